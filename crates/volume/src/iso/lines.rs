//! Isolines: marching squares with the asymptotic decider, joined into polylines, and
//! pictures of them (SVG, and PNG over the slice in grey).

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec2;

use crate::error::{Result, VolumeError};
use crate::sample::Sample;
use crate::volume::{AnyVolume, Volume};

/// A 2-D grid of samples, x fastest: sample `(x, y)` is at point `(x, y)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Field2 {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl Field2 {
    /// A field of `width x height` samples. Fails when `data` has another length.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if width.checked_mul(height) != Some(data.len()) {
            return Err(VolumeError::Invalid(format!(
                "a {width}x{height} field needs {} samples but {} were given",
                width.saturating_mul(height),
                data.len()
            )));
        }
        Ok(Field2 { width, height, data })
    }

    /// A field whose sample `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> f32) -> Self {
        let data = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
        Field2 { width, height, data }
    }

    /// The z-slice `z` of a volume (x across, y down the rows).
    pub fn z_slice<T: Sample>(vol: &Volume<T>, z: usize) -> Result<Self> {
        let [nx, ny, nz] = vol.dims();
        if z >= nz {
            return Err(VolumeError::Invalid(format!("slice z = {z} outside a volume of {nz} slices")));
        }
        let s = &vol.as_slice()[nx * ny * z..][..nx * ny];
        Ok(Field2 { width: nx, height: ny, data: s.iter().map(|v| v.to_f32()).collect() })
    }

    /// [`z_slice`](Self::z_slice) of a volume of any sample type.
    pub fn z_slice_any(vol: &AnyVolume, z: usize) -> Result<Self> {
        match vol {
            AnyVolume::U8(v) => Self::z_slice(v, z),
            AnyVolume::U16(v) => Self::z_slice(v, z),
            AnyVolume::I16(v) => Self::z_slice(v, z),
            AnyVolume::F32(v) => Self::z_slice(v, z),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The samples, x fastest.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Sample `(x, y)`. Panics when out of range.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        assert!(
            x < self.width && y < self.height,
            "sample ({x}, {y}) outside a {}x{} field",
            self.width,
            self.height
        );
        self.data[x + self.width * y]
    }

    /// Smallest and largest sample, NaN ignored.
    pub fn value_range(&self) -> (f32, f32) {
        self.data
            .iter()
            .filter(|v| !v.is_nan())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    }

    /// Bilinear interpolation at `p` (clamped to the grid).
    pub fn sample_bilinear(&self, p: Vec2) -> f32 {
        let cell = |v: f32, n: usize| {
            if n == 1 {
                return (0, 0, 0.0);
            }
            let v = v.clamp(0.0, (n - 1) as f32);
            let i = (v as usize).min(n - 2);
            (i, i + 1, v - i as f32)
        };
        let (x0, x1, tx) = cell(p.x, self.width);
        let (y0, y1, ty) = cell(p.y, self.height);
        let at = |x: usize, y: usize| self.data[x + self.width * y];
        let a = at(x0, y0) + tx * (at(x1, y0) - at(x0, y0));
        let b = at(x0, y1) + tx * (at(x1, y1) - at(x0, y1));
        a + ty * (b - a)
    }
}

/// A connected isoline: points in grid coordinates, joined in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    pub points: Vec<Vec2>,
    /// True for a loop: the last point joins the first (which is not repeated). An open
    /// chain starts and ends on the grid's border.
    pub closed: bool,
}

impl Polyline {
    /// The segments, including the closing one of a loop.
    pub fn segments(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.points.len();
        let count = if self.closed { n } else { n.saturating_sub(1) };
        (0..count).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }

    /// Length in grid units.
    pub fn length(&self) -> f32 {
        self.segments().map(|(a, b)| a.distance(b)).sum()
    }
}

/// The isolines of one value.
#[derive(Clone, Debug, PartialEq)]
pub struct Isoline {
    pub value: f32,
    pub polylines: Vec<Polyline>,
}

/// The isolines of `field` at each of `values`.
///
/// Samples at or above a value are inside. Lines are directed so that, with x to the right
/// and y up, the inside is on the right: loops around a maximum run clockwise in that
/// frame (counter-clockwise in a picture with row 0 at the top, as [`write_png`] draws).
/// Samples that are NaN count as outside.
pub fn isolines(field: &Field2, values: &[f32]) -> Vec<Isoline> {
    values.iter().map(|&v| isoline(field, v)).collect()
}

/// The isolines of `field` at `value` (see [`isolines`]).
pub fn isoline(field: &Field2, value: f32) -> Isoline {
    let (w, h) = (field.width, field.height);
    let mut polylines = Vec::new();
    if w < 2 || h < 2 || value.is_nan() {
        return Isoline { value, polylines };
    }
    // Edge ids: horizontal edges (x, y)-(x + 1, y) first, then vertical (x, y)-(x, y + 1).
    let nh = (w - 1) * h;
    let hedge = |x: usize, y: usize| x + (w - 1) * y;
    let vedge = |x: usize, y: usize| nh + x + w * y;
    let ne = nh + w * (h - 1);
    let mut next = vec![u32::MAX; ne];
    let mut has_prev = vec![false; ne];
    let d = |x: usize, y: usize| field.data[x + w * y] - value;
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            // Counter-clockwise with y up; edge k joins corner k and corner k + 1.
            let dv = [d(x, y), d(x + 1, y), d(x + 1, y + 1), d(x, y + 1)];
            let ins = dv.map(|v| v >= 0.0);
            let n_in = ins.iter().filter(|&&i| i).count();
            if n_in == 0 || n_in == 4 {
                continue;
            }
            let edges = [hedge(x, y), vedge(x + 1, y), hedge(x, y + 1), vedge(x, y)];
            let saddle = ins[0] == ins[2] && ins[1] == ins[3];
            let join = saddle && {
                let (p02, p13) = ((dv[0] as f64) * (dv[2] as f64), (dv[1] as f64) * (dv[3] as f64));
                if ins[0] { p02 >= p13 } else { p13 >= p02 }
            };
            for k in 0..4 {
                if ins[k] || !ins[(k + 1) % 4] {
                    continue;
                }
                let end = if join {
                    edges[(k + 3) % 4]
                } else {
                    let mut j = k + 1;
                    while ins[(j + 1) % 4] {
                        j += 1;
                    }
                    edges[j % 4]
                };
                next[edges[k]] = end as u32;
                has_prev[end] = true;
            }
        }
    }
    let point = |e: usize| -> Vec2 {
        let (x, y, dx, dy) =
            if e < nh { (e % (w - 1), e / (w - 1), 1, 0) } else { ((e - nh) % w, (e - nh) / w, 0, 1) };
        let (a, b) = (d(x, y), d(x + dx, y + dy));
        let t = a / (a - b);
        Vec2::new(x as f32 + t * dx as f32, y as f32 + t * dy as f32)
    };
    let mut seen = vec![false; ne];
    // Open chains start at a point with no segment coming in (on the border).
    for e in 0..ne {
        if next[e] == u32::MAX || has_prev[e] {
            continue;
        }
        let mut pts = Vec::new();
        let mut cur = e;
        loop {
            seen[cur] = true;
            pts.push(point(cur));
            if next[cur] == u32::MAX {
                break;
            }
            cur = next[cur] as usize;
        }
        polylines.push(Polyline { points: pts, closed: false });
    }
    // What is left are loops.
    for e in 0..ne {
        if next[e] == u32::MAX || seen[e] {
            continue;
        }
        let mut pts = Vec::new();
        let mut cur = e;
        while !seen[cur] {
            seen[cur] = true;
            pts.push(point(cur));
            cur = next[cur] as usize;
        }
        polylines.push(Polyline { points: pts, closed: true });
    }
    Isoline { value, polylines }
}

/// How [`write_svg`] and [`write_png`] draw.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Pixels per sample spacing.
    pub scale: u32,
    /// Line width in pixels.
    pub line_width: f32,
    /// Line colour of each isovalue (cycled).
    pub colors: Vec<[u8; 3]>,
    /// Values shown black and white in the PNG (default: the field's range).
    pub range: Option<(f32, f32)>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            scale: 4,
            line_width: 1.5,
            colors: vec![
                [230, 25, 75],
                [60, 180, 75],
                [0, 130, 200],
                [245, 130, 48],
                [145, 30, 180],
                [70, 240, 240],
                [240, 50, 230],
                [210, 245, 60],
            ],
            range: None,
        }
    }
}

impl PlotOptions {
    fn color(&self, i: usize) -> [u8; 3] {
        if self.colors.is_empty() { [255, 0, 0] } else { self.colors[i % self.colors.len()] }
    }

    /// Pixel position of grid point `p` (sample `(x, y)` at the centre of its pixel block,
    /// row 0 at the top).
    fn to_pixel(&self, p: Vec2) -> Vec2 {
        (p + Vec2::splat(0.5)) * self.scale.max(1) as f32
    }
}

/// Writes the isolines as an SVG picture of the field's size (`scale` pixels per sample,
/// row 0 at the top): one `<polygon>` per loop and one `<polyline>` per open chain.
pub fn write_svg(path: &Path, field: &Field2, lines: &[Isoline], opts: &PlotOptions) -> Result<()> {
    let s = opts.scale.max(1) as usize;
    let (pw, ph) = (field.width * s, field.height * s);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{pw}" height="{ph}" viewBox="0 0 {pw} {ph}">"#
    );
    let _ = writeln!(out, r##"<rect width="{pw}" height="{ph}" fill="white" stroke="#888"/>"##);
    for (i, iso) in lines.iter().enumerate() {
        let [r, g, b] = opts.color(i);
        let _ = writeln!(
            out,
            r##"<g fill="none" stroke="#{r:02x}{g:02x}{b:02x}" stroke-width="{}" stroke-linejoin="round"><title>{}</title>"##,
            opts.line_width, iso.value
        );
        for pl in &iso.polylines {
            let pts: Vec<String> = pl
                .points
                .iter()
                .map(|&p| {
                    let q = opts.to_pixel(p);
                    format!("{:.2},{:.2}", q.x, q.y)
                })
                .collect();
            let tag = if pl.closed { "polygon" } else { "polyline" };
            let _ = writeln!(out, r#"<{tag} points="{}"/>"#, pts.join(" "));
        }
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    std::fs::write(path, out).map_err(|e| VolumeError::Io { path: path.to_path_buf(), source: e })
}

/// Writes a PNG of the field in grey (bilinear, `scale` pixels per sample, row 0 at the top,
/// `range` or the field's range from black to white) with the isolines drawn over it,
/// antialiased.
pub fn write_png(path: &Path, field: &Field2, lines: &[Isoline], opts: &PlotOptions) -> Result<()> {
    let s = opts.scale.max(1) as usize;
    let (pw, ph) = (field.width * s, field.height * s);
    let (lo, hi) = opts.range.unwrap_or_else(|| field.value_range());
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut rgb = vec![[0f32; 3]; pw * ph];
    for py in 0..ph {
        for px in 0..pw {
            let p = Vec2::new((px as f32 + 0.5) / s as f32 - 0.5, (py as f32 + 0.5) / s as f32 - 0.5);
            let v = field.sample_bilinear(p);
            let g = if v.is_nan() { 0.0 } else { ((v - lo) / span).clamp(0.0, 1.0) };
            rgb[px + pw * py] = [g; 3];
        }
    }
    let half = 0.5 * opts.line_width.max(0.1);
    let mut cover = vec![0f32; pw * ph];
    for (i, iso) in lines.iter().enumerate() {
        cover.iter_mut().for_each(|c| *c = 0.0);
        for pl in &iso.polylines {
            for (a, b) in pl.segments() {
                let (a, b) = (opts.to_pixel(a), opts.to_pixel(b));
                let (mn, mx) = (a.min(b) - Vec2::splat(half + 1.0), a.max(b) + Vec2::splat(half + 1.0));
                let (x0, y0) = (mn.x.max(0.0) as usize, mn.y.max(0.0) as usize);
                let (x1, y1) = ((mx.x.max(0.0) as usize).min(pw - 1), (mx.y.max(0.0) as usize).min(ph - 1));
                for py in y0..=y1 {
                    for px in x0..=x1 {
                        let c = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                        let ab = b - a;
                        let t = if ab.length_squared() > 0.0 {
                            ((c - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        let dist = c.distance(a + ab * t);
                        let k = (half + 0.5 - dist).clamp(0.0, 1.0);
                        let cv = &mut cover[px + pw * py];
                        *cv = cv.max(k);
                    }
                }
            }
        }
        let col = opts.color(i).map(|c| c as f32 / 255.0);
        for (p, &k) in rgb.iter_mut().zip(&cover) {
            if k > 0.0 {
                for ch in 0..3 {
                    p[ch] += k * (col[ch] - p[ch]);
                }
            }
        }
    }
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|p| [p[0], p[1], p[2], 1.0].map(|c| (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8))
        .collect();
    prism_core::image_io::write_png_rgba8(path, pw as u32, ph as u32, &bytes)
        .map_err(|e| VolumeError::Invalid(e.to_string()))
}
