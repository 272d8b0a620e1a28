//! Isosurfaces and isolines: `isosurface` in Prism's world coordinates, `marching_cubes`
//! with scikit-image's signature, axis order and return values (a drop-in replacement),
//! and `isolines` on 2-D arrays.

use crate::arrays::{F32Array1, F32Array2, I32Array2, describe, faces_array, shape_of, vec3_array};
use crate::errors::{to_py, value_error};
use crate::volume::{PyVolume, from_array, volume_arg};
use glam::Vec3;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use prism_volume::iso::lines::isoline;
use prism_volume::iso::{Field2, IsoOptions, extract_any};
use pyo3::prelude::*;
use pyo3::types::PyList;

fn check_level(vol: &PyVolume, level: f32) -> PyResult<()> {
    let (lo, hi) = vol.prepared.value_range();
    if !level.is_finite() {
        return Err(value_error(format!("level {level}: must be a finite number")));
    }
    if level < lo || level > hi {
        return Err(value_error(format!(
            "level {level}: surface level must be within the volume's value range {lo} .. {hi}"
        )));
    }
    Ok(())
}

fn extract(py: Python<'_>, vol: &PyVolume, level: f32, normals: bool) -> PyResult<prism_core::Mesh> {
    check_level(vol, level)?;
    let v = vol.volume();
    let out = py.detach(|| extract_any(v, &[level], &IsoOptions { normals, color: None }).map_err(to_py))?;
    Ok(out.mesh)
}

/// The isosurface of `volume` at `level` as `(vertices, faces, normals)`: float32 (N, 3)
/// world positions (x, y, z, with the volume's spacing and origin), int32 (M, 3) triangles
/// counter-clockwise seen from the lower values, float32 (N, 3) unit normals pointing
/// towards lower values (None with `normals=False`). `volume` is a Volume or a 3-D array
/// indexed [z, y, x].
#[pyfunction]
#[pyo3(signature = (volume, level=None, normals=true))]
pub fn isosurface<'py>(
    py: Python<'py>,
    volume: &Bound<'py, PyAny>,
    level: Option<f32>,
    normals: bool,
) -> PyResult<(F32Array2<'py>, I32Array2<'py>, Option<F32Array2<'py>>)> {
    let vol = volume_arg(volume)?;
    let vol = vol.get();
    let level = level.unwrap_or_else(|| {
        let (lo, hi) = vol.prepared.value_range();
        0.5 * (lo + hi)
    });
    let mesh = extract(py, vol, level, normals)?;
    let n = if normals { Some(vec3_array(py, &mesh.normals)?) } else { None };
    Ok((vec3_array(py, &mesh.positions)?, faces_array(py, &mesh.indices)?, n))
}

/// scikit-image's `measure.marching_cubes`, computed by Prism: the same arguments and the
/// same `(verts, faces, normals, values)` in the array's own axis order, scaled by
/// `spacing`. `method` is accepted and ignored (Prism's marching cubes is topologically
/// correct, like Lewiner's); `step_size` other than 1 and `mask` are refused.
#[pyfunction]
#[pyo3(signature = (volume, level=None, *, spacing=(1.0, 1.0, 1.0), gradient_direction="descent", step_size=1, allow_degenerate=true, method="lewiner", mask=None))]
#[allow(clippy::too_many_arguments)]
pub fn marching_cubes<'py>(
    py: Python<'py>,
    volume: &Bound<'py, PyAny>,
    level: Option<f32>,
    spacing: (f32, f32, f32),
    gradient_direction: &str,
    step_size: usize,
    allow_degenerate: bool,
    method: &str,
    mask: Option<&Bound<'py, PyAny>>,
) -> PyResult<(F32Array2<'py>, I32Array2<'py>, F32Array2<'py>, F32Array1<'py>)> {
    let _ = allow_degenerate;
    if !matches!(method, "lewiner" | "lorensen") {
        return Err(value_error(format!("method {method:?}: expected \"lewiner\" or \"lorensen\"")));
    }
    if step_size != 1 {
        return Err(value_error(format!("step_size {step_size}: only 1 is supported")));
    }
    if mask.is_some_and(|m| !m.is_none()) {
        return Err(value_error("mask: not supported"));
    }
    let flip = match gradient_direction {
        "descent" => false,
        "ascent" => true,
        g => {
            return Err(value_error(format!("gradient_direction {g:?}: expected \"descent\" or \"ascent\"")));
        }
    };
    let (s0, s1, s2) = spacing;
    if ![s0, s1, s2].iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(value_error(format!("spacing {spacing:?}: every component must be positive")));
    }
    let shape = shape_of(volume).filter(|s| s.len() == 3).ok_or_else(|| {
        value_error(format!("volume: expected a 3-D numpy array, got {}", describe(volume)))
    })?;
    let _ = shape;
    // Array axis 2 varies fastest, so it is Prism's x: the geometry is given reversed.
    let vol = from_array(volume, Vec3::new(s2, s1, s0), Vec3::ZERO)?;
    let level = level.unwrap_or_else(|| {
        let (lo, hi) = vol.prepared.value_range();
        0.5 * (lo + hi)
    });
    let mesh = extract(py, &vol, level, true)?;
    let v = vol.volume();
    let (verts, normals, values, faces) = py.detach(|| {
        let verts: Vec<Vec3> = mesh.positions.iter().map(|p| Vec3::new(p.z, p.y, p.x)).collect();
        let sign = if flip { -1.0 } else { 1.0 };
        let normals: Vec<Vec3> = mesh.normals.iter().map(|n| sign * Vec3::new(n.z, n.y, n.x)).collect();
        let values: Vec<f32> = mesh
            .positions
            .iter()
            .map(|p| v.sample_trilinear(Vec3::new(p.x / s2, p.y / s1, p.z / s0)))
            .collect();
        // Reversing the axes mirrors the mesh, which turns Prism's counter-clockwise
        // triangles clockwise seen from the lower values: scikit-image's winding (measured:
        // its face normals point against its vertex normals). "ascent" flips both.
        let faces: Vec<[u32; 3]> =
            mesh.indices.iter().map(|t| if flip { [t[0], t[2], t[1]] } else { *t }).collect();
        (verts, normals, values, faces)
    });
    Ok((
        vec3_array(py, &verts)?,
        faces_array(py, &faces)?,
        vec3_array(py, &normals)?,
        PyArray1::from_vec(py, values),
    ))
}

/// The isolines of a 2-D array (indexed [y, x]) at `level`: a list of float32 (M, 2)
/// arrays of (x, y) points in grid units, one per connected line; a closed loop repeats
/// its first point at the end. With a sequence of levels, a list of such lists.
#[pyfunction]
#[pyo3(signature = (field, level))]
pub fn isolines<'py>(
    py: Python<'py>,
    field: &Bound<'py, PyAny>,
    level: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyList>> {
    let shape = shape_of(field).filter(|s| s.len() == 2).ok_or_else(|| {
        value_error(format!("field: expected a 2-D array of shape (H, W), got {}", describe(field)))
    })?;
    let np = py.import("numpy")?;
    let data = np.call_method1("ascontiguousarray", (field, "float32"))?;
    let data: Vec<f32> = data
        .cast::<PyArrayDyn<f32>>()?
        .readonly()
        .as_slice()
        .map_err(|e| value_error(e.to_string()))?
        .to_vec();
    let f = Field2::new(shape[1], shape[0], data).map_err(to_py)?;
    let one = |py: Python<'py>, value: f32| -> PyResult<Bound<'py, PyList>> {
        if !value.is_finite() {
            return Err(value_error(format!("level {value}: must be a finite number")));
        }
        let iso = py.detach(|| isoline(&f, value));
        let lines: Vec<Bound<'py, PyArray2<f32>>> = iso
            .polylines
            .iter()
            .map(|p| {
                let mut pts = p.points.clone();
                if p.closed && !pts.is_empty() {
                    pts.push(pts[0]);
                }
                crate::arrays::new_f32_2d(py, bytemuck::cast_slice(&pts), pts.len(), 2)
            })
            .collect::<PyResult<_>>()?;
        PyList::new(py, lines)
    };
    if let Ok(v) = level.extract::<f32>() {
        return one(py, v);
    }
    let levels: Vec<f32> = level.extract().map_err(|_| {
        value_error(format!("level: expected a number or a sequence of numbers, got {}", describe(level)))
    })?;
    let all: Vec<Bound<'py, PyList>> = levels.into_iter().map(|v| one(py, v)).collect::<PyResult<_>>()?;
    PyList::new(py, all)
}
