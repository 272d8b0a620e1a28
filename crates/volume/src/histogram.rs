//! Histograms of voxel values and classification into materials (section 9 of the course
//! notes, Figures 22 to 25).
//!
//! The peaks of a volume's histogram are usually the materials in it (air, fat, muscle,
//! bone in a CT scan) and the troughs between peaks the transitions between them. A
//! [`Histogram`] finds peaks on a smoothed (by default logarithmic) copy of itself, keeping
//! local maxima whose *prominence* (how far they stand above the highest col separating
//! them from higher ground) is a large enough share of the curve's range; the material
//! boundaries are the lowest points between neighbouring peaks. A [`Classification`] is a
//! list of value ranges with a colour and an opacity each, made automatically from the
//! peaks, from the usual CT Hounsfield ranges, or from quantiles.

use std::path::Path;

use crate::sample::{Sample, VoxelSlice};
use crate::volume::{AnyVolume, Volume};

/// Anything whose voxel values can be histogrammed.
pub trait AsVoxels {
    fn voxel_slice(&self) -> VoxelSlice<'_>;
}

impl<T: Sample> AsVoxels for Volume<T> {
    fn voxel_slice(&self) -> VoxelSlice<'_> {
        self.voxels()
    }
}

impl AsVoxels for AnyVolume {
    fn voxel_slice(&self) -> VoxelSlice<'_> {
        self.voxels()
    }
}

impl AsVoxels for VoxelSlice<'_> {
    fn voxel_slice(&self) -> VoxelSlice<'_> {
        *self
    }
}

/// How bar heights are measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    /// Voxel counts.
    Linear,
    /// `ln(1 + count)`: small materials stay visible next to a huge background peak. The
    /// default.
    #[default]
    Log,
}

/// A histogram of voxel values over `[min, max)` in equal bins.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    counts: Vec<u64>,
    min: f32,
    max: f32,
    below: u64,
    above: u64,
    scale: Scale,
}

/// A peak of a histogram.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    pub bin: usize,
    /// The value at the centre of the peak's bin.
    pub value: f32,
    /// Voxels in the peak's bin.
    pub count: u64,
    /// Height of the smoothed curve at the peak (in the histogram's [`Scale`]).
    pub height: f64,
    /// Height above the highest col that separates the peak from higher ground (or from the
    /// lowest point of the curve, for the highest peak).
    pub prominence: f64,
}

/// How [`Histogram::peaks`] works.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeakOptions {
    /// Standard deviation of the Gaussian smoothing, in bins; `None` for `bins / 128`, at
    /// least 1.
    pub smoothing: Option<f32>,
    /// The least prominence a peak needs, as a share of the smoothed curve's range
    /// (max - min).
    pub min_prominence: f64,
    /// At most this many peaks (the most prominent ones) are kept.
    pub max_peaks: usize,
}

impl Default for PeakOptions {
    fn default() -> Self {
        PeakOptions { smoothing: None, min_prominence: 0.05, max_peaks: 8 }
    }
}

/// Integer-valued slices are counted exactly per value, then grouped into bins.
fn integer_counts<T: Sample>(s: &[T], to_i: impl Fn(T) -> i32, bins: usize) -> Histogram {
    let Some((lo, hi)) = s.iter().map(|&v| to_i(v)).fold(None, |acc: Option<(i32, i32)>, v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    }) else {
        return Histogram::from_counts(vec![0; bins.max(1)], 0.0, 1.0);
    };
    let values = (hi - lo + 1) as usize;
    let mut table = vec![0u64; values];
    for &v in s {
        table[(to_i(v) - lo) as usize] += 1;
    }
    // Whole-number bin widths, so that every bin covers as many values as every other.
    let width = values.div_ceil(bins.max(1));
    let n = values.div_ceil(width);
    let mut counts = vec![0u64; n];
    for (i, c) in table.iter().enumerate() {
        counts[i / width] += c;
    }
    Histogram::from_counts(counts, lo as f32, (lo as i64 + (n * width) as i64) as f32)
}

impl Histogram {
    /// The histogram of every voxel of `volume` over its value range, with at most `bins`
    /// bins. Integer samples get bins a whole number of values wide (so fewer bins than
    /// asked when the range is narrow: a `u8` volume with 256 bins or more gets one bin
    /// per value); float samples get exactly `bins` bins over `[min, max]`. NaN is skipped.
    pub fn new<V: AsVoxels + ?Sized>(volume: &V, bins: usize) -> Histogram {
        let bins = bins.max(1);
        match volume.voxel_slice() {
            VoxelSlice::U8(s) => integer_counts(s, |v| v as i32, bins),
            VoxelSlice::U16(s) => integer_counts(s, |v| v as i32, bins),
            VoxelSlice::I16(s) => integer_counts(s, |v| v as i32, bins),
            VoxelSlice::F32(s) => {
                let (lo, hi) = s
                    .iter()
                    .filter(|v| v.is_finite())
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
                if lo > hi {
                    return Histogram::from_counts(vec![0; bins], 0.0, 1.0);
                }
                let hi = if hi > lo { hi } else { lo + 1.0 };
                Self::with_range(volume, bins, lo, hi)
            }
        }
    }

    /// The histogram over `[min, max)` in `bins` equal bins; `max` itself goes in the last
    /// bin, values outside are counted by [`outside`](Self::outside), NaN is skipped.
    /// Panics unless `min < max`.
    pub fn with_range<V: AsVoxels + ?Sized>(volume: &V, bins: usize, min: f32, max: f32) -> Histogram {
        assert!(min < max, "histogram range {min}..{max} is empty");
        let mut h = Histogram::from_counts(vec![0; bins.max(1)], min, max);
        let n = h.counts.len();
        let scale = n as f64 / (max as f64 - min as f64);
        let mut add = |v: f32| {
            if v.is_nan() {
                return;
            }
            if v < min {
                h.below += 1;
            } else if v > max {
                h.above += 1;
            } else {
                let i = (((v - min) as f64 * scale) as usize).min(n - 1);
                h.counts[i] += 1;
            }
        };
        match volume.voxel_slice() {
            VoxelSlice::U8(s) => s.iter().for_each(|&v| add(v as f32)),
            VoxelSlice::U16(s) => s.iter().for_each(|&v| add(v as f32)),
            VoxelSlice::I16(s) => s.iter().for_each(|&v| add(v as f32)),
            VoxelSlice::F32(s) => s.iter().for_each(|&v| add(v)),
        }
        h
    }

    /// A histogram from counts over `[min, max)`.
    pub fn from_counts(counts: Vec<u64>, min: f32, max: f32) -> Histogram {
        assert!(!counts.is_empty(), "a histogram needs a bin");
        Histogram { counts, min, max, below: 0, above: 0, scale: Scale::Log }
    }

    /// Sets the scale of [`heights`](Self::heights), peak detection and drawing.
    pub fn with_scale(mut self, scale: Scale) -> Histogram {
        self.scale = scale;
        self
    }

    pub fn scale(&self) -> Scale {
        self.scale
    }

    pub fn bins(&self) -> usize {
        self.counts.len()
    }

    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// `(min, max)` of the binned range.
    pub fn range(&self) -> (f32, f32) {
        (self.min, self.max)
    }

    pub fn bin_width(&self) -> f32 {
        (self.max - self.min) / self.counts.len() as f32
    }

    /// The value at the centre of bin `i`.
    pub fn bin_center(&self, i: usize) -> f32 {
        self.min + (i as f32 + 0.5) * self.bin_width()
    }

    /// The bin holding `v`, if inside the range.
    pub fn bin_of(&self, v: f32) -> Option<usize> {
        if !(self.min..=self.max).contains(&v) {
            return None;
        }
        Some((((v - self.min) / self.bin_width()) as usize).min(self.counts.len() - 1))
    }

    /// Voxels counted in the bins.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Voxels below and above the range (only with [`with_range`](Self::with_range)).
    pub fn outside(&self) -> (u64, u64) {
        (self.below, self.above)
    }

    /// Bar heights in the histogram's scale.
    pub fn heights(&self) -> Vec<f64> {
        match self.scale {
            Scale::Linear => self.counts.iter().map(|&c| c as f64).collect(),
            Scale::Log => self.counts.iter().map(|&c| (c as f64).ln_1p()).collect(),
        }
    }

    /// [`heights`](Self::heights) smoothed by a Gaussian of standard deviation `sigma` bins
    /// (renormalised at the ends; `sigma <= 0` leaves them as they are).
    pub fn smoothed(&self, sigma: f32) -> Vec<f64> {
        let h = self.heights();
        if sigma <= 0.0 || !sigma.is_finite() {
            return h;
        }
        let r = (3.0 * sigma).ceil() as isize;
        let kernel: Vec<f64> = (-r..=r).map(|k| (-0.5 * (k as f64 / sigma as f64).powi(2)).exp()).collect();
        let n = h.len() as isize;
        (0..n)
            .map(|i| {
                let (mut sum, mut wsum) = (0.0, 0.0);
                for (j, w) in (i - r..=i + r).zip(&kernel) {
                    if (0..n).contains(&j) {
                        sum += w * h[j as usize];
                        wsum += w;
                    }
                }
                sum / wsum
            })
            .collect()
    }

    fn sigma(&self, opts: &PeakOptions) -> f32 {
        opts.smoothing.unwrap_or((self.bins() as f32 / 128.0).max(1.0))
    }

    /// The peaks of the smoothed histogram, lowest value first (see [`PeakOptions`]).
    pub fn peaks(&self, opts: &PeakOptions) -> Vec<Peak> {
        let h = self.smoothed(self.sigma(opts));
        let n = h.len();
        let (lo, hi) = h.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        // A flat curve (up to rounding in the smoothing) has no peaks.
        if hi - lo <= 1e-9 * hi.abs() {
            return Vec::new();
        }
        let threshold = opts.min_prominence * (hi - lo);
        let mut peaks = Vec::new();
        let mut a = 0;
        while a < n {
            let mut b = a;
            while b + 1 < n && h[b + 1] == h[a] {
                b += 1;
            }
            let rises = a == 0 || h[a - 1] < h[a];
            let falls = b == n - 1 || h[b + 1] < h[b];
            if rises && falls && h[a] > lo {
                let k = (a + b) / 2;
                let prominence = h[k] - col(&h, a, b);
                if prominence >= threshold {
                    peaks.push(Peak {
                        bin: k,
                        value: self.bin_center(k),
                        count: self.counts[k],
                        height: h[k],
                        prominence,
                    });
                }
            }
            a = b + 1;
        }
        if peaks.len() > opts.max_peaks {
            peaks.sort_by(|p, q| q.prominence.total_cmp(&p.prominence));
            peaks.truncate(opts.max_peaks);
            peaks.sort_by_key(|p| p.bin);
        }
        peaks
    }

    /// The material boundaries between neighbouring `peaks`: the value at the lowest point
    /// of the smoothed curve between each pair.
    pub fn boundaries(&self, peaks: &[Peak], opts: &PeakOptions) -> Vec<f32> {
        let h = self.smoothed(self.sigma(opts));
        peaks
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0].bin, w[1].bin);
                let trough = (a..=b).min_by(|&i, &j| h[i].total_cmp(&h[j])).unwrap_or(a);
                self.bin_center(trough)
            })
            .collect()
    }

    /// The value below which a share `q` (0 to 1) of the counted voxels lie, interpolated
    /// within the bin.
    pub fn quantile(&self, q: f64) -> f32 {
        let total = self.total();
        if total == 0 {
            return self.min;
        }
        let target = q.clamp(0.0, 1.0) * total as f64;
        let mut acc = 0.0;
        for (i, &c) in self.counts.iter().enumerate() {
            let next = acc + c as f64;
            if next >= target && c > 0 {
                let t = ((target - acc) / c as f64).clamp(0.0, 1.0) as f32;
                return self.min + (i as f32 + t) * self.bin_width();
            }
            acc = next;
        }
        self.max
    }

    /// Draws the histogram as a PNG: bars in its scale (log by default), the smoothed
    /// curve, peaks (red) and material boundaries (blue) from [`PeakOptions::default`].
    pub fn draw_png(&self, path: &Path, width: u32, height: u32) -> prism_core::Result<()> {
        let opts = PeakOptions::default();
        let c = Classification::automatic(self, &opts);
        self.draw_png_with(path, width, height, &c, &opts)
    }

    /// Like [`draw_png`](Self::draw_png), with the material ranges of `classification`
    /// tinted in the background and its boundaries marked.
    pub fn draw_png_with(
        &self,
        path: &Path,
        width: u32,
        height: u32,
        classification: &Classification,
        opts: &PeakOptions,
    ) -> prism_core::Result<()> {
        let (w, h) = (width as usize, height as usize);
        let mut px = vec![255u8; w * h * 4];
        let heights = self.heights();
        let smooth = self.smoothed(self.sigma(opts));
        let top = heights.iter().chain(&smooth).fold(0.0f64, |a, &b| a.max(b)).max(1e-12);
        let bins = self.bins();
        let value_at = |x: usize| self.min + (x as f32 + 0.5) / w as f32 * (self.max - self.min);
        let column_of = |v: f32| -> Option<usize> {
            let t = (v - self.min) / (self.max - self.min);
            (0.0..=1.0).contains(&t).then(|| ((t * w as f32) as usize).min(w.saturating_sub(1)))
        };
        let put = |px: &mut [u8], x: usize, y: usize, c: [u8; 3]| {
            if x < w && y < h {
                let i = 4 * (y * w + x);
                px[i..i + 3].copy_from_slice(&c);
                px[i + 3] = 255;
            }
        };
        let level =
            |v: f64| -> usize { h - 1 - ((v / top).clamp(0.0, 1.0) * (h as f64 - 1.0)).round() as usize };
        for x in 0..w {
            // Material tint.
            if let Some(m) = classification.material(value_at(x)) {
                let tint = m.color.map(|c| (255.0 - 0.18 * 255.0 * (1.0 - c.clamp(0.0, 1.0))) as u8);
                for y in 0..h {
                    put(&mut px, x, y, tint);
                }
            }
            // The bar: the tallest bin under this column.
            let b0 = x * bins / w;
            let b1 = ((x + 1) * bins / w).max(b0 + 1).min(bins);
            let bar = heights[b0..b1].iter().fold(0.0f64, |a, &b| a.max(b));
            for y in level(bar)..h {
                put(&mut px, x, y, [90, 90, 90]);
            }
        }
        // The smoothed curve.
        let mut prev: Option<usize> = None;
        for x in 0..w {
            let b = (x * bins / w).min(bins - 1);
            let y = level(smooth[b]);
            let (a, z) = match prev {
                Some(p) => (p.min(y), p.max(y)),
                None => (y, y),
            };
            for yy in a..=z {
                put(&mut px, x, yy, [20, 60, 200]);
            }
            prev = Some(y);
        }
        // Boundaries (dashed blue) and peaks (red, with a marker at the top).
        for b in classification.boundaries() {
            if let Some(x) = column_of(b) {
                for y in (0..h).filter(|y| (y / 4) % 2 == 0) {
                    put(&mut px, x, y, [0, 90, 255]);
                }
            }
        }
        for p in self.peaks(opts) {
            if let Some(x) = column_of(p.value) {
                let y0 = level(p.height);
                for y in y0..h {
                    put(&mut px, x, y, [220, 20, 20]);
                }
                for dy in 0..5usize {
                    for dx in 0..=dy {
                        let y = y0.saturating_sub(6) + dy;
                        put(&mut px, x + dx, y, [220, 20, 20]);
                        put(&mut px, x.wrapping_sub(dx), y, [220, 20, 20]);
                    }
                }
            }
        }
        prism_core::image_io::write_png_rgba8(path, width, height, &px)
    }
}

/// The height of the highest col between the plateau `a..=b` of `h` and higher ground: on
/// each side, the lowest point before the curve rises above the plateau; sides that reach
/// the end without rising above it do not count (for the highest peak, the lowest point of
/// the curve is used).
fn col(h: &[f64], a: usize, b: usize) -> f64 {
    let top = h[a];
    let mut left_min = top;
    let mut left_higher = false;
    for i in (0..a).rev() {
        if h[i] > top {
            left_higher = true;
            break;
        }
        left_min = left_min.min(h[i]);
    }
    let mut right_min = top;
    let mut right_higher = false;
    for &v in &h[b + 1..] {
        if v > top {
            right_higher = true;
            break;
        }
        right_min = right_min.min(v);
    }
    match (left_higher, right_higher) {
        (true, true) => left_min.max(right_min),
        (true, false) => left_min,
        (false, true) => right_min,
        (false, false) => left_min.min(right_min),
    }
}

/// A material: a value range `[min, max)` with a colour and an opacity (Figures 23 to 25).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub min: f32,
    pub max: f32,
    /// The histogram peak the material was found from, if any.
    pub peak: Option<f32>,
    /// Linear RGB, 0 to 1.
    pub color: [f32; 3],
    /// 0 (invisible) to 1 (opaque).
    pub opacity: f32,
}

/// Materials in ascending, non-overlapping value ranges.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Classification {
    pub materials: Vec<Material>,
}

/// Colours for automatically found materials.
const PALETTE: [[f32; 3]; 8] = [
    [0.05, 0.05, 0.05],
    [0.95, 0.80, 0.45],
    [0.80, 0.25, 0.20],
    [0.95, 0.95, 0.90],
    [0.30, 0.60, 0.90],
    [0.40, 0.80, 0.40],
    [0.70, 0.40, 0.80],
    [0.90, 0.55, 0.20],
];

impl Classification {
    /// Materials between `min`, the `boundaries` (ascending) and `max`, named by `name(i)`,
    /// coloured from a palette and made more opaque the higher their values (the first is
    /// transparent: usually air or background).
    pub fn from_boundaries(
        min: f32,
        boundaries: &[f32],
        max: f32,
        name: impl Fn(usize) -> String,
    ) -> Classification {
        let mut edges = vec![min];
        edges.extend(boundaries.iter().copied().filter(|b| *b > min && *b < max));
        edges.push(max);
        let n = edges.len() - 1;
        let materials = edges
            .windows(2)
            .enumerate()
            .map(|(i, e)| Material {
                name: name(i),
                min: e[0],
                max: e[1],
                peak: None,
                color: PALETTE[i % PALETTE.len()],
                opacity: if i == 0 { 0.0 } else { 0.2 + 0.7 * i as f32 / (n - 1).max(1) as f32 },
            })
            .collect();
        Classification { materials }
    }

    /// Materials from the histogram's peaks: one per peak, split at the troughs between
    /// them, covering the whole range. A histogram without peaks gives one material.
    pub fn automatic(hist: &Histogram, opts: &PeakOptions) -> Classification {
        let peaks = hist.peaks(opts);
        let bounds = hist.boundaries(&peaks, opts);
        let (min, max) = hist.range();
        let mut c = Classification::from_boundaries(min, &bounds, max, |i| format!("material {}", i + 1));
        for (m, p) in c.materials.iter_mut().zip(&peaks) {
            m.peak = Some(p.value);
        }
        c
    }

    /// The usual CT materials in Hounsfield units, as in Figures 23 to 25: air (below -200,
    /// transparent), fat (-200 to -20, transparent), soft tissue and muscle (-20 to 200,
    /// partly transparent) and bone (200 and up, nearly opaque). The outer ranges extend to
    /// -3024 and 32767, the limits of stored CT values.
    pub fn ct_hounsfield() -> Classification {
        let m = |name: &str, min: f32, max: f32, peak: f32, color: [f32; 3], opacity: f32| Material {
            name: name.into(),
            min,
            max,
            peak: Some(peak),
            color,
            opacity,
        };
        Classification {
            materials: vec![
                m("air", -3024.0, -200.0, -1000.0, [0.0, 0.0, 0.0], 0.0),
                m("fat", -200.0, -20.0, -100.0, [0.95, 0.80, 0.45], 0.0),
                m("soft tissue", -20.0, 200.0, 40.0, [0.80, 0.25, 0.20], 0.3),
                m("bone", 200.0, 32767.0, 1000.0, [1.0, 1.0, 0.95], 0.9),
            ],
        }
    }

    /// Materials split at the given quantiles (ascending shares between 0 and 1) of the
    /// histogram, named after their share range (`q0-q50`).
    pub fn quantiles(hist: &Histogram, qs: &[f64]) -> Classification {
        let bounds: Vec<f32> = qs.iter().map(|&q| hist.quantile(q)).collect();
        let mut edges = vec![0.0];
        edges.extend(qs.iter().map(|q| q * 100.0));
        edges.push(100.0);
        let (min, max) = hist.range();
        let mut all = vec![min];
        all.extend(bounds);
        all.push(max);
        let mut c = Classification::default();
        let n = all.len() - 1;
        for i in 0..n {
            if all[i + 1] <= all[i] {
                continue; // an empty range (many voxels of one value)
            }
            c.materials.push(Material {
                name: format!("q{}-q{}", edges[i], edges[i + 1]),
                min: all[i],
                max: all[i + 1],
                peak: None,
                color: PALETTE[i % PALETTE.len()],
                opacity: if i == 0 { 0.0 } else { 0.2 + 0.7 * i as f32 / (n - 1).max(1) as f32 },
            });
        }
        c
    }

    /// A generic preset for data with no known units: background (the lowest half of the
    /// voxels), low (to the 90th percentile), medium (to the 98th) and high (the top 2 %).
    pub fn quantile_preset(hist: &Histogram) -> Classification {
        let mut c = Classification::quantiles(hist, &[0.5, 0.9, 0.98]);
        let names = ["background", "low", "medium", "high"];
        if c.materials.len() == names.len() {
            for (m, n) in c.materials.iter_mut().zip(names) {
                m.name = n.into();
            }
        }
        c
    }

    /// The index of the material holding `v` (the last material includes its maximum).
    pub fn classify(&self, v: f32) -> Option<usize> {
        let last = self.materials.len().checked_sub(1)?;
        self.materials
            .iter()
            .position(|m| v >= m.min && v < m.max)
            .or_else(|| (v == self.materials[last].max).then_some(last))
    }

    /// The material holding `v`.
    pub fn material(&self, v: f32) -> Option<&Material> {
        self.classify(v).map(|i| &self.materials[i])
    }

    /// The values between neighbouring materials.
    pub fn boundaries(&self) -> Vec<f32> {
        self.materials.windows(2).map(|w| w[1].min).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u8_gets_one_bin_per_value() {
        let v = Volume::from_fn([16, 16, 1], |x, y, _| (x * 16 + y) as u8);
        let h = Histogram::new(&v, 256);
        assert_eq!(h.bins(), 256);
        assert_eq!(h.range(), (0.0, 256.0));
        assert!(h.counts().iter().all(|&c| c == 1));
        let h = Histogram::new(&v, 100);
        // 256 values in bins 3 wide: 86 bins covering 0..258.
        assert_eq!((h.bins(), h.range()), (86, (0.0, 258.0)));
        assert_eq!(h.total(), 256);
    }

    #[test]
    fn float_range_and_outside() {
        let v = Volume::new([4, 1, 1], vec![0.0f32, 0.5, 1.0, f32::NAN]).unwrap();
        let h = Histogram::new(&v, 2);
        assert_eq!(h.counts(), &[1, 2]);
        let h = Histogram::with_range(&v, 4, 0.25, 0.75);
        assert_eq!(h.outside(), (1, 1));
        assert_eq!(h.total(), 1);
    }

    #[test]
    fn prominence_of_a_small_peak_on_a_slope() {
        // Two peaks: 10 at bin 2 and 6 at bin 6, with a col of 3 between them.
        let h = Histogram::from_counts(vec![1, 5, 10, 5, 3, 4, 6, 4, 1], 0.0, 9.0).with_scale(Scale::Linear);
        let p = h.peaks(&PeakOptions { smoothing: Some(0.0), min_prominence: 0.0, max_peaks: 8 });
        assert_eq!(p.iter().map(|p| p.bin).collect::<Vec<_>>(), [2, 6]);
        assert_eq!(p[1].prominence, 3.0);
        assert_eq!(p[0].prominence, 9.0);
        let b = h.boundaries(&p, &PeakOptions { smoothing: Some(0.0), ..PeakOptions::default() });
        assert_eq!(b, [4.5]);
    }

    #[test]
    fn quantiles_interpolate() {
        let h = Histogram::from_counts(vec![10, 10], 0.0, 2.0);
        assert_eq!(h.quantile(0.5), 1.0);
        assert_eq!(h.quantile(0.25), 0.5);
        assert_eq!(h.quantile(1.0), 2.0);
    }

    #[test]
    fn classification_lookup() {
        let c = Classification::ct_hounsfield();
        assert_eq!(c.material(-1000.0).unwrap().name, "air");
        assert_eq!(c.material(-100.0).unwrap().name, "fat");
        assert_eq!(c.material(40.0).unwrap().name, "soft tissue");
        assert_eq!(c.material(1500.0).unwrap().name, "bone");
        assert_eq!(c.classify(-5000.0), None);
        assert_eq!(c.boundaries(), [-200.0, -20.0, 200.0]);
    }
}
