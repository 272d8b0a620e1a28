//! Counts of what a render did, because the notes ask how fast secondary rays multiply.

use std::ops::AddAssign;

/// Rays by kind. Each tile counts its own and the totals are summed, so no atomics are
/// touched per ray.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
    pub refraction: u64,
    pub max_depth: u32,
}

impl RayStats {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection + self.refraction
    }
}

impl AddAssign for RayStats {
    fn add_assign(&mut self, o: Self) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.max_depth = self.max_depth.max(o.max_depth);
    }
}
