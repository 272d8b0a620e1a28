//! Turning a SCENE argument into a scene: a file path (TOML scene or mesh) or a built-in name.

use anyhow::{Result, bail};
use prism_scene::Scene;
use std::path::Path;

pub const MESH_EXTENSIONS: &[&str] = &["obj", "ply", "gltf", "glb"];

pub fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// Load `arg` as a scene. Files win over built-in names.
pub fn load(arg: &str) -> Result<Scene> {
    let scene = load_quietly(arg)?;
    // What the loaders repaired, one line each, the first few of many.
    const SHOWN: usize = 8;
    for w in scene.warnings.iter().take(SHOWN) {
        eprintln!("warning: {w}");
    }
    if scene.warnings.len() > SHOWN {
        eprintln!("warning: ... and {} more repairs like these", scene.warnings.len() - SHOWN);
    }
    Ok(scene)
}

fn load_quietly(arg: &str) -> Result<Scene> {
    let path = Path::new(arg);
    if path.exists() {
        let ext = extension(path);
        match ext.as_str() {
            "toml" => return Ok(prism_scene::load_scene_file(path)?),
            "pbrt" => return Ok(prism_scene::pbrt::load_pbrt(path)?),
            "xml" => return Ok(prism_scene::mitsuba_xml::load_mitsuba_xml(path)?),
            _ => {}
        }
        if MESH_EXTENSIONS.contains(&ext.as_str()) || arg.to_ascii_lowercase().ends_with(".ply.gz") {
            let imported = prism_scene::mesh_io::load_mesh_file(path)?;
            if imported.mesh.indices.is_empty() {
                bail!("{arg}: the mesh has no triangles, nothing to render");
            }
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            return Ok(prism_scene::builtin::scene_from_mesh(&name, imported));
        }
        bail!(
            "{arg}: not a scene (.toml, .pbrt, Mitsuba .xml) or mesh ({}) file",
            MESH_EXTENSIONS.join(", ")
        );
    }
    if prism_scene::builtin::is_builtin(arg) {
        return Ok(prism_scene::builtin::builtin(arg)?);
    }
    // The rasterizer's test worlds are scenes too (any renderer can draw them).
    if let Some(w) = prism_raster::worlds::world(arg) {
        return Ok(w.scene);
    }
    if path.extension().is_some() {
        bail!("{arg}: no such file");
    }
    let names: Vec<&str> =
        prism_scene::builtin::BUILTINS.iter().chain(prism_raster::worlds::WORLDS).map(|b| b.0).collect();
    bail!("{arg}: not a scene file or a built-in scene (built-ins: {})", names.join(", "))
}
