//! `prism.accel.Scene`: the acceleration structures of `prism bench accel` over a triangle
//! mesh given as numpy arrays, with the closest-hit and any-hit queries that embreex and
//! trimesh's ray module offer. Queries release the GIL and run on every core (rayon), and
//! write straight into new numpy arrays.
//!
//! Rays follow Embree's convention: `t` is measured in units of the given direction's
//! length (o + t d), and a hit counts for tmin <= t <= tmax. Prism traces unit directions,
//! so the bounds are scaled by |d| on the way in and t divided by it on the way out.

use crate::arrays::{F32Array1, F32Array2, Floats, I32Array1, describe, floats, vec3_rows};
use crate::errors::value_error;
use glam::Vec3A;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use prism_accel::{
    BruteForce, Bvh, Grid, KdTree, Octree, SpatialIndex, SphereBvh, Triangles, WideTriangleBvh8,
};
use prism_core::Ray;
use pyo3::prelude::*;
use rayon::prelude::*;

/// Names of the structures, as `prism bench accel --structure` spells them.
pub const STRUCTURES: &str = "bvh, bvh-wide, bvh-spatial, bvh-sphere, grid, octree, kdtree, brute";

/// Rays per parallel work item: large enough to amortise scheduling, small enough to
/// balance two cores on uneven rays.
const CHUNK: usize = 1024;

enum Index {
    /// No triangles: every ray misses.
    Empty,
    Bvh(Bvh),
    Wide(WideTriangleBvh8),
    Sphere(SphereBvh),
    Grid(Grid),
    Octree(Octree),
    Kd(KdTree),
    Brute,
}

impl Index {
    fn closest(&self, tris: &Triangles, r: &Ray) -> Option<(u32, f32)> {
        match self {
            Index::Empty => None,
            Index::Bvh(i) => SpatialIndex::closest_hit(i, tris, r),
            Index::Wide(i) => i.closest_hit(r),
            Index::Sphere(i) => SpatialIndex::closest_hit(i, tris, r),
            Index::Grid(i) => SpatialIndex::closest_hit(i, tris, r),
            Index::Octree(i) => SpatialIndex::closest_hit(i, tris, r),
            Index::Kd(i) => SpatialIndex::closest_hit(i, tris, r),
            Index::Brute => BruteForce.closest_hit(tris, r),
        }
    }

    fn any(&self, tris: &Triangles, r: &Ray) -> bool {
        match self {
            Index::Empty => false,
            Index::Bvh(i) => SpatialIndex::any_hit(i, tris, r),
            Index::Wide(i) => i.any_hit(r),
            Index::Sphere(i) => SpatialIndex::any_hit(i, tris, r),
            Index::Grid(i) => SpatialIndex::any_hit(i, tris, r),
            Index::Octree(i) => SpatialIndex::any_hit(i, tris, r),
            Index::Kd(i) => SpatialIndex::any_hit(i, tris, r),
            Index::Brute => BruteForce.any_hit(tris, r),
        }
    }
}

/// A triangle mesh with an acceleration structure, for ray queries.
#[pyclass(name = "Scene", module = "prism.accel", frozen)]
pub struct AccelScene {
    tris: Triangles,
    index: Index,
    structure: String,
}

/// A per-ray bound: one value for all rays, or one per ray.
enum PerRay<'py> {
    All(f32),
    Each(Floats<'py>),
}

fn per_ray<'py>(obj: &Bound<'py, PyAny>, what: &str, n: usize) -> PyResult<PerRay<'py>> {
    if let Ok(v) = obj.extract::<f32>() {
        if v.is_nan() {
            return Err(value_error(format!("{what}: must not be NaN")));
        }
        return Ok(PerRay::All(v));
    }
    let f = floats(obj, what, 0).map_err(|_| {
        value_error(format!(
            "{what}: expected a number or a float array of shape ({n},), got {}",
            describe(obj)
        ))
    })?;
    if f.as_slice().len() != n {
        return Err(value_error(format!("{what}: expected shape ({n},), got {}", describe(obj))));
    }
    Ok(PerRay::Each(f))
}

/// The slices of one batch of rays, all borrowed for the traversal with the GIL released.
struct Rays<'a> {
    origins: &'a [f32],
    dirs: &'a [f32],
    tmin: (f32, &'a [f32]),
    tmax: (f32, &'a [f32]),
}

impl Rays<'_> {
    fn len(&self) -> usize {
        self.origins.len() / 3
    }

    /// Ray `i` with a unit direction and bounds in its units, and |d|; `None` when the
    /// direction has no length or a component is not finite.
    #[inline]
    fn get(&self, i: usize) -> Option<(Ray, f32)> {
        let o = Vec3A::new(self.origins[3 * i], self.origins[3 * i + 1], self.origins[3 * i + 2]);
        let d = Vec3A::new(self.dirs[3 * i], self.dirs[3 * i + 1], self.dirs[3 * i + 2]);
        let len = d.length();
        if !(len > 0.0 && len.is_finite() && o.is_finite()) {
            return None;
        }
        let pick = |(all, each): (f32, &[f32])| if each.is_empty() { all } else { each[i] };
        let mut r = Ray::new(o, d / len);
        r.t_min = (pick(self.tmin) * len).max(0.0);
        r.t_max = pick(self.tmax) * len;
        Some((r, len))
    }

    /// The first ray that `get` refuses, for the error message.
    fn first_bad(&self) -> Option<usize> {
        (0..self.len()).into_par_iter().find_first(|&i| self.get(i).is_none())
    }
}

/// Barycentric (u, v) of point `p` in triangle (a, b, c): the weights of b and c, as Embree
/// reports them.
#[inline]
fn barycentric(t: &prism_core::shape::Triangle, p: Vec3A) -> (f32, f32) {
    let [a, b, c] = t.v;
    let (e1, e2, ep) = (b - a, c - a, p - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (dp1, dp2) = (ep.dot(e1), ep.dot(e2));
    let den = d11 * d22 - d12 * d12;
    if den.abs() < f32::MIN_POSITIVE {
        return (0.0, 0.0);
    }
    let u = (d22 * dp1 - d12 * dp2) / den;
    let v = (d11 * dp2 - d12 * dp1) / den;
    (u, v)
}

impl AccelScene {
    fn rays<'py>(
        &self,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        tmin: &Bound<'py, PyAny>,
        tmax: &Bound<'py, PyAny>,
    ) -> PyResult<(Floats<'py>, Floats<'py>, PerRay<'py>, PerRay<'py>)> {
        let o = floats(origins, "origins", 3)?;
        let d = floats(directions, "directions", 3)?;
        if o.as_slice().len() != d.as_slice().len() {
            return Err(value_error(format!(
                "origins and directions: expected the same shape (N, 3), got {} and {}",
                describe(origins),
                describe(directions)
            )));
        }
        let n = o.as_slice().len() / 3;
        Ok((o, d, per_ray(tmin, "tmin", n)?, per_ray(tmax, "tmax", n)?))
    }
}

fn bound_parts<'a>(b: &'a PerRay<'_>) -> (f32, &'a [f32]) {
    match b {
        PerRay::All(v) => (*v, &[]),
        PerRay::Each(f) => (0.0, f.as_slice()),
    }
}

fn bad_ray(i: usize, r: &Rays<'_>) -> PyErr {
    value_error(format!(
        "ray {i}: the direction ({}, {}, {}) has no length, or the ray is not finite",
        r.dirs[3 * i],
        r.dirs[3 * i + 1],
        r.dirs[3 * i + 2]
    ))
}

#[pymethods]
impl AccelScene {
    /// Builds `structure` over the triangles `faces` (int, (M, 3)) of `vertices` (float,
    /// (N, 3)). Triangle ids in results are rows of `faces`.
    #[new]
    #[pyo3(signature = (vertices, faces, structure="bvh"))]
    fn new(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        structure: &str,
    ) -> PyResult<Self> {
        let v = vec3_rows(vertices, "vertices")?;
        let f = crate::arrays::faces(faces, "faces", v.len())?;
        let tris = Triangles(
            f.iter().map(|t| prism_core::shape::Triangle::from_array(t.map(|i| v[i as usize]))).collect(),
        );
        let s = structure.to_string();
        if !STRUCTURES.split(", ").any(|n| n == structure) {
            return Err(value_error(format!("structure {structure:?}: expected one of {STRUCTURES}")));
        }
        let index = py.detach(|| {
            if tris.0.is_empty() {
                return Index::Empty;
            }
            let bounds = || tris.bounds();
            match s.as_str() {
                "bvh" => Index::Bvh(Bvh::build(&bounds())),
                "bvh-wide" => Index::Wide(WideTriangleBvh8::build(&tris.0)),
                "bvh-spatial" => Index::Wide(WideTriangleBvh8::build_spatial(&tris.0)),
                "bvh-sphere" => Index::Sphere(SphereBvh::build(&bounds())),
                "grid" => Index::Grid(Grid::build(&tris, Grid::DEFAULT_DENSITY)),
                "octree" => Index::Octree(Octree::build(
                    &tris,
                    Octree::DEFAULT_MAX_PER_LEAF,
                    Octree::DEFAULT_MAX_DEPTH,
                )),
                "kdtree" => Index::Kd(KdTree::build(&tris)),
                _ => Index::Brute,
            }
        });
        Ok(AccelScene { tris, index, structure: s })
    }

    /// The structure's name.
    #[getter]
    fn structure(&self) -> &str {
        &self.structure
    }

    /// Number of triangles.
    #[getter]
    fn triangle_count(&self) -> usize {
        self.tris.0.len()
    }

    /// Closest hits of the rays `origins + t * directions` (float, (N, 3) each) with
    /// `tmin <= t <= tmax` (numbers, or float arrays of shape (N,)). Returns `(t, triangle,
    /// uv)`: float32 (N,) distances in units of each direction's length (inf for a miss),
    /// int32 (N,) triangle ids (-1 for a miss) and float32 (N, 2) barycentric (u, v) of the
    /// hit, the weights of the triangle's second and third vertices (0 for a miss).
    #[pyo3(signature = (origins, directions, tmin=None, tmax=None))]
    fn intersect<'py>(
        &self,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        tmin: Option<&Bound<'py, PyAny>>,
        tmax: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(F32Array1<'py>, I32Array1<'py>, F32Array2<'py>)> {
        let zero = 0.0f32.into_pyobject(py)?.into_any();
        let inf = f32::INFINITY.into_pyobject(py)?.into_any();
        let (o, d, t0, t1) = self.rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf))?;
        let rays = Rays {
            origins: o.as_slice(),
            dirs: d.as_slice(),
            tmin: bound_parts(&t0),
            tmax: bound_parts(&t1),
        };
        let n = rays.len();
        let t_arr = PyArray1::<f32>::zeros(py, n, false);
        let id_arr = PyArray1::<i32>::zeros(py, n, false);
        let uv_arr = PyArray2::<f32>::zeros(py, [n, 2], false);
        {
            let mut t_rw = t_arr.readwrite();
            let mut id_rw = id_arr.readwrite();
            let mut uv_rw = uv_arr.readwrite();
            let ts = t_rw.as_slice_mut()?;
            let ids = id_rw.as_slice_mut()?;
            let uvs = uv_rw.as_slice_mut()?;
            let bad = py.detach(|| {
                if let Some(i) = rays.first_bad() {
                    return Some(i);
                }
                ts.par_chunks_mut(CHUNK)
                    .zip(ids.par_chunks_mut(CHUNK))
                    .zip(uvs.par_chunks_mut(2 * CHUNK))
                    .enumerate()
                    .for_each(|(c, ((ts, ids), uvs))| {
                        for k in 0..ts.len() {
                            let i = c * CHUNK + k;
                            let Some((ray, len)) = rays.get(i) else { continue };
                            match self.index.closest(&self.tris, &ray) {
                                Some((id, t)) => {
                                    ts[k] = t / len;
                                    ids[k] = id as i32;
                                    let (u, v) = barycentric(&self.tris.0[id as usize], ray.at(t));
                                    uvs[2 * k] = u;
                                    uvs[2 * k + 1] = v;
                                }
                                None => {
                                    ts[k] = f32::INFINITY;
                                    ids[k] = -1;
                                }
                            }
                        }
                    });
                None
            });
            if let Some(i) = bad {
                return Err(bad_ray(i, &rays));
            }
        }
        Ok((t_arr, id_arr, uv_arr))
    }

    /// Whether each ray hits anything with `tmin <= t <= tmax`: a bool (N,) array.
    #[pyo3(signature = (origins, directions, tmin=None, tmax=None))]
    fn occluded<'py>(
        &self,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        tmin: Option<&Bound<'py, PyAny>>,
        tmax: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let zero = 0.0f32.into_pyobject(py)?.into_any();
        let inf = f32::INFINITY.into_pyobject(py)?.into_any();
        let (o, d, t0, t1) = self.rays(origins, directions, tmin.unwrap_or(&zero), tmax.unwrap_or(&inf))?;
        let rays = Rays {
            origins: o.as_slice(),
            dirs: d.as_slice(),
            tmin: bound_parts(&t0),
            tmax: bound_parts(&t1),
        };
        let out = PyArray1::<bool>::zeros(py, rays.len(), false);
        {
            let mut rw = out.readwrite();
            let hits = rw.as_slice_mut()?;
            let bad = py.detach(|| {
                if let Some(i) = rays.first_bad() {
                    return Some(i);
                }
                hits.par_chunks_mut(CHUNK).enumerate().for_each(|(c, hits)| {
                    for (k, h) in hits.iter_mut().enumerate() {
                        if let Some((ray, _)) = rays.get(c * CHUNK + k) {
                            *h = self.index.any(&self.tris, &ray);
                        }
                    }
                });
                None
            });
            if let Some(i) = bad {
                return Err(bad_ray(i, &rays));
            }
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("prism.accel.Scene({} triangles, structure={:?})", self.tris.0.len(), self.structure)
    }
}
