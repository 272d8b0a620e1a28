//! Mesh files by extension: [`load_mesh_file`] and [`write_mesh_file`] dispatch to the OBJ,
//! PLY and glTF modules, plus small helpers the loaders share.
//!
//! Conventions every loader follows (see [`Imported`]):
//! * triangles keep the file's order, polygons become fans (v0, vk, vk+1);
//! * if the file assigns no materials at all, `materials` and `mesh.material_ids` are empty;
//!   otherwise every triangle has a material id and triangles the file leaves without one
//!   use a trailing material named `default`;
//! * normals are unit length; texture coordinates use v = 0 at the bottom of the image;
//! * when parts of a file have an attribute and others lack it, the others get computed
//!   smooth normals, zero texture coordinates and white vertex colours;
//! * every error is one line that starts with the file's path.

use crate::{Imported, Result, SceneError, Texture};
use prism_core::Mesh;
use std::path::Path;
use std::sync::Arc;

/// Load an OBJ (with its MTL files), PLY, glTF or GLB file, chosen by extension.
pub fn load_mesh_file(path: &Path) -> Result<Imported> {
    match extension(path).as_str() {
        "obj" => crate::obj::load_obj(path),
        "ply" => crate::ply::load_ply(path),
        "gz" if path.to_string_lossy().to_ascii_lowercase().ends_with(".ply.gz") => {
            crate::ply::load_ply(path)
        }
        "gltf" | "glb" => crate::gltf_io::load_gltf(path),
        "mtl" => Err(SceneError::invalid(
            path,
            "a .mtl file is a material library, not a mesh: load the .obj file that uses it",
        )),
        ext => Err(unknown_extension(path, ext)),
    }
}

/// Like [`load_mesh_file`], but an OBJ's material libraries are not read: for inspecting the
/// geometry of a model whose `.mtl` or textures are missing.
pub fn load_mesh_geometry(path: &Path) -> Result<Imported> {
    match extension(path).as_str() {
        "obj" => crate::obj::load_obj_geometry(path),
        _ => load_mesh_file(path),
    }
}

/// Write a mesh, chosen by extension: `.ply` (binary little-endian), `.obj` (with `vn`/`vt`
/// when present and vertex colours as `v x y z r g b`), `.gltf` (one file, buffer embedded
/// as a base64 `data:` URI) or `.glb`.
pub fn write_mesh_file(path: &Path, mesh: &Mesh) -> Result<()> {
    match extension(path).as_str() {
        "ply" => crate::ply::write_ply(path, mesh, true),
        "obj" => crate::obj::write_obj(path, mesh),
        "gltf" | "glb" => crate::gltf_io::write_gltf(path, mesh),
        ext => Err(unknown_extension(path, ext)),
    }
}

/// The lower-case extension of `path`, or "" when it has none.
pub(crate) fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

fn unknown_extension(path: &Path, ext: &str) -> SceneError {
    let what =
        if ext.is_empty() { "no extension".to_string() } else { format!("unknown extension '.{ext}'") };
    SceneError::invalid(path, format!("{what}: mesh files must be .obj, .ply (or .ply.gz), .gltf or .glb"))
}

/// Collapse a (library) message onto one line: runs of whitespace, including newlines and
/// tabs, become one space.
pub(crate) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Load an image texture. The error is a plain message (the caller adds which file
/// referenced the texture); a missing file is reported as "not found".
pub(crate) fn read_texture(file: &Path) -> std::result::Result<Texture, String> {
    if !file.is_file() {
        return Err(format!("texture {} not found", file.display()));
    }
    let image = prism_core::image_io::read_image(file).map_err(|e| {
        let msg = one_line(&e.to_string());
        let prefix = format!("{}: ", file.display());
        format!("cannot read texture {}: {}", file.display(), msg.strip_prefix(&prefix).unwrap_or(&msg))
    })?;
    Ok(Texture::image(file.to_path_buf(), Arc::new(image)))
}

/// Merge loaded parts (each with `material_ids` set, one per triangle) into one mesh.
///
/// If some parts have normals and others do not, the others get smooth normals computed
/// from their geometry (rather than a meaningless constant). Normals are normalised; parts
/// with a zero-length normal get their normals recomputed.
pub(crate) fn merge_parts(mut parts: Vec<Mesh>) -> Mesh {
    let any_normals = parts.iter().any(|p| !p.normals.is_empty());
    for p in &mut parts {
        let mut degenerate = false;
        for n in &mut p.normals {
            match n.try_normalize() {
                Some(u) => *n = u,
                None => degenerate = true,
            }
        }
        if (any_normals && p.normals.is_empty()) || degenerate {
            p.compute_smooth_normals();
        }
    }
    if parts.len() == 1 {
        return parts.pop().unwrap_or_default();
    }
    let mut out = Mesh::default();
    for p in &parts {
        out.append(p, 0);
    }
    out
}

/// Finish an import: drop the material ids when there are no materials (the file assigns
/// none), and validate the mesh.
pub(crate) fn finish(path: &Path, mut imported: Imported) -> Result<Imported> {
    if imported.materials.is_empty() {
        imported.mesh.material_ids.clear();
    }
    imported.mesh.validate(&path.display().to_string())?;
    Ok(imported)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::test_data::data_file;
    use std::time::Instant;

    #[test]
    fn unknown_extensions_are_rejected_clearly() {
        let e = load_mesh_file(Path::new("model.stl")).unwrap_err().to_string();
        assert!(e.contains("model.stl") && e.contains("unknown extension '.stl'"), "{e}");
        let e = load_mesh_file(Path::new("model")).unwrap_err().to_string();
        assert!(e.contains("no extension"), "{e}");
        let e = write_mesh_file(Path::new("out.fbx"), &prism_core::mesh::cube()).unwrap_err().to_string();
        assert!(e.contains("out.fbx") && e.contains("'.fbx'"), "{e}");
        let e = load_mesh_file(Path::new("x.MTL")).unwrap_err().to_string();
        assert!(e.contains("material library"), "{e}");
    }

    #[test]
    fn write_mesh_file_round_trips_every_format() {
        let dir = prism_core::test_data::scratch_dir("mesh-io");
        let mut m = prism_core::mesh::cube();
        m.colors =
            m.positions.iter().map(|p| (*p * 0.5 + 0.5).clamp(glam::Vec3::ZERO, glam::Vec3::ONE)).collect();
        for name in ["c.ply", "c.obj", "c.gltf", "c.glb", "C.PLY"] {
            let p = dir.join(name);
            write_mesh_file(&p, &m).unwrap();
            let back = load_mesh_file(&p).unwrap().mesh;
            assert_eq!(back.indices, m.indices, "{name}");
            assert_eq!(back.positions, m.positions, "{name}");
            assert_eq!(back.normals.len(), m.normals.len(), "{name}");
            assert_eq!(back.uvs.len(), m.uvs.len(), "{name}");
            for (a, b) in back.colors.iter().zip(&m.colors) {
                assert!((*a - *b).abs().max_element() < 0.01, "{name}: {a} vs {b}");
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Every mesh file under `../shared/data/meshes` loads, except the ones whose companion
    /// files are missing from the data set (those must fail, naming the missing file).
    #[test]
    fn every_real_mesh_file_loads() {
        let Some(root) = data_file("meshes") else { return };
        let mut files = Vec::new();
        let mut stack = vec![root];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if ["obj", "ply", "gltf", "glb"].contains(&extension(&p).as_str()) {
                    files.push(p);
                }
            }
        }
        files.sort();
        assert!(files.len() >= 10, "only {} mesh files found", files.len());
        // water.obj says `mtllib water.mtl`, but the data set has no water.mtl.
        let known_broken = [("water.obj", "water.mtl")];
        // Triangle counts stated in ../shared/data/SOURCES.md.
        let expected = [
            ("bun_zipper.ply", 69_451),
            ("sponza.obj", 66_454),
            ("icosphere8.ply", 1_310_720),
            ("dragon_vrip_res3_vcg.ply", 47_794),
            ("lucy_decimated_vtk.ply", 99_970),
            ("teapot.obj", 6_320),
            ("Duck.glb", 4_212),
            ("DamagedHelmet.gltf", 15_452),
            ("CornellBox-Original.obj", 36),
            ("CornellBox-Sphere.obj", 2_188),
            ("CornellBox-Water.obj", 7_088),
            ("cornell_box.obj", 36),
        ];
        for f in &files {
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            let t = Instant::now();
            let r = load_mesh_file(f);
            let dt = t.elapsed();
            if let Some((_, missing)) = known_broken.iter().find(|(n, _)| *n == name) {
                let e = r.expect_err("a mesh with a missing MTL must not load").to_string();
                assert!(e.contains(missing) && e.contains(&name), "{e}");
                eprintln!("{name}: fails as expected: {e}");
                continue;
            }
            let imp = r.unwrap_or_else(|e| panic!("{e}"));
            eprintln!(
                "{name}: {} vertices, {} triangles, {} materials, {} textures in {:.0} ms",
                imp.mesh.vertex_count(),
                imp.mesh.triangle_count(),
                imp.materials.len(),
                imp.textures.len(),
                dt.as_secs_f64() * 1e3
            );
            assert!(imp.mesh.triangle_count() > 0, "{name}");
            if let Some((_, n)) = expected.iter().find(|(n, _)| *n == name) {
                assert_eq!(imp.mesh.triangle_count(), *n, "{name}");
            }
        }
    }
}
