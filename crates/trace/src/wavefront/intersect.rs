//! Intersect stage: the closest hit of every live path's ray, through the world's
//! single-ray queries (the 8-wide BVH picked at run time). Kept apart from shading so a
//! profile can tell traversal from the rest.

use super::Wavefront;
use super::batch::PathBatch;
use crate::stats::RayStats;

impl Wavefront<'_> {
    pub(super) fn intersect(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        for &i in &batch.live {
            let i = i as usize;
            stats.max_depth = stats.max_depth.max(batch.depth[i]);
            batch.hit[i] = self.world.intersect(&batch.ray[i]);
        }
    }
}
