//! `--method raycast`: primary rays only, shaded by local illumination (section 6, steps 1
//! and 2). Area lights get one shadow feeler per camera sample by default, so more samples
//! per pixel soften their shadows; point, spot and directional lights cast hard shadows.

use crate::local::Local;
use crate::stats::RayStats;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};

pub struct Raycast<'a> {
    pub local: Local<'a>,
    pub background: Rgb,
    /// Replaces `background` when set.
    pub env: Option<&'a crate::envmap::EnvMap>,
}

impl Raycast<'_> {
    /// Radiance along a camera ray.
    pub fn radiance(&self, ray: &Ray, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let Some(hit) = self.local.world.intersect(ray) else {
            return self.env.map_or(self.background, |e| e.radiance(ray.dir));
        };
        stats.max_depth = stats.max_depth.max(1);
        self.local.shade(&hit, -ray.dir, hit.t, sampler, stats)
    }
}
