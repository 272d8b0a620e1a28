//! glTF 2.0: [`load_gltf`] for `.gltf` (external `.bin` and image files, or `data:` URIs)
//! and `.glb`, and [`write_gltf`].
//!
//! The `gltf` crate parses and validates the JSON (index ranges, required extensions, ...).
//! Everything that touches binary data is done here with explicit bounds checks (the GLB
//! container, buffers, buffer views, accessors including sparse ones), because the crate's
//! own accessor readers index slices directly and would panic on a short buffer.
//!
//! What is imported: the default scene (else the first, else every root node), walked
//! depth-first applying node transforms (matrix or TRS) to positions and, by the inverse
//! transpose, to normals, flipping the winding under a negative determinant; every
//! primitive of mode triangles (also strips and fans) with POSITION, NORMAL, TEXCOORD_0
//! (v flipped: glTF's v = 0 is the top of the image) and COLOR_0; metallic-roughness
//! materials and KHR_lights_punctual lights. Consecutive primitives of one node that share
//! their vertex accessors share vertices, so a file written by [`write_gltf`] reads back
//! with the same vertex count.
//!
//! Material mapping: diffuse = base colour factor (times the base colour texture, decoded
//! as sRGB), metallic, roughness, emission = emissive factor * KHR_materials_emissive_strength
//! (times the mean of the emissive texture, when there is one, since [`Material`] has no
//! emission texture), transparency = KHR_materials_transmission, ior = KHR_materials_ior,
//! two_sided = doubleSided. Lights: colour * intensity, as given (candela for point and spot
//! lights, lux for directional ones).

use crate::mesh_io::{extension, finish, merge_parts, one_line, read_texture};
use crate::{ColorSource, Imported, Light, Material, Result, SceneError, Texture};
use glam::{Affine3A, Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};
use prism_core::color::srgb_decode;
use prism_core::{HdrImage, Mesh, Rgb};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Accessors without a buffer view (all zeros, maybe sparse) larger than this are refused:
/// their count would otherwise decide an allocation with nothing in the file to back it.
const MAX_IMPLICIT_ELEMENTS: usize = 1 << 24;

/// Load a `.gltf` or `.glb` file.
pub fn load_gltf(path: &Path) -> Result<Imported> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    let bad = |m: String| SceneError::invalid(path, m);
    let (json, blob) = if bytes.starts_with(b"glTF") {
        split_glb(&bytes).map_err(bad)?
    } else if extension(path) == "glb" {
        let magic = String::from_utf8_lossy(&bytes[..bytes.len().min(4)]).escape_debug().to_string();
        return Err(bad(format!("not a GLB file: bad magic \"{magic}\" (expected \"glTF\")")));
    } else {
        (&bytes[..], None)
    };
    let root: gltf::json::Root =
        gltf::json::deserialize::from_slice(json).map_err(|e| bad(format!("invalid glTF JSON: {e}")))?;
    // The gltf crate's validation indexes a primitive's POSITION accessor before checking
    // that it exists (and panics): check every attribute's accessor first.
    for (mi, m) in root.meshes.iter().enumerate() {
        for a in m.primitives.iter().flat_map(|p| p.attributes.values()) {
            if a.value() >= root.accessors.len() {
                let n = root.accessors.len();
                return Err(bad(format!(
                    "mesh {mi}: attribute accessor {} out of range ({n} accessors)",
                    a.value()
                )));
            }
        }
    }
    let doc = gltf::Document::from_json(root).map_err(|e| bad(describe(&e)))?;
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let buffers = load_buffers(path, &dir, &doc, blob)?;
    for view in doc.views() {
        let len = buffers[view.buffer().index()].0.len();
        if view.offset() as u128 + view.length() as u128 > len as u128 {
            return Err(bad(format!(
                "buffer view {} (bytes {}..{}) runs past the end of buffer {} ({len} bytes): buffer too short",
                view.index(),
                view.offset(),
                view.offset() as u128 + view.length() as u128,
                view.buffer().index()
            )));
        }
    }

    let mut ctx = Ctx {
        path,
        dir,
        doc: &doc,
        buffers,
        textures: Vec::new(),
        texture_of_image: HashMap::new(),
        images: HashMap::new(),
    };
    let mut materials = Vec::new();
    for m in doc.materials() {
        materials.push(ctx.material(&m)?);
    }

    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !child[n.index()]).collect()
        }
    };
    let mut visited = vec![false; doc.nodes().len()];
    let mut parts: Vec<Part> = Vec::new();
    let mut lights = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(bad(format!(
                "node {} is reached twice (the node hierarchy has a cycle or a node with two parents)",
                node.index()
            )));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                ctx.primitive(&prim, node.index(), mesh.index(), world, &mut parts)?;
            }
        }
        if let Some(light) = node.light() {
            lights.push(convert_light(&light, world));
        }
        let children: Vec<gltf::Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }

    let needs_default = parts.iter().any(|p| p.mesh.material_ids.contains(&u32::MAX));
    if needs_default && !materials.is_empty() {
        materials.push(Material { name: "default".into(), ..Default::default() });
    }
    let slot = materials.len().saturating_sub(1) as u32;
    let meshes = parts
        .into_iter()
        .map(|mut p| {
            for id in &mut p.mesh.material_ids {
                if *id == u32::MAX {
                    *id = slot;
                }
            }
            if p.world != Mat4::IDENTITY {
                p.mesh.transform(&Affine3A::from_mat4(p.world));
            }
            p.mesh
        })
        .collect();
    let mesh = merge_parts(meshes);
    finish(path, Imported { mesh, materials, textures: ctx.textures, lights, warnings: Vec::new() })
}

/// Write `mesh` as glTF 2.0: `.glb` when the extension is `.glb`, otherwise one `.gltf`
/// file whose buffer is a base64 `data:` URI. Attributes: POSITION (with min/max), NORMAL,
/// TEXCOORD_0 (v flipped to glTF's convention) and COLOR_0 (linear RGB) when present;
/// one primitive per run of equal material ids, with placeholder materials.
pub fn write_gltf(path: &Path, mesh: &Mesh) -> Result<()> {
    write_gltf_as(path, mesh, false)
}

/// Like [`write_gltf`], but every primitive gets a white `KHR_materials_unlit` material, so
/// viewers show the vertex colours as they are instead of lighting them again: for baked
/// lighting such as a radiosity solution.
pub fn write_gltf_unlit(path: &Path, mesh: &Mesh) -> Result<()> {
    write_gltf_as(path, mesh, true)
}

fn write_gltf_as(path: &Path, mesh: &Mesh, unlit: bool) -> Result<()> {
    mesh.validate(&path.display().to_string())?;
    let glb = extension(path) == "glb";
    let bytes = gltf_bytes(mesh, glb, unlit);
    std::fs::write(path, bytes).map_err(|e| SceneError::io(path, e))
}

fn gltf_bytes(mesh: &Mesh, glb: bool, unlit: bool) -> Vec<u8> {
    use serde_json::{Value, json};
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut view = |bin: &mut Vec<u8>, data: Vec<u8>, target: u32| {
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len(), "target": target}));
        bin.extend(data);
        views.len() - 1
    };
    let floats = |v: &mut dyn Iterator<Item = f32>| v.flat_map(f32::to_le_bytes).collect::<Vec<u8>>();
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    const FLOAT: u32 = 5126;
    const UNSIGNED_INT: u32 = 5125;

    let mut primitives = Vec::new();
    let mut material_count = 0;
    if !mesh.indices.is_empty() {
        let n = mesh.vertex_count();
        let mut attributes = serde_json::Map::new();
        let (lo, hi) = mesh.positions.iter().fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        let v = view(&mut bin, floats(&mut mesh.positions.iter().flat_map(|p| p.to_array())), ARRAY_BUFFER);
        accessors.push(json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array()}));
        attributes.insert("POSITION".into(), json!(accessors.len() - 1));
        let mut add =
            |name: &str, data: Vec<u8>, ty: &str, attributes: &mut serde_json::Map<String, Value>| {
                let v = view(&mut bin, data, ARRAY_BUFFER);
                accessors.push(json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": ty}));
                attributes.insert(name.into(), json!(accessors.len() - 1));
            };
        if !mesh.normals.is_empty() {
            add(
                "NORMAL",
                floats(&mut mesh.normals.iter().flat_map(|p| p.to_array())),
                "VEC3",
                &mut attributes,
            );
        }
        if !mesh.uvs.is_empty() {
            add(
                "TEXCOORD_0",
                floats(&mut mesh.uvs.iter().flat_map(|t| [t.x, 1.0 - t.y])),
                "VEC2",
                &mut attributes,
            );
        }
        if !mesh.colors.is_empty() {
            add(
                "COLOR_0",
                floats(&mut mesh.colors.iter().flat_map(|c| c.to_array())),
                "VEC3",
                &mut attributes,
            );
        }
        let index_bytes: Vec<u8> = mesh.indices.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
        let iv = view(&mut bin, index_bytes, ELEMENT_ARRAY_BUFFER);
        // One primitive per run of equal material ids keeps the triangle order.
        let mut start = 0;
        while start < mesh.indices.len() {
            let id = mesh.material_ids.get(start).copied();
            let mut end = start + 1;
            while end < mesh.indices.len() && mesh.material_ids.get(end).copied() == id {
                end += 1;
            }
            accessors.push(json!({"bufferView": iv, "byteOffset": start * 12, "componentType": UNSIGNED_INT,
                "count": (end - start) * 3, "type": "SCALAR"}));
            let mut prim =
                json!({"attributes": attributes.clone(), "indices": accessors.len() - 1, "mode": 4});
            if let Some(id) = id.or(unlit.then_some(0)) {
                prim["material"] = json!(id);
                material_count = material_count.max(id as usize + 1);
            }
            primitives.push(prim);
            start = end;
        }
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "Prism"},
        "scene": 0,
        "scenes": [{"nodes": if primitives.is_empty() { json!([]) } else { json!([0]) }}],
    });
    if !primitives.is_empty() {
        doc["nodes"] = json!([{"mesh": 0}]);
        doc["meshes"] = json!([{"primitives": primitives}]);
        doc["accessors"] = json!(accessors);
        doc["bufferViews"] = json!(views);
        let materials: Vec<Value> = (0..material_count)
            .map(|k| {
                let mut m = json!({"name": format!("material_{k}"), "doubleSided": true, "pbrMetallicRoughness":
                    {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}});
                if unlit {
                    m["pbrMetallicRoughness"]["baseColorFactor"] = json!([1.0, 1.0, 1.0, 1.0]);
                    m["extensions"] = json!({"KHR_materials_unlit": {}});
                }
                m
            })
            .collect();
        if unlit {
            doc["extensionsUsed"] = json!(["KHR_materials_unlit"]);
        }
        if !materials.is_empty() {
            doc["materials"] = json!(materials);
        }
        doc["buffers"] = if glb {
            json!([{"byteLength": bin.len()}])
        } else {
            json!([{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64_encode(&bin))}])
        };
    }
    if !glb {
        let mut s = serde_json::to_vec_pretty(&doc).unwrap_or_default();
        s.push(b'\n');
        return s;
    }
    let mut json = serde_json::to_vec(&doc).unwrap_or_default();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(bin);
    }
    out
}

/// Split a GLB container into its JSON chunk and optional BIN chunk.
fn split_glb(b: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    let u32_at = |o: usize| b.get(o..o + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize);
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err(format!("truncated GLB: {} bytes, the header alone needs 12", b.len()));
    };
    if version != 2 {
        return Err(format!("unsupported GLB version {version} (expected 2)"));
    }
    if length > b.len() {
        return Err(format!("truncated GLB: the header says {length} bytes, the file has {}", b.len()));
    }
    // Everything after the declared length is ignored.
    let b = &b[..length];
    let u32_at = |o: usize| b.get(o..o + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize);
    let (Some(json_len), Some(b"JSON")) = (u32_at(12), b.get(16..20)) else {
        return Err(format!("GLB of {length} bytes has no JSON chunk"));
    };
    let json_end = 20 + json_len;
    if json_end > length {
        return Err(format!(
            "truncated GLB: the JSON chunk of {json_len} bytes runs past the end ({length} bytes)"
        ));
    }
    let json = &b[20..json_end];
    let mut bin = None;
    // A chunk of another type (allowed by the format) is skipped.
    if let (Some(bin_len), Some(b"BIN\0")) = (u32_at(json_end), b.get(json_end + 4..json_end + 8)) {
        let end = json_end + 8 + bin_len;
        if end > length {
            return Err(format!(
                "truncated GLB: the BIN chunk of {bin_len} bytes runs past the end ({length} bytes)"
            ));
        }
        bin = Some(&b[json_end + 8..end]);
    }
    Ok((json, bin))
}

/// One line describing a `gltf` error (validation errors list their JSON paths).
fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => {
            let shown: Vec<String> = errors.iter().take(3).map(|(p, e)| format!("{p}: {e}")).collect();
            let more =
                if errors.len() > 3 { format!(" (and {} more)", errors.len() - 3) } else { String::new() };
            format!("invalid glTF: {}{more}", shown.join("; "))
        }
        e => format!("invalid glTF: {}", one_line(&e.to_string())),
    }
}

/// Read every buffer: the GLB BIN chunk, a `data:` URI or a file beside the glTF file.
fn load_buffers(
    path: &Path,
    dir: &Path,
    doc: &gltf::Document,
    blob: Option<&[u8]>,
) -> Result<Vec<gltf::buffer::Data>> {
    let bad = |m: String| SceneError::invalid(path, m);
    let mut out = Vec::new();
    for b in doc.buffers() {
        let i = b.index();
        let (data, what) = match b.source() {
            gltf::buffer::Source::Bin => match blob {
                Some(bin) => (bin.to_vec(), "the GLB BIN chunk".to_string()),
                None => return Err(bad(format!("buffer {i} has no uri and there is no GLB BIN chunk"))),
            },
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => (
                decode_data_uri(uri).map_err(|e| bad(format!("buffer {i}: {e}")))?,
                "its data: URI".to_string(),
            ),
            gltf::buffer::Source::Uri(uri) => {
                let file = resolve_uri(dir, uri).map_err(|e| bad(format!("buffer {i}: {e}")))?;
                let data = std::fs::read(&file).map_err(|e| {
                    let why = if e.kind() == std::io::ErrorKind::NotFound {
                        "not found".into()
                    } else {
                        e.to_string()
                    };
                    bad(format!("buffer {i}: file {} {why}", file.display()))
                })?;
                (data, file.display().to_string())
            }
        };
        if data.len() < b.length() {
            return Err(bad(format!(
                "buffer {i} declares byteLength {} but {what} has only {} bytes: buffer too short",
                b.length(),
                data.len()
            )));
        }
        out.push(gltf::buffer::Data(data));
    }
    Ok(out)
}

/// The file a relative (or `file:`) URI names, percent-decoded, beside the glTF file.
fn resolve_uri(dir: &Path, uri: &str) -> std::result::Result<PathBuf, String> {
    let rest = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:"));
    if rest.is_none() && uri.contains("://") {
        return Err(format!("unsupported URI '{uri}' (only relative files and data: URIs)"));
    }
    let decoded = percent_decode(rest.unwrap_or(uri));
    Ok(dir.join(decoded))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let hex = |k: usize| b.get(k).and_then(|&c| (c as char).to_digit(16));
    let mut i = 0;
    while i < b.len() {
        match (b[i], hex(i + 1), hex(i + 2)) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (c, _, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn decode_data_uri(uri: &str) -> std::result::Result<Vec<u8>, String> {
    let Some((_, data)) = uri.split_once(";base64,") else {
        return Err("data: URI is not base64-encoded".into());
    };
    base64_decode(data).ok_or_else(|| "data: URI holds invalid base64".to_string())
}

const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64_encode(data: &[u8]) -> String {
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let n = chunk.iter().enumerate().fold(0u32, |n, (k, &b)| n | (b as u32) << (16 - 8 * k));
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(BASE64[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Decode standard or URL-safe base64, with or without padding; white space is ignored.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0);
    let mut padding = false;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        if padding {
            return None;
        }
        acc = acc << 6 | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// The vertices and triangles of consecutive primitives of one node that share their
/// vertex attribute accessors.
struct Part {
    node: usize,
    attributes: [Option<usize>; 4],
    world: Mat4,
    mesh: Mesh,
}

struct Ctx<'a> {
    path: &'a Path,
    dir: PathBuf,
    doc: &'a gltf::Document,
    buffers: Vec<gltf::buffer::Data>,
    textures: Vec<Texture>,
    texture_of_image: HashMap<usize, u32>,
    images: HashMap<usize, Arc<HdrImage>>,
}

impl Ctx<'_> {
    fn bad(&self, m: String) -> SceneError {
        SceneError::invalid(self.path, m)
    }

    fn primitive(
        &mut self,
        prim: &gltf::Primitive,
        node: usize,
        mesh: usize,
        world: Mat4,
        parts: &mut Vec<Part>,
    ) -> Result<()> {
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            return Ok(());
        }
        let Some(pos) = prim.get(&Semantic::Positions) else { return Ok(()) };
        let what = format!("mesh {mesh} primitive {}", prim.index());
        let normal = prim.get(&Semantic::Normals);
        let uv = prim.get(&Semantic::TexCoords(0));
        let color = prim.get(&Semantic::Colors(0));
        let attributes = [
            Some(pos.index()),
            normal.as_ref().map(|a| a.index()),
            uv.as_ref().map(|a| a.index()),
            color.as_ref().map(|a| a.index()),
        ];
        let reuse = parts.last().is_some_and(|p| p.node == node && p.attributes == attributes);
        if !reuse {
            let n = pos.count();
            let positions = self.vec3s(&pos, &format!("{what} POSITION"))?;
            let mut m = Mesh { positions, ..Default::default() };
            let check_count = |a: &gltf::Accessor, name: &str| {
                if a.count() != n {
                    Err(self.bad(format!("{what}: {name} has {} elements but POSITION has {n}", a.count())))
                } else {
                    Ok(())
                }
            };
            if let Some(a) = &normal {
                check_count(a, "NORMAL")?;
                m.normals = self.vec3s(a, &format!("{what} NORMAL"))?;
            }
            if let Some(a) = &uv {
                check_count(a, "TEXCOORD_0")?;
                if a.dimensions() != Dimensions::Vec2 {
                    return Err(self.bad(format!("{what}: TEXCOORD_0 is {:?}, not VEC2", a.dimensions())));
                }
                let f = self.floats(a, &format!("{what} TEXCOORD_0"))?;
                m.uvs = f.chunks_exact(2).map(|c| Vec2::new(c[0], 1.0 - c[1])).collect();
            }
            if let Some(a) = &color {
                check_count(a, "COLOR_0")?;
                let k = match a.dimensions() {
                    Dimensions::Vec3 => 3,
                    Dimensions::Vec4 => 4,
                    d => return Err(self.bad(format!("{what}: COLOR_0 is {d:?}, not VEC3 or VEC4"))),
                };
                let f = self.floats(a, &format!("{what} COLOR_0"))?;
                m.colors = f.chunks_exact(k).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
            }
            parts.push(Part { node, attributes, world, mesh: m });
        }
        let Some(part) = parts.last_mut() else { return Ok(()) };
        let n = part.mesh.vertex_count();
        let indices: Vec<u32> = match prim.indices() {
            Some(a) => {
                let idx = self.indices(&a, &format!("{what} indices"))?;
                if let Some(&i) = idx.iter().find(|&&i| i as usize >= n) {
                    return Err(self.bad(format!("{what}: index {i} out of range ({n} vertices)")));
                }
                idx
            }
            None => (0..n as u32).collect(),
        };
        let k = indices.len();
        let tris: Vec<[u32; 3]> = match mode {
            Mode::Triangles => {
                if !k.is_multiple_of(3) {
                    return Err(self.bad(format!("{what}: {k} indices is not a multiple of 3")));
                }
                indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
            Mode::TriangleStrip => (0..k.saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [indices[i], indices[i + 1], indices[i + 2]]
                    } else {
                        [indices[i], indices[i + 2], indices[i + 1]]
                    }
                })
                .collect(),
            _ => (0..k.saturating_sub(2)).map(|i| [indices[i + 1], indices[i + 2], indices[0]]).collect(),
        };
        let id = prim.material().index().map_or(u32::MAX, |i| i as u32);
        part.mesh.material_ids.extend(std::iter::repeat_n(id, tris.len()));
        part.mesh.indices.extend(tris);
        Ok(())
    }

    fn vec3s(&self, a: &gltf::Accessor, what: &str) -> Result<Vec<Vec3>> {
        if a.dimensions() != Dimensions::Vec3 {
            return Err(self.bad(format!("{what} is {:?}, not VEC3", a.dimensions())));
        }
        Ok(self.floats(a, what)?.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
    }

    /// An accessor's components as floats (normalised integers mapped to [0, 1] or [-1, 1]).
    fn floats(&self, a: &gltf::Accessor, what: &str) -> Result<Vec<f32>> {
        let norm = a.normalized();
        self.read(a, what, |b, dt| match dt {
            DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            DataType::U8 if norm => b[0] as f32 / 255.0,
            DataType::U8 => b[0] as f32,
            DataType::I8 if norm => (b[0] as i8 as f32 / 127.0).max(-1.0),
            DataType::I8 => b[0] as i8 as f32,
            DataType::U16 if norm => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
            DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
            DataType::I16 if norm => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
            DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f32,
            DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
        })
    }

    fn indices(&self, a: &gltf::Accessor, what: &str) -> Result<Vec<u32>> {
        if a.dimensions() != Dimensions::Scalar
            || matches!(a.data_type(), DataType::F32 | DataType::I8 | DataType::I16)
        {
            return Err(self.bad(format!(
                "{what}: indices must be unsigned integer scalars, not {:?} {:?}",
                a.data_type(),
                a.dimensions()
            )));
        }
        self.read(a, what, |b, dt| match dt {
            DataType::U8 => b[0] as u32,
            DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        })
    }

    /// Read every component of an accessor (dense data, then sparse substitutions), with
    /// every range checked against its buffer view first.
    fn read<T: Copy + Default>(
        &self,
        a: &gltf::Accessor,
        what: &str,
        conv: impl Fn(&[u8], DataType) -> T,
    ) -> Result<Vec<T>> {
        let dt = a.data_type();
        let comps = a.dimensions().multiplicity();
        if matches!(a.dimensions(), Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4) {
            return Err(self.bad(format!("{what}: matrix accessors are not vertex data")));
        }
        let csize = dt.size();
        let elem = csize * comps;
        let count = a.count();
        let ai = a.index();
        let mut out: Vec<T> = match a.view() {
            Some(view) => {
                let stride = view.stride().unwrap_or(elem);
                if stride < elem {
                    return Err(self.bad(format!(
                        "{what}: accessor {ai} has byteStride {stride}, less than its element size {elem}"
                    )));
                }
                let data = self.view_bytes(&view);
                let need = if count == 0 {
                    0
                } else {
                    a.offset() as u128 + (count as u128 - 1) * stride as u128 + elem as u128
                };
                if need > data.len() as u128 {
                    return Err(self.bad(format!(
                        "{what}: accessor {ai} needs {need} bytes of buffer view {} which has {}: buffer too short",
                        view.index(),
                        data.len()
                    )));
                }
                let mut out = Vec::with_capacity(count * comps);
                for k in 0..count {
                    let base = a.offset() + k * stride;
                    for c in 0..comps {
                        let o = base + c * csize;
                        out.push(conv(&data[o..o + csize], dt));
                    }
                }
                out
            }
            None => {
                if count > MAX_IMPLICIT_ELEMENTS {
                    return Err(self.bad(format!(
                        "{what}: accessor {ai} has no buffer view and a count of {count} (too large)"
                    )));
                }
                vec![T::default(); count * comps]
            }
        };
        if let Some(sparse) = a.sparse() {
            let sc = sparse.count();
            let idx = sparse.indices();
            let isize = idx.index_type().size();
            let ib = self.view_bytes(&idx.view());
            let vals = sparse.values();
            let vb = self.view_bytes(&vals.view());
            let ineed = idx.offset() as u128 + sc as u128 * isize as u128;
            let vneed = vals.offset() as u128 + sc as u128 * elem as u128;
            if ineed > ib.len() as u128 || vneed > vb.len() as u128 {
                return Err(self.bad(format!(
                    "{what}: sparse accessor {ai} runs past its buffer views: buffer too short"
                )));
            }
            for s in 0..sc {
                let o = idx.offset() + s * isize;
                let b = &ib[o..o + isize];
                let i = match isize {
                    1 => b[0] as usize,
                    2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                };
                if i >= count {
                    return Err(self.bad(format!("{what}: sparse index {i} out of range ({count} elements)")));
                }
                for c in 0..comps {
                    let o = vals.offset() + s * elem + c * csize;
                    out[i * comps + c] = conv(&vb[o..o + csize], dt);
                }
            }
        }
        Ok(out)
    }

    /// The bytes of a buffer view (its range was checked when the buffers were loaded).
    fn view_bytes(&self, view: &gltf::buffer::View) -> &[u8] {
        let buf = &self.buffers[view.buffer().index()].0;
        buf.get(view.offset()..view.offset() + view.length()).unwrap_or(&[])
    }

    fn material(&mut self, m: &gltf::Material) -> Result<Material> {
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let index = m.index().unwrap_or(0);
        let texture = match pbr.base_color_texture() {
            Some(info) => Some(self.texture(info.texture().source().index(), index)?),
            None => None,
        };
        let mut emission = Rgb::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        if let Some(info) = m.emissive_texture().filter(|_| emission != Rgb::ZERO) {
            emission *= self.image(info.texture().source().index(), index)?.mean();
        }
        Ok(Material {
            name: m.name().map_or_else(|| format!("material_{index}"), String::from),
            diffuse: ColorSource { value: Rgb::new(r, g, b).max(Rgb::ZERO), texture },
            emission: emission.max(Rgb::ZERO),
            roughness: pbr.roughness_factor().clamp(0.0, 1.0),
            metallic: pbr.metallic_factor().clamp(0.0, 1.0),
            transparency: m.transmission().map_or(0.0, |t| t.transmission_factor()).clamp(0.0, 1.0),
            ior: m.ior().unwrap_or(1.5),
            two_sided: m.double_sided(),
            ..Default::default()
        })
    }

    /// The texture index of an image, loading it the first time.
    fn texture(&mut self, image: usize, material: usize) -> Result<u32> {
        if let Some(&t) = self.texture_of_image.get(&image) {
            return Ok(t);
        }
        let img = self.image(image, material)?;
        let doc = self.doc;
        let json = &doc.as_json().images[image];
        let path = match &json.uri {
            Some(uri) if !uri.starts_with("data:") => resolve_uri(&self.dir, uri).unwrap_or_default(),
            _ => PathBuf::from(format!("{}#image{image}", self.path.display())),
        };
        self.textures.push(Texture::image(path, img));
        let t = self.textures.len() as u32 - 1;
        self.texture_of_image.insert(image, t);
        Ok(t)
    }

    /// Decode an image (a file beside the glTF file, a data: URI or a buffer view), cached.
    fn image(&mut self, image: usize, material: usize) -> Result<Arc<HdrImage>> {
        if let Some(img) = self.images.get(&image) {
            return Ok(img.clone());
        }
        let doc = self.doc;
        let json = &doc.as_json().images[image];
        let context = format!("material {material}: image {image}");
        let decoded = match (&json.buffer_view, &json.uri) {
            (Some(_), _) if json.mime_type.is_none() => {
                return Err(self.bad(format!("{context} is in a buffer view but has no mimeType")));
            }
            (None, None) => return Err(self.bad(format!("{context} has neither a uri nor a bufferView"))),
            (None, Some(uri)) if !uri.starts_with("data:") => {
                let file = resolve_uri(&self.dir, uri).map_err(|e| self.bad(format!("{context}: {e}")))?;
                match read_texture(&file).map_err(|e| self.bad(format!("{context}: {e}")))? {
                    Texture::Image { image, .. } => image,
                    _ => unreachable!("read_texture returns images"),
                }
            }
            _ => {
                let Some(gimg) = self.doc.images().nth(image) else {
                    return Err(self.bad(format!("{context} does not exist")));
                };
                let data = gltf::image::Data::from_source(gimg.source(), Some(&self.dir), &self.buffers)
                    .map_err(|e| {
                        self.bad(format!("{context}: cannot decode: {}", one_line(&e.to_string())))
                    })?;
                Arc::new(to_hdr(&data).map_err(|e| self.bad(format!("{context}: {e}")))?)
            }
        };
        self.images.insert(image, decoded.clone());
        Ok(decoded)
    }
}

/// Convert decoded 8/16-bit (sRGB) or float (linear) pixels to a linear HDR image.
fn to_hdr(d: &gltf::image::Data) -> std::result::Result<HdrImage, String> {
    use gltf::image::Format::*;
    let (channels, bytes) = match d.format {
        R8 => (1, 1),
        R8G8 => (2, 1),
        R8G8B8 => (3, 1),
        R8G8B8A8 => (4, 1),
        R16 => (1, 2),
        R16G16 => (2, 2),
        R16G16B16 => (3, 2),
        R16G16B16A16 => (4, 2),
        R32G32B32FLOAT => (3, 4),
        R32G32B32A32FLOAT => (4, 4),
    };
    let (w, h) = (d.width as usize, d.height as usize);
    let px = channels * bytes;
    if d.pixels.len() != w * h * px {
        return Err(format!("decoded image has {} bytes for {w}x{h} pixels", d.pixels.len()));
    }
    let value = |b: &[u8]| match bytes {
        1 => srgb_decode(b[0] as f32 / 255.0),
        2 => srgb_decode(u16::from_ne_bytes([b[0], b[1]]) as f32 / 65535.0),
        _ => f32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
    };
    let pixels = d
        .pixels
        .chunks_exact(px)
        .map(|p| {
            let c = |k: usize| value(&p[k * bytes..(k + 1) * bytes]);
            if channels < 3 { Rgb::splat(c(0)) } else { Rgb::new(c(0), c(1), c(2)) }
        })
        .collect();
    Ok(HdrImage { width: w, height: h, pixels })
}

fn convert_light(l: &gltf::khr_lights_punctual::Light, world: Mat4) -> Light {
    use gltf::khr_lights_punctual::Kind;
    let value = Rgb::from(l.color()) * l.intensity();
    let position = world.transform_point3(Vec3::ZERO);
    let direction = world.transform_vector3(Vec3::NEG_Z).try_normalize().unwrap_or(Vec3::NEG_Z);
    match l.kind() {
        Kind::Directional => Light::Directional { direction, irradiance: value },
        Kind::Point => Light::Point { position, intensity: value },
        Kind::Spot { inner_cone_angle, outer_cone_angle } => Light::Spot {
            position,
            direction,
            intensity: value,
            inner: inner_cone_angle,
            outer: outer_cone_angle,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::test_data::data_file;
    use std::time::Instant;

    fn tmp(test: &str) -> PathBuf {
        prism_core::test_data::scratch_dir(&format!("gltf/{test}"))
    }

    #[test]
    fn base64_round_trips() {
        for n in 0..20 {
            let data: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            let s = base64_encode(&data);
            assert_eq!(s.len() % 4, 0);
            assert_eq!(base64_decode(&s).unwrap(), data);
        }
        assert_eq!(base64_encode(b"Man"), "TWFu");
        assert_eq!(base64_encode(b"Ma"), "TWE=");
        assert_eq!(base64_decode("TWE").unwrap(), b"Ma");
        assert!(base64_decode("TW!u").is_none());
        assert_eq!(percent_decode("my%20file%2Ebin%"), "my file.bin%");
    }

    fn scene_json(bin: &[u8]) -> String {
        let uri = format!("data:application/octet-stream;base64,{}", base64_encode(bin));
        format!(
            r#"{{
  "asset": {{"version": "2.0"}},
  "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior",
                     "KHR_materials_emissive_strength"],
  "extensions": {{"KHR_lights_punctual": {{"lights": [
    {{"type": "point", "color": [1, 0.5, 0.25], "intensity": 10}},
    {{"type": "spot", "intensity": 5, "spot": {{"innerConeAngle": 0.2, "outerConeAngle": 0.5}}}},
    {{"type": "directional", "intensity": 3}}]}}}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 3, 4, 5, 6]}}],
  "nodes": [
    {{"translation": [10, 0, 0], "children": [1, 2]}},
    {{"mesh": 0, "scale": [-1, 1, 1]}},
    {{"mesh": 0, "matrix": [0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0, 5, 0, 1]}},
    {{"translation": [1, 2, 3], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}},
    {{"rotation": [-0.70710678, 0, 0, 0.70710678], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}},
    {{"extensions": {{"KHR_lights_punctual": {{"light": 2}}}}}},
    {{"mesh": 1}}
  ],
  "meshes": [
    {{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}, "indices": 3, "material": 0}}]}},
    {{"primitives": [{{"attributes": {{"POSITION": 0}}}}, {{"attributes": {{"POSITION": 0}}, "mode": 1}}]}}
  ],
  "materials": [{{"name": "glassy", "doubleSided": true, "emissiveFactor": [1, 0.5, 0],
    "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.6, 0.7, 1], "metallicFactor": 0.25, "roughnessFactor": 0.125}},
    "extensions": {{"KHR_materials_transmission": {{"transmissionFactor": 0.9}}, "KHR_materials_ior": {{"ior": 1.33}},
                   "KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}}}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 0, "byteOffset": 72, "componentType": 5126, "count": 3, "type": "VEC2"}},
    {{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [{{"buffer": 0, "byteLength": 96}}, {{"buffer": 0, "byteOffset": 96, "byteLength": 6}}],
  "buffers": [{{"byteLength": {len}, "uri": "{uri}"}}]
}}"#,
            len = bin.len()
        )
    }

    fn scene_bin() -> Vec<u8> {
        let f: [f32; 24] =
            [0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1.];
        let mut bin: Vec<u8> = f.iter().flat_map(|x| x.to_le_bytes()).collect();
        bin.extend([0u16, 1, 2, 0].iter().flat_map(|x| x.to_le_bytes()));
        bin
    }

    #[test]
    fn nodes_materials_and_lights() {
        let d = tmp("scene");
        let p = d.join("scene.gltf");
        std::fs::write(&p, scene_json(&scene_bin())).unwrap();
        let imp = load_gltf(&p).unwrap();
        let m = &imp.mesh;
        // Mirrored instance: winding flipped so the geometric normal still matches NORMAL.
        assert_eq!(
            m.triangle(0),
            [Vec3::new(10.0, 0.0, 0.0), Vec3::new(10.0, 1.0, 0.0), Vec3::new(9.0, 0.0, 0.0)]
        );
        // Rotated (matrix) instance.
        let [a, b, c] = m.triangle(1);
        for (p, q) in
            [(a, Vec3::new(10.0, 5.0, 0.0)), (b, Vec3::new(10.0, 6.0, 0.0)), (c, Vec3::new(9.0, 5.0, 0.0))]
        {
            assert!((p - q).length() < 1e-6, "{p} vs {q}");
        }
        // The non-indexed primitive at the root; the line primitive is skipped.
        assert_eq!(m.triangle(2), [Vec3::ZERO, Vec3::X, Vec3::Y]);
        assert_eq!(m.triangle_count(), 3);
        for t in 0..2 {
            let [a, b, c] = m.triangle(t);
            let g = (b - a).cross(c - a).normalize();
            let n = m.normals[m.indices[t][0] as usize];
            assert!(g.dot(n) > 0.999, "triangle {t}: {g} vs {n}");
        }
        // v flipped.
        assert_eq!(m.uvs[m.indices[1][0] as usize], Vec2::new(0.0, 1.0));
        assert_eq!(m.uvs[m.indices[1][2] as usize], Vec2::new(0.0, 0.0));
        assert_eq!(m.material_ids, vec![0, 0, 1]);
        let g = &imp.materials[0];
        assert_eq!(g.name, "glassy");
        assert_eq!(g.diffuse, ColorSource::constant(Rgb::new(0.5, 0.6, 0.7)));
        assert_eq!((g.metallic, g.roughness, g.transparency, g.ior), (0.25, 0.125, 0.9, 1.33));
        assert_eq!(g.emission, Rgb::new(4.0, 2.0, 0.0));
        assert!(g.two_sided);
        assert_eq!(imp.materials[1].name, "default");
        assert_eq!(imp.lights.len(), 3);
        assert_eq!(
            imp.lights[0],
            Light::Point { position: Vec3::new(1.0, 2.0, 3.0), intensity: Rgb::new(10.0, 5.0, 2.5) }
        );
        let Light::Spot { position, direction, intensity, inner, outer } = imp.lights[1].clone() else {
            panic!()
        };
        assert!(position.length() < 1e-6 && (direction - Vec3::NEG_Y).length() < 1e-6, "{direction}");
        assert_eq!((intensity, inner, outer), (Rgb::splat(5.0), 0.2, 0.5));
        assert_eq!(imp.lights[2], Light::Directional { direction: Vec3::NEG_Z, irradiance: Rgb::splat(3.0) });
    }

    /// A 1x2 image, red on top and blue below, as a data: URI PNG. glTF's uv (0.5, 0.25) is
    /// in the upper half: after import, `Texture::eval` must give red there.
    #[test]
    fn data_uri_image_and_v_flip() {
        let d = tmp("datauri");
        let png = d.join("rb.png");
        prism_core::image_io::write_png_rgba8(&png, 1, 2, &[255, 0, 0, 255, 0, 0, 255, 255]).unwrap();
        let png_uri = format!("data:image/png;base64,{}", base64_encode(&std::fs::read(&png).unwrap()));
        let f: [f32; 15] = [0., 0., 0., 1., 0., 0., 0., 1., 0., 0.5, 0.25, 0.5, 0.75, 0.5, 0.5];
        let bin: Vec<u8> = f.iter().flat_map(|x| x.to_le_bytes()).collect();
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            "textures": [{"source": 0}],
            "images": [{"uri": png_uri}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                {"bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC2"}
            ],
            "bufferViews": [{"buffer": 0, "byteLength": 60}],
            "buffers": [{"byteLength": 60, "uri": format!("data:application/octet-stream;base64,{}", base64_encode(&bin))}]
        });
        let p = d.join("tex.gltf");
        std::fs::write(&p, doc.to_string()).unwrap();
        let imp = load_gltf(&p).unwrap();
        assert_eq!(imp.materials[0].name, "material_0");
        assert_eq!(imp.materials[0].diffuse.texture, Some(0));
        let t = &imp.textures[0];
        let uv = imp.mesh.uvs[0];
        assert_eq!(uv, Vec2::new(0.5, 0.75));
        assert!((t.eval(uv) - Rgb::X).length() < 1e-5, "{}", t.eval(uv));
        assert!((t.eval(imp.mesh.uvs[1]) - Rgb::Z).length() < 1e-5, "{}", t.eval(imp.mesh.uvs[1]));
    }

    #[test]
    fn broken_files_are_reported() {
        let d = tmp("broken");
        let err = |name: &str, bytes: &[u8]| {
            let p = d.join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = load_gltf(&p).unwrap_err().to_string();
            assert!(e.contains(name) && !e.contains('\n'), "{e}");
            e
        };
        let bin = scene_bin();
        let e = err("short.gltf", scene_json(&bin[..90]).as_bytes());
        assert!(e.contains("buffer view 0 (bytes 0..96)") && e.contains("buffer too short"), "{e}");
        let e = err(
            "len.gltf",
            scene_json(&bin).replace(r#""byteLength": 104"#, r#""byteLength": 200"#).as_bytes(),
        );
        assert!(e.contains("byteLength 200") && e.contains("104 bytes") && e.contains("too short"), "{e}");
        let e = err("range.gltf", scene_json(&bin).replace("\"indices\": 3", "\"indices\": 7").as_bytes());
        assert!(e.contains("indices: Index out of bounds"), "{e}");
        let e = err("idx.gltf", scene_json(&[&bin[..96], &[0, 0, 9, 0, 2, 0, 0, 0][..]].concat()).as_bytes());
        assert!(e.contains("index 9 out of range (3 vertices)"), "{e}");
        let e = err("json.gltf", b"{\"asset\": {\"version\": \"2.0\"}, ");
        assert!(e.contains("invalid glTF JSON"), "{e}");
        let e = err(
            "bin.gltf",
            br#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4, "uri": "gone.bin"}]}"#,
        );
        assert!(e.contains("gone.bin") && e.contains("not found"), "{e}");
        let e = err("magic.glb", b"GLTF\x02\0\0\0\x20\0\0\0");
        assert!(e.contains("bad magic"), "{e}");
        let e = err("tiny.glb", b"glTF\x02\0");
        assert!(e.contains("truncated GLB"), "{e}");
        let cube = gltf_bytes(&prism_core::mesh::cube(), true, false);
        let e = err("cut.glb", &cube[..cube.len() - 10]);
        assert!(e.contains("truncated GLB"), "{e}");
        let mut wrong = cube.clone();
        wrong[8..12].copy_from_slice(&4u32.to_le_bytes());
        let e = err("len.glb", &wrong);
        assert!(e.contains("JSON chunk"), "{e}");
        let stride =
            scene_json(&bin).replace(r#""byteLength": 96}"#, r#""byteLength": 96, "byteStride": 4}"#);
        let e = err("stride.gltf", stride.as_bytes());
        assert!(e.contains("byteStride 4"), "{e}");
    }

    #[test]
    fn write_gltf_round_trips() {
        let d = tmp("write");
        let mut m = prism_core::mesh::cube();
        m.colors = m.positions.iter().map(|p| *p * 0.25 + 0.5).collect();
        m.material_ids = (0..12).map(|t| [0, 0, 2, 2, 2, 1, 0, 0, 0, 0, 1, 1][t]).collect();
        for name in ["cube.gltf", "cube.glb"] {
            let p = d.join(name);
            write_gltf(&p, &m).unwrap();
            let back = load_gltf(&p).unwrap();
            let b = &back.mesh;
            assert_eq!(b.positions, m.positions, "{name}");
            assert_eq!(b.indices, m.indices, "{name}");
            assert_eq!(b.normals, m.normals, "{name}");
            assert_eq!(b.colors, m.colors, "{name}");
            assert_eq!(b.material_ids, m.material_ids, "{name}");
            assert_eq!(back.materials.len(), 3);
            for (x, y) in b.uvs.iter().zip(&m.uvs) {
                assert!((*x - *y).length() < 1e-6);
            }
        }
        // No material ids, no optional attributes, and an empty mesh.
        let plain = Mesh { normals: Vec::new(), ..prism_core::mesh::icosphere(1) };
        let p = d.join("ico.glb");
        write_gltf(&p, &plain).unwrap();
        let back = load_gltf(&p).unwrap();
        assert_eq!(back.mesh, plain);
        assert!(back.materials.is_empty());
        write_gltf(&p, &Mesh::default()).unwrap();
        assert_eq!(load_gltf(&p).unwrap().mesh, Mesh::default());
    }

    #[test]
    fn write_gltf_unlit_marks_white_unlit_materials() {
        let d = tmp("unlit");
        let mut m = prism_core::mesh::cube();
        m.colors = m.positions.iter().map(|p| *p * 0.25 + 0.5).collect();
        for name in ["cube.gltf", "cube.glb"] {
            let p = d.join(name);
            write_gltf_unlit(&p, &m).unwrap();
            let back = load_gltf(&p).unwrap();
            assert_eq!(back.mesh.colors, m.colors, "{name}");
            // Without material ids every primitive still gets the one unlit material.
            assert_eq!(back.materials.len(), 1, "{name}");
            assert_eq!(back.materials[0].diffuse.value, Rgb::ONE, "{name}");
        }
        let text = std::fs::read_to_string(d.join("cube.gltf")).unwrap();
        assert!(text.contains("KHR_materials_unlit") && text.contains("extensionsUsed"));
        write_gltf(&d.join("lit.gltf"), &m).unwrap();
        assert!(!std::fs::read_to_string(d.join("lit.gltf")).unwrap().contains("unlit"));
    }

    #[test]
    fn duck_glb() {
        let Some(p) = data_file("meshes/gltf/Duck/Duck.glb") else { return };
        let t = Instant::now();
        let imp = load_gltf(&p).unwrap();
        eprintln!("Duck.glb: {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
        let m = &imp.mesh;
        assert_eq!((m.vertex_count(), m.triangle_count()), (2_399, 4_212));
        assert_eq!((m.normals.len(), m.uvs.len()), (2_399, 2_399));
        // The root node scales by 0.01: the accessor's max y is 163.97.
        let b = m.bounds();
        assert!((b.max.y - 1.6397).abs() < 1e-3 && (b.min.y - 0.0993).abs() < 1e-3, "{b:?}");
        assert_eq!(imp.materials.len(), 1);
        assert_eq!(imp.materials[0].name, "blinn3-fx");
        assert_eq!(imp.materials[0].diffuse.texture, Some(0));
        let Texture::Image { image, .. } = &imp.textures[0] else { panic!() };
        assert!(image.width > 0 && image.mean().max_element() > 0.05);
        assert!(imp.lights.is_empty());
    }

    #[test]
    fn damaged_helmet_gltf() {
        let Some(p) = data_file("meshes/gltf/DamagedHelmet/glTF/DamagedHelmet.gltf") else { return };
        let t = Instant::now();
        let imp = load_gltf(&p).unwrap();
        eprintln!("DamagedHelmet.gltf: {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
        let m = &imp.mesh;
        assert_eq!((m.vertex_count(), m.triangle_count()), (14_359, 15_452));
        assert_eq!(imp.textures.len(), 1, "only the base colour texture is a material texture");
        let mat = &imp.materials[0];
        assert_eq!(mat.diffuse.texture, Some(0));
        assert_eq!((mat.metallic, mat.roughness), (1.0, 1.0));
        // Emissive factor 1 scaled by the mean of the (mostly black) emissive texture.
        assert!(mat.emission.max_element() > 0.0 && mat.emission.max_element() < 0.5, "{}", mat.emission);
        // The node's rotation (180 degrees about (0, 1, -1)) maps y to -z and z to -y: the
        // accessor's y range [-1, 1] becomes z, its z range [-0.90100, 0.90097] becomes y.
        let b = m.bounds();
        assert!((b.max.z - 1.0).abs() < 1e-4 && (b.min.z + 1.0).abs() < 1e-4, "{b:?}");
        assert!((b.max.y - 0.90100).abs() < 1e-4 && (b.min.y + 0.90097).abs() < 1e-4, "{b:?}");
    }
}
