//! `prism.volume.Volume`: a voxel grid from a file or from a numpy array. A C-contiguous
//! array of uint8, uint16, int16 or float32 is shared, not copied: the volume keeps a
//! reference to it, so a 1 GB scan costs no second gigabyte. Its histogram and
//! classification come back as arrays and plain dicts.
//!
//! Axis order: a numpy volume is indexed `[z, y, x]` (C order, x varies fastest), which is
//! Prism's sample order; `dims`, `spacing` and `origin` are given in (x, y, z) order.

use crate::arrays::{describe, shape_of, vec3_arg};
use crate::errors::{require_exists, to_py, value_error};
use glam::Vec3;
use numpy::{
    Element, PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use prism_volume::render::PreparedVolume;
use prism_volume::{
    AnyVolume, Classification, Endian, Histogram, PeakOptions, RawHint, Sample, ScalarType, Volume,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// Samples that a numpy array owns, shared with a [`Volume`] without a copy.
///
/// The reference to the array keeps its buffer alive, and numpy does not reallocate the
/// buffer of an array that others refer to (`resize` refuses), so the pointer stays valid
/// for the life of this value.
struct NumpySamples<T> {
    _array: Py<PyAny>,
    ptr: *const T,
    len: usize,
}

// The samples are only read, and the array reference is released under Python's rules
// whichever thread drops it (PyO3 defers the decref to when a thread holds the GIL).
unsafe impl<T: Sync> Send for NumpySamples<T> {}
unsafe impl<T: Sync> Sync for NumpySamples<T> {}

impl<T> AsRef<[T]> for NumpySamples<T> {
    fn as_ref(&self) -> &[T] {
        // SAFETY: `ptr` points at `len` initialised, aligned samples of the array kept
        // alive by `_array` (checked C-contiguous and aligned when made).
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// A histogram's counts and bin edges.
type Histogram1d<'py> = (Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<f64>>);

/// A voxel grid ready for rendering, isosurfaces, isolines and histograms.
#[pyclass(name = "Volume", module = "prism.volume", frozen)]
pub struct PyVolume {
    pub prepared: PreparedVolume,
    /// The numpy array the samples are shared with, when they came from one.
    source: Option<Py<PyAny>>,
}

impl PyVolume {
    pub fn volume(&self) -> &AnyVolume {
        self.prepared.volume()
    }

    fn new(volume: AnyVolume, source: Option<Py<PyAny>>) -> PyVolume {
        PyVolume { prepared: PreparedVolume::new(volume), source }
    }
}

/// Shares a C-contiguous, aligned array of `T` as a volume, or `None` when it is not one.
fn share<T: Sample + Element>(array: &Bound<'_, PyAny>, dims: [usize; 3]) -> PyResult<Option<AnyVolume>> {
    let Ok(a) = array.cast::<PyArrayDyn<T>>() else { return Ok(None) };
    let ptr = a.data() as *const T;
    if !a.is_c_contiguous() || !(ptr as usize).is_multiple_of(align_of::<T>()) {
        return Ok(None);
    }
    let samples = NumpySamples { _array: array.clone().unbind(), ptr, len: a.len() };
    Ok(Some(Volume::from_shared(dims, Arc::new(samples)).map_err(to_py)?.into_any()))
}

/// A volume from any 3-D array of numbers, shared when it can be.
pub fn from_array(array: &Bound<'_, PyAny>, spacing: Vec3, origin: Vec3) -> PyResult<PyVolume> {
    let py = array.py();
    let shape = shape_of(array).ok_or_else(|| {
        value_error(format!(
            "volume: expected a 3-D numpy array of shape (nz, ny, nx), got {}",
            describe(array)
        ))
    })?;
    if shape.len() != 3 {
        return Err(value_error(format!(
            "volume: expected a 3-D array of shape (nz, ny, nx), got {}",
            describe(array)
        )));
    }
    let dims = [shape[2], shape[1], shape[0]];
    let mut shared = None;
    for attempt in 0..2 {
        let a = if attempt == 0 {
            array.clone()
        } else {
            // Not shareable as it is: one contiguous copy, converted to float32 unless it
            // already has a type Prism stores.
            let kind = array.cast::<PyUntypedArray>()?.dtype().kind();
            if !matches!(kind, b'b' | b'i' | b'u' | b'f') {
                return Err(value_error(format!(
                    "volume: expected an array of numbers (uint8, uint16, int16 or float32 are shared, others converted to float32), got {}",
                    describe(array)
                )));
            }
            let np = py.import("numpy")?;
            let keeps = [is::<u8>(array), is::<u16>(array), is::<i16>(array), is::<f32>(array)];
            if keeps.iter().any(|k| *k) {
                np.call_method1("ascontiguousarray", (array,))?
            } else {
                np.call_method1("ascontiguousarray", (array, "float32"))?
            }
        };
        shared = match share::<u8>(&a, dims)? {
            Some(v) => Some((v, a)),
            None => match share::<u16>(&a, dims)? {
                Some(v) => Some((v, a)),
                None => match share::<i16>(&a, dims)? {
                    Some(v) => Some((v, a)),
                    None => share::<f32>(&a, dims)?.map(|v| (v, a)),
                },
            },
        };
        if shared.is_some() {
            break;
        }
    }
    let (mut vol, a) =
        shared.ok_or_else(|| value_error(format!("volume: cannot use {}", describe(array))))?;
    vol.set_geometry(spacing, origin, glam::Mat3::IDENTITY);
    Ok(PyVolume::new(vol, Some(a.unbind())))
}

fn is<T: Element>(a: &Bound<'_, PyAny>) -> bool {
    crate::arrays::is_dtype::<T>(a)
}

/// Spacing from an optional argument: positive and finite along every axis.
pub fn spacing_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec3> {
    let Some(o) = obj else { return Ok(Vec3::ONE) };
    let s = vec3_arg(o, "spacing")?;
    if s.min_element() <= 0.0 {
        return Err(value_error(format!(
            "spacing: every component must be positive, got {:?}",
            s.to_array()
        )));
    }
    Ok(s)
}

/// Makes a volume from a 3-D numpy array indexed `[z, y, x]`.
#[pyfunction]
#[pyo3(signature = (array, spacing=None, origin=None))]
pub fn from_numpy(
    array: &Bound<'_, PyAny>,
    spacing: Option<&Bound<'_, PyAny>>,
    origin: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyVolume> {
    let spacing = spacing_arg(spacing)?;
    let origin = match origin {
        Some(o) => vec3_arg(o, "origin")?,
        None => Vec3::ZERO,
    };
    from_array(array, spacing, origin)
}

/// Loads a volume file (raw, NRRD, MetaImage, NIfTI, VTK, DICOM file or folder).
#[pyfunction]
#[pyo3(signature = (path, dims=None, dtype=None, endian="little", spacing=None, origin=None, header_bytes=0))]
#[allow(clippy::too_many_arguments)]
pub fn load(
    py: Python<'_>,
    path: PathBuf,
    dims: Option<(usize, usize, usize)>,
    dtype: Option<&str>,
    endian: &str,
    spacing: Option<&Bound<'_, PyAny>>,
    origin: Option<&Bound<'_, PyAny>>,
    header_bytes: u64,
) -> PyResult<PyVolume> {
    require_exists(&path)?;
    let scalar =
        match dtype {
            None => None,
            Some(d) => Some(ScalarType::from_name(d).ok_or_else(|| {
                value_error(format!("dtype {d:?}: expected uint8, uint16, int16 or float32"))
            })?),
        };
    let endian = match endian {
        "little" => Endian::Little,
        "big" => Endian::Big,
        e => return Err(value_error(format!("endian {e:?}: expected \"little\" or \"big\""))),
    };
    let hint = RawHint {
        dims: dims.map(|(x, y, z)| [x, y, z]),
        scalar,
        endian,
        spacing: spacing.map(|s| spacing_arg(Some(s))).transpose()?,
        origin: origin.map(|o| vec3_arg(o, "origin")).transpose()?,
        header_bytes,
        series: None,
    };
    let vol = py.detach(|| prism_volume::load_volume(&path, &hint).map_err(to_py))?;
    Ok(py.detach(|| PyVolume::new(vol, None)))
}

fn material_dict<'py>(py: Python<'py>, m: &prism_volume::Material) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &m.name)?;
    d.set_item("min", m.min)?;
    d.set_item("max", m.max)?;
    d.set_item("peak", m.peak)?;
    d.set_item("color", m.color.to_vec())?;
    d.set_item("opacity", m.opacity)?;
    Ok(d)
}

#[pymethods]
impl PyVolume {
    /// Samples along x, y and z.
    #[getter]
    fn dims(&self) -> (usize, usize, usize) {
        let [x, y, z] = self.volume().dims();
        (x, y, z)
    }

    /// The numpy shape `(nz, ny, nx)`.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        let [x, y, z] = self.volume().dims();
        (z, y, x)
    }

    #[getter]
    fn spacing(&self) -> (f32, f32, f32) {
        self.volume().spacing().into()
    }

    #[getter]
    fn origin(&self) -> (f32, f32, f32) {
        self.volume().origin().into()
    }

    /// The sample type: "uint8", "uint16", "int16" or "float32".
    #[getter]
    fn dtype(&self) -> &'static str {
        match self.volume().scalar_type() {
            ScalarType::U8 => "uint8",
            ScalarType::U16 => "uint16",
            ScalarType::I16 => "int16",
            ScalarType::F32 => "float32",
        }
    }

    /// (lowest, highest) sample value, NaN ignored.
    #[getter]
    fn value_range(&self) -> (f32, f32) {
        self.prepared.value_range()
    }

    /// True when the samples are shared with a numpy array (no copy was made).
    #[getter]
    fn shares_numpy(&self) -> bool {
        self.source.is_some()
    }

    /// True when the samples are memory-mapped from a raw file.
    #[getter]
    fn is_mapped(&self) -> bool {
        self.volume().is_mapped()
    }

    /// The samples as a numpy array of shape (nz, ny, nx): the shared array itself for a
    /// volume made from one, else a new copy.
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(s) = &self.source {
            return Ok(s.bind(py).clone());
        }
        let [x, y, z] = self.volume().dims();
        let flat: Bound<'py, PyAny> = match self.volume() {
            AnyVolume::U8(v) => PyArray1::from_slice(py, v.as_slice()).into_any(),
            AnyVolume::U16(v) => PyArray1::from_slice(py, v.as_slice()).into_any(),
            AnyVolume::I16(v) => PyArray1::from_slice(py, v.as_slice()).into_any(),
            AnyVolume::F32(v) => PyArray1::from_slice(py, v.as_slice()).into_any(),
        };
        flat.call_method1("reshape", ((z, y, x),))
    }

    /// The histogram as `(counts, edges)`, like `numpy.histogram`: `bins` counts (uint64)
    /// and `bins + 1` bin edges (float64). Integer volumes with `bins` at least their
    /// value span get one bin per value.
    #[pyo3(signature = (bins=256))]
    fn histogram<'py>(&self, py: Python<'py>, bins: usize) -> PyResult<Histogram1d<'py>> {
        let h = self.histogram_of(py, bins)?;
        let (lo, hi) = h.range();
        let n = h.bins();
        let edges: Vec<f64> =
            (0..=n).map(|i| lo as f64 + (hi as f64 - lo as f64) * i as f64 / n as f64).collect();
        Ok((PyArray1::from_slice(py, h.counts()), PyArray1::from_vec(py, edges)))
    }

    /// The materials found from the histogram's peaks (split at the troughs between them), as
    /// `prism volume histogram` prints them: a list of dicts with `name`, `min`, `max`,
    /// `peak`, `color` (linear RGB) and `opacity`. `preset="ct"` gives the CT materials in
    /// Hounsfield units instead, `"quantiles"` background/low/medium/high by voxel share.
    /// With `labels=True` also returns an array shaped like the volume (uint8) holding
    /// each voxel's material index (255 where none holds it, e.g. NaN).
    #[pyo3(signature = (bins=256, preset="peaks", labels=false))]
    fn classify<'py>(
        &self,
        py: Python<'py>,
        bins: usize,
        preset: &str,
        labels: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let c = match preset {
            "ct" => Classification::ct_hounsfield(),
            "peaks" | "quantiles" => {
                let h = self.histogram_of(py, bins)?;
                if preset == "peaks" {
                    Classification::automatic(&h, &PeakOptions::default())
                } else {
                    Classification::quantile_preset(&h)
                }
            }
            p => {
                return Err(value_error(format!(
                    "preset {p:?}: expected \"peaks\", \"quantiles\" or \"ct\""
                )));
            }
        };
        let list: Vec<Bound<'py, PyDict>> =
            c.materials.iter().map(|m| material_dict(py, m)).collect::<PyResult<_>>()?;
        let list = pyo3::types::PyList::new(py, list)?;
        if !labels {
            return Ok(list.into_any());
        }
        let vol = self.volume();
        let n = vol.voxel_count();
        let out: Vec<u8> = py.detach(|| {
            use rayon::prelude::*;
            let label = |v: f32| c.classify(v).map_or(255, |i| i.min(254) as u8);
            match vol {
                AnyVolume::U8(v) => v.as_slice().par_iter().map(|&s| label(s as f32)).collect(),
                AnyVolume::U16(v) => v.as_slice().par_iter().map(|&s| label(s as f32)).collect(),
                AnyVolume::I16(v) => v.as_slice().par_iter().map(|&s| label(s as f32)).collect(),
                AnyVolume::F32(v) => v.as_slice().par_iter().map(|&s| label(s)).collect(),
            }
        });
        debug_assert_eq!(out.len(), n);
        let [x, y, z] = vol.dims();
        let arr = PyArray1::from_vec(py, out).reshape([z, y, x])?;
        Ok(pyo3::types::PyTuple::new(py, [list.into_any(), arr.into_any()])?.into_any())
    }

    fn __repr__(&self) -> String {
        let [x, y, z] = self.volume().dims();
        let s = self.volume().spacing();
        let (lo, hi) = self.prepared.value_range();
        format!(
            "Volume({x}x{y}x{z} {}, spacing ({}, {}, {}), values {lo} .. {hi}{})",
            self.dtype(),
            s.x,
            s.y,
            s.z,
            if self.source.is_some() { ", shared with numpy" } else { "" }
        )
    }
}

impl PyVolume {
    fn histogram_of(&self, py: Python<'_>, bins: usize) -> PyResult<Histogram> {
        if !(1..=1 << 20).contains(&bins) {
            return Err(value_error(format!("bins {bins}: must be between 1 and 1048576")));
        }
        let vol = self.volume();
        Ok(py.detach(|| Histogram::new(vol, bins)))
    }
}

/// A `Volume`, or any 3-D array (made into one, shared when possible).
pub fn volume_arg(obj: &Bound<'_, PyAny>) -> PyResult<Py<PyVolume>> {
    if let Ok(v) = obj.cast::<PyVolume>() {
        return Ok(v.clone().unbind());
    }
    if shape_of(obj).is_some() {
        return Py::new(obj.py(), from_array(obj, Vec3::ONE, Vec3::ZERO)?);
    }
    Err(value_error(format!(
        "volume: expected a prism.volume.Volume or a 3-D numpy array, got {}",
        describe(obj)
    )))
}
