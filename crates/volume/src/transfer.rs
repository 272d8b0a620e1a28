//! Transfer functions: what colour and opacity a sample value gets (section 10 of the notes,
//! Figures 24 and 25).
//!
//! A [`TransferFunction`] is two piecewise-linear tables over the value axis, one of colours
//! (linear RGB) and one of opacities, each given by control points. Between points values are
//! interpolated linearly; outside the first and last point the end values hold. Two points at
//! the same value make a jump.
//!
//! **Opacity is per reference step.** An opacity says how much one sample hides when the
//! samples are `reference_step` voxel lengths apart (voxel length = the smallest voxel
//! spacing; 1 by default, as VTK's `ScalarOpacityUnitDistance`). A renderer that samples every
//! `step` instead uses the corrected opacity
//! `alpha' = 1 - (1 - alpha)^(step / reference_step)` ([`correct_opacity`]), so that an image
//! does not get darker when the step shrinks.
//!
//! Renderers do not evaluate the control points per sample: [`TransferFunction::lut`] makes
//! a [`Lut`], a table of `LUT_SIZE` entries over the function's domain with the opacity
//! already corrected for a step, colours premultiplied by opacity, and an index that tells in
//! O(1) whether a value range maps to zero opacity (for empty-space skipping).
//! [`PreIntegrated`] tabulates whole ray segments over (front value, back value) pairs
//! (Engel, Kraus and Ertl 2001).
//!
//! # File format
//!
//! TOML (`.toml`) or JSON (`.json`): an optional `reference_step` (voxel lengths, default 1),
//! an optional `name`, and a list of control points, each with a `value` and a `color`
//! (`[r, g, b]`, linear, 0 to 1), an `opacity` (0 to 1), or both. A point without `color`
//! only shapes the opacity table, one without `opacity` only the colour table.
//!
//! ```toml
//! name = "blue-white-red ramp"
//! reference_step = 1.0
//!
//! [[points]]
//! value = 0.0
//! color = [0.23, 0.30, 0.75]
//! opacity = 0.0
//!
//! [[points]]
//! value = 127.5
//! color = [0.87, 0.87, 0.87]
//!
//! [[points]]
//! value = 255.0
//! color = [0.71, 0.02, 0.15]
//! opacity = 0.05
//! ```
//!
//! In JSON the same is `{"reference_step": 1, "points": [{"value": 0, "color": [0.23, 0.3,
//! 0.75], "opacity": 0}, ...]}`; a bare list of points is accepted too. Points may come in
//! any order (they are sorted by value, keeping the file order of equal values).

use std::io;
use std::path::{Path, PathBuf};

use glam::Vec4;
use serde::{Deserialize, Serialize};

use crate::histogram::Classification;

/// Entries of the tables [`TransferFunction::lut`] makes.
pub const LUT_SIZE: usize = 4096;

/// Problems reading, writing or building a transfer function. Each message is one line.
#[derive(Debug, thiserror::Error)]
pub enum TransferError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("transfer function: {0}")]
    Invalid(String),
}

/// One control point of a transfer function: a value with its colour and opacity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlPoint {
    pub value: f32,
    /// Linear RGB, 0 to 1.
    pub color: [f32; 3],
    /// 0 (invisible) to 1 (opaque), per reference step.
    pub opacity: f32,
}

impl ControlPoint {
    pub fn new(value: f32, color: [f32; 3], opacity: f32) -> ControlPoint {
        ControlPoint { value, color, opacity }
    }
}

/// Piecewise-linear colour and opacity over the value axis; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    /// A name for presets and files (may be empty).
    pub name: String,
    /// Voxel lengths (of the smallest spacing) that the opacities are given for.
    pub reference_step: f32,
    /// Colour control points, sorted by value.
    colors: Vec<(f32, [f32; 3])>,
    /// Opacity control points, sorted by value.
    opacities: Vec<(f32, f32)>,
}

/// `1 - (1 - alpha)^ratio`: the opacity of a sample `ratio` reference steps long.
#[inline]
pub fn correct_opacity(alpha: f32, ratio: f32) -> f32 {
    if alpha <= 0.0 {
        0.0
    } else if alpha >= 1.0 {
        1.0
    } else if ratio == 1.0 {
        alpha
    } else {
        1.0 - (1.0 - alpha).powf(ratio)
    }
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// Piecewise-linear interpolation in sorted `(value, y)` points; the ends hold outside.
fn eval_table<Y: Copy>(pts: &[(f32, Y)], v: f32, mix: impl Fn(Y, Y, f32) -> Y) -> Y {
    let i = pts.partition_point(|p| p.0 <= v);
    if i == 0 {
        return pts[0].1;
    }
    if i == pts.len() {
        return pts[pts.len() - 1].1;
    }
    let (a, b) = (pts[i - 1], pts[i]);
    let span = b.0 - a.0;
    let t = if span > 0.0 { ((v - a.0) / span).clamp(0.0, 1.0) } else { 1.0 };
    mix(a.1, b.1, t)
}

// The serialised form: points with optional colour and opacity.
#[derive(Serialize, Deserialize)]
struct FilePoint {
    value: f32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    color: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    opacity: Option<f32>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileForm {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference_step: Option<f32>,
    points: Vec<FilePoint>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum JsonForm {
    Full(FileForm),
    List(Vec<FilePoint>),
}

impl TransferFunction {
    /// A transfer function through `points` (any order; each gives both a colour and an
    /// opacity), with opacities per voxel length.
    pub fn from_points(points: &[ControlPoint]) -> Result<TransferFunction, TransferError> {
        let colors = points.iter().map(|p| (p.value, p.color)).collect();
        let opacities = points.iter().map(|p| (p.value, p.opacity)).collect();
        TransferFunction::from_tables(colors, opacities)
    }

    /// A transfer function from separate colour and opacity control points (any order).
    pub fn from_tables(
        mut colors: Vec<(f32, [f32; 3])>,
        mut opacities: Vec<(f32, f32)>,
    ) -> Result<TransferFunction, TransferError> {
        if colors.is_empty() {
            return Err(TransferError::Invalid("no colour control point".into()));
        }
        if opacities.is_empty() {
            return Err(TransferError::Invalid("no opacity control point".into()));
        }
        for (v, c) in &colors {
            if !v.is_finite() {
                return Err(TransferError::Invalid(format!("control point value {v} is not finite")));
            }
            if c.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return Err(TransferError::Invalid(format!(
                    "colour {c:?} at value {v} must be finite and not negative"
                )));
            }
        }
        for (v, a) in &opacities {
            if !v.is_finite() {
                return Err(TransferError::Invalid(format!("control point value {v} is not finite")));
            }
            if !(0.0..=1.0).contains(a) {
                return Err(TransferError::Invalid(format!("opacity {a} at value {v} is not within 0 to 1")));
            }
        }
        colors.sort_by(|a, b| a.0.total_cmp(&b.0));
        opacities.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(TransferFunction { name: String::new(), reference_step: 1.0, colors, opacities })
    }

    /// Sets the name (builder style).
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.into();
        self
    }

    /// Sets the reference step in voxel lengths (builder style). Panics unless positive.
    pub fn with_reference_step(mut self, step: f32) -> Self {
        assert!(step > 0.0 && step.is_finite(), "reference step must be positive, got {step}");
        self.reference_step = step;
        self
    }

    /// The colour control points, sorted by value.
    pub fn color_points(&self) -> &[(f32, [f32; 3])] {
        &self.colors
    }

    /// The opacity control points, sorted by value.
    pub fn opacity_points(&self) -> &[(f32, f32)] {
        &self.opacities
    }

    /// The value range the control points span (both tables).
    pub fn domain(&self) -> (f32, f32) {
        let lo = self.colors[0].0.min(self.opacities[0].0);
        let hi = self.colors[self.colors.len() - 1].0.max(self.opacities[self.opacities.len() - 1].0);
        (lo, hi)
    }

    /// The colour at `v`.
    pub fn color(&self, v: f32) -> [f32; 3] {
        eval_table(&self.colors, v, |a, b, t| [lerp(a[0], b[0], t), lerp(a[1], b[1], t), lerp(a[2], b[2], t)])
    }

    /// The opacity at `v` (per reference step).
    pub fn opacity(&self, v: f32) -> f32 {
        eval_table(&self.opacities, v, lerp)
    }

    /// Colour and opacity at `v`: `[r, g, b, alpha]`, not premultiplied.
    pub fn eval(&self, v: f32) -> [f32; 4] {
        let c = self.color(v);
        [c[0], c[1], c[2], self.opacity(v)]
    }

    /// A lookup table over [`domain`](Self::domain) for samples `step` voxel lengths apart.
    pub fn lut(&self, step: f32) -> Lut {
        let (lo, hi) = self.domain();
        self.lut_over(lo, hi, LUT_SIZE, step)
    }

    /// A lookup table of `entries` values from `lo` to `hi` for samples `step` voxel lengths
    /// apart.
    pub fn lut_over(&self, lo: f32, hi: f32, entries: usize, step: f32) -> Lut {
        let entries = entries.clamp(2, 1 << 20);
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let base: Vec<[f32; 4]> =
            (0..entries).map(|i| self.eval(lo + (hi - lo) * i as f32 / (entries - 1) as f32)).collect();
        Lut::from_base(lo, hi, base, step / self.reference_step)
    }

    // ---- presets --------------------------------------------------------------------

    /// The ramp of the peers' `vtk_volume.py`: opacity from 0 at `lo` to `opacity_max` at
    /// `hi` (per voxel length), colour blue (0.23, 0.30, 0.75) at `lo`, white (0.87) halfway
    /// and red (0.71, 0.02, 0.15) at `hi`.
    pub fn ramp(lo: f32, hi: f32, opacity_max: f32) -> TransferFunction {
        let mid = 0.5 * (lo + hi);
        TransferFunction::from_tables(
            vec![(lo, [0.23, 0.30, 0.75]), (mid, [0.87, 0.87, 0.87]), (hi, [0.71, 0.02, 0.15])],
            vec![(lo, 0.0), (hi, opacity_max.clamp(0.0, 1.0))],
        )
        .expect("valid ramp")
        .named("ramp")
    }

    /// A grey ramp: black and transparent at `lo` to white with `opacity_max` at `hi`.
    pub fn grey_ramp(lo: f32, hi: f32, opacity_max: f32) -> TransferFunction {
        TransferFunction::from_tables(
            vec![(lo, [0.0; 3]), (hi, [1.0; 3])],
            vec![(lo, 0.0), (hi, opacity_max.clamp(0.0, 1.0))],
        )
        .expect("valid ramp")
        .named("grey ramp")
    }

    /// CT bone in Hounsfield units: transparent below 150 HU, then a ramp to ivory bone
    /// (opacity 0.7 at 400 HU, 0.9 from 1500 HU).
    pub fn ct_bone() -> TransferFunction {
        TransferFunction::from_tables(
            vec![
                (-3024.0, [0.0, 0.0, 0.0]),
                (150.0, [0.55, 0.25, 0.15]),
                (400.0, [0.90, 0.82, 0.68]),
                (1500.0, [1.0, 1.0, 0.95]),
                (3071.0, [1.0, 1.0, 1.0]),
            ],
            vec![(-3024.0, 0.0), (150.0, 0.0), (400.0, 0.7), (1500.0, 0.9), (3071.0, 0.9)],
        )
        .expect("valid preset")
        .named("ct-bone")
    }

    /// CT skin in Hounsfield units: the air-skin boundary (-600 to -200 HU) as a thin
    /// skin-coloured layer, soft tissue faint (0.04), bone from 200 HU fairly opaque.
    pub fn ct_skin() -> TransferFunction {
        TransferFunction::from_tables(
            vec![
                (-3024.0, [0.0, 0.0, 0.0]),
                (-600.0, [0.75, 0.50, 0.40]),
                (-350.0, [0.93, 0.70, 0.58]),
                (0.0, [0.85, 0.45, 0.38]),
                (200.0, [0.90, 0.82, 0.68]),
                (1500.0, [1.0, 1.0, 0.95]),
            ],
            vec![
                (-3024.0, 0.0),
                (-600.0, 0.0),
                (-400.0, 0.4),
                (-250.0, 0.4),
                (-100.0, 0.04),
                (150.0, 0.04),
                (300.0, 0.6),
                (1500.0, 0.85),
            ],
        )
        .expect("valid preset")
        .named("ct-skin")
    }

    /// One flat step per material of a [`Classification`] (its colour and opacity), with
    /// linear transitions `ramp` wide centred on the boundaries between materials.
    pub fn from_classification(c: &Classification, ramp: f32) -> Result<TransferFunction, TransferError> {
        if c.materials.is_empty() {
            return Err(TransferError::Invalid("classification has no material".into()));
        }
        let half = 0.5 * ramp.max(0.0);
        let mut colors = Vec::new();
        let mut opacities = Vec::new();
        let n = c.materials.len();
        for (i, m) in c.materials.iter().enumerate() {
            let lo = if i == 0 { m.min } else { (m.min + half).min(0.5 * (m.min + m.max)) };
            let hi = if i + 1 == n { m.max } else { (m.max - half).max(0.5 * (m.min + m.max)) };
            for v in [lo, hi] {
                colors.push((v, m.color));
                opacities.push((v, m.opacity.clamp(0.0, 1.0)));
            }
        }
        Ok(TransferFunction::from_tables(colors, opacities)?.named("classification"))
    }

    /// A preset by name: `ramp` and `grey` (over `lo..hi`, opacity 0.05), `ct-bone`,
    /// `ct-skin`.
    pub fn preset(name: &str, lo: f32, hi: f32) -> Option<TransferFunction> {
        match name {
            "ramp" => Some(TransferFunction::ramp(lo, hi, 0.05)),
            "grey" | "grey-ramp" | "gray" => Some(TransferFunction::grey_ramp(lo, hi, 0.05)),
            "ct-bone" | "bone" => Some(TransferFunction::ct_bone()),
            "ct-skin" | "skin" => Some(TransferFunction::ct_skin()),
            _ => None,
        }
    }

    // ---- files ------------------------------------------------------------------------

    fn from_file_form(f: FileForm) -> Result<TransferFunction, TransferError> {
        let mut colors = Vec::new();
        let mut opacities = Vec::new();
        for p in &f.points {
            if p.color.is_none() && p.opacity.is_none() {
                return Err(TransferError::Invalid(format!(
                    "the point at value {} has neither a colour nor an opacity",
                    p.value
                )));
            }
            if let Some(c) = p.color {
                colors.push((p.value, c));
            }
            if let Some(a) = p.opacity {
                opacities.push((p.value, a));
            }
        }
        let mut tf = TransferFunction::from_tables(colors, opacities)?;
        if let Some(s) = f.reference_step {
            if !(s > 0.0 && s.is_finite()) {
                return Err(TransferError::Invalid(format!("reference_step {s} must be positive")));
            }
            tf.reference_step = s;
        }
        tf.name = f.name.unwrap_or_default();
        Ok(tf)
    }

    fn to_file_form(&self) -> FileForm {
        // Merge the two tables: a value present in both becomes one point (when the values
        // repeat, pair them up in order).
        let mut points: Vec<FilePoint> = Vec::new();
        let (mut i, mut j) = (0, 0);
        while i < self.colors.len() || j < self.opacities.len() {
            let cv = self.colors.get(i).map(|p| p.0);
            let ov = self.opacities.get(j).map(|p| p.0);
            match (cv, ov) {
                (Some(c), Some(o)) if c == o => {
                    points.push(FilePoint {
                        value: c,
                        color: Some(self.colors[i].1),
                        opacity: Some(self.opacities[j].1),
                    });
                    i += 1;
                    j += 1;
                }
                (Some(c), o) if o.is_none_or(|o| c < o) => {
                    points.push(FilePoint { value: c, color: Some(self.colors[i].1), opacity: None });
                    i += 1;
                }
                _ => {
                    points.push(FilePoint {
                        value: ov.unwrap(),
                        color: None,
                        opacity: Some(self.opacities[j].1),
                    });
                    j += 1;
                }
            }
        }
        FileForm {
            name: (!self.name.is_empty()).then(|| self.name.clone()),
            reference_step: Some(self.reference_step),
            points,
        }
    }

    /// Parses the TOML form.
    pub fn from_toml_str(s: &str) -> Result<TransferFunction, TransferError> {
        Self::parse_toml(s, Path::new("<toml>"))
    }

    /// Parses the JSON form (an object with `points`, or a bare list of points).
    pub fn from_json_str(s: &str) -> Result<TransferFunction, TransferError> {
        Self::parse_json(s, Path::new("<json>"))
    }

    fn parse_toml(s: &str, path: &Path) -> Result<TransferFunction, TransferError> {
        let f: FileForm = toml::from_str(s).map_err(|e| TransferError::Parse {
            path: path.to_path_buf(),
            message: one_line(&e.to_string()),
        })?;
        Self::from_file_form(f)
            .map_err(|e| TransferError::Parse { path: path.to_path_buf(), message: inner_message(e) })
    }

    fn parse_json(s: &str, path: &Path) -> Result<TransferFunction, TransferError> {
        let f: JsonForm = serde_json::from_str(s).map_err(|e| TransferError::Parse {
            path: path.to_path_buf(),
            message: one_line(&e.to_string()),
        })?;
        let f = match f {
            JsonForm::Full(f) => f,
            JsonForm::List(points) => FileForm { name: None, reference_step: None, points },
        };
        Self::from_file_form(f)
            .map_err(|e| TransferError::Parse { path: path.to_path_buf(), message: inner_message(e) })
    }

    /// The TOML form.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(&self.to_file_form()).expect("a transfer function serialises")
    }

    /// The JSON form (pretty-printed).
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(&self.to_file_form()).expect("a transfer function serialises")
    }

    /// Reads a `.toml` or `.json` file.
    pub fn load(path: &Path) -> Result<TransferFunction, TransferError> {
        let s = std::fs::read_to_string(path)
            .map_err(|e| TransferError::Io { path: path.to_path_buf(), source: e })?;
        match extension(path).as_str() {
            "toml" => Self::parse_toml(&s, path),
            "json" => Self::parse_json(&s, path),
            other => Err(TransferError::Parse {
                path: path.to_path_buf(),
                message: format!("unknown transfer function extension '.{other}' (known: .toml, .json)"),
            }),
        }
    }

    /// Writes a `.toml` or `.json` file.
    pub fn save(&self, path: &Path) -> Result<(), TransferError> {
        let s = match extension(path).as_str() {
            "toml" => self.to_toml_string(),
            "json" => self.to_json_string(),
            other => {
                return Err(TransferError::Parse {
                    path: path.to_path_buf(),
                    message: format!("unknown transfer function extension '.{other}' (known: .toml, .json)"),
                });
            }
        };
        std::fs::write(path, s).map_err(|e| TransferError::Io { path: path.to_path_buf(), source: e })
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn inner_message(e: TransferError) -> String {
    match e {
        TransferError::Invalid(m) => m,
        other => other.to_string(),
    }
}

/// A transfer function tabulated for one sampling step: what renderers look up per sample.
///
/// Entry `i` holds the function at `lo + i * (hi - lo) / (len - 1)`; a value is looked up at
/// its nearest entry (values outside `lo..hi` at the end entries).
#[derive(Clone, Debug)]
pub struct Lut {
    pub lo: f32,
    pub hi: f32,
    scale: f32,
    /// Step length over the reference step the opacities were corrected for.
    pub ratio: f32,
    /// Straight colour and opacity per reference step (uncorrected).
    pub base: Vec<[f32; 4]>,
    /// Premultiplied colour and opacity corrected for the step: `(a r, a g, a b, a)`.
    pub rgba: Vec<Vec4>,
    /// Optical depth per reference step, `-ln(1 - alpha)` (infinite for alpha 1).
    pub tau: Vec<f32>,
    /// `next_visible[i]`: the first entry at or after `i` with opacity above 0 (`len` if none).
    next_visible: Vec<u32>,
}

impl Lut {
    fn from_base(lo: f32, hi: f32, base: Vec<[f32; 4]>, ratio: f32) -> Lut {
        let n = base.len();
        assert!((2..1 << 24).contains(&n), "a lookup table needs 2 to 2^24 entries, got {n}");
        let mut lut = Lut {
            lo,
            hi,
            scale: (n - 1) as f32 / (hi - lo),
            ratio,
            tau: base.iter().map(|b| -(1.0 - b[3]).ln()).collect(),
            rgba: Vec::new(),
            base,
            next_visible: vec![0; n],
        };
        lut.rgba = lut.corrected(ratio);
        let mut next = n as u32;
        for i in (0..n).rev() {
            if lut.base[i][3] > 0.0 {
                next = i as u32;
            }
            lut.next_visible[i] = next;
        }
        lut
    }

    /// The premultiplied table corrected for a step `ratio` reference steps long.
    pub fn corrected(&self, ratio: f32) -> Vec<Vec4> {
        self.base
            .iter()
            .map(|b| {
                let a = correct_opacity(b[3], ratio);
                Vec4::new(b[0] * a, b[1] * a, b[2] * a, a)
            })
            .collect()
    }

    /// The same table for another step ratio.
    pub fn with_ratio(&self, ratio: f32) -> Lut {
        Lut { ratio, rgba: self.corrected(ratio), ..self.clone() }
    }

    /// Entries.
    pub fn len(&self) -> usize {
        self.base.len()
    }

    pub fn is_empty(&self) -> bool {
        self.base.is_empty()
    }

    /// Entries per unit value: `index(v)` is `(v - lo) * scale() + 0.5`, clamped, truncated.
    #[inline(always)]
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The entry of value `v` (NaN maps to entry 0).
    #[inline(always)]
    pub fn index(&self, v: f32) -> usize {
        // f32::max and min return the other operand for NaN: x is finite, 0 to len - 1.
        let x = ((v - self.lo) * self.scale + 0.5).max(0.0).min((self.base.len() - 1) as f32);
        // SAFETY: x is finite and within 0..len <= 2^31 (checked when the table is made).
        (unsafe { x.to_int_unchecked::<i32>() }) as usize
    }

    /// Premultiplied, step-corrected colour and opacity of `v`.
    #[inline(always)]
    pub fn premultiplied(&self, v: f32) -> Vec4 {
        self.rgba[self.index(v)]
    }

    /// True when every value in `lo..=hi` maps to zero opacity.
    #[inline]
    pub fn is_transparent(&self, lo: f32, hi: f32) -> bool {
        if lo.is_nan() || hi.is_nan() {
            return false;
        }
        let (a, b) = (self.index(lo), self.index(hi));
        self.next_visible[a] as usize > b
    }

    /// The value of entry `i`.
    pub fn value_of(&self, i: usize) -> f32 {
        self.lo + i as f32 / self.scale
    }
}

/// Pre-integrated lookup table: premultiplied colour and opacity of a whole ray segment of
/// one step from a sample of value `front` to one of value `back`, the values in between
/// taken as linear along the segment (Engel, Kraus and Ertl 2001). Rendering with it
/// captures thin features of the transfer function that fall between two samples.
#[derive(Clone, Debug)]
pub struct PreIntegrated {
    pub lo: f32,
    pub hi: f32,
    n: usize,
    scale: f32,
    /// Step over reference step the table was integrated for.
    pub ratio: f32,
    /// `table[front * n + back]`.
    table: Vec<Vec4>,
}

impl PreIntegrated {
    /// Integrates `tf` over `n` x `n` (front, back) pairs of its domain for segments `step`
    /// voxel lengths long. Each segment is integrated in sub-steps no coarser than the
    /// table's bins (front-to-back, with corrected opacity per sub-step).
    pub fn new(tf: &TransferFunction, n: usize, step: f32) -> PreIntegrated {
        use rayon::prelude::*;
        let n = n.clamp(2, 1024);
        let (lo, hi) = tf.domain();
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let ratio = step / tf.reference_step;
        // A fine table of the function to integrate from (4 entries per bin).
        let fine_n = 4 * (n - 1) + 1;
        let fine: Vec<[f32; 4]> =
            (0..fine_n).map(|i| tf.eval(lo + (hi - lo) * i as f32 / (fine_n - 1) as f32)).collect();
        let mut table = vec![Vec4::ZERO; n * n];
        table.par_chunks_mut(n).enumerate().for_each(|(f, row)| {
            for (b, out) in row.iter_mut().enumerate() {
                let (ff, fb) = ((4 * f) as f32, (4 * b) as f32);
                let m = ((ff - fb).abs().ceil() as usize).max(8);
                let sub = ratio / m as f32;
                let (mut c, mut a) = ([0.0f32; 3], 0.0f32);
                for s in 0..m {
                    let x = ff + (fb - ff) * (s as f32 + 0.5) / m as f32;
                    let e = fine[(x + 0.5) as usize];
                    let ai = correct_opacity(e[3], sub);
                    let w = (1.0 - a) * ai;
                    c[0] += w * e[0];
                    c[1] += w * e[1];
                    c[2] += w * e[2];
                    a += w;
                }
                *out = Vec4::new(c[0], c[1], c[2], a);
            }
        });
        PreIntegrated { lo, hi, n, scale: (n - 1) as f32 / (hi - lo), ratio, table }
    }

    /// Table size along each axis.
    pub fn size(&self) -> usize {
        self.n
    }

    #[inline(always)]
    fn index(&self, v: f32) -> usize {
        (((v - self.lo) * self.scale + 0.5) as usize).min(self.n - 1)
    }

    /// Premultiplied `(r, g, b, alpha)` of a segment from `front` to `back`.
    #[inline(always)]
    pub fn lookup(&self, front: f32, back: f32) -> Vec4 {
        self.table[self.index(front) * self.n + self.index(back)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_linear_with_held_ends_and_jumps() {
        let tf = TransferFunction::from_tables(
            vec![(0.0, [0.0, 0.0, 0.0]), (10.0, [1.0, 0.5, 0.0])],
            vec![(0.0, 0.0), (5.0, 0.2), (5.0, 0.8), (10.0, 1.0)],
        )
        .unwrap();
        assert_eq!(tf.color(-3.0), [0.0; 3]);
        assert_eq!(tf.color(5.0), [0.5, 0.25, 0.0]);
        assert_eq!(tf.color(20.0), [1.0, 0.5, 0.0]);
        assert!((tf.opacity(2.5) - 0.1).abs() < 1e-6);
        assert!((tf.opacity(5.0) - 0.8).abs() < 1e-6);
        assert!((tf.opacity(7.5) - 0.9).abs() < 1e-6);
        assert_eq!(tf.domain(), (0.0, 10.0));
    }

    #[test]
    fn opacity_correction_composes() {
        // Two half steps hide as much as one full step.
        let a = 0.3;
        let h = correct_opacity(a, 0.5);
        assert!((1.0 - (1.0 - h) * (1.0 - h) - a).abs() < 1e-6);
        assert_eq!(correct_opacity(1.0, 0.1), 1.0);
        assert_eq!(correct_opacity(0.0, 3.0), 0.0);
        let tf = TransferFunction::ramp(0.0, 1.0, 0.5).with_reference_step(2.0);
        let lut = tf.lut(1.0);
        let last = lut.rgba[lut.len() - 1];
        assert!((last.w - correct_opacity(0.5, 0.5)).abs() < 1e-6);
    }

    #[test]
    fn lut_transparency_ranges() {
        let tf =
            TransferFunction::from_tables(vec![(0.0, [1.0; 3])], vec![(0.0, 0.0), (0.5, 0.0), (0.6, 1.0)])
                .unwrap();
        let lut = tf.lut_over(0.0, 1.0, 101, 1.0);
        assert!(lut.is_transparent(0.0, 0.49));
        assert!(!lut.is_transparent(0.0, 0.55));
        assert!(!lut.is_transparent(0.7, 0.9));
        assert!(!lut.is_transparent(f32::NAN, 0.1));
    }

    #[test]
    fn files_round_trip() {
        let tf = TransferFunction::ramp(0.0, 255.0, 0.05).with_reference_step(0.5);
        let t = TransferFunction::from_toml_str(&tf.to_toml_string()).unwrap();
        assert_eq!(t, tf);
        let j = TransferFunction::from_json_str(&tf.to_json_string()).unwrap();
        assert_eq!(j, tf);
        let bare = TransferFunction::from_json_str(
            r#"[{"value": 1, "color": [1, 0, 0], "opacity": 0.5}, {"value": 0, "opacity": 0}]"#,
        )
        .unwrap();
        assert_eq!(bare.opacity_points(), &[(0.0, 0.0), (1.0, 0.5)]);
        assert_eq!(bare.color_points().len(), 1);
        let e = TransferFunction::from_json_str(r#"[{"value": 1, "color": [1, 1, 1], "opacity": 1.5}]"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("opacity 1.5"), "{e}");
        let e = TransferFunction::from_toml_str("points = 3").unwrap_err().to_string();
        assert!(e.starts_with("<toml>:") && !e.contains('\n'), "{e}");
    }

    #[test]
    fn pre_integration_of_a_constant_is_the_corrected_lut() {
        let tf = TransferFunction::from_tables(vec![(0.0, [0.2, 0.4, 0.6])], vec![(0.0, 0.3), (1.0, 0.3)])
            .unwrap();
        let pi = PreIntegrated::new(&tf, 64, 0.5);
        let got = pi.lookup(0.2, 0.9);
        let a = correct_opacity(0.3, 0.5);
        assert!((got.w - a).abs() < 1e-5, "{got:?}");
        assert!((got.y - 0.4 * a).abs() < 1e-5);
    }
}
