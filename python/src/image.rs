//! `prism.image`: reading and writing images (PNG, JPEG, TGA, OpenEXR, Radiance HDR, PFM)
//! as linear (H, W, 3) float32 arrays, so renders can be saved, and references such as
//! Mitsuba's EXR compared, without another imaging library.

use crate::arrays::describe;
use crate::errors::{require_exists, to_py, value_error};
use numpy::{PyArray1, PyArray3, PyArrayDyn, PyArrayMethods};
use prism_core::image_io::{WriteOptions, read_image, write_image};
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_core::{HdrImage, Rgb};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Reads an image as linear float32 (H, W, 3), row 0 at the top (PNG and JPEG are
/// sRGB-decoded).
#[pyfunction]
pub fn image_read<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f32>>> {
    require_exists(&path)?;
    let img = py.detach(|| read_image(&path)).map_err(to_py)?;
    let flat: &[f32] = bytemuck::cast_slice(&img.pixels);
    PyArray1::from_slice(py, flat).reshape([img.height, img.width, 3])
}

/// Writes a linear (H, W, 3) or (H, W, 4) (alpha dropped) float array by extension:
/// `.png` (tone mapped, sRGB 8-bit), `.exr`, `.pfm`, `.hdr`.
#[pyfunction]
#[pyo3(signature = (path, image, exposure=0.0, tonemap="clamp"))]
pub fn image_write(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    exposure: f32,
    tonemap: &str,
) -> PyResult<()> {
    let refuse = || {
        value_error(format!(
            "image: expected a float array of shape (H, W, 3) or (H, W, 4), got {}",
            describe(image)
        ))
    };
    let shape = crate::arrays::shape_of(image).ok_or_else(refuse)?;
    if shape.len() != 3 || !(shape[2] == 3 || shape[2] == 4) {
        return Err(refuse());
    }
    let tonemap: ToneMap = tonemap.parse().map_err(|e| value_error(format!("tonemap: {e}")))?;
    if !exposure.is_finite() {
        return Err(value_error("exposure: must be finite"));
    }
    let np = py.import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (image, "float32"))?;
    let a = a.cast::<PyArrayDyn<f32>>()?.readonly();
    let s = a.as_slice().map_err(|e| value_error(e.to_string()))?;
    let c = shape[2];
    let pixels: Vec<Rgb> = s.chunks_exact(c).map(|p| Rgb::new(p[0], p[1], p[2])).collect();
    let img = HdrImage { width: shape[1], height: shape[0], pixels };
    let opts = WriteOptions { tone: ToneSettings { exposure, tonemap }, ..Default::default() };
    py.detach(|| write_image(&path, &img, &opts)).map_err(to_py)
}
