//! The native part of the `prism` Python package (`prism._prism`): bindings of Prism's
//! crates (not the command line) with numpy arrays in and out. The pure-Python modules in
//! `python/prism/` give these functions their public names and docstrings.
//!
//! One file per concept: errors and arrays at the boundary, interruptible long jobs, then
//! one file per area (volumes, isosurfaces, volume rendering, ray queries, scenes,
//! rendering, radiosity, meshes, images).

mod accel;
mod arrays;
mod errors;
mod image;
mod interrupt;
mod iso;
mod mesh;
mod radiosity;
mod render;
mod scene;
mod volume;
mod volume_render;

use pyo3::prelude::*;

/// The data folder's file `rel` (PRISM_DATA, else ../shared/data beside the workspace this
/// was built from), or None when it is missing.
#[pyfunction]
fn data_file(rel: &str) -> Option<std::path::PathBuf> {
    prism_core::test_data::data_file(rel)
}

/// Worker threads the queries and renderers use (every core by default).
#[pyfunction]
fn thread_count() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _prism(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(data_file, m)?)?;
    m.add_function(wrap_pyfunction!(thread_count, m)?)?;
    // Volumes.
    m.add_class::<volume::PyVolume>()?;
    m.add_function(wrap_pyfunction!(volume::load, m)?)?;
    m.add_function(wrap_pyfunction!(volume::from_numpy, m)?)?;
    m.add_function(wrap_pyfunction!(iso::isosurface, m)?)?;
    m.add_function(wrap_pyfunction!(iso::marching_cubes, m)?)?;
    m.add_function(wrap_pyfunction!(iso::isolines, m)?)?;
    m.add("volume_render", wrap_pyfunction!(volume_render::render, m)?)?;
    // Ray queries.
    m.add("AccelScene", m.py().get_type::<accel::AccelScene>())?;
    // Scenes and rendering.
    m.add_class::<scene::PyScene>()?;
    m.add_function(wrap_pyfunction!(scene::load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(radiosity::radiosity_solve, m)?)?;
    // Files.
    m.add_function(wrap_pyfunction!(mesh::mesh_load, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_save, m)?)?;
    m.add_function(wrap_pyfunction!(image::image_read, m)?)?;
    m.add_function(wrap_pyfunction!(image::image_write, m)?)?;
    Ok(())
}
