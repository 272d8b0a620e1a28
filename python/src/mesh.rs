//! `prism.mesh.load` and `prism.mesh.save`: OBJ, PLY (and `.ply.gz` to read) and glTF
//! meshes as numpy arrays, through the scene crate's readers and writers (triangles keep
//! the file's order, polygons become fans, as everywhere in Prism).

use crate::arrays::{describe, faces_array, floats, vec2_rows, vec3_array, vec3_rows};
use crate::errors::{require_exists, to_py, value_error};
use numpy::PyArray1;
use prism_core::Mesh;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Reads a mesh file into a dict of arrays: `vertices` float32 (N, 3), `faces` int32
/// (M, 3), and `normals` (N, 3), `uvs` (N, 2), `colors` (N, 3) linear RGB, `material_ids`
/// int32 (M,) where the file has them (else None), `materials` (names) and `warnings`.
#[pyfunction]
pub fn mesh_load<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    require_exists(&path)?;
    let imported = py.detach(|| prism_scene::mesh_io::load_mesh_file(&path)).map_err(to_py)?;
    mesh_dict(
        py,
        &imported.mesh,
        imported.materials.iter().map(|m| m.name.clone()).collect(),
        imported.warnings,
    )
}

pub fn mesh_dict<'py>(
    py: Python<'py>,
    m: &Mesh,
    materials: Vec<String>,
    warnings: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("vertices", vec3_array(py, &m.positions)?)?;
    d.set_item("faces", faces_array(py, &m.indices)?)?;
    d.set_item("normals", if m.normals.is_empty() { None } else { Some(vec3_array(py, &m.normals)?) })?;
    let uvs = if m.uvs.is_empty() {
        None
    } else {
        Some(crate::arrays::new_f32_2d(py, bytemuck::cast_slice(&m.uvs), m.uvs.len(), 2)?)
    };
    d.set_item("uvs", uvs)?;
    d.set_item("colors", if m.colors.is_empty() { None } else { Some(vec3_array(py, &m.colors)?) })?;
    let ids = if m.material_ids.is_empty() {
        None
    } else {
        Some(PyArray1::from_vec(py, m.material_ids.iter().map(|&i| i as i32).collect::<Vec<_>>()))
    };
    d.set_item("material_ids", ids)?;
    d.set_item("materials", materials)?;
    d.set_item("warnings", warnings)?;
    Ok(d)
}

fn optional<'a, 'py>(o: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    o.filter(|x| !x.is_none())
}

/// Writes a mesh by extension: `.ply` (binary), `.obj`, `.gltf` or `.glb`.
#[pyfunction]
#[pyo3(signature = (path, vertices, faces, normals=None, uvs=None, colors=None))]
pub fn mesh_save(
    py: Python<'_>,
    path: PathBuf,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    normals: Option<&Bound<'_, PyAny>>,
    uvs: Option<&Bound<'_, PyAny>>,
    colors: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let positions = vec3_rows(vertices, "vertices")?;
    let n = positions.len();
    let indices = crate::arrays::faces(faces, "faces", n)?;
    let mut mesh = Mesh { positions, indices, ..Default::default() };
    let same = |what: &str, len: usize, obj: &Bound<'_, PyAny>| -> PyResult<()> {
        if len == n {
            Ok(())
        } else {
            Err(value_error(format!("{what}: expected one row per vertex ({n}), got {}", describe(obj))))
        }
    };
    if let Some(o) = optional(normals) {
        mesh.normals = vec3_rows(o, "normals")?;
        same("normals", mesh.normals.len(), o)?;
    }
    if let Some(o) = optional(uvs) {
        mesh.uvs = vec2_rows(o, "uvs")?;
        same("uvs", mesh.uvs.len(), o)?;
    }
    if let Some(o) = optional(colors) {
        let c = floats(o, "colors", 3)?;
        mesh.colors = c.as_slice().chunks_exact(3).map(|c| glam::Vec3::new(c[0], c[1], c[2])).collect();
        same("colors", mesh.colors.len(), o)?;
    }
    mesh.validate(&path.display().to_string()).map_err(to_py)?;
    py.detach(|| prism_scene::mesh_io::write_mesh_file(&path, &mesh)).map_err(to_py)
}
