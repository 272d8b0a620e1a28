//! Intersect stage: the closest hit of every live path's ray. Camera rays (the first
//! bounce: a wave's consecutive slots are one pixel's samples) go through the 8-wide BVH
//! in packets of [`PACKET`], which gives each ray exactly its single-ray hit; later
//! bounces are incoherent and go one by one. Kept apart from shading so a profile can tell
//! traversal from the rest.

use super::Wavefront;
use super::batch::PathBatch;
use crate::stats::RayStats;

/// Rays per packet.
pub const PACKET: usize = 16;

impl Wavefront<'_> {
    pub(super) fn intersect(&self, batch: &mut PathBatch, coherent: bool, stats: &mut RayStats) {
        for &i in &batch.live {
            stats.max_depth = stats.max_depth.max(batch.depth[i as usize]);
        }
        if coherent && self.world.packets_apply() {
            for chunk in batch.live.chunks(PACKET) {
                let n = chunk.len();
                // Short chunks repeat their last ray (its answer is the same).
                let rays = std::array::from_fn(|k| batch.ray[chunk[k.min(n - 1)] as usize]);
                let hits = self.world.intersect_packet::<PACKET>(&rays);
                for (k, &i) in chunk.iter().enumerate() {
                    batch.hit[i as usize] = hits[k];
                }
            }
            return;
        }
        for &i in &batch.live {
            let i = i as usize;
            batch.hit[i] = self.world.intersect(&batch.ray[i]);
        }
    }
}
