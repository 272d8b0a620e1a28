//! Random numbers and the warps that turn them into samples.
//!
//! Numbers come from a counter-based hash of (seed, pixel, sample index, dimension), not from
//! a stream that threads share or split: the value a pixel sees never depends on which thread
//! rendered it or in what order, so images are identical at any thread count.

use glam::{Vec2, Vec3A};
use std::f32::consts::{FRAC_PI_4, PI, TAU};

/// A strong 64-bit mix (the SplitMix64 finaliser).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random numbers of one camera sample: pixel `pixel` (a linear index), sample `index`.
/// Each call to `next_*` uses the next dimension.
#[derive(Clone, Debug)]
pub struct Sampler {
    key: u64,
    dim: u64,
}

impl Sampler {
    pub fn new(seed: u64, pixel: u64, index: u64) -> Self {
        let key = mix64(mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(pixel)).wrapping_add(index));
        Sampler { key, dim: 0 }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.dim += 1;
        mix64(self.key.wrapping_add(self.dim.wrapping_mul(0x9e37_79b9_7f4a_7c15)))
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// Shirley and Chiu's concentric map of the unit square onto the unit disc: area-preserving
/// and low distortion, so stratified squares stay stratified on the lens.
#[inline]
pub fn concentric_disc(u: Vec2) -> Vec2 {
    let o = u * 2.0 - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - FRAC_PI_4 * (o.x / o.y))
    };
    Vec2::new(theta.cos(), theta.sin()) * r
}

/// Uniform point in a regular polygon with `n` vertices inscribed in the unit circle, the first
/// at angle `rotation`: pick one of the n triangles fanned from the centre, then a uniform
/// point in it.
#[inline]
pub fn regular_polygon(n: u32, rotation: f32, u: Vec2) -> Vec2 {
    let n = n.max(3);
    let k = ((u.x * n as f32) as u32).min(n - 1);
    let ux = u.x * n as f32 - k as f32;
    let a0 = rotation + TAU * k as f32 / n as f32;
    let a1 = a0 + TAU / n as f32;
    let b = uniform_triangle(Vec2::new(ux, u.y));
    Vec2::from_angle(a0) * b.x + Vec2::from_angle(a1) * b.y
}

/// Barycentrics (b1, b2) of a uniform point on a triangle (b0 = 1 - b1 - b2).
#[inline]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let s = u.x.sqrt();
    Vec2::new(1.0 - s, u.y * s)
}

/// Cosine-weighted direction on the hemisphere around +z; pdf = cos(theta) / pi.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disc(u);
    Vec3A::new(d.x, d.y, (1.0 - d.length_squared()).max(0.0).sqrt())
}

/// Uniform direction on the unit sphere; pdf = 1 / (4 pi).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3A {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampler_is_deterministic_and_uniform() {
        let mut a = Sampler::new(7, 100, 3);
        let mut b = Sampler::new(7, 100, 3);
        let xs: Vec<f32> = (0..1000).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..1000).map(|_| b.next_f32()).collect();
        assert_eq!(xs, ys);
        assert_ne!(Sampler::new(7, 101, 3).next_f32(), Sampler::new(7, 100, 3).next_f32());
        // Mean and a coarse histogram of many keys' first numbers.
        let mut hist = [0u32; 10];
        let n = 100_000;
        let mut sum = 0.0f64;
        for p in 0..n {
            let x = Sampler::new(1, p, 0).next_f32();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
            hist[(x * 10.0) as usize] += 1;
        }
        assert!((sum / n as f64 - 0.5).abs() < 0.005);
        for h in hist {
            assert!((h as f64 - n as f64 / 10.0).abs() < 0.03 * n as f64 / 10.0 * 3.0);
        }
    }

    #[test]
    fn warps_stay_in_their_domains_and_are_uniform() {
        let mut s = Sampler::new(3, 0, 0);
        let (mut in_half, n) = (0, 20_000);
        for _ in 0..n {
            let d = concentric_disc(s.next_2d());
            assert!(d.length() <= 1.0 + 1e-6);
            if d.length_squared() < 0.5 {
                in_half += 1;
            }
            let h = cosine_hemisphere(s.next_2d());
            assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-5);
            assert!((uniform_sphere(s.next_2d()).length() - 1.0).abs() < 1e-5);
            let p = regular_polygon(6, 0.0, s.next_2d());
            // Inside the hexagon: within the apothem along every edge normal.
            for k in 0..6 {
                let mid = Vec2::from_angle(TAU * (k as f32 + 0.5) / 6.0);
                assert!(p.dot(mid) <= (TAU / 12.0).cos() + 1e-5);
            }
        }
        // Half the disc's area lies within radius sqrt(1/2).
        assert!((in_half as f64 / n as f64 - 0.5).abs() < 0.02);
    }
}
