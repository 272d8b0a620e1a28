//! Moving contents (section 11.7's question): a BVH kept over primitives that move between
//! frames. Refitting keeps the tree and only recomputes boxes, which is linear and cheap,
//! but as primitives drift from where the tree grouped them, boxes grow and overlap and every
//! ray pays for it. Rebuilding restores a good tree at the price of a full SAH build.
//!
//! The policy here measures instead of guessing: after each refit the tree's SAH cost (the
//! expected work per ray) is compared with its cost right after the last build, and the tree
//! is rebuilt once it has grown by more than a chosen factor. Coherent motion (a rigid object
//! moving) never triggers it; primitives that scatter do, as soon as refitting stops paying.

use prism_core::Aabb;

use crate::bvh::Bvh;

/// When to rebuild instead of refitting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RebuildPolicy {
    /// Refit only (the tree's shape is kept for ever).
    NeverRebuild,
    /// Rebuild on every update.
    AlwaysRebuild,
    /// Refit, and rebuild when the SAH cost exceeds `factor` times its value after the last
    /// build (e.g. 1.5: rays may get up to 50% more expensive before a rebuild).
    CostGrowth(f32),
}

impl Default for RebuildPolicy {
    fn default() -> Self {
        RebuildPolicy::CostGrowth(1.5)
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Update {
    Refit { cost: f32 },
    Rebuilt { refit_cost: f32, cost: f32 },
}

/// Counts over the life of a [`DynamicBvh`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DynamicStats {
    pub updates: usize,
    pub rebuilds: usize,
    /// Sum of the SAH cost after each update (divide by `updates` for the mean).
    pub cost_sum: f64,
}

/// A BVH over moving primitives with a rebuild-versus-refit policy.
#[derive(Debug)]
pub struct DynamicBvh {
    bvh: Bvh,
    built_cost: f32,
    policy: RebuildPolicy,
    stats: DynamicStats,
}

impl DynamicBvh {
    pub fn new(bounds: &[Aabb], policy: RebuildPolicy) -> DynamicBvh {
        let bvh = Bvh::build(bounds);
        let built_cost = bvh.stats().sah_cost;
        DynamicBvh { bvh, built_cost, policy, stats: DynamicStats::default() }
    }

    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    pub fn stats(&self) -> DynamicStats {
        self.stats
    }

    /// The primitives have moved to `bounds` (one box per primitive, as at construction):
    /// refit, and rebuild if the policy says so.
    pub fn update(&mut self, bounds: &[Aabb]) -> Update {
        self.stats.updates += 1;
        let result = if self.policy == RebuildPolicy::AlwaysRebuild {
            self.rebuild(bounds, f32::NAN)
        } else {
            self.bvh.refit(bounds);
            let cost = self.bvh.stats().sah_cost;
            match self.policy {
                RebuildPolicy::CostGrowth(f) if cost > f * self.built_cost => self.rebuild(bounds, cost),
                _ => Update::Refit { cost },
            }
        };
        self.stats.cost_sum += match result {
            Update::Refit { cost } | Update::Rebuilt { cost, .. } => cost as f64,
        };
        result
    }

    fn rebuild(&mut self, bounds: &[Aabb], refit_cost: f32) -> Update {
        self.bvh = Bvh::build(bounds);
        self.built_cost = self.bvh.stats().sah_cost;
        self.stats.rebuilds += 1;
        Update::Rebuilt { refit_cost, cost: self.built_cost }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use prism_core::Ray;
    use prism_core::shape::Sphere;

    fn spheres(centres: &[Vec3A]) -> Vec<Aabb> {
        centres.iter().map(|&c| Aabb::new(c - Vec3A::splat(0.1), c + Vec3A::splat(0.1))).collect()
    }

    /// A deterministic scatter: each sphere flies off in its own direction.
    fn scattered(n: usize, t: f32) -> Vec<Vec3A> {
        (0..n)
            .map(|i| {
                let h = |k: u64| {
                    let mut x = (i as u64) << 8 | k;
                    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                    ((x ^ (x >> 31)) >> 40) as f32 / 16777216.0
                };
                let start = Vec3A::new(h(1), h(2), h(3)) * 4.0;
                let dir = Vec3A::new(h(4) - 0.5, h(5) - 0.5, h(6) - 0.5) * 8.0;
                start + dir * t
            })
            .collect()
    }

    fn closest(bvh: &Bvh, centres: &[Vec3A], ray: &Ray) -> Option<(u32, f32)> {
        bvh.closest_hit(ray, |p, r| Sphere::new(centres[p as usize], 0.1).intersect(r).map(|h| h.t))
    }

    #[test]
    fn coherent_motion_only_refits_and_scattering_rebuilds() {
        let n = 2000;
        // A rigid translation: the tree stays as good as new.
        let c0 = scattered(n, 0.0);
        let mut d = DynamicBvh::new(&spheres(&c0), RebuildPolicy::CostGrowth(1.2));
        for k in 1..=10 {
            let moved: Vec<Vec3A> = c0.iter().map(|c| *c + Vec3A::X * k as f32).collect();
            assert!(matches!(d.update(&spheres(&moved)), Update::Refit { .. }));
        }
        assert_eq!(d.stats().rebuilds, 0);
        // Scattering: refitting alone lets the cost grow without bound; the policy holds it.
        let mut refit = DynamicBvh::new(&spheres(&c0), RebuildPolicy::NeverRebuild);
        let mut policy = DynamicBvh::new(&spheres(&c0), RebuildPolicy::CostGrowth(1.5));
        let mut always = DynamicBvh::new(&spheres(&c0), RebuildPolicy::AlwaysRebuild);
        for k in 1..=20 {
            let c = scattered(n, k as f32 * 0.05);
            let b = spheres(&c);
            refit.update(&b);
            policy.update(&b);
            always.update(&b);
            let fresh = always.bvh().stats().sah_cost;
            let kept = policy.bvh().stats().sah_cost;
            assert!(kept <= 1.5 * policy.built_cost + 1e-3, "frame {k}: {kept}");
            assert!(kept <= 1.5 * fresh * 1.05, "frame {k}: policy {kept} vs fresh {fresh}");
            // Every tree still answers exactly (refit keeps queries correct).
            for j in 0..50 {
                let o = Vec3A::new(-5.0, j as f32 * 0.1 - 1.0, 2.0);
                let ray = Ray::new(o, (Vec3A::new(2.0, 2.0, 2.0) - o).normalize());
                let want = (0..n as u32)
                    .filter_map(|p| Sphere::new(c[p as usize], 0.1).intersect(&ray).map(|h| (p, h.t)))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                for t in [&refit, &policy, &always] {
                    assert_eq!(closest(t.bvh(), &c, &ray).map(|h| h.0), want.map(|h| h.0));
                }
            }
        }
        let mean = |d: &DynamicBvh| d.stats().cost_sum / d.stats().updates as f64;
        println!(
            "mean SAH cost: refit only {:.1}, policy {:.1} ({} rebuilds), always {:.1}",
            mean(&refit),
            mean(&policy),
            policy.stats().rebuilds,
            mean(&always)
        );
        assert!(mean(&refit) > 2.0 * mean(&always), "scattering must degrade a refit-only tree");
        assert!(policy.stats().rebuilds > 0 && policy.stats().rebuilds < 20);
        assert!(mean(&policy) < 0.75 * mean(&refit));
    }
}
