//! HDR film: weighted accumulation of radiance samples through a reconstruction filter.
//!
//! A pixel's value is `sum w(x - c) L / sum w(x - c)` over the samples near its centre `c`.
//! Films add up associatively (weighted sums, never averages of averages), so tiles rendered
//! apart, by any number of threads or machines, merge into exactly the same image as long as
//! they are merged in a fixed order.

use crate::color::Rgb;
use crate::hdr_image::HdrImage;
use glam::{Vec2, Vec4, Vec4Swizzles};

/// A separable reconstruction filter, `w(dx, dy) = f(dx) f(dy)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Each sample counts for the one pixel it falls in (radius 0.5).
    Box,
    /// A triangle of the given radius in pixels.
    Tent { radius: f32 },
    /// A Gaussian of standard deviation `sigma`, cut at `radius` and shifted so it reaches 0
    /// there (Mitsuba's windowed Gaussian: sigma 0.5, radius 2).
    Gaussian { sigma: f32, radius: f32 },
}

impl Default for Filter {
    fn default() -> Self {
        Filter::Gaussian { sigma: 0.5, radius: 2.0 }
    }
}

impl Filter {
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box => 0.5,
            Filter::Tent { radius } | Filter::Gaussian { radius, .. } => radius,
        }
    }

    /// What the windowed Gaussian subtracts so it reaches zero at its radius (0 for the
    /// others): computed once per sample, not once per tap.
    #[inline]
    fn cutoff(&self) -> f32 {
        match *self {
            Filter::Gaussian { sigma, radius } => (-radius * radius / (2.0 * sigma * sigma)).exp(),
            _ => 0.0,
        }
    }

    #[inline]
    fn eval_1d(&self, x: f32) -> f32 {
        self.eval_1d_cut(x, self.cutoff())
    }

    /// `out[k]` = [`Filter::eval_1d_cut`] at `x0 - k`: a row of taps one pixel apart. The
    /// Gaussian's come from two exponentials and a recurrence (successive taps' ratio
    /// falls by a constant factor), not one exponential per tap.
    #[inline]
    fn taps(&self, x0: f32, cutoff: f32, out: &mut [f32]) {
        self.taps_with(x0, &TapConsts::new(self, cutoff), out);
    }

    /// [`Filter::taps`] with the constants that depend only on the filter made once (a film
    /// keeps them: they cost a division and an exponential per axis per sample).
    #[inline]
    fn taps_with(&self, x0: f32, k: &TapConsts, out: &mut [f32]) {
        if let Filter::Gaussian { .. } = *self {
            // exp(-c (x0 - k)^2): the ratio of tap k + 1 to tap k is exp(c (2 x0 - 2k - 1)).
            let c = k.c;
            let (mut e, mut ratio) = ((-c * x0 * x0).exp(), (c * (2.0 * x0 - 1.0)).exp());
            for w in out {
                *w = (e - k.cutoff).max(0.0);
                e *= ratio;
                ratio *= k.step;
            }
            return;
        }
        for (i, w) in out.iter_mut().enumerate() {
            *w = self.eval_1d_cut(x0 - i as f32, k.cutoff);
        }
    }

    /// [`Filter::eval_1d`] with its [`Filter::cutoff`] given.
    #[inline]
    fn eval_1d_cut(&self, x: f32, cutoff: f32) -> f32 {
        match *self {
            Filter::Box => {
                if (-0.5..0.5).contains(&x) {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Tent { radius } => (1.0 - x.abs() / radius).max(0.0),
            Filter::Gaussian { sigma, .. } => ((-x * x / (2.0 * sigma * sigma)).exp() - cutoff).max(0.0),
        }
    }

    /// `out[k]`: the filter's weight along one axis at `x0 - k` (a row of taps one pixel
    /// apart, as the film splats a sample with).
    #[inline]
    pub fn row(&self, x0: f32, out: &mut [f32]) {
        self.taps(x0, self.cutoff(), out);
    }

    #[inline]
    pub fn eval(&self, d: Vec2) -> f32 {
        self.eval_1d(d.x) * self.eval_1d(d.y)
    }
}

/// `v.floor() as i64` from the truncating conversion: without SSE4.1 (the baseline target)
/// `floor` is a library call, four of which cost a splat as much as its sums.
#[inline(always)]
fn floor_i64(v: f32) -> i64 {
    let t = v as i64; // saturating; NaN gives 0 as `floor() as i64` does
    if (t as f32) > v { t.saturating_sub(1) } else { t }
}

/// `v.ceil() as i64`, as [`floor_i64`].
#[inline(always)]
fn ceil_i64(v: f32) -> i64 {
    let t = v as i64;
    if (t as f32) < v { t.saturating_add(1) } else { t }
}

/// What [`Filter::taps`] needs besides the tap position: the cutoff, and for the Gaussian
/// `c = 1 / (2 sigma^2)` and the recurrence's step `exp(-2c)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TapConsts {
    cutoff: f32,
    c: f32,
    step: f32,
}

impl TapConsts {
    #[inline]
    fn new(filter: &Filter, cutoff: f32) -> Self {
        match *filter {
            Filter::Gaussian { sigma, .. } => {
                let c = 1.0 / (2.0 * sigma * sigma);
                TapConsts { cutoff, c, step: (-2.0 * c).exp() }
            }
            _ => TapConsts { cutoff, c: 0.0, step: 0.0 },
        }
    }
}

/// A rectangle of accumulated samples. The whole image is one `Film`; a tile is a `Film` with
/// an offset, covering its pixels plus a border of the filter radius.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: usize,
    pub height: usize,
    /// Position of this rectangle's pixel (0, 0) in the full image.
    pub x0: i64,
    pub y0: i64,
    /// The full image size, so samples are never splatted outside it.
    pub full: (usize, usize),
    /// Set once, with `cut` derived from it (see [`Film::filter`]).
    filter: Filter,
    /// The filter's [`Filter::cutoff`] and tap constants, computed once.
    cut: TapConsts,
    sum: Vec<[f32; 3]>,
    weight: Vec<f32>,
    /// Light splatted onto the whole image by light paths (bidirectional methods' light
    /// tracing), summed over `splat_spp` samples per pixel; empty when nothing splats. It is
    /// kept apart from `sum` because it is normalised by the number of light paths, not by
    /// filter weights: a pixel's splat sum over its samples per pixel is its estimate.
    splat: Vec<[f32; 3]>,
    splat_spp: u32,
}

impl Film {
    pub fn new(width: usize, height: usize, filter: Filter) -> Self {
        Film::tile(0, 0, width, height, (width, height), filter)
    }

    /// A tile covering pixels `[x0, x0 + w) x [y0, y0 + h)` of a `full` image.
    pub fn tile(x0: i64, y0: i64, width: usize, height: usize, full: (usize, usize), filter: Filter) -> Self {
        let n = width * height;
        let cut = TapConsts::new(&filter, filter.cutoff());
        Film {
            width,
            height,
            x0,
            y0,
            full,
            filter,
            cut,
            sum: vec![[0.0; 3]; n],
            weight: vec![0.0; n],
            splat: Vec::new(),
            splat_spp: 0,
        }
    }

    /// Add a whole image of splatted light, the sum over `spp` light paths per pixel (row
    /// by row, `width * height` values). Only a full-image film takes splats; `false` when
    /// this one is a tile or the size differs.
    pub fn add_splats(&mut self, splat: &[[f32; 3]], spp: u32) -> bool {
        if (self.x0, self.y0) != (0, 0)
            || (self.width, self.height) != self.full
            || splat.len() != self.sum.len()
        {
            return false;
        }
        if self.splat.is_empty() {
            self.splat = vec![[0.0; 3]; self.sum.len()];
        }
        for (a, b) in self.splat.iter_mut().zip(splat) {
            for c in 0..3 {
                a[c] += b[c];
            }
        }
        self.splat_spp += spp;
        true
    }

    /// The splatted light and the samples per pixel it sums (empty and 0 without splats).
    pub fn splats(&self) -> (&[[f32; 3]], u32) {
        (&self.splat, self.splat_spp)
    }

    /// A tile for rendering samples with film positions in `[x0, x1) x [y0, y1)`: it also
    /// covers the border that the filter reaches into, clipped to the image.
    pub fn tile_for(
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
        full: (usize, usize),
        filter: Filter,
    ) -> Self {
        let r = filter.radius().ceil() as i64;
        let tx0 = (x0 as i64 - r).max(0);
        let ty0 = (y0 as i64 - r).max(0);
        let tx1 = (x1 as i64 + r).min(full.0 as i64);
        let ty1 = (y1 as i64 + r).min(full.1 as i64);
        Film::tile(tx0, ty0, (tx1 - tx0) as usize, (ty1 - ty0) as usize, full, filter)
    }

    /// The reconstruction filter the samples are splatted with.
    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Add radiance `l` seen at continuous image position `p` (pixels, full-image frame).
    /// Non-finite samples are dropped rather than poisoning the pixel.
    #[inline]
    pub fn add_sample(&mut self, p: Vec2, l: Rgb) {
        self.add_weighted_sample(p, l, 1.0);
    }

    /// Add a sample that stands for `weight` ordinary ones (e.g. a sub-square of an
    /// adaptively refined pixel, weighted by its area).
    #[inline]
    pub fn add_weighted_sample(&mut self, p: Vec2, l: Rgb, weight: f32) {
        if !l.is_finite() || weight.is_nan() || weight <= 0.0 {
            return;
        }
        let r = self.filter.radius();
        // Pixel i covers [i, i + 1) with its centre at i + 0.5.
        let lo_x = ceil_i64(p.x - 0.5 - r).max(self.x0).max(0);
        let hi_x = floor_i64(p.x - 0.5 + r).min(self.x0 + self.width as i64 - 1).min(self.full.0 as i64 - 1);
        let lo_y = ceil_i64(p.y - 0.5 - r).max(self.y0).max(0);
        let hi_y = floor_i64(p.y - 0.5 + r).min(self.y0 + self.height as i64 - 1).min(self.full.1 as i64 - 1);
        // The filter is separable: evaluate each axis once (at most 2r + 1 taps per axis).
        const TAPS: usize = 34;
        let (nx, ny) = ((hi_x - lo_x + 1).max(0) as usize, (hi_y - lo_y + 1).max(0) as usize);
        if nx == 0 || ny == 0 || nx > TAPS || ny > TAPS {
            return;
        }
        let (x0, y0) = (p.x - (lo_x as f32 + 0.5), p.y - (lo_y as f32 + 0.5));
        let first = (lo_y - self.y0) as usize * self.width + (lo_x - self.x0) as usize;
        // A sample of the default Gaussian (radius 2) away from the image's edges covers 4 x 4
        // pixels: that case is unrolled, its taps in fixed arrays.
        if nx == 4 && ny == 4 {
            let (mut wx, mut wy) = ([0f32; 4], [0f32; 4]);
            self.filter.taps_with(x0, &self.cut, &mut wx);
            self.filter.taps_with(y0, &self.cut, &mut wy);
            let wx = Vec4::from_array(wx);
            // The sample's colour lined up with a row of four pixels' sums, three floats
            // each, read as three 4-lane vectors: (r g b r) (g b r g) (b r g b).
            let lv =
                [Vec4::new(l.x, l.y, l.z, l.x), Vec4::new(l.y, l.z, l.x, l.y), Vec4::new(l.z, l.x, l.y, l.z)];
            for (ky, fy) in wy.into_iter().enumerate() {
                self.add_row4(first + ky * self.width, wx, fy * weight, &lv);
            }
            return;
        }
        let mut wx = [0f32; TAPS];
        let mut wy = [0f32; TAPS];
        self.filter.taps_with(x0, &self.cut, &mut wx[..nx]);
        self.filter.taps_with(y0, &self.cut, &mut wy[..ny]);
        for (ky, &fy) in wy[..ny].iter().enumerate() {
            self.add_row(first + ky * self.width, &wx[..nx], fy * weight, l);
        }
    }

    /// [`Film::add_row`] for a row of four pixels, in 4-lane vectors: each lane does the
    /// multiplications and the addition the scalar loop does, so the sums are the same to
    /// the bit.
    #[inline(always)]
    fn add_row4(&mut self, start: usize, wx: Vec4, fy: f32, lv: &[Vec4; 3]) {
        if fy <= 0.0 {
            return;
        }
        let w = wx * fy;
        let sums: &mut [f32; 12] = bytemuck::cast_mut::<[[f32; 3]; 4], [f32; 12]>(
            (&mut self.sum[start..start + 4]).try_into().expect("a row of four pixels"),
        );
        let terms = [w.xxxy() * lv[0], w.yyzz() * lv[1], w.zwww() * lv[2]];
        for (chunk, t) in sums.chunks_exact_mut(4).zip(terms) {
            (Vec4::from_slice(chunk) + t).write_to_slice(chunk);
        }
        let weights = &mut self.weight[start..start + 4];
        (Vec4::from_slice(weights) + w).write_to_slice(weights);
    }

    /// Add `l` with weights `wx[k] * fy` to the pixels `start..start + wx.len()` of one row:
    /// the row as one slice, so one bounds check per row, not two per tap. A zero weight
    /// adds +0 and -0 terms, which leave every sum as it was (no sum is ever -0), so no tap
    /// is skipped.
    #[inline(always)]
    fn add_row<W: AsRef<[f32]> + ?Sized>(&mut self, start: usize, wx: &W, fy: f32, l: Rgb) {
        if fy <= 0.0 {
            return;
        }
        let wx = wx.as_ref();
        let n = wx.len();
        let sums = &mut self.sum[start..start + n];
        let weights = &mut self.weight[start..start + n];
        for k in 0..n {
            let w = wx[k] * fy;
            let s = &mut sums[k];
            s[0] += w * l.x;
            s[1] += w * l.y;
            s[2] += w * l.z;
            weights[k] += w;
        }
    }

    /// Add another film's sums into this one where they overlap (and its splats, when both
    /// cover the whole image).
    pub fn merge(&mut self, other: &Film) {
        if !other.splat.is_empty() {
            self.add_splats(&other.splat, other.splat_spp);
        }
        for oy in 0..other.height {
            let y = other.y0 + oy as i64 - self.y0;
            if y < 0 || y >= self.height as i64 {
                continue;
            }
            for ox in 0..other.width {
                let x = other.x0 + ox as i64 - self.x0;
                if x < 0 || x >= self.width as i64 {
                    continue;
                }
                let (i, j) = (y as usize * self.width + x as usize, oy * other.width + ox);
                for c in 0..3 {
                    self.sum[i][c] += other.sum[j][c];
                }
                self.weight[i] += other.weight[j];
            }
        }
    }

    /// Sum of filter weights at a pixel of this rectangle.
    pub fn weight_at(&self, x: usize, y: usize) -> f32 {
        self.weight[y * self.width + x]
    }

    /// The image: weighted sums divided by weights (pixels with no weight are black), plus
    /// the splatted light over its samples per pixel.
    pub fn resolve(&self) -> HdrImage {
        let mut pixels: Vec<Rgb> = self
            .sum
            .iter()
            .zip(&self.weight)
            .map(|(s, &w)| if w > 0.0 { Rgb::new(s[0], s[1], s[2]) / w } else { Rgb::ZERO })
            .collect();
        if self.splat_spp > 0 {
            let k = 1.0 / self.splat_spp as f32;
            for (p, s) in pixels.iter_mut().zip(&self.splat) {
                *p += Rgb::new(s[0], s[1], s[2]) * k;
            }
        }
        HdrImage { width: self.width, height: self.height, pixels }
    }

    /// A full-image film from saved sums and weights (a checkpoint); `None` when the sizes
    /// do not match.
    pub fn from_raw(
        width: usize,
        height: usize,
        filter: Filter,
        sum: Vec<[f32; 3]>,
        weight: Vec<f32>,
    ) -> Option<Self> {
        (sum.len() == width * height && weight.len() == width * height).then_some(Film {
            width,
            height,
            x0: 0,
            y0: 0,
            full: (width, height),
            filter,
            cut: TapConsts::new(&filter, filter.cutoff()),
            sum,
            weight,
            splat: Vec::new(),
            splat_spp: 0,
        })
    }

    /// Raw sums and weights, for checkpoint files.
    pub fn raw(&self) -> (&[[f32; 3]], &[f32]) {
        (&self.sum, &self.weight)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recurrence gives the taps that evaluating the filter at each one gives.
    #[test]
    fn filter_taps_are_the_filter_at_each_tap() {
        let filters = [
            Filter::Box,
            Filter::Tent { radius: 1.5 },
            Filter::default(),
            Filter::Gaussian { sigma: 2.0, radius: 6.0 },
        ];
        let mut s = crate::sampling::Sampler::new(2, 0, 0);
        for f in filters {
            let r = f.radius();
            for _ in 0..1000 {
                let x0 = r * s.next_f32();
                let mut out = [0f32; 13];
                let n = (2.0 * r).ceil() as usize + 1;
                f.taps(x0, f.cutoff(), &mut out[..n]);
                for (k, &w) in out[..n].iter().enumerate() {
                    let want = f.eval_1d(x0 - k as f32);
                    assert!((w - want).abs() <= 2e-6 * want.max(1.0), "{f:?} x0 {x0} tap {k}: {w} vs {want}");
                }
            }
        }
    }

    /// The splat's fast paths (the unrolled 4 x 4 Gaussian in vector lanes, the row slices,
    /// the conversions without `floor`) give the sums of the plain loop over every tap to
    /// the bit, with every filter, in tiles and at the image's edges.
    #[test]
    fn splats_are_the_plain_tap_loop_to_the_bit() {
        fn plain(f: &mut Film, p: Vec2, l: Rgb, weight: f32) {
            let r = f.filter.radius();
            let lo_x = ((p.x - 0.5 - r).ceil() as i64).max(f.x0).max(0);
            let hi_x =
                ((p.x - 0.5 + r).floor() as i64).min(f.x0 + f.width as i64 - 1).min(f.full.0 as i64 - 1);
            let lo_y = ((p.y - 0.5 - r).ceil() as i64).max(f.y0).max(0);
            let hi_y =
                ((p.y - 0.5 + r).floor() as i64).min(f.y0 + f.height as i64 - 1).min(f.full.1 as i64 - 1);
            for y in lo_y..=hi_y {
                let wy = tap(&f.filter, p.y - (lo_y as f32 + 0.5), (y - lo_y) as usize) * weight;
                for x in lo_x..=hi_x {
                    let w = tap(&f.filter, p.x - (lo_x as f32 + 0.5), (x - lo_x) as usize) * wy;
                    if w <= 0.0 {
                        continue;
                    }
                    let i = (y - f.y0) as usize * f.width + (x - f.x0) as usize;
                    for c in 0..3 {
                        f.sum[i][c] += w * l[c];
                    }
                    f.weight[i] += w;
                }
            }
        }
        /// Tap `k` of the row [`Filter::taps`] makes from `x0`.
        fn tap(f: &Filter, x0: f32, k: usize) -> f32 {
            let mut out = [0f32; 34];
            f.taps(x0, f.cutoff(), &mut out[..k + 1]);
            out[k]
        }
        let mut s = crate::sampling::Sampler::new(5, 0, 0);
        for filter in [
            Filter::default(),
            Filter::Box,
            Filter::Tent { radius: 1.5 },
            Filter::Gaussian { sigma: 1.0, radius: 3.0 },
        ] {
            for (x0, y0, w, h) in [(0, 0, 12, 9), (3, 2, 6, 5)] {
                let mut fast = Film::tile(x0, y0, w, h, (12, 9), filter);
                let mut slow = fast.clone();
                for k in 0..4000 {
                    let p = Vec2::new(s.next_f32() * 14.0 - 1.0, s.next_f32() * 11.0 - 1.0);
                    let p = if k % 7 == 0 { p.floor() + 0.5 } else { p };
                    let l = Rgb::new(s.next_f32(), s.next_f32() - 0.3, 4.0 * s.next_f32());
                    let weight = if k % 3 == 0 { 0.25 + s.next_f32() } else { 1.0 };
                    fast.add_weighted_sample(p, l, weight);
                    plain(&mut slow, p, l, weight);
                }
                let bits = |f: &Film| {
                    f.sum.iter().flatten().chain(&f.weight).map(|v| v.to_bits()).collect::<Vec<_>>()
                };
                assert_eq!(bits(&fast), bits(&slow), "{filter:?} tile at ({x0}, {y0})");
                assert!(fast.weight.iter().any(|&w| w > 0.0));
            }
        }
    }

    #[test]
    fn floor_and_ceil_by_truncation_are_the_library_ones() {
        let mut s = crate::sampling::Sampler::new(6, 0, 0);
        let mut values =
            vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.5, -2.5, 1e-30, -1e-30, 8388607.5, -8388607.5];
        values.extend([
            3e9,
            -3e9,
            1e19,
            -1e19,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ]);
        values.extend((0..10000).map(|_| (s.next_f32() - 0.5) * 600.0));
        for v in values {
            assert_eq!(floor_i64(v), v.floor() as i64, "floor {v}");
            assert_eq!(ceil_i64(v), v.ceil() as i64, "ceil {v}");
        }
    }

    #[test]
    fn constant_radiance_resolves_to_itself_with_every_filter() {
        for filter in [Filter::Box, Filter::Tent { radius: 1.5 }, Filter::default()] {
            let mut f = Film::new(8, 6, filter);
            let mut s = crate::sampling::Sampler::new(1, 0, 0);
            for y in 0..6 {
                for x in 0..8 {
                    for _ in 0..16 {
                        let p = Vec2::new(x as f32, y as f32) + s.next_2d();
                        f.add_sample(p, Rgb::new(0.25, 0.5, 2.0));
                    }
                }
            }
            for p in f.resolve().pixels {
                assert!((p - Rgb::new(0.25, 0.5, 2.0)).length() < 1e-5, "{filter:?}");
            }
        }
    }

    #[test]
    fn box_keeps_samples_in_their_pixel_and_gaussian_spreads() {
        let mut f = Film::new(4, 4, Filter::Box);
        f.add_sample(Vec2::new(1.5, 2.5), Rgb::ONE);
        assert_eq!(f.weight_at(1, 2), 1.0);
        assert_eq!(f.raw().1.iter().filter(|&&w| w > 0.0).count(), 1);
        let mut g = Film::new(8, 8, Filter::default());
        g.add_sample(Vec2::new(4.5, 4.5), Rgb::ONE);
        assert!(g.weight_at(4, 4) > g.weight_at(5, 4) && g.weight_at(5, 4) > 0.0);
        assert_eq!(g.weight_at(7, 4), 0.0, "radius 2 stops before 3 pixels");
        g.add_sample(Vec2::new(1.0, 1.0), Rgb::splat(f32::NAN));
        assert!(g.resolve().pixels.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn tiles_merge_to_the_same_image_as_one_film() {
        let filter = Filter::default();
        let (w, h) = (10, 7);
        let sample = |x: usize, y: usize, k: u64| {
            let mut s = crate::sampling::Sampler::new(9, (y * w + x) as u64, k);
            let p = Vec2::new(x as f32, y as f32) + s.next_2d();
            (p, Rgb::new(s.next_f32(), s.next_f32(), 1.0))
        };
        let mut whole = Film::new(w, h, filter);
        for y in 0..h {
            for x in 0..w {
                for k in 0..4 {
                    let (p, l) = sample(x, y, k);
                    whole.add_sample(p, l);
                }
            }
        }
        let mut merged = Film::new(w, h, filter);
        for (tx, ty) in [(0, 0), (5, 0), (0, 4), (5, 4)] {
            let mut t = Film::tile_for(tx, ty, (tx + 5).min(w), (ty + 4).min(h), (w, h), filter);
            for y in ty..(ty + 4).min(h) {
                for x in tx..(tx + 5).min(w) {
                    for k in 0..4 {
                        let (p, l) = sample(x, y, k);
                        t.add_sample(p, l);
                    }
                }
            }
            merged.merge(&t);
        }
        let (a, b) = (whole.resolve(), merged.resolve());
        for (p, q) in a.pixels.iter().zip(&b.pixels) {
            assert!((*p - *q).length() < 1e-5);
        }
    }
}
