//! Shadow stage: the bounce's queued feelers as one any-hit stream (each stops at its first
//! blocker); an unblocked one adds its contribution to its path. A path's feelers are
//! queued in the order the scalar tracer adds their light, so its sums keep that order.
//! (Packets did not pay: see `intersect`.)

use super::Wavefront;
use super::batch::PathBatch;
use crate::stats::RayStats;

impl Wavefront<'_> {
    #[inline(never)] // (a stage of its own in profiles)
    pub(super) fn trace_shadows(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        stats.shadow += batch.shadows.len() as u64;
        for s in &batch.shadows {
            if !self.world.occluded(&s.ray) {
                batch.l[s.path as usize] += s.contribution;
            }
        }
        batch.shadows.clear();
    }
}
