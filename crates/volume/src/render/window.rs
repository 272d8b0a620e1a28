//! A brick of a larger volume ray cast on its own, as sort-last rendering does
//! (crates/distributed): the brick's rays take exactly the sample positions that rays
//! through the whole volume take inside the brick's part of it, so that the bricks' images
//! composited in visibility order give the whole volume's image (to rounding, and but for
//! early ray termination, which each brick does alone).
//!
//! Sample positions are those of [`Positions`] over the ray's span through the *whole*
//! volume's box; the brick keeps those in its own box, half-open along the ray (a sample
//! exactly on a cut belongs to the brick the ray enters there). The brick's volume may hold
//! more samples than its own box (a ghost layer), so that interpolation and gradients near
//! its faces read the same samples the whole volume's would.

use super::raycast::Positions;
use glam::Vec3;

/// Where a brick lies in the whole volume, in the brick volume's voxel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleWindow {
    /// The whole volume's box of sample centres.
    pub full_lo: Vec3,
    pub full_hi: Vec3,
    /// The part of it whose sample positions this brick renders.
    pub own_lo: Vec3,
    pub own_hi: Vec3,
    /// Distance between samples in world units: the ray caster's step (in voxel lengths)
    /// times the voxel length. Rendering with another step breaks the correspondence.
    pub dt: f32,
}

/// The span `t0..t1` of `o + d t` inside the box `lo..=hi`, or `None`.
#[inline]
fn slab(o: Vec3, d: Vec3, lo: Vec3, hi: Vec3, mut t0: f32, mut t1: f32) -> Option<(f32, f32)> {
    for a in 0..3 {
        if d[a].abs() < 1e-12 {
            if o[a] < lo[a] || o[a] > hi[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[a];
        let (mut ta, mut tb) = ((lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
    }
    (t1 > t0).then_some((t0, t1))
}

impl SampleWindow {
    /// The span to ray cast, `t0..t1` within `t_min..t_max`: its samples (at the ray
    /// caster's spacing from `t0`) are the whole volume's samples in this brick.
    pub(crate) fn clip(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let (g0, g1) = slab(o, d, self.full_lo, self.full_hi, t_min, t_max)?;
        let (a, b) = slab(o, d, self.own_lo, self.own_hi, g0, g1)?;
        let pos = Positions::new(g0, g1, self.dt);
        let first = if a <= g0 { 0 } else { pos.first_at_or_after(a) };
        let end = if b >= g1 { pos.n } else { pos.first_at_or_after(b).min(pos.n) };
        if end <= first {
            return None;
        }
        let t0 = if first == 0 { g0 } else { g0 + first as f32 * self.dt };
        let t1 = if end == pos.n { g1 } else { g0 + end as f32 * self.dt };
        Some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two bricks split at x = 5 of a 0..=10 volume share out a ray's samples: the same
    /// positions as the whole span, each once.
    #[test]
    fn bricks_take_the_whole_rays_samples_once() {
        let (o, d, dt) = (Vec3::new(-3.0, 0.5, 0.5), Vec3::new(1.0, 0.0, 0.0), 0.7);
        let full = (Vec3::ZERO, Vec3::splat(10.0));
        let whole = Positions::new(3.0, 13.0, dt);
        let want: Vec<f32> = (0..whole.n).map(|i| whole.pos(i)).collect();
        let mut got = Vec::new();
        for (lo, hi) in [(0.0, 5.0), (5.0, 10.0)] {
            let w = SampleWindow {
                full_lo: full.0,
                full_hi: full.1,
                own_lo: Vec3::new(lo, 0.0, 0.0),
                own_hi: Vec3::new(hi, 10.0, 10.0),
                dt,
            };
            let (t0, t1) = w.clip(o, d, 0.0, f32::INFINITY).expect("crosses");
            let p = Positions::new(t0, t1, dt);
            got.extend((0..p.n).map(|i| p.pos(i)));
        }
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
        }
    }
}
