//! Reading numpy arrays with their shapes and dtypes checked, and writing results into new
//! numpy-owned arrays. Every refusal names the argument, the expected shape and dtype, and
//! what was given, in one line.

use crate::errors::value_error;
use glam::Vec3;
use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArray, PyUntypedArrayMethods, dtype,
};
use pyo3::prelude::*;

/// Result arrays, by dtype and rank.
pub type F32Array1<'py> = Bound<'py, numpy::PyArray1<f32>>;
pub type F32Array2<'py> = Bound<'py, PyArray2<f32>>;
pub type I32Array1<'py> = Bound<'py, numpy::PyArray1<i32>>;
pub type I32Array2<'py> = Bound<'py, PyArray2<i32>>;

/// "float64 array of shape (3, 2)", or the Python type name of something that is no array.
pub fn describe(obj: &Bound<'_, PyAny>) -> String {
    match obj.cast::<PyUntypedArray>() {
        Ok(a) => {
            let shape: Vec<String> = a.shape().iter().map(|n| n.to_string()).collect();
            let shape =
                if shape.len() == 1 { format!("({},)", shape[0]) } else { format!("({})", shape.join(", ")) };
            format!("{} array of shape {shape}", a.dtype())
        }
        Err(_) => obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "object".into()),
    }
}

/// Whether `obj` is a numpy array of element type `T`.
pub fn is_dtype<T: Element>(obj: &Bound<'_, PyAny>) -> bool {
    obj.cast::<PyUntypedArray>().is_ok_and(|a| a.dtype().is_equiv_to(&dtype::<T>(obj.py())))
}

/// The shape of a numpy array, or `None` for anything else.
pub fn shape_of(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    obj.cast::<PyUntypedArray>().ok().map(|a| a.shape().to_vec())
}

/// Float samples either borrowed from a C-contiguous float32 array (no copy) or converted
/// from another float dtype or layout into a vector.
pub enum Floats<'py> {
    Borrowed(PyReadonlyArrayDyn<'py, f32>),
    Owned(Vec<f32>),
}

impl Floats<'_> {
    pub fn as_slice(&self) -> &[f32] {
        match self {
            // (`floats` only borrows contiguous arrays, so `as_slice` cannot fail here.)
            Floats::Borrowed(a) => a.as_slice().unwrap_or(&[]),
            Floats::Owned(v) => v,
        }
    }
}

/// A float array of shape `(N, cols)` (or `(N,)` when `cols` is 0), float32 or float64;
/// `expected` describes it for the error message.
pub fn floats<'py>(obj: &Bound<'py, PyAny>, what: &str, cols: usize) -> PyResult<Floats<'py>> {
    let expected = if cols == 0 { "(N,)".to_string() } else { format!("(N, {cols})") };
    let refuse = || {
        value_error(format!(
            "{what}: expected a float32 or float64 array of shape {expected}, got {}",
            describe(obj)
        ))
    };
    let shape = shape_of(obj).ok_or_else(refuse)?;
    let ok = if cols == 0 { shape.len() == 1 } else { shape.len() == 2 && shape[1] == cols };
    if !ok {
        return Err(refuse());
    }
    if let Ok(a) = obj.cast::<PyArrayDyn<f32>>() {
        let r = a.readonly();
        if r.as_slice().is_ok() {
            return Ok(Floats::Borrowed(r));
        }
        return Ok(Floats::Owned(r.as_array().iter().copied().collect()));
    }
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(Floats::Owned(a.readonly().as_array().iter().map(|&v| v as f32).collect()));
    }
    Err(refuse())
}

/// An `(N, 3)` float array as points.
pub fn vec3_rows(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec3>> {
    let f = floats(obj, what, 3)?;
    let s = f.as_slice();
    let rows: Vec<Vec3> = s.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    if let Some(i) = rows.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!("{what}: row {i} is not finite ({:?})", rows[i].to_array())));
    }
    Ok(rows)
}

/// An `(N, 2)` float array as pairs.
pub fn vec2_rows(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<glam::Vec2>> {
    let f = floats(obj, what, 2)?;
    Ok(f.as_slice().chunks_exact(2).map(|c| glam::Vec2::new(c[0], c[1])).collect())
}

/// An `(M, 3)` integer array of vertex indices, each checked against `vertex_count`.
pub fn faces(obj: &Bound<'_, PyAny>, what: &str, vertex_count: usize) -> PyResult<Vec<[u32; 3]>> {
    let refuse = || {
        value_error(format!(
            "{what}: expected an integer array of shape (M, 3) (vertex indices), got {}",
            describe(obj)
        ))
    };
    let shape = shape_of(obj).ok_or_else(refuse)?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(refuse());
    }
    let values: Vec<i64> = if let Ok(a) = obj.cast::<PyArrayDyn<i64>>() {
        a.readonly().as_array().iter().copied().collect()
    } else if let Ok(a) = obj.cast::<PyArrayDyn<i32>>() {
        a.readonly().as_array().iter().map(|&v| v as i64).collect()
    } else if let Ok(a) = obj.cast::<PyArrayDyn<u32>>() {
        a.readonly().as_array().iter().map(|&v| v as i64).collect()
    } else if let Ok(a) = obj.cast::<PyArrayDyn<u64>>() {
        a.readonly().as_array().iter().map(|&v| v.min(i64::MAX as u64) as i64).collect()
    } else {
        return Err(refuse());
    };
    if let Some(i) = values.iter().position(|&v| v < 0 || v as u64 >= vertex_count as u64) {
        return Err(value_error(format!(
            "{what}: face {} refers to vertex {} but there are {vertex_count} vertices",
            i / 3,
            values[i]
        )));
    }
    Ok(values.chunks_exact(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect())
}

/// A 3-vector from any sequence of three finite numbers.
pub fn vec3_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec3> {
    let v: Vec<f64> = obj.extract().map_err(|_| {
        value_error(format!("{what}: expected three numbers (x, y, z), got {}", describe(obj)))
    })?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(value_error(format!("{what}: expected three finite numbers, got {v:?}")));
    }
    Ok(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32))
}

/// A new `(rows, cols)` float32 array holding `data` (row-major), owned by numpy.
pub fn new_f32_2d<'py>(
    py: Python<'py>,
    data: &[f32],
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let a = PyArray1::from_slice(py, data);
    a.reshape([rows, cols])
}

/// Points as a new `(N, 3)` float32 array.
pub fn vec3_array<'py>(py: Python<'py>, v: &[Vec3]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    new_f32_2d(py, bytemuck::cast_slice(v), v.len(), 3)
}

/// Triangles as a new `(M, 3)` int32 array (the dtype scikit-image and trimesh use).
pub fn faces_array<'py>(py: Python<'py>, f: &[[u32; 3]]) -> PyResult<Bound<'py, PyArray2<i32>>> {
    // (Indices stay below 2^31: no mesh that large fits in memory.)
    let flat: &[i32] = bytemuck::cast_slice(f);
    PyArray1::from_slice(py, flat).reshape([f.len(), 3])
}
