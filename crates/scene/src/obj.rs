//! Wavefront OBJ with MTL material libraries: [`load_obj`] (through `tobj`) and [`write_obj`].
//!
//! `tobj` does the assembly (single index, fan triangulation, one model per group or
//! material change, in file order, so concatenating the models keeps the order of the `f`
//! lines). Before it runs, a strict pass over the text checks what `tobj` would accept
//! silently or report without a line number: every number parses and is finite, every
//! `v`/`vt`/`vn` index of every face is in range, vertex colours are all-or-none, every
//! `mtllib` file exists and every `usemtl` names a material in them. MTL files are checked
//! the same way (and normalised, so `Kd 0.5` means grey instead of making `tobj` panic).
//!
//! MTL mapping to [`Material`]: `Kd` (times `map_Kd`, decoded as sRGB) -> diffuse, `Ks` ->
//! specular, `Ns` -> shininess, `Ke` -> emission, `Ni` -> ior, `Pr`/`Pm` -> roughness/
//! metallic. Transparency is `1 - d`, else `Tr`; the refracting illumination models (4, 6,
//! 7, 9) make a material clear glass unless `d` says otherwise. Models 3 to 9 (ray traced
//! reflection) use `Ks` as the mirror weight.
//!
//! Texture coordinates are taken as they are: OBJ's v = 0 is the bottom of the image, as
//! [`crate::Texture::eval`] expects. Vertex colours (`v x y z r g b`) are linear RGB.

use crate::mesh_io::{finish, merge_parts, read_texture};
use crate::{ColorSource, Imported, Material, Result, SceneError};
use glam::{Vec2, Vec3};
use prism_core::{Mesh, Rgb};
use std::borrow::Cow;
use std::cell::Cell;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Load an OBJ file and the MTL files and textures it references.
pub fn load_obj(path: &Path) -> Result<Imported> {
    load(path, true)
}

/// Load only an OBJ file's geometry, ignoring its `mtllib` and `usemtl` lines: for
/// inspecting a model whose material files are missing.
pub fn load_obj_geometry(path: &Path) -> Result<Imported> {
    load(path, false)
}

fn load(path: &Path, with_materials: bool) -> Result<Imported> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let scan = scan_obj(path, text)?;
    let dir = path.parent().unwrap_or(Path::new(""));

    let mut libs = Vec::with_capacity(scan.mtllibs.len());
    for (line, rest) in scan.mtllibs.iter().filter(|_| with_materials) {
        libs.push(load_mtllib(path, dir, *line, rest)?);
    }
    if !libs.is_empty() {
        for (line, name) in &scan.usemtls {
            if !libs.iter().any(|l| l.names.contains_key(name)) {
                let files: Vec<String> =
                    libs.iter().flat_map(|l| l.files.iter().map(|f| file_name(f))).collect();
                return Err(SceneError::invalid(
                    path,
                    format!("line {line}: usemtl '{name}': no such material in {}", files.join(", ")),
                ));
            }
        }
    }

    let text: Cow<str> = if scan.needs_rewrite { Cow::Owned(rewrite(text)) } else { Cow::Borrowed(text) };
    // Single index, fan triangulation, points and lines ignored.
    let options = tobj::GPU_LOAD_OPTIONS;
    // tobj calls the loader once per `mtllib` line, in file order: hand it what was loaded.
    let next_lib = Cell::new(0);
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        let i = next_lib.get();
        next_lib.set(i + 1);
        libs.get(i).map(|l| l.tobj.clone()).unwrap_or(Err(tobj::LoadError::OpenFileFailed))
    })
    .map_err(|e| SceneError::invalid(path, format!("cannot parse OBJ: {e}")))?;

    // Materials in tobj's order (the libraries' in mtllib order), textures shared by path.
    let mut materials = Vec::new();
    let mut textures = Vec::new();
    let mut texture_ids: HashMap<PathBuf, u32> = HashMap::new();
    for lib in &libs {
        let tobj_mats = lib.tobj.as_ref().map(|(m, _)| m.as_slice()).unwrap_or(&[]);
        for (m, origin) in tobj_mats.iter().zip(&lib.origins) {
            let mut mat = convert_material(m);
            if let (Some(tex), Some(line)) = (&m.diffuse_texture, origin.map_kd_line) {
                let mtl = &lib.files[origin.file];
                let file = texture_path(mtl.parent().unwrap_or(Path::new("")), tex);
                let id = match texture_ids.get(&file) {
                    Some(&id) => id,
                    None => {
                        let t = read_texture(&file).map_err(|e| {
                            SceneError::invalid(
                                path,
                                format!("material '{}' ({} line {line}): {e}", m.name, file_name(mtl)),
                            )
                        })?;
                        textures.push(t);
                        let id = textures.len() as u32 - 1;
                        texture_ids.insert(file, id);
                        id
                    }
                };
                mat.diffuse.texture = Some(id);
            }
            materials.push(mat);
        }
    }

    let mut parts = Vec::with_capacity(models.len());
    let mut needs_default = false;
    for model in &models {
        let m = &model.mesh;
        if m.indices.is_empty() {
            continue;
        }
        let n = m.positions.len() / 3;
        let vec3s = |v: &[f32]| v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect::<Vec<_>>();
        // tobj leaves an attribute short when some faces of a model have it and others do
        // not; it cannot be lined up with the vertices then, so it is dropped for the model.
        let normals = if m.normals.len() == 3 * n { vec3s(&m.normals) } else { Vec::new() };
        let uvs = if m.texcoords.len() == 2 * n {
            m.texcoords.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect()
        } else {
            Vec::new()
        };
        let colors = if m.vertex_color.len() == 3 * n { vec3s(&m.vertex_color) } else { Vec::new() };
        let indices: Vec<[u32; 3]> = m.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let id = match m.material_id {
            Some(i) if i < materials.len() => i as u32,
            _ => {
                needs_default = true;
                u32::MAX
            }
        };
        let material_ids = vec![id; indices.len()];
        parts.push(Mesh { positions: vec3s(&m.positions), normals, uvs, colors, indices, material_ids });
    }
    if needs_default && !materials.is_empty() {
        let slot = materials.len() as u32;
        materials.push(Material { name: "default".into(), ..Default::default() });
        for p in &mut parts {
            for id in &mut p.material_ids {
                if *id == u32::MAX {
                    *id = slot;
                }
            }
        }
    }
    let mesh = merge_parts(parts);
    finish(path, Imported { mesh, materials, textures, lights: Vec::new(), warnings: Vec::new() })
}

/// Write `mesh` as OBJ: `v` (with linear RGB when the mesh has colours), `vt`, `vn` and one
/// `f` line per triangle. Material ids are not written (there is no MTL to refer to).
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    mesh.validate(&path.display().to_string())?;
    let file = std::fs::File::create(path).map_err(|e| SceneError::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let write = |w: &mut std::io::BufWriter<std::fs::File>| -> std::io::Result<()> {
        writeln!(
            w,
            "# written by Prism: {} vertices, {} triangles",
            mesh.vertex_count(),
            mesh.triangle_count()
        )?;
        for (i, p) in mesh.positions.iter().enumerate() {
            match mesh.colors.get(i) {
                Some(c) => writeln!(w, "v {} {} {} {} {} {}", p.x, p.y, p.z, c.x, c.y, c.z)?,
                None => writeln!(w, "v {} {} {}", p.x, p.y, p.z)?,
            }
        }
        for t in &mesh.uvs {
            writeln!(w, "vt {} {}", t.x, t.y)?;
        }
        for n in &mesh.normals {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
        let (uv, nrm) = (!mesh.uvs.is_empty(), !mesh.normals.is_empty());
        for tri in &mesh.indices {
            w.write_all(b"f")?;
            for &i in tri {
                let i = i as u64 + 1;
                match (uv, nrm) {
                    (true, true) => write!(w, " {i}/{i}/{i}")?,
                    (true, false) => write!(w, " {i}/{i}")?,
                    (false, true) => write!(w, " {i}//{i}")?,
                    (false, false) => write!(w, " {i}")?,
                }
            }
            w.write_all(b"\n")?;
        }
        w.flush()
    };
    write(&mut w).map_err(|e| SceneError::io(path, e))
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}

/// What the strict pass over an OBJ file found.
struct ObjScan {
    /// (line, rest of the line) of each `mtllib`.
    mtllibs: Vec<(usize, String)>,
    /// (line, material name) of each `usemtl`.
    usemtls: Vec<(usize, String)>,
    /// Whether some lines must be rewritten before tobj sees them (see [`rewrite`]).
    needs_rewrite: bool,
}

/// Check every line of an OBJ file; the first problem is an error naming its line.
fn scan_obj(path: &Path, text: &str) -> Result<ObjScan> {
    let mut scan = ObjScan { mtllibs: Vec::new(), usemtls: Vec::new(), needs_rewrite: false };
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    // Lines of the first vertex with and without a colour: tobj needs all or none.
    let (mut first_colored, mut first_plain) = (None, None);
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let fail = |m: String| SceneError::invalid(path, format!("line {n}: {m}"));
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "v" => {
                nv += 1;
                let mut vals = [0f32; 6];
                let mut k = 0;
                for w in words {
                    let x = number(w).map_err(|_| fail(format!("bad number '{w}' in vertex {nv}")))?;
                    if k < 6 {
                        vals[k] = x;
                    }
                    k += 1;
                }
                if k < 3 {
                    return Err(fail(format!("vertex {nv} has {k} coordinates (needs x y z)")));
                }
                if !(k == 3 || k == 4 || k == 6) {
                    return Err(fail(format!(
                        "vertex {nv} has {k} numbers (expected x y z [w] or x y z r g b)"
                    )));
                }
                if let Some(x) = vals[..3].iter().find(|x| !x.is_finite()) {
                    return Err(fail(format!("vertex {nv} has a non-finite coordinate ({x})")));
                }
                if k == 4 && (vals[3] == 0.0 || !vals[3].is_finite()) {
                    return Err(fail(format!(
                        "vertex {nv} has weight w = {} (must be finite and non-zero)",
                        vals[3]
                    )));
                }
                if k == 6 {
                    if let Some(x) = vals[3..].iter().find(|x| !x.is_finite()) {
                        return Err(fail(format!("vertex {nv} has a non-finite colour ({x})")));
                    }
                    first_colored.get_or_insert(n);
                } else {
                    first_plain.get_or_insert(n);
                }
            }
            "vt" => {
                nvt += 1;
                check_numbers(words, 2, "texture coordinate", nvt).map_err(fail)?;
            }
            "vn" => {
                nvn += 1;
                check_numbers(words, 3, "normal", nvn).map_err(fail)?;
            }
            "f" => {
                let mut k = 0;
                for w in words {
                    k += 1;
                    check_face_vertex(w, nv, nvt, nvn).map_err(fail)?;
                }
                if k < 3 {
                    return Err(fail(format!("face has {k} vertices (a face needs at least 3)")));
                }
            }
            // tobj reads `l` like `f`, so a polyline of 3 or more points would become faces.
            "l" if words.by_ref().count() >= 3 => scan.needs_rewrite = true,
            "mtllib" => {
                let rest = rest_after(line, key);
                if rest.is_empty() {
                    return Err(fail("mtllib without a file name".into()));
                }
                scan.mtllibs.push((n, rest.to_string()));
            }
            "usemtl" => {
                let rest = rest_after(line, key);
                if rest.is_empty() {
                    return Err(fail("usemtl without a material name".into()));
                }
                // tobj takes the name after the first space of the untrimmed line.
                if !line.starts_with("usemtl ") || line.trim_end() != format!("usemtl {rest}") {
                    scan.needs_rewrite = true;
                }
                scan.usemtls.push((n, rest.to_string()));
            }
            _ => {}
        }
    }
    if let (Some(c), Some(p)) = (first_colored, first_plain) {
        let line = c.max(p);
        return Err(SceneError::invalid(
            path,
            format!("line {line}: some vertices have colours (v x y z r g b) and some do not"),
        ));
    }
    Ok(scan)
}

/// Parse an OBJ/MTL number (tobj uses Rust's float syntax too).
fn number(w: &str) -> std::result::Result<f32, ()> {
    w.parse::<f32>().map_err(|_| ())
}

/// The first `count` words must be finite numbers (tobj ignores any further ones).
fn check_numbers<'a>(
    mut words: impl Iterator<Item = &'a str>,
    count: usize,
    what: &str,
    index: usize,
) -> std::result::Result<(), String> {
    for k in 0..count {
        let Some(w) = words.next() else {
            return Err(format!("{what} {index} has {k} numbers (needs {count})"));
        };
        let x = number(w).map_err(|_| format!("bad number '{w}' in {what} {index}"))?;
        if !x.is_finite() {
            return Err(format!("{what} {index} is not finite ({w})"));
        }
    }
    Ok(())
}

/// Check one `v`, `v/vt`, `v//vn` or `v/vt/vn` word of a face against the counts so far.
fn check_face_vertex(w: &str, nv: usize, nvt: usize, nvn: usize) -> std::result::Result<(), String> {
    let mut parts = w.split('/');
    let kinds = [
        ("vertex", "vertices", nv),
        ("texture coordinate", "texture coordinates", nvt),
        ("normal", "normals", nvn),
    ];
    for (k, (what, plural, count)) in kinds.into_iter().enumerate() {
        let Some(s) = parts.next() else { break };
        if s.is_empty() && k > 0 {
            continue;
        }
        let x: i64 = s.parse().map_err(|_| format!("bad face vertex '{w}'"))?;
        let ok = match x {
            0 => return Err(format!("face {what} index 0 in '{w}' (OBJ indices start at 1)")),
            x if x > 0 => x as u64 <= count as u64,
            x => x.unsigned_abs() <= count as u64,
        };
        if !ok {
            return Err(format!("face {what} index {x} out of range ({count} {plural})"));
        }
    }
    if parts.next().is_some() {
        return Err(format!("bad face vertex '{w}' (more than v/vt/vn)"));
    }
    Ok(())
}

/// The text of `line` after its first word `key`, trimmed.
fn rest_after<'a>(line: &'a str, key: &str) -> &'a str {
    let t = line.trim_start();
    t.get(key.len()..).unwrap_or("").trim()
}

/// Rewrite the lines tobj would misread: polylines (`l` with 3 or more points) are dropped,
/// `usemtl` lines are put in the canonical `usemtl name` form.
fn rewrite(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("l") if words.by_ref().count() >= 3 => {}
            Some("usemtl") => {
                out.push_str("usemtl ");
                out.push_str(rest_after(line, "usemtl"));
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

/// One `mtllib` line: its files, parsed (merged) as tobj receives them.
struct MtlLib {
    files: Vec<PathBuf>,
    tobj: tobj::MTLLoadResult,
    /// Per material (in tobj's order): which of `files` it comes from and where its map_Kd is.
    origins: Vec<MtlOrigin>,
    names: HashMap<String, ()>,
}

#[derive(Clone, Copy)]
struct MtlOrigin {
    file: usize,
    map_kd_line: Option<usize>,
}

/// Load the files of one `mtllib` line (the rest of the line is one file name if such a file
/// exists, else a list of names separated by white space).
fn load_mtllib(obj: &Path, dir: &Path, line: usize, rest: &str) -> Result<MtlLib> {
    let names: Vec<&str> =
        if dir.join(rest).is_file() { vec![rest] } else { rest.split_whitespace().collect() };
    let mut lib = MtlLib {
        files: Vec::new(),
        tobj: Ok(Default::default()),
        origins: Vec::new(),
        names: HashMap::new(),
    };
    for name in names {
        let file = dir.join(name);
        let bytes = std::fs::read(&file).map_err(|e| {
            let why = if e.kind() == std::io::ErrorKind::NotFound {
                "not found".to_string()
            } else {
                e.to_string()
            };
            SceneError::invalid(obj, format!("line {line}: material library {} {why}", file.display()))
        })?;
        let text = String::from_utf8_lossy(&bytes);
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        let (clean, map_kd_lines) = normalise_mtl(&file, obj, text)?;
        let (mats, map) = tobj::load_mtl_buf(&mut clean.as_bytes()).map_err(|e| {
            SceneError::invalid(&file, format!("cannot parse MTL (used by {}): {e}", obj.display()))
        })?;
        let file_index = lib.files.len();
        lib.files.push(file);
        for m in &mats {
            lib.origins.push(MtlOrigin { file: file_index, map_kd_line: map_kd_lines.get(&m.name).copied() });
            lib.names.insert(m.name.clone(), ());
        }
        if let Ok((all, all_map)) = &mut lib.tobj {
            let offset = all.len();
            all.extend(mats);
            for (k, v) in map {
                all_map.insert(k, v + offset);
            }
        }
    }
    Ok(lib)
}

/// Check an MTL file line by line and return it in a form tobj reads without surprises
/// (trimmed lines; one-value colours expanded to three), with the line of each material's
/// `map_Kd`.
fn normalise_mtl(file: &Path, obj: &Path, text: &str) -> Result<(String, HashMap<String, usize>)> {
    let mut out = String::with_capacity(text.len() + 64);
    let mut map_kd = HashMap::new();
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let fail = |m: String| {
            SceneError::invalid(file, format!("line {n}: {m} (material library of {})", obj.display()))
        };
        let line = raw.trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else {
            out.push('\n');
            continue;
        };
        match key {
            "newmtl" => {
                current = rest_after(line, key).to_string();
                if current.is_empty() {
                    return Err(fail("newmtl without a material name".into()));
                }
                out.push_str(line);
            }
            "Ka" | "Kd" | "Ks" | "Ke" | "Tf" => {
                let mut vals = Vec::with_capacity(3);
                for w in words.by_ref() {
                    match number(w) {
                        Ok(x) if vals.len() < 3 => vals.push(x),
                        _ => break,
                    }
                }
                if let Some(x) = vals.iter().find(|x| !x.is_finite()) {
                    return Err(fail(format!("{key} is not finite ({x})")));
                }
                let rgb = match vals.len() {
                    1 => [vals[0]; 3],
                    3 => [vals[0], vals[1], vals[2]],
                    _ => {
                        return Err(fail(format!("{key} needs 3 numbers (r g b): '{line}'")));
                    }
                };
                out.push_str(&format!("{key} {} {} {}", rgb[0], rgb[1], rgb[2]));
            }
            "Ns" | "Ni" | "d" | "Tr" | "Pr" | "Pm" => {
                let w = words.next().unwrap_or("");
                match number(w) {
                    Ok(x) if x.is_finite() => out.push_str(&format!("{key} {x}")),
                    _ => return Err(fail(format!("{key} needs a finite number, found '{w}'"))),
                }
            }
            "illum" => {
                let w = words.next().unwrap_or("");
                match w.parse::<u8>() {
                    Ok(x) => out.push_str(&format!("illum {x}")),
                    Err(_) => return Err(fail(format!("illum needs an integer 0-10, found '{w}'"))),
                }
            }
            "map_Ka" | "map_Kd" | "map_Ks" | "map_Bump" | "map_bump" | "map_Ns" | "map_ns" | "map_NS"
            | "bump" | "map_d" => {
                if rest_after(line, key).is_empty() {
                    return Err(fail(format!("{key} without a file name")));
                }
                if key == "map_Kd" {
                    map_kd.insert(current.clone(), n);
                }
                out.push_str(line);
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    Ok((out, map_kd))
}

/// The file a `map_Kd` value names, after its options (`-s 1 1 1`, `-bm 0.5`, ...),
/// relative to the MTL file's folder.
fn texture_path(mtl_dir: &Path, value: &str) -> PathBuf {
    let mut rest = value.trim();
    while let Some(opt) = rest.split_whitespace().next() {
        let args: (usize, usize) = match opt {
            "-blendu" | "-blendv" | "-cc" | "-clamp" | "-bm" | "-boost" | "-texres" | "-imfchan"
            | "-type" => (1, 1),
            "-mm" => (2, 2),
            "-o" | "-s" | "-t" => (1, 3),
            _ => break,
        };
        rest = rest[opt.len()..].trim_start();
        for k in 0..args.1 {
            let Some(a) = rest.split_whitespace().next() else { break };
            if k >= args.0 && number(a).is_err() {
                break;
            }
            rest = rest[a.len()..].trim_start();
        }
    }
    let p = mtl_dir.join(rest);
    if !p.exists() && rest.contains('\\') {
        let q = mtl_dir.join(rest.replace('\\', "/"));
        if q.exists() {
            return q;
        }
    }
    p
}

fn convert_material(m: &tobj::Material) -> Material {
    let mut out = Material { name: m.name.clone(), ..Default::default() };
    let rgb = |c: [f32; 3]| Rgb::from(c).max(Rgb::ZERO);
    if let Some(kd) = m.diffuse {
        out.diffuse = ColorSource::constant(rgb(kd));
    }
    if let Some(ks) = m.specular {
        out.specular = rgb(ks);
    }
    if let Some(ns) = m.shininess {
        out.shininess = ns.max(0.0);
    }
    if let Some(ke) = m.emissive {
        out.emission = rgb(ke);
    }
    if let Some(ni) = m.optical_density.filter(|&n| n > 0.0) {
        out.ior = ni;
    }
    let param =
        |k: &str| m.unknown_param.get(k).and_then(|v| v.split_whitespace().next()?.parse::<f32>().ok());
    if let Some(r) = param("Pr") {
        out.roughness = r.clamp(0.0, 1.0);
    }
    if let Some(x) = param("Pm") {
        out.metallic = x.clamp(0.0, 1.0);
    }
    out.transparency = match (m.dissolve, param("Tr")) {
        (Some(d), _) => 1.0 - d.clamp(0.0, 1.0),
        (None, Some(tr)) => tr.clamp(0.0, 1.0),
        (None, None) => 0.0,
    };
    match m.illumination_model {
        Some(4 | 6 | 7 | 9) => {
            out.mirror = out.specular;
            if m.dissolve.is_none_or(|d| d >= 1.0) && out.transparency == 0.0 {
                out.transparency = 1.0;
            }
        }
        Some(3 | 5 | 8) => out.mirror = out.specular,
        _ => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Texture;
    use prism_core::test_data::data_file;

    fn tmp(test: &str) -> PathBuf {
        prism_core::test_data::scratch_dir(&format!("obj/{test}"))
    }

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn err(dir: &Path, obj: &str) -> String {
        let p = write(dir, "bad.obj", obj);
        let e = load_obj(&p).unwrap_err().to_string();
        assert!(e.contains("bad.obj") && !e.contains('\n'), "{e}");
        e
    }

    const MTL: &str = "\
# two materials
newmtl red
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 100
illum 2
newmtl blue
  Kd 0.1 0.1 0.8   # trailing comment
  Ke 2 3 4
  Ni 1.33
  d 0.25
newmtl mirror
Kd 0.5
Ks 0.9 0.9 0.9
illum 5
newmtl glass
Ks 0.3 0.3 0.3
Ni 2.5
illum 7
newmtl tr_only
Tr 0.4
Pr 0.3
Pm 1
";

    const OBJ: &str = "\
mtllib two.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 2 0 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
g first
usemtl red
f 1/1/1 2/2/1 3/3/1 4/4/1
g second
usemtl blue
f 2 6 3
o third
usemtl red
f 1 2 6 3 5
g first
f 4 3 5
usemtl mirror
f -3 -2 -1
";

    #[test]
    fn groups_materials_and_polygons_keep_file_order() {
        let d = tmp("order");
        write(&d, "two.mtl", MTL);
        let p = write(&d, "groups.obj", OBJ);
        let imp = load_obj(&p).unwrap();
        let m = &imp.mesh;
        let v = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y, Vec3::Z, Vec3::new(2.0, 0.0, 0.0)];
        // Expected triangles (1-based OBJ indices), in file order, fans (v0, vk, vk+1).
        let expected: [[usize; 3]; 8] =
            [[1, 2, 3], [1, 3, 4], [2, 6, 3], [1, 2, 6], [1, 6, 3], [1, 3, 5], [4, 3, 5], [4, 5, 6]];
        assert_eq!(m.triangle_count(), expected.len());
        for (t, e) in expected.iter().enumerate() {
            assert_eq!(m.triangle(t), e.map(|i| v[i - 1]), "triangle {t}");
        }
        let names: Vec<&str> =
            m.material_ids.iter().map(|&i| imp.materials[i as usize].name.as_str()).collect();
        assert_eq!(names, ["red", "red", "blue", "red", "red", "red", "red", "mirror"]);
        // The quad has uvs; the other groups get zeros. Normals exist everywhere (the
        // groups without vn get computed ones) and are unit length.
        assert_eq!(m.uvs.len(), m.vertex_count());
        assert_eq!(m.normals.len(), m.vertex_count());
        assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
        assert_eq!(m.uvs[m.indices[0][2] as usize], Vec2::new(1.0, 1.0));
    }

    #[test]
    fn mtl_parameters_map_to_materials() {
        let d = tmp("mtl");
        write(&d, "two.mtl", MTL);
        let p = write(&d, "groups.obj", OBJ);
        let imp = load_obj(&p).unwrap();
        let by_name = |n: &str| imp.materials.iter().find(|m| m.name == n).unwrap();
        let red = by_name("red");
        assert_eq!(red.diffuse, ColorSource::constant(Rgb::new(0.8, 0.1, 0.1)));
        assert_eq!(red.specular, Rgb::splat(0.5));
        assert_eq!(red.shininess, 100.0);
        assert_eq!((red.mirror, red.transparency), (Rgb::ZERO, 0.0));
        let blue = by_name("blue");
        assert_eq!(blue.emission, Rgb::new(2.0, 3.0, 4.0));
        assert_eq!(blue.ior, 1.33);
        assert_eq!(blue.transparency, 0.75);
        let mirror = by_name("mirror");
        assert_eq!(mirror.diffuse.value, Rgb::splat(0.5), "Kd with one value is grey");
        assert_eq!(mirror.mirror, Rgb::splat(0.9));
        let glass = by_name("glass");
        assert_eq!((glass.transparency, glass.ior, glass.mirror), (1.0, 2.5, Rgb::splat(0.3)));
        let tr = by_name("tr_only");
        assert_eq!((tr.transparency, tr.roughness, tr.metallic), (0.4, 0.3, 1.0));
        assert!(imp.textures.is_empty());
    }

    #[test]
    fn missing_files_are_errors_that_name_them() {
        let d = tmp("missing");
        let p = write(&d, "a.obj", "mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        let e = load_obj(&p).unwrap_err().to_string();
        assert!(e.contains("a.obj") && e.contains("nowhere.mtl") && e.contains("not found"), "{e}");
        assert!(e.contains("line 1"), "{e}");

        write(&d, "t.mtl", "newmtl wood\nKd 1 1 1\nmap_Kd -s 2 2 1 textures/wood.png\n");
        let p = write(&d, "b.obj", "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wood\nf 1 2 3\n");
        let e = load_obj(&p).unwrap_err().to_string();
        assert!(e.contains("b.obj") && e.contains("t.mtl line 3") && e.contains("textures/wood.png"), "{e}");
        assert!(e.contains("not found") && !e.contains('\n'), "{e}");

        let p = write(&d, "c.obj", "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl oak\nf 1 2 3\n");
        let e = load_obj(&p).unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("'oak'") && e.contains("t.mtl"), "{e}");
    }

    /// OBJ's v = 0 is the bottom of the image, as `Texture::eval` expects: no flip.
    #[test]
    fn texture_v_points_up() {
        let d = tmp("vup");
        prism_core::image_io::write_png_rgba8(&d.join("rb.png"), 1, 2, &[255, 0, 0, 255, 0, 0, 255, 255])
            .unwrap();
        write(&d, "rb.mtl", "newmtl rb\nKd 1 1 1\nmap_Kd rb.png\n");
        let obj =
            "mtllib rb.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 0.75\nvt 0.5 0.25\nusemtl rb\nf 1/1 2/2 3/1\n";
        let imp = load_obj(&write(&d, "rb.obj", obj)).unwrap();
        let t = &imp.textures[0];
        let uv = |k: usize| imp.mesh.uvs[imp.mesh.indices[0][k] as usize];
        assert!((t.eval(uv(0)) - Rgb::X).length() < 1e-5, "top is red");
        assert!((t.eval(uv(1)) - Rgb::Z).length() < 1e-5, "bottom is blue");
        assert_eq!(imp.materials[0].diffuse.texture, Some(0));
    }

    #[test]
    fn textures_are_loaded_once_per_file() {
        let Some(png) = data_file("meshes/cornell_box/mcguire/index.png") else { return };
        let d = tmp("tex");
        let mtl = format!(
            "newmtl a\nKd 1 1 1\nmap_Kd -bm 0.5 -o 0 0 {png}\nnewmtl b\nKd 0.5 0.5 0.5\nmap_Kd {png}\n",
            png = png.display()
        );
        write(&d, "t.mtl", &mtl);
        let obj = "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n\
                   usemtl a\nf 1/1 2/2 3/3\nusemtl b\nf 1/1 3/3 2/2\n";
        let imp = load_obj(&write(&d, "t.obj", obj)).unwrap();
        assert_eq!(imp.textures.len(), 1);
        assert_eq!(imp.materials[0].diffuse.texture, Some(0));
        assert_eq!(imp.materials[1].diffuse.texture, Some(0));
        let Texture::Image { image, .. } = &imp.textures[0] else { panic!() };
        assert!(image.width > 0 && image.height > 0);
    }

    #[test]
    fn malformed_obj_lines_are_reported_with_line_numbers() {
        let d = tmp("malformed");
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let e = err(&d, &format!("{tri}f 1 2 40\n"));
        assert!(e.contains("line 4: face vertex index 40 out of range (3 vertices)"), "{e}");
        let e = err(&d, &format!("{tri}vt 0 0\nf 1/1 2/2 3/3\n"));
        assert!(
            e.contains("line 5: face texture coordinate index 2 out of range (1 texture coordinates)"),
            "{e}"
        );
        let e = err(&d, &format!("{tri}f 1//1 2//1 3//1\n"));
        assert!(e.contains("normal index 1 out of range (0 normals)"), "{e}");
        let e = err(&d, &format!("{tri}f 1 2 -4\n"));
        assert!(e.contains("index -4 out of range"), "{e}");
        let e = err(&d, &format!("{tri}f 0 1 2\n"));
        assert!(e.contains("index 0"), "{e}");
        let e = err(&d, "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
        assert!(e.contains("line 2") && e.contains("non-finite"), "{e}");
        let e = err(&d, "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n");
        assert!(e.contains("line 2") && e.contains("non-finite"), "{e}");
        let e = err(&d, "v 0 0 0\nv 1 0 1e39\nv 0 1 0\nf 1 2 3\n");
        assert!(e.contains("non-finite"), "{e}");
        let e = err(&d, &format!("{tri}vn 0 0 NaN\n"));
        assert!(e.contains("line 4: normal 1 is not finite"), "{e}");
        let e = err(&d, "v 0 0 0\nv 1 0\n");
        assert!(e.contains("line 2: vertex 2 has 2 coordinates"), "{e}");
        let e = err(&d, "v 0 0 0\nv 1 zero 0\n");
        assert!(e.contains("bad number 'zero'"), "{e}");
        let e = err(&d, &format!("{tri}f 1 2\n"));
        assert!(e.contains("face has 2 vertices"), "{e}");
        let e = err(&d, &format!("{tri}f 1 2 x\n"));
        assert!(e.contains("bad face vertex 'x'"), "{e}");
        let e = err(&d, "v 0 0 0 1 1 1\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        assert!(e.contains("line 2") && e.contains("colours"), "{e}");
    }

    #[test]
    fn relative_indices_crlf_and_polylines() {
        let d = tmp("misc");
        let text = "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nf -4 -3 -2 -1\r\nl 1 2 3 4\r\n  usemtl\tx\r\nf 1 3 4\r\n";
        let m = load_obj(&write(&d, "crlf.obj", text)).unwrap().mesh;
        assert_eq!(m.triangle_count(), 3, "the polyline must not become triangles");
        assert_eq!(m.triangle(1), [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]);
    }

    #[test]
    fn write_obj_round_trips() {
        let d = tmp("write");
        let mut m = prism_core::mesh::cube();
        m.colors = m.positions.iter().map(|p| *p * 0.25 + 0.5).collect();
        let p = d.join("cube.obj");
        write_obj(&p, &m).unwrap();
        let back = load_obj(&p).unwrap();
        assert!(back.materials.is_empty() && back.mesh.material_ids.is_empty());
        let b = &back.mesh;
        assert_eq!(b.indices, m.indices);
        assert_eq!(b.positions, m.positions);
        assert_eq!(b.uvs, m.uvs);
        assert_eq!(b.colors, m.colors);
        assert_eq!(b.normals, m.normals);

        // Only positions: plain `f a b c` lines.
        let ico = prism_core::mesh::icosphere(1);
        let plain = Mesh { normals: Vec::new(), ..ico.clone() };
        write_obj(&p, &plain).unwrap();
        let back = load_obj(&p).unwrap().mesh;
        for t in 0..plain.triangle_count() {
            assert_eq!(back.triangle(t), plain.triangle(t));
        }
    }

    /// tobj keeps `f` order across Sponza's 68 groups: compare with a direct reading.
    #[test]
    fn sponza_triangles_are_in_file_order() {
        let Some(p) = data_file("meshes/sponza_dabrovic/sponza.obj") else { return };
        let imp = load_obj(&p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let mut v = Vec::new();
        let mut tris = Vec::new();
        for line in text.lines() {
            let mut w = line.split_whitespace();
            match w.next() {
                Some("v") => {
                    let c: Vec<f32> = w.take(3).map(|x| x.parse().unwrap()).collect();
                    v.push(Vec3::new(c[0], c[1], c[2]));
                }
                Some("f") => {
                    let idx: Vec<usize> =
                        w.map(|t| t.split('/').next().unwrap().parse::<usize>().unwrap() - 1).collect();
                    for k in 1..idx.len() - 1 {
                        tris.push([v[idx[0]], v[idx[k]], v[idx[k + 1]]]);
                    }
                }
                _ => {}
            }
        }
        assert_eq!(imp.mesh.triangle_count(), 66_454);
        assert_eq!(tris.len(), 66_454);
        for (t, expected) in tris.iter().enumerate() {
            assert_eq!(&imp.mesh.triangle(t), expected, "triangle {t}");
        }
        assert!(imp.materials.is_empty(), "sponza.obj has no mtllib");
        assert_eq!(imp.mesh.normals.len(), imp.mesh.vertex_count());
        assert_eq!(imp.mesh.uvs.len(), imp.mesh.vertex_count());
    }

    #[test]
    fn mcguire_cornell_box_materials() {
        let Some(p) = data_file("meshes/cornell_box/mcguire/CornellBox-Sphere.obj") else { return };
        let imp = load_obj(&p).unwrap();
        assert_eq!(imp.mesh.triangle_count(), 2_188);
        let m = |n: &str| imp.materials.iter().find(|m| m.name == n).unwrap();
        assert_eq!(m("light").emission, Rgb::splat(10.0));
        assert_eq!(m("leftSphere").mirror, Rgb::splat(0.95));
        assert_eq!((m("rightSphere").transparency, m("rightSphere").ior), (1.0, 2.5));
        assert!(imp.mesh.material_ids.iter().all(|&i| (i as usize) < imp.materials.len()));
    }
}
