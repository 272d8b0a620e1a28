//! `prism.volume.render`: direct volume rendering by any of the four methods of `prism
//! volume render`, returning the premultiplied linear RGBA image as an (H, W, 4) float32
//! array (row 0 at the top), with the options checked as the command line checks them.

use crate::arrays::{describe, floats, vec3_arg};
use crate::errors::{to_py, value_error};
use crate::volume::volume_arg;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use prism_core::Rgb;
use prism_volume::render::{
    Mode, OrbitCamera, PreparedVolume, RayCastSettings, Shading, ShearWarpSettings, SliceOrientation,
    SliceSettings, SplatSettings, raycast, shear_warp, slices, splat,
};
use prism_volume::transfer::{ControlPoint, TransferFunction};
use prism_volume::{Classification, Histogram, PeakOptions};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;

const MAX_SIDE: u32 = 16_384;
const PRESETS: &str = "auto, ramp, grey, ct-bone, ct-skin";

/// The transfer function `prism volume render` picks with `--tf auto`: one flat step per
/// material of the histogram, more opaque the higher; a grey ramp without materials.
fn automatic_tf(pv: &PreparedVolume) -> TransferFunction {
    let (lo, hi) = pv.value_range();
    let h = Histogram::new(pv.volume(), 256);
    let mut c = Classification::automatic(&h, &PeakOptions::default());
    if c.materials.len() < 2 {
        c = Classification::quantile_preset(&h);
    }
    let top = c.materials.len().saturating_sub(1).max(1) as f32;
    for (i, m) in c.materials.iter_mut().enumerate() {
        m.opacity = 0.8 * (i as f32 / top).powi(2);
    }
    if c.materials.len() >= 2
        && let Ok(tf) = TransferFunction::from_classification(&c, 0.02 * (hi - lo))
    {
        return tf;
    }
    TransferFunction::grey_ramp(lo, hi, 0.05)
}

/// A preset name, a `.toml`/`.json` file, or an (N, 5) array of control points
/// (value, r, g, b, opacity) in ascending value.
fn transfer_function(tf: &Bound<'_, PyAny>, pv: &PreparedVolume) -> PyResult<TransferFunction> {
    let (lo, hi) = pv.value_range();
    if let Ok(spec) = tf.extract::<String>() {
        if spec == "auto" {
            return Ok(automatic_tf(pv));
        }
        if let Some(t) = TransferFunction::preset(&spec, lo, hi) {
            return Ok(t);
        }
        let path = Path::new(&spec);
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        if ext == "toml" || ext == "json" || path.is_file() {
            crate::errors::require_exists(path)?;
            return TransferFunction::load(path).map_err(to_py);
        }
        return Err(value_error(format!(
            "tf {spec:?}: no such preset ({PRESETS}) and not a .toml or .json transfer function file"
        )));
    }
    let points = floats(tf, "tf", 5).map_err(|_| {
        value_error(format!(
            "tf: expected a preset name ({PRESETS}), a .toml/.json file, or an (N, 5) array of (value, r, g, b, opacity), got {}",
            describe(tf)
        ))
    })?;
    let cps: Vec<ControlPoint> = points
        .as_slice()
        .chunks_exact(5)
        .map(|c| ControlPoint::new(c[0], [c[1], c[2], c[3]], c[4]))
        .collect();
    TransferFunction::from_points(&cps).map_err(to_py)
}

/// The orbit camera from a dict with any of `azimuth`, `elevation` (degrees), `distance`,
/// `fov` (degrees), `target` (x, y, z), `up` (x, y, z), `orthographic` (bool).
fn orbit(camera: Option<&Bound<'_, PyDict>>) -> PyResult<OrbitCamera> {
    let mut o = OrbitCamera::vtk();
    let Some(d) = camera else { return Ok(o) };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let num = |what: &str| -> PyResult<f32> {
            let x: f32 = v.extract().map_err(|_| {
                value_error(format!("camera[{what:?}]: expected a number, got {}", describe(&v)))
            })?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(value_error(format!("camera[{what:?}] {x}: must be finite")))
            }
        };
        match key.as_str() {
            "azimuth" => o.azimuth = num("azimuth")?,
            "elevation" => o.elevation = num("elevation")?,
            "distance" => {
                let x = num("distance")?;
                if x <= 0.0 {
                    return Err(value_error(format!("camera[\"distance\"] {x}: must be positive")));
                }
                o.distance = Some(x);
            }
            "fov" => {
                let x = num("fov")?;
                if !(x > 0.0 && x < 180.0) {
                    return Err(value_error(format!(
                        "camera[\"fov\"] {x}: must be between 0 and 180 degrees"
                    )));
                }
                o.fov = x;
            }
            "target" => o.target = Some(vec3_arg(&v, "camera[\"target\"]")?),
            "up" => o.up = vec3_arg(&v, "camera[\"up\"]")?,
            "orthographic" => {
                if v.is_truthy()? {
                    o = o.orthographic();
                }
            }
            other => {
                return Err(value_error(format!(
                    "camera: unknown key {other:?} (azimuth, elevation, distance, fov, target, up, orthographic)"
                )));
            }
        }
    }
    Ok(o)
}

/// Renders `volume` (a Volume or a 3-D array) through a transfer function; see the module
/// documentation of `prism.volume` for every option.
#[pyfunction]
#[pyo3(signature = (volume, method="raycast", mode="composite", tf=None, camera=None, size=(512, 512), step=None, shade=None, iso_level=None, background=(0.0, 0.0, 0.0)))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    volume: &Bound<'py, PyAny>,
    method: &str,
    mode: &str,
    tf: Option<&Bound<'py, PyAny>>,
    camera: Option<&Bound<'py, PyDict>>,
    size: (u32, u32),
    step: Option<f32>,
    shade: Option<bool>,
    iso_level: Option<f32>,
    background: (f32, f32, f32),
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let vol = volume_arg(volume)?;
    let pv = &vol.get().prepared;
    let d = pv.dims();
    if d.iter().any(|&n| n < 2) {
        return Err(value_error(format!(
            "volume: a {}x{}x{} volume has no inside to render (at least 2 samples along each axis)",
            d[0], d[1], d[2]
        )));
    }
    let (lo, hi) = pv.value_range();
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(value_error(format!("volume: the value range {lo} .. {hi} is not finite")));
    }
    let (w, h) = size;
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(value_error(format!("size {size:?}: width and height must be between 1 and {MAX_SIDE}")));
    }
    if let Some(s) = step
        && !(s.is_finite() && (0.01..=64.0).contains(&s))
    {
        return Err(value_error(format!("step {s}: must be between 0.01 and 64 voxel lengths")));
    }
    let bg = Rgb::new(background.0, background.1, background.2);
    if !(bg.is_finite() && bg.min_element() >= 0.0) {
        return Err(value_error(format!(
            "background {background:?}: expected three finite numbers, none negative"
        )));
    }
    let tf = match tf {
        None => automatic_tf(pv),
        Some(t) => transfer_function(t, pv)?,
    };
    let orbit = orbit(camera)?;
    let cam = orbit.camera(pv, w, h);
    if method != "raycast" {
        if mode != "composite" || iso_level.is_some() {
            return Err(value_error(format!(
                "mode and iso_level need method=\"raycast\" ({method} composites only)"
            )));
        }
        if shade == Some(true) {
            return Err(value_error(format!("shade needs method=\"raycast\" ({method} is unshaded)")));
        }
    }
    let out = match method {
        "raycast" => {
            let m = match mode {
                "composite" | "mip" | "average" if iso_level.is_some() => {
                    return Err(value_error(format!("iso_level needs mode=\"iso\", not {mode:?}")));
                }
                "composite" => Mode::Composite,
                "mip" => Mode::Mip,
                "average" => Mode::Average,
                "iso" => {
                    let value = iso_level.unwrap_or(0.5 * (lo + hi));
                    if !value.is_finite() {
                        return Err(value_error(format!("iso_level {value}: must be a finite number")));
                    }
                    Mode::Iso { value }
                }
                m => return Err(value_error(format!("mode {m:?}: expected composite, mip, average or iso"))),
            };
            let shadeable = matches!(m, Mode::Composite | Mode::Iso { .. });
            if shade == Some(true) && !shadeable {
                return Err(value_error("shade: only the composite and iso modes are shaded"));
            }
            let mut s = RayCastSettings::default();
            if let Some(step) = step {
                s = s.with_step(step);
            }
            s.mode = m;
            s.shading = (shadeable && shade.unwrap_or(true)).then(Shading::default);
            s.background = bg;
            py.detach(|| raycast::render(pv, &tf, &cam, &s))
        }
        "shear-warp" | "splat" if step.is_some() => {
            return Err(value_error(format!(
                "step applies to raycast and slices; {method} samples each voxel (slice) once"
            )));
        }
        "shear-warp" => {
            let s = ShearWarpSettings { background: bg, ..Default::default() };
            py.detach(|| shear_warp::render(pv, &tf, &cam, &s))
        }
        "splat" => {
            let s = SplatSettings { background: bg, ..Default::default() };
            py.detach(|| splat::render(pv, &tf, &cam, &s))
        }
        "slices-axis" | "slices-view" => {
            let o = if method == "slices-axis" { SliceOrientation::Axis } else { SliceOrientation::View };
            let mut s = SliceSettings::default().with_orientation(o);
            if let Some(step) = step {
                s.slices_per_voxel = 1.0 / step;
            }
            s.background = bg;
            py.detach(|| slices::render(pv, &tf, &cam, &s))
        }
        m => {
            return Err(value_error(format!(
                "method {m:?}: expected raycast, shear-warp, splat, slices-axis or slices-view"
            )));
        }
    };
    let flat: &[f32] = bytemuck::cast_slice(&out.rgba);
    PyArray1::from_slice(py, flat).reshape([out.height, out.width, 4])
}
