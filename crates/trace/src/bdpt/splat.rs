//! A whole-image buffer that light paths from every thread add to at once (light tracing,
//! strategy t = 1, lands anywhere on the film).
//!
//! Sums are kept in fixed point in atomic integers: integer addition is associative, so the
//! image is the same whatever order the threads add in, and a render is the same at any
//! thread count. At 2^-24 per unit, a pixel holds sums up to 10^12 before it would wrap;
//! single splats are capped far below that, and non-finite ones dropped.

use glam::Vec2;
use prism_core::Rgb;
use std::sync::atomic::{AtomicU64, Ordering};

const SCALE: f64 = (1u64 << 24) as f64;
/// The largest single splat kept (a firefly beyond it would only be noise).
const MAX_SPLAT: f32 = 1e8;

pub struct SplatBuffer {
    width: usize,
    height: usize,
    sums: Vec<AtomicU64>,
}

impl SplatBuffer {
    pub fn new(width: usize, height: usize) -> Self {
        SplatBuffer { width, height, sums: (0..width * height * 3).map(|_| AtomicU64::new(0)).collect() }
    }

    /// Add `l` to the pixel that film position `p` (continuous pixels) falls in.
    #[inline]
    pub fn add(&self, p: Vec2, l: Rgb) {
        if !(p.x >= 0.0 && p.y >= 0.0) {
            return;
        }
        let (x, y) = (p.x as usize, p.y as usize);
        if x >= self.width || y >= self.height || !l.is_finite() {
            return;
        }
        let i = (y * self.width + x) * 3;
        for (c, v) in [l.x, l.y, l.z].into_iter().enumerate() {
            if v > 0.0 {
                let q = (v.min(MAX_SPLAT) as f64 * SCALE) as u64;
                self.sums[i + c].fetch_add(q, Ordering::Relaxed);
            }
        }
    }

    /// The sums, pixel by pixel.
    pub fn to_rgb(&self) -> Vec<[f32; 3]> {
        self.sums
            .chunks_exact(3)
            .map(|c| {
                let v = |k: usize| (c[k].load(Ordering::Relaxed) as f64 / SCALE) as f32;
                [v(0), v(1), v(2)]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Sums are exact to the fixed-point unit and the same in any order of adding.
    #[test]
    fn sums_do_not_depend_on_the_order_of_adding() {
        let values: Vec<f32> = (0..10_000).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 + 1e-7).collect();
        let a = SplatBuffer::new(2, 1);
        let b = SplatBuffer::new(2, 1);
        values.par_iter().for_each(|&v| a.add(Vec2::new(1.5, 0.5), Rgb::splat(v)));
        values.iter().rev().for_each(|&v| b.add(Vec2::new(1.5, 0.5), Rgb::splat(v)));
        assert_eq!(a.to_rgb(), b.to_rgb());
        let want: f64 = values.iter().map(|&v| v as f64).sum();
        assert!((a.to_rgb()[1][0] as f64 - want).abs() < 1e-3 * want);
        assert_eq!(a.to_rgb()[0], [0.0; 3]);
        // Off the film, and non-finite light, is dropped.
        a.add(Vec2::new(2.0, 0.5), Rgb::ONE);
        a.add(Vec2::new(0.5, 0.5), Rgb::splat(f32::NAN));
        assert_eq!(a.to_rgb()[0], [0.0; 3]);
    }
}
