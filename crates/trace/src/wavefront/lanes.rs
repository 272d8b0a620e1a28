//! Eight paths per instruction: `wide::f32x8` lanes and 3-vectors of them, with gathers
//! from the per-path arrays and scatters back.
//!
//! `wide` picks its instructions when it is compiled: on a baseline x86-64 build an `f32x8`
//! is a pair of SSE registers, with `-C target-cpu` of an AVX2 machine one AVX register.
//! Arithmetic is IEEE single precision per lane with no fused multiply-add, in the order
//! the scalar path tracer uses, so a lane computes what the scalar code computes.

use glam::Vec3A;
use wide::f32x8;

/// Paths shaded per instruction.
pub const W: usize = 8;

pub type F = f32x8;

/// Lane `k` of `v`.
#[inline(always)]
pub fn lane(v: F, k: usize) -> f32 {
    v.as_array()[k]
}

/// A lane vector from one number per lane.
#[inline(always)]
pub fn gather(f: impl FnMut(usize) -> f32) -> F {
    F::from_array(std::array::from_fn::<f32, W, _>(f))
}

/// Eight 3-vectors, one per lane.
#[derive(Clone, Copy, Debug)]
pub struct V3 {
    pub x: F,
    pub y: F,
    pub z: F,
}

impl V3 {
    /// One vector per lane, from `f(lane)`.
    #[inline(always)]
    pub fn gather(mut f: impl FnMut(usize) -> Vec3A) -> V3 {
        let v: [Vec3A; W] = std::array::from_fn(&mut f);
        V3 { x: gather(|k| v[k].x), y: gather(|k| v[k].y), z: gather(|k| v[k].z) }
    }

    #[inline(always)]
    pub fn get(&self, k: usize) -> Vec3A {
        Vec3A::new(lane(self.x, k), lane(self.y, k), lane(self.z, k))
    }

    #[inline(always)]
    pub fn dot(self, o: V3) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    pub fn scale(self, s: F) -> V3 {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }

    /// Per lane `if mask { a } else { b }`.
    #[inline(always)]
    pub fn select(mask: F, a: V3, b: V3) -> V3 {
        V3 { x: mask.select(a.x, b.x), y: mask.select(a.y, b.y), z: mask.select(a.z, b.z) }
    }

    #[inline(always)]
    pub fn max_element(self) -> F {
        self.x.max(self.y).max(self.z)
    }

    #[inline(always)]
    pub fn abs_max_element(self) -> F {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }
}

impl std::ops::Mul for V3 {
    type Output = V3;
    #[inline(always)]
    fn mul(self, o: V3) -> V3 {
        V3 { x: self.x * o.x, y: self.y * o.y, z: self.z * o.z }
    }
}

impl std::ops::Add for V3 {
    type Output = V3;
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl std::ops::Neg for V3 {
    type Output = V3;
    #[inline(always)]
    fn neg(self) -> V3 {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
}

/// `prism_core::shape::orthonormal_basis` in lanes (Duff et al. 2017): two tangents that
/// make a right-handed frame with the unit normal `n`.
#[inline(always)]
pub fn orthonormal_basis(n: V3) -> (V3, V3) {
    let one = F::splat(1.0);
    let sign = one.copysign(n.z);
    let a = -one / (sign + n.z);
    let b = n.x * n.y * a;
    (
        V3 { x: one + sign * n.x * n.x * a, y: sign * b, z: -sign * n.x },
        V3 { x: b, y: sign + n.y * n.y * a, z: -n.y },
    )
}

/// `prism_core::ray::offset_origin` in lanes: `p` moved off its surface along `n`, by an
/// amount that grows with the coordinates' size.
#[inline(always)]
pub fn offset_origin(p: V3, n: V3) -> V3 {
    let scale = p.abs_max_element().max(F::splat(1.0));
    p + n.scale(scale * F::splat(2e-5))
}

/// `(sin x, cos x)` for `|x| <= pi/4` by the series `prism_core::sampling` uses.
#[inline(always)]
fn sin_cos_quarter(x: F) -> (F, F) {
    let x2 = x * x;
    let s = x
        * (F::splat(1.0)
            + x2 * (F::splat(-1.0 / 6.0) + x2 * (F::splat(1.0 / 120.0) + x2 * F::splat(-1.0 / 5040.0))));
    let c = F::splat(1.0)
        + x2 * (F::splat(-0.5)
            + x2 * (F::splat(1.0 / 24.0) + x2 * (F::splat(-1.0 / 720.0) + x2 * F::splat(1.0 / 40320.0))));
    (s, c)
}

/// `prism_core::sampling::cosine_hemisphere` in lanes: Shirley and Chiu's concentric map of
/// the square onto the disc, lifted to the hemisphere around +z (pdf cos / pi).
#[inline(always)]
pub fn cosine_hemisphere(ux: F, uy: F) -> V3 {
    let (zero, one, two) = (F::splat(0.0), F::splat(1.0), F::splat(2.0));
    let (ox, oy) = (ux * two - one, uy * two - one);
    let x_major = ox.abs().simd_gt(oy.abs());
    // The ratio of the minor to the major coordinate, and the major one's value.
    let (num, den) = (x_major.select(oy, ox), x_major.select(ox, oy));
    let centre = ox.simd_eq(zero) & oy.simd_eq(zero);
    let ratio = centre.select(zero, num / den);
    let (s, c) = sin_cos_quarter(F::splat(std::f32::consts::FRAC_PI_4) * ratio);
    let r = centre.select(zero, den);
    let (dx, dy) = (x_major.select(c, s) * r, x_major.select(s, c) * r);
    let z = (one - (dx * dx + dy * dy)).max(zero).sqrt();
    V3 { x: dx, y: dy, z }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    /// The lanes compute what the scalar functions compute, bit for bit.
    #[test]
    fn lanes_equal_the_scalar_functions() {
        let mut s = prism_core::sampling::Sampler::new(7, 0, 0);
        for _ in 0..200 {
            let u: [Vec2; W] = std::array::from_fn(|_| s.next_2d());
            let mut u2 = u;
            u2[3] = Vec2::splat(0.5); // the disc's centre
            u2[5] = Vec2::new(0.5, 0.9);
            let d = cosine_hemisphere(gather(|k| u2[k].x), gather(|k| u2[k].y));
            for (k, &u) in u2.iter().enumerate() {
                assert_eq!(d.get(k), prism_core::sampling::cosine_hemisphere(u), "lane {k}");
            }
            let n = V3::gather(|k| prism_core::sampling::uniform_sphere(u[k]));
            let (a, b) = orthonormal_basis(n);
            for k in 0..W {
                let (sa, sb) = prism_core::shape::orthonormal_basis(n.get(k));
                assert_eq!((a.get(k), b.get(k)), (sa, sb));
                let p = n.get(k) * 3.0;
                let o = offset_origin(V3::gather(|_| p), n);
                assert_eq!(o.get(k), prism_core::ray::offset_origin(p, n.get(k)));
            }
        }
    }
}
