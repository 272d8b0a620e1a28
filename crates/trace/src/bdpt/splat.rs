//! A whole-image buffer that light paths from every thread add to at once (light tracing,
//! strategy t = 1, lands anywhere on the film).
//!
//! Sums are kept in fixed point in atomic integers: integer addition is associative, so the
//! image is the same whatever order the threads add in, and a render is the same at any
//! thread count. At 2^-24 per unit, a pixel holds sums up to 10^12 before it would wrap;
//! single splats are capped far below that, and non-finite ones dropped.
//!
//! A splat is spread over the pixels the film's reconstruction filter reaches, with the
//! filter's weights normalised to sum to one: the camera strategies' samples are filtered
//! the same way (normalised by their weights), so both kinds blur the image alike. With a
//! box filter a splat lands in one pixel.

use glam::Vec2;
use prism_core::{Filter, Rgb};
use std::sync::atomic::{AtomicU64, Ordering};

const SCALE: f64 = (1u64 << 24) as f64;
/// The largest single splat kept (a firefly beyond it would only be noise).
const MAX_SPLAT: f32 = 1e8;

pub struct SplatBuffer {
    width: usize,
    height: usize,
    filter: Filter,
    sums: Vec<AtomicU64>,
}

/// Most filter taps along one axis (as the film allows).
const TAPS: usize = 34;

impl SplatBuffer {
    pub fn new(width: usize, height: usize, filter: Filter) -> Self {
        let sums = (0..width * height * 3).map(|_| AtomicU64::new(0)).collect();
        SplatBuffer { width, height, filter, sums }
    }

    /// Add `l` seen at film position `p` (continuous pixels), spread by the filter.
    #[inline]
    pub fn add(&self, p: Vec2, l: Rgb) {
        let inside = p.x >= 0.0 && p.y >= 0.0 && p.x < self.width as f32 && p.y < self.height as f32;
        if !(inside && l.is_finite()) || l.max_element() <= 0.0 {
            return;
        }
        let r = self.filter.radius();
        let (lo_x, hi_x) = ((p.x - 0.5 - r).ceil() as i64, (p.x - 0.5 + r).floor() as i64);
        let (lo_y, hi_y) = ((p.y - 0.5 - r).ceil() as i64, (p.y - 0.5 + r).floor() as i64);
        let (nx, ny) = ((hi_x - lo_x + 1).max(0) as usize, (hi_y - lo_y + 1).max(0) as usize);
        if nx == 0 || ny == 0 || nx > TAPS || ny > TAPS {
            return;
        }
        let (mut wx, mut wy) = ([0f32; TAPS], [0f32; TAPS]);
        self.filter.row(p.x - (lo_x as f32 + 0.5), &mut wx[..nx]);
        self.filter.row(p.y - (lo_y as f32 + 0.5), &mut wy[..ny]);
        let total = wx[..nx].iter().sum::<f32>() * wy[..ny].iter().sum::<f32>();
        if total <= 0.0 {
            return;
        }
        let l = l.min(Rgb::splat(MAX_SPLAT)) / total;
        for (ky, &fy) in wy[..ny].iter().enumerate() {
            let y = lo_y + ky as i64;
            if fy <= 0.0 || y < 0 || y >= self.height as i64 {
                continue;
            }
            for (kx, &fx) in wx[..nx].iter().enumerate() {
                let x = lo_x + kx as i64;
                if fx <= 0.0 || x < 0 || x >= self.width as i64 {
                    continue;
                }
                let i = (y as usize * self.width + x as usize) * 3;
                let w = (fx * fy) as f64 * SCALE;
                for (c, v) in [l.x, l.y, l.z].into_iter().enumerate() {
                    if v > 0.0 {
                        self.sums[i + c].fetch_add((v as f64 * w) as u64, Ordering::Relaxed);
                    }
                }
            }
        }
    }

    /// The sums, pixel by pixel.
    pub fn to_rgb(&self) -> Vec<[f32; 3]> {
        rgb_from_raw(&self.raw_sums())
    }

    /// The fixed-point sums themselves (three per pixel, row by row): buffers filled apart
    /// (by processes each tracing some tiles) add up as integers, wrapping, to exactly the
    /// sums one buffer would hold.
    pub fn raw_sums(&self) -> Vec<u64> {
        self.sums.iter().map(|s| s.load(Ordering::Relaxed)).collect()
    }
}

/// Colours, pixel by pixel, from [`SplatBuffer::raw_sums`] (as [`SplatBuffer::to_rgb`]).
pub fn rgb_from_raw(raw: &[u64]) -> Vec<[f32; 3]> {
    raw.chunks_exact(3)
        .map(|c| {
            let v = |k: usize| (c[k] as f64 / SCALE) as f32;
            [v(0), v(1), v(2)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Sums are exact to the fixed-point unit and the same in any order of adding.
    #[test]
    fn sums_do_not_depend_on_the_order_of_adding() {
        let values: Vec<f32> = (0..10_000).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 + 1e-7).collect();
        let a = SplatBuffer::new(2, 1, Filter::Box);
        let b = SplatBuffer::new(2, 1, Filter::Box);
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

#[cfg(test)]
mod filter_tests {
    use super::*;

    /// A splat spreads over the filter's reach with weights that sum to one.
    #[test]
    fn a_filtered_splat_keeps_its_light() {
        let b = SplatBuffer::new(16, 16, Filter::Gaussian { sigma: 0.5, radius: 2.0 });
        b.add(Vec2::new(7.3, 8.6), Rgb::splat(2.0));
        let sums = b.to_rgb();
        let total: f32 = sums.iter().map(|p| p[0]).sum();
        assert!((total - 2.0).abs() < 1e-4, "{total}");
        assert!(sums.iter().filter(|p| p[0] > 0.0).count() > 4);
        // The pixel under the point gets the most.
        let best = (0..256).max_by(|&i, &j| sums[i][0].total_cmp(&sums[j][0])).unwrap();
        assert_eq!((best % 16, best / 16), (7, 8));
    }
}
