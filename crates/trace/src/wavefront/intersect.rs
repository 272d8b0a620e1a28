//! Intersect stage: the closest hit of every live path's ray, through the world's
//! single-ray queries (the 8-wide BVH, AVX2 or SSE chosen at run time). Kept apart from
//! shading so a profile can tell traversal from the rest.
//!
//! Packets did not pay: camera rays in 16-ray packets (a wave's consecutive slots are one
//! pixel's samples) through the 8-wide BVH's packet traversal took 3% more instructions
//! than single rays on the Cornell box (callgrind, 64 x 64 at 64 spp), and shadow feelers
//! of the first bounce 16% more, so both go one ray at a time.

use super::Wavefront;
use super::batch::PathBatch;
use crate::stats::RayStats;

impl Wavefront<'_> {
    #[inline(never)] // (a stage of its own in profiles)
    pub(super) fn intersect(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        for &i in &batch.live {
            let i = i as usize;
            stats.max_depth = stats.max_depth.max(batch.depth[i]);
            batch.hit[i] = self.world.intersect(&batch.ray[i]);
        }
    }
}
