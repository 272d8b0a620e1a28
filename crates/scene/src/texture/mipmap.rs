//! Mip-map pyramids for image textures, and trilinear lookups in them.
//!
//! Each level halves the previous one (rounding down, never below 1) with an exact box filter:
//! an output texel is the area-weighted mean of the source texels its footprint covers. For even
//! sizes that is the usual 2x2 average; for an odd size `n` shrinking to `m = n / 2` each output
//! covers `n / m` source texels (three taps, the outer two partly), so every level keeps the
//! image's mean exactly and the 1x1 top is the mean of the whole image, whatever its size.

use super::bilinear;
use glam::Vec2;
use prism_core::{HdrImage, Rgb};
use std::fmt;
use std::sync::Arc;

/// A mip-map pyramid: level 0 is the image itself (shared, not copied), each further level is
/// half the size of the one before (rounding down, at least 1), the last one is 1x1.
#[derive(Clone, PartialEq)]
pub struct MipMap {
    base: Arc<HdrImage>,
    coarser: Vec<HdrImage>,
}

impl MipMap {
    /// Build the pyramid down to 1x1. An empty image (or one whose pixel buffer does not match
    /// its size) gets no coarser levels.
    pub fn new(base: Arc<HdrImage>) -> MipMap {
        let mut coarser: Vec<HdrImage> = Vec::new();
        loop {
            let last = coarser.last().unwrap_or(&base);
            let (w, h) = (last.width, last.height);
            if w == 0 || h == 0 || (w == 1 && h == 1) || last.pixels.len() != w * h {
                break;
            }
            let next = downsample(last);
            coarser.push(next);
        }
        MipMap { base, coarser }
    }

    /// The number of levels (1 + floor(log2(max(width, height))) for a non-empty image).
    pub fn levels(&self) -> usize {
        1 + self.coarser.len()
    }

    /// Level `i` (0 = the full-size image). Panics if `i >= self.levels()`.
    pub fn level(&self, i: usize) -> &HdrImage {
        if i == 0 { &self.base } else { &self.coarser[i - 1] }
    }

    /// The (fractional) level for a lookup whose footprint is `footprint` uv units wide:
    /// log2(footprint * max(width, height)) clamped to [0, levels - 1]; 0 when `footprint` is
    /// zero, negative or NaN.
    pub fn lod(&self, footprint: f32) -> f32 {
        let size = self.base.width.max(self.base.height) as f32;
        if footprint.is_nan() || footprint <= 0.0 || size == 0.0 {
            return 0.0;
        }
        (footprint * size).log2().clamp(0.0, (self.levels() - 1) as f32)
    }

    /// Trilinear lookup: bilinear (wrapping) in the two levels around [`MipMap::lod`], blended
    /// linearly between them. With `footprint <= 0` or NaN this is exactly a bilinear lookup of
    /// level 0.
    pub fn lookup(&self, uv: Vec2, footprint: f32) -> Rgb {
        let lambda = self.lod(footprint);
        let lower = lambda.floor();
        let t = lambda - lower;
        let i = lower as usize;
        let c = bilinear(self.level(i), uv);
        if t > 0.0 && i + 1 < self.levels() { c.lerp(bilinear(self.level(i + 1), uv), t) } else { c }
    }
}

impl fmt::Debug for MipMap {
    /// Level sizes only: the pixels of level 0 are already in the texture's `image`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sizes: Vec<(usize, usize)> =
            (0..self.levels()).map(|i| (self.level(i).width, self.level(i).height)).collect();
        f.debug_struct("MipMap").field("levels", &sizes).finish()
    }
}

/// Box-filter weights shrinking `n` texels to `m` (1 <= m <= n): for each output texel, the first
/// source texel it covers and the weights of the consecutive source texels from there (summing
/// to 1). Output `i` covers source [i n / m, (i + 1) n / m); measured in units of 1 / m, source
/// texel `j` is [j m, (j + 1) m) and output `i` is [i n, (i + 1) n), so the overlaps are whole
/// numbers and each weight is exactly overlap / n.
fn box_weights(n: usize, m: usize) -> Vec<(usize, Vec<f32>)> {
    (0..m)
        .map(|i| {
            let (lo, hi) = (i * n, (i + 1) * n);
            let (first, last) = (lo / m, (hi - 1) / m);
            let weights = (first..=last)
                .map(|j| {
                    let overlap = hi.min((j + 1) * m) - lo.max(j * m);
                    overlap as f32 / n as f32
                })
                .collect();
            (first, weights)
        })
        .collect()
}

/// The next level: half the size in each direction (rounding down, at least 1), box filtered;
/// separable, rows first.
fn downsample(img: &HdrImage) -> HdrImage {
    let (w, h) = (img.width, img.height);
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let (wx, wy) = (box_weights(w, nw), box_weights(h, nh));
    let mut rows = Vec::with_capacity(nw * h);
    for y in 0..h {
        for (first, weights) in &wx {
            let s = weights.iter().enumerate().fold(Rgb::ZERO, |s, (k, &c)| s + img.get(first + k, y) * c);
            rows.push(s);
        }
    }
    HdrImage::from_fn(nw, nh, |x, y| {
        let (first, weights) = &wy[y];
        weights.iter().enumerate().fold(Rgb::ZERO, |s, (k, &c)| s + rows[(first + k) * nw + x] * c)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic, non-constant test image.
    fn pattern(w: usize, h: usize) -> HdrImage {
        HdrImage::from_fn(w, h, |x, y| {
            let k = (x * 7 + y * 13 + x * y * 3) % 17;
            Rgb::new(k as f32 / 16.0, ((x + 2 * y) % 5) as f32, (x * x + y) as f32 * 0.1)
        })
    }

    fn close(a: Rgb, b: Rgb, tol: f32) -> bool {
        (a - b).abs().max_element() <= tol * (1.0 + b.abs().max_element())
    }

    #[test]
    fn weights_sum_to_one_and_cover_each_texel_equally() {
        for n in 1..40 {
            let m = (n / 2).max(1);
            let ws = box_weights(n, m);
            let mut per_source = vec![0.0f64; n];
            for (first, w) in &ws {
                let s: f32 = w.iter().sum();
                assert!((s - 1.0).abs() < 1e-6, "n={n}: weights sum to {s}");
                for (k, &c) in w.iter().enumerate() {
                    per_source[first + k] += c as f64;
                }
            }
            for (j, s) in per_source.iter().enumerate() {
                assert!((s - m as f64 / n as f64).abs() < 1e-6, "n={n}: source {j} has total weight {s}");
            }
        }
        assert_eq!(box_weights(4, 2), vec![(0, vec![0.5, 0.5]), (2, vec![0.5, 0.5])]);
        assert_eq!(box_weights(5, 2), vec![(0, vec![0.4, 0.4, 0.2]), (2, vec![0.2, 0.4, 0.4])]);
        assert_eq!(box_weights(3, 1), vec![(0, vec![1.0 / 3.0; 3])]);
    }

    #[test]
    fn level_sizes_halve_rounding_down_to_one_by_one() {
        let sizes = |w, h| {
            let m = MipMap::new(Arc::new(pattern(w, h)));
            (0..m.levels()).map(|i| (m.level(i).width, m.level(i).height)).collect::<Vec<_>>()
        };
        assert_eq!(sizes(8, 8), vec![(8, 8), (4, 4), (2, 2), (1, 1)]);
        assert_eq!(sizes(5, 3), vec![(5, 3), (2, 1), (1, 1)]);
        assert_eq!(sizes(8, 2), vec![(8, 2), (4, 1), (2, 1), (1, 1)]);
        assert_eq!(sizes(1, 7), vec![(1, 7), (1, 3), (1, 1)]);
        assert_eq!(sizes(1, 1), vec![(1, 1)]);
        assert_eq!(MipMap::new(Arc::new(HdrImage::new(0, 4))).levels(), 1);
        for (w, h) in [(13, 6), (100, 37), (64, 1), (3, 3)] {
            let m = MipMap::new(Arc::new(pattern(w, h)));
            assert_eq!(m.levels(), 1 + (w.max(h) as f32).log2().floor() as usize, "{w}x{h}");
        }
    }

    #[test]
    fn level_zero_is_the_image_shared() {
        let img = Arc::new(pattern(6, 4));
        let m = MipMap::new(img.clone());
        assert!(std::ptr::eq(m.level(0), &*img));
    }

    #[test]
    fn top_level_is_the_mean_for_power_of_two_sizes() {
        for (w, h) in [(8, 8), (16, 4), (1, 32), (2, 1)] {
            let img = pattern(w, h);
            let m = MipMap::new(Arc::new(img.clone()));
            let top = m.level(m.levels() - 1);
            assert_eq!((top.width, top.height), (1, 1));
            assert!(close(top.get(0, 0), img.mean(), 1e-6), "{w}x{h}: {} vs {}", top.get(0, 0), img.mean());
        }
    }

    #[test]
    fn top_level_is_the_mean_for_odd_sizes() {
        for (w, h) in [(3, 1), (5, 3), (7, 7), (13, 6), (1, 9), (100, 37), (33, 65)] {
            let img = pattern(w, h);
            let m = MipMap::new(Arc::new(img.clone()));
            let top = m.level(m.levels() - 1);
            assert!(close(top.get(0, 0), img.mean(), 1e-5), "{w}x{h}: {} vs {}", top.get(0, 0), img.mean());
            // And every level in between keeps the mean too.
            for i in 0..m.levels() {
                assert!(close(m.level(i).mean(), img.mean(), 1e-5), "{w}x{h} level {i}");
            }
        }
        // A plain 2x2 average that dropped or clamped the odd column would not give 3 here.
        let img = HdrImage::from_fn(3, 1, |x, _| Rgb::splat([0.0, 3.0, 6.0][x]));
        assert_eq!(MipMap::new(Arc::new(img)).level(1).get(0, 0), Rgb::splat(3.0));
        let img = HdrImage::from_fn(5, 1, |x, _| Rgb::splat(x as f32 * 10.0));
        let l1 = MipMap::new(Arc::new(img)).level(1).clone();
        assert!(close(l1.get(0, 0), Rgb::splat((0.0 + 10.0 + 0.5 * 20.0) / 2.5), 1e-6));
        assert!(close(l1.get(1, 0), Rgb::splat((0.5 * 20.0 + 30.0 + 40.0) / 2.5), 1e-6));
    }

    #[test]
    fn constant_image_is_constant_at_every_level_and_footprint() {
        let c = Rgb::new(0.3, 1.7, 0.05);
        for (w, h) in [(7, 5), (8, 8), (1, 3), (17, 2)] {
            let m = MipMap::new(Arc::new(HdrImage::from_fn(w, h, |_, _| c)));
            for i in 0..m.levels() {
                assert!(m.level(i).pixels.iter().all(|&p| close(p, c, 1e-6)), "{w}x{h} level {i}");
            }
            for fp in [0.0, 1e-4, 1.0 / w as f32, 0.3, 1.0, 7.5, f32::INFINITY, f32::NAN, -1.0] {
                for uv in [Vec2::new(0.1, 0.9), Vec2::new(-3.3, 0.5), Vec2::new(0.77, 12.01)] {
                    let v = m.lookup(uv, fp);
                    assert!(close(v, c, 1e-6), "{w}x{h} footprint {fp} at {uv}: {v}");
                }
            }
        }
    }

    #[test]
    fn lod_follows_the_footprint() {
        let m = MipMap::new(Arc::new(pattern(8, 4)));
        assert_eq!(m.levels(), 4);
        assert_eq!(m.lod(1.0 / 8.0), 0.0);
        assert_eq!(m.lod(2.0 / 8.0), 1.0);
        assert_eq!(m.lod(4.0 / 8.0), 2.0);
        assert!((m.lod(3.0 / 8.0) - 3f32.log2()).abs() < 1e-6);
        assert_eq!(m.lod(0.01), 0.0);
        assert_eq!(m.lod(100.0), 3.0);
        assert_eq!(m.lod(f32::INFINITY), 3.0);
        assert_eq!(m.lod(f32::NAN), 0.0);
        assert_eq!(m.lod(-1.0), 0.0);
        assert_eq!(m.lod(0.0), 0.0);
    }
}
