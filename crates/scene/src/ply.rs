//! Stanford PLY: [`load_ply`] (ascii, binary little- and big-endian, through `ply-rs-bw`)
//! and [`write_ply`].
//!
//! Vertex properties read: `x y z`, `nx ny nz`, texture coordinates as `u v`, `s t`,
//! `texture_u texture_v` or `texture_s texture_t`, and colours `red green blue` (integers
//! are 8-bit sRGB, `ushort` 16-bit sRGB, floats linear). Faces: a `vertex_indices` (or
//! `vertex_index`) list of any length, fan-triangulated in file order. Other elements and
//! properties are skipped.
//!
//! Before any payload is read, the header's element counts are checked against the bytes
//! that follow it (each element needs at least a known number of bytes), so a header that
//! claims billions of vertices in a tiny file is rejected at once instead of allocating.

use crate::mesh_io::{finish, merge_parts, one_line};
use crate::{Imported, Result, SceneError};
use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};
use prism_core::Mesh;
use prism_core::color::{srgb_decode, srgb_encode, to_u8};
use std::io::{Cursor, Write};
use std::path::Path;

/// Load a PLY mesh.
pub fn load_ply(path: &Path) -> Result<Imported> {
    let mut bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    let bad = |m: String| SceneError::invalid(path, m);
    if bytes.starts_with(&[0x1f, 0x8b]) {
        // A gzip-compressed PLY (`.ply.gz`, as pbrt-v4 scenes ship them).
        let mut out = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(&bytes[..]), &mut out)
            .map_err(|e| bad(format!("bad gzip data: {}", one_line(&e.to_string()))))?;
        bytes = out;
    }
    if !bytes.starts_with(b"ply") {
        return Err(bad("not a PLY file (it does not start with 'ply')".into()));
    }
    let mut reader = Reader::new(Cursor::new(&bytes[..]));
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| bad(format!("bad PLY header: {}", one_line(&e.to_string()))))?;
    let payload_bytes = bytes.len().saturating_sub(reader.get_ref().position() as usize);
    check_counts(&header, payload_bytes).map_err(bad)?;

    let vdef =
        header.elements.get("vertex").ok_or_else(|| bad("no 'vertex' element in the header".into()))?;
    let fdef = header
        .elements
        .get("face")
        .ok_or_else(|| bad("no 'face' element in the header (point clouds are not supported)".into()))?;
    if vdef.count > u32::MAX as usize {
        return Err(bad(format!("{} vertices is more than 32-bit indices can address", vdef.count)));
    }
    for c in ["x", "y", "z"] {
        if !vdef.properties.contains_key(c) {
            return Err(bad(format!("the vertex element has no '{c}' property")));
        }
    }
    match fdef.properties.iter().find(|(k, _)| is_index_list(k)) {
        Some((_, p)) if matches!(p.data_type, PropertyType::List(..)) => {}
        Some((k, _)) => return Err(bad(format!("face property '{k}' is not a list"))),
        None => return Err(bad("the face element has no 'vertex_indices' list".into())),
    }
    let has = |names: &[&str]| names.iter().all(|n| vdef.properties.contains_key(*n));
    let has_normals = has(&["nx", "ny", "nz"]);
    let has_uvs = UV_NAMES.iter().any(|[u, v]| has(&[u, v]));
    let has_colors = has(&["red", "green", "blue"]) || has(&["diffuse_red", "diffuse_green", "diffuse_blue"]);

    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for (name, def) in &header.elements {
        let read = match name.as_str() {
            "vertex" => Parser::<PlyVertex>::new()
                .read_payload_for_element(&mut reader, def, &header)
                .map(|v| vertices = v),
            "face" => Parser::<PlyFace>::new()
                .read_payload_for_element(&mut reader, def, &header)
                .map(|f| faces = f),
            _ => Parser::<Skip>::new().read_payload_for_element(&mut reader, def, &header).map(drop),
        };
        read.map_err(|e| bad(payload_error(name, header.encoding, &e)))?;
    }

    let nv = vertices.len();
    let mut mesh = Mesh {
        positions: vertices.iter().map(|v| Vec3::from(v.p)).collect(),
        normals: if has_normals { vertices.iter().map(|v| Vec3::from(v.n)).collect() } else { Vec::new() },
        uvs: if has_uvs { vertices.iter().map(|v| Vec2::from(v.uv)).collect() } else { Vec::new() },
        colors: if has_colors { vertices.iter().map(|v| Vec3::from(v.c)).collect() } else { Vec::new() },
        ..Default::default()
    };
    drop(vertices);
    mesh.indices.reserve(faces.len());
    for (f, face) in faces.iter().enumerate() {
        if let Some(i) = face.negative {
            return Err(bad(format!("face {f} uses vertex {i}")));
        }
        let idx = &face.indices;
        if idx.len() < 3 {
            return Err(bad(format!("face {f} has {} vertices (a face needs at least 3)", idx.len())));
        }
        if let Some(&i) = idx.iter().find(|&&i| i as usize >= nv) {
            return Err(bad(format!("face {f} uses vertex {i}, but there are only {nv} vertices")));
        }
        for k in 1..idx.len() - 1 {
            mesh.indices.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    drop(faces);
    // Non-finite normals, degenerate triangles and unused vertices are repaired with a
    // warning (real scenes have them); what cannot be repaired is refused.
    let mut warnings = Vec::new();
    crate::mesh_repair::repair(&mut mesh, &path.display().to_string(), &mut warnings);
    mesh.validate(&path.display().to_string())?;
    let mesh = merge_parts(vec![mesh]);
    finish(path, Imported { mesh, warnings, ..Default::default() })
}

/// Write `mesh` as PLY, binary little-endian or ascii: `x y z`, then `nx ny nz`, `u v` and
/// `red green blue` (uchar, sRGB-encoded) when the mesh has them; faces as
/// `list uchar uint vertex_indices`.
pub fn write_ply(path: &Path, mesh: &Mesh, binary: bool) -> Result<()> {
    write_ply_as(path, mesh, if binary { Encoding::BinaryLittleEndian } else { Encoding::Ascii })
}

fn write_ply_as(path: &Path, mesh: &Mesh, encoding: Encoding) -> Result<()> {
    mesh.validate(&path.display().to_string())?;
    let file = std::fs::File::create(path).map_err(|e| SceneError::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    write_ply_to(&mut w, mesh, encoding).and_then(|_| w.flush()).map_err(|e| SceneError::io(path, e))
}

fn write_ply_to(w: &mut impl Write, mesh: &Mesh, encoding: Encoding) -> std::io::Result<()> {
    let (n, uv, c) = (!mesh.normals.is_empty(), !mesh.uvs.is_empty(), !mesh.colors.is_empty());
    writeln!(w, "ply\nformat {encoding} 1.0\ncomment written by Prism")?;
    writeln!(w, "element vertex {}", mesh.vertex_count())?;
    let mut props = vec!["x", "y", "z"];
    if n {
        props.extend(["nx", "ny", "nz"]);
    }
    if uv {
        props.extend(["u", "v"]);
    }
    for p in props {
        writeln!(w, "property float {p}")?;
    }
    if c {
        writeln!(w, "property uchar red\nproperty uchar green\nproperty uchar blue")?;
    }
    writeln!(w, "element face {}", mesh.triangle_count())?;
    writeln!(w, "property list uchar uint vertex_indices\nend_header")?;
    let rgb8 = |c: Vec3| c.to_array().map(|x| to_u8(srgb_encode(x)));
    match encoding {
        Encoding::Ascii => {
            for i in 0..mesh.vertex_count() {
                let p = mesh.positions[i];
                write!(w, "{} {} {}", p.x, p.y, p.z)?;
                if n {
                    let q = mesh.normals[i];
                    write!(w, " {} {} {}", q.x, q.y, q.z)?;
                }
                if uv {
                    write!(w, " {} {}", mesh.uvs[i].x, mesh.uvs[i].y)?;
                }
                if c {
                    let [r, g, b] = rgb8(mesh.colors[i]);
                    write!(w, " {r} {g} {b}")?;
                }
                writeln!(w)?;
            }
            for [a, b, c] in &mesh.indices {
                writeln!(w, "3 {a} {b} {c}")?;
            }
        }
        Encoding::BinaryLittleEndian | Encoding::BinaryBigEndian => {
            let big = encoding == Encoding::BinaryBigEndian;
            let f = |x: f32| if big { x.to_be_bytes() } else { x.to_le_bytes() };
            let u = |x: u32| if big { x.to_be_bytes() } else { x.to_le_bytes() };
            let mut buf = Vec::with_capacity(64);
            for i in 0..mesh.vertex_count() {
                buf.clear();
                let mut put = |v: Vec3| buf.extend(v.to_array().iter().flat_map(|&x| f(x)));
                put(mesh.positions[i]);
                if n {
                    put(mesh.normals[i]);
                }
                if uv {
                    buf.extend(f(mesh.uvs[i].x));
                    buf.extend(f(mesh.uvs[i].y));
                }
                if c {
                    buf.extend(rgb8(mesh.colors[i]));
                }
                w.write_all(&buf)?;
            }
            for t in &mesh.indices {
                buf.clear();
                buf.push(3);
                buf.extend(t.iter().flat_map(|&i| u(i)));
                w.write_all(&buf)?;
            }
        }
    }
    Ok(())
}

const UV_NAMES: [[&str; 2]; 4] =
    [["u", "v"], ["s", "t"], ["texture_u", "texture_v"], ["texture_s", "texture_t"]];

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

fn scalar_size(t: &ScalarType) -> u128 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// The fewest bytes one element can take: binary scalars at their size and lists at the
/// size of their (zero) count; ascii values at one character plus a separator.
fn min_element_bytes(def: &ElementDef, encoding: Encoding) -> u128 {
    match encoding {
        Encoding::Ascii => 2 * def.properties.len() as u128,
        _ => def
            .properties
            .values()
            .map(|p| match &p.data_type {
                PropertyType::Scalar(t) => scalar_size(t),
                PropertyType::List(count, _) => scalar_size(count),
            })
            .sum(),
    }
}

/// Reject element counts the file cannot hold, before anything is allocated for them.
fn check_counts(header: &Header, payload_bytes: usize) -> std::result::Result<(), String> {
    let mut need: u128 = 0;
    for (name, def) in &header.elements {
        let per = min_element_bytes(def, header.encoding);
        if per == 0 && def.count > 0 {
            return Err(format!("element '{name}' has no properties but a count of {}", def.count));
        }
        need += per * def.count as u128;
        // An ascii file may end without a final newline.
        let slack = if header.encoding == Encoding::Ascii { 1 } else { 0 };
        if need > payload_bytes as u128 + slack {
            return Err(format!(
                "header declares {} '{name}' elements, needing at least {need} bytes, but only \
                 {payload_bytes} bytes follow the header (truncated file or corrupt header)",
                def.count
            ));
        }
    }
    Ok(())
}

fn payload_error(element: &str, encoding: Encoding, e: &ply_rs_bw::parser::ParseError) -> String {
    let mut msg = one_line(&e.to_string());
    if encoding != Encoding::Ascii {
        // The parser counts binary elements as "lines"; that number means nothing to a reader.
        if let Some(rest) = msg.strip_prefix("Line ").and_then(|r| r.split_once(": ")) {
            msg = rest.1.to_string();
        }
    } else if let Some(rest) = msg.strip_prefix("Line ") {
        msg = format!("line {rest}");
    }
    if e.kind() == std::io::ErrorKind::UnexpectedEof {
        format!("truncated file: {msg}")
    } else {
        format!("bad '{element}' data: {msg}")
    }
}

/// How an integer colour channel is scaled: 8-bit or 16-bit sRGB.
#[derive(Clone, Copy)]
enum Channel {
    Linear,
    Srgb8,
    Srgb16,
}

#[derive(Default)]
struct PlyVertex {
    p: [f32; 3],
    n: [f32; 3],
    uv: [f32; 2],
    c: [f32; 3],
}

impl PlyVertex {
    fn put(&mut self, name: &str, x: f64, channel: Channel) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            "u" | "s" | "texture_u" | "texture_s" => &mut self.uv[0],
            "v" | "t" | "texture_v" | "texture_t" => &mut self.uv[1],
            "red" | "green" | "blue" | "diffuse_red" | "diffuse_green" | "diffuse_blue" => {
                let k = match name.trim_start_matches("diffuse_") {
                    "red" => 0,
                    "green" => 1,
                    _ => 2,
                };
                self.c[k] = match channel {
                    Channel::Linear => x as f32,
                    Channel::Srgb8 => srgb_decode((x / 255.0).clamp(0.0, 1.0) as f32),
                    Channel::Srgb16 => srgb_decode((x / 65535.0).clamp(0.0, 1.0) as f32),
                };
                return PropertyAccessResult::Set;
            }
            _ => return PropertyAccessResult::Ignored,
        };
        *slot = x as f32;
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_char(&mut self, name: &str, v: i8) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb8)
    }
    fn set_uchar(&mut self, name: &str, v: u8) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb8)
    }
    fn set_short(&mut self, name: &str, v: i16) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb8)
    }
    fn set_ushort(&mut self, name: &str, v: u16) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb16)
    }
    fn set_int(&mut self, name: &str, v: i32) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb8)
    }
    fn set_uint(&mut self, name: &str, v: u32) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Srgb8)
    }
    fn set_float(&mut self, name: &str, v: f32) -> PropertyAccessResult {
        self.put(name, v as f64, Channel::Linear)
    }
    fn set_double(&mut self, name: &str, v: f64) -> PropertyAccessResult {
        self.put(name, v, Channel::Linear)
    }
}

/// A face's vertex indices; `negative` records a negative index (an error).
#[derive(Default)]
struct PlyFace {
    indices: Vec<u32>,
    negative: Option<i64>,
}

impl PlyFace {
    fn set_signed(&mut self, name: &str, v: impl Iterator<Item = i64>) -> PropertyAccessResult {
        if !is_index_list(name) {
            return PropertyAccessResult::Ignored;
        }
        self.indices.clear();
        for i in v {
            match u32::try_from(i) {
                Ok(i) => self.indices.push(i),
                Err(_) => {
                    self.negative.get_or_insert(i);
                }
            }
        }
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if is_index_list(name) { BeginList::Fill(&mut self.indices) } else { BeginList::UseSetter }
    }
    fn set_list_int(&mut self, name: &str, v: Vec<i32>) -> PropertyAccessResult {
        if !is_index_list(name) {
            return PropertyAccessResult::Ignored;
        }
        if let Some(&neg) = v.iter().find(|&&i| i < 0) {
            self.negative = Some(neg as i64);
        }
        // Same size and alignment: this reuses the parser's allocation.
        self.indices = v.into_iter().map(|i| i as u32).collect();
        PropertyAccessResult::Set
    }
    fn set_list_char(&mut self, name: &str, v: Vec<i8>) -> PropertyAccessResult {
        self.set_signed(name, v.into_iter().map(i64::from))
    }
    fn set_list_uchar(&mut self, name: &str, v: Vec<u8>) -> PropertyAccessResult {
        self.set_signed(name, v.into_iter().map(i64::from))
    }
    fn set_list_short(&mut self, name: &str, v: Vec<i16>) -> PropertyAccessResult {
        self.set_signed(name, v.into_iter().map(i64::from))
    }
    fn set_list_ushort(&mut self, name: &str, v: Vec<u16>) -> PropertyAccessResult {
        self.set_signed(name, v.into_iter().map(i64::from))
    }
    fn set_list_float(&mut self, name: &str, _: Vec<f32>) -> PropertyAccessResult {
        if is_index_list(name) {
            PropertyAccessResult::UnsupportedType
        } else {
            PropertyAccessResult::Ignored
        }
    }
    fn set_list_double(&mut self, name: &str, _: Vec<f64>) -> PropertyAccessResult {
        if is_index_list(name) {
            PropertyAccessResult::UnsupportedType
        } else {
            PropertyAccessResult::Ignored
        }
    }
}

/// An element whose values are parsed (to get past them) and dropped.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::test_data::data_file;
    use std::path::PathBuf;
    use std::time::Instant;

    fn tmp(test: &str) -> PathBuf {
        prism_core::test_data::scratch_dir(&format!("ply/{test}"))
    }

    fn load_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Result<Imported> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        load_ply(&p)
    }

    fn err(dir: &Path, bytes: &[u8]) -> String {
        let e = load_bytes(dir, "bad.ply", bytes).unwrap_err().to_string();
        assert!(e.contains("bad.ply") && !e.contains('\n'), "{e}");
        e
    }

    fn test_mesh() -> Mesh {
        let mut m = prism_core::mesh::cube();
        m.colors = m.positions.iter().map(|p| *p * 0.3 + 0.5).collect();
        m
    }

    fn assert_same(a: &Mesh, b: &Mesh) {
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.normals, b.normals);
        assert_eq!(a.uvs, b.uvs);
        assert_eq!(a.indices, b.indices);
        assert_eq!(a.colors.len(), b.colors.len());
        for (x, y) in a.colors.iter().zip(&b.colors) {
            // 8-bit sRGB quantisation.
            let (ex, ey) = (x.to_array().map(srgb_encode), y.to_array().map(srgb_encode));
            for k in 0..3 {
                assert!((ex[k] - ey[k]).abs() <= 0.5 / 255.0 + 1e-6, "{x} vs {y}");
            }
        }
    }

    #[test]
    fn round_trips_in_all_encodings() {
        let d = tmp("round");
        let m = test_mesh();
        for (name, enc) in [
            ("a.ply", Encoding::Ascii),
            ("le.ply", Encoding::BinaryLittleEndian),
            ("be.ply", Encoding::BinaryBigEndian),
        ] {
            let p = d.join(name);
            write_ply_as(&p, &m, enc).unwrap();
            let back = load_ply(&p).unwrap();
            assert!(back.materials.is_empty() && back.mesh.material_ids.is_empty());
            assert_same(&back.mesh, &m);
        }
        // Positions only.
        let ico = Mesh { normals: Vec::new(), ..prism_core::mesh::icosphere(2) };
        let p = d.join("ico.ply");
        write_ply(&p, &ico, true).unwrap();
        assert_same(&load_ply(&p).unwrap().mesh, &ico);
        write_ply(&p, &ico, false).unwrap();
        assert_same(&load_ply(&p).unwrap().mesh, &ico);
    }

    #[test]
    fn polygons_names_and_colour_types() {
        let d = tmp("poly");
        let text = "ply\nformat ascii 1.0\ncomment a quad and a pentagon\n\
            element vertex 6\nproperty double x\nproperty double y\nproperty double z\n\
            property float s\nproperty float t\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
            property float confidence\n\
            element face 2\nproperty uchar flags\nproperty list uchar ushort vertex_index\n\
            element extra 1\nproperty list uchar float junk\nend_header\n\
            0 0 0 0 0 255 0 0 1\n1 0 0 1 0 0 255 0 1\n1 1 0 1 1 0 0 255 1\n0 1 0 0 1 128 128 128 1\n\
            2 0 0 0.5 0.5 0 0 0 1\n2 2 0 1 1 255 255 255 1\n\
            7 4 0 1 2 3\n0 5 1 4 5 2 3\n2 0.5 0.25";
        let m = load_bytes(&d, "poly.ply", text.as_bytes()).unwrap().mesh;
        assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 3]]);
        assert_eq!(m.uvs[2], Vec2::new(1.0, 1.0));
        assert_eq!(m.colors[0], Vec3::X);
        assert!((m.colors[3].x - srgb_decode(128.0 / 255.0)).abs() < 1e-6);
        assert!(m.normals.is_empty());
    }

    #[test]
    fn float_colours_are_linear_and_normals_are_normalised() {
        let d = tmp("float");
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
            property float red\nproperty float green\nproperty float blue\n\
            element face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0 0 0 2 0.5 0.25 1\n1 0 0 0 0 3 0.5 0.25 1\n0 1 0 0 0 4 0.5 0.25 1\n3 0 1 2\n";
        let m = load_bytes(&d, "f.ply", text.as_bytes()).unwrap().mesh;
        assert_eq!(m.colors[1], Vec3::new(0.5, 0.25, 1.0));
        assert!(m.normals.iter().all(|&n| n == Vec3::Z));
    }

    #[test]
    fn malformed_files_are_rejected() {
        let d = tmp("bad");
        let head = |n: usize, f: usize| {
            format!(
                "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n\
                 property float z\nelement face {f}\nproperty list uchar int vertex_indices\nend_header\n"
            )
        };
        let e = err(&d, format!("{}0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", head(3, 1)).as_bytes());
        assert!(e.contains("face 0 uses vertex 7, but there are only 3 vertices"), "{e}");
        let e = err(&d, format!("{}0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", head(3, 1)).as_bytes());
        assert!(e.contains("face 0 uses vertex -1"), "{e}");
        // The ascii grammar has no NaN; binary files can hold one.
        let e = err(&d, format!("{}0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", head(3, 1)).as_bytes());
        assert!(e.contains("line 11") && e.contains("nan"), "{e}");
        let mut nan = prism_core::mesh::cube();
        nan.positions[5].y = f32::NAN;
        let mut bytes = Vec::new();
        write_ply_to(&mut bytes, &nan, Encoding::BinaryBigEndian).unwrap();
        let e = err(&d, &bytes);
        assert!(e.contains("vertex 5 has a non-finite coordinate"), "{e}");
        let e = err(&d, format!("{}0 0 0\n1 zork 0\n0 1 0\n3 0 1 2\n", head(3, 1)).as_bytes());
        assert!(e.contains("line 11") && e.contains("zork"), "{e}");
        let e = err(&d, format!("{}0 0 0\n1 0 0\n0 1 0\n2 0 1\n", head(3, 1)).as_bytes());
        assert!(e.contains("face 0 has 2 vertices"), "{e}");
        let e = err(&d, format!("{}0 0 0\n1 0 0\n", head(3, 1)).as_bytes());
        assert!(e.contains("header declares"), "{e}");
        let e = err(
            &d,
            b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n",
        );
        assert!(e.contains("no 'vertex' element"), "{e}");
        let e = err(&d, b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n");
        assert!(e.contains("no 'face' element"), "{e}");
        let e = err(&d, b"PLY\n");
        assert!(e.contains("not a PLY file"), "{e}");
        let e = err(&d, b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
        assert!(e.contains("bad PLY header"), "{e}");
    }

    #[test]
    fn crlf_ascii_file() {
        let d = tmp("crlf");
        let text = "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n\
            property float z\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n\
            0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n";
        let m = load_bytes(&d, "crlf.ply", text.as_bytes()).unwrap().mesh;
        assert_eq!(m.triangle(0), [Vec3::ZERO, Vec3::X, Vec3::Y]);
    }

    #[test]
    fn truncated_binary_is_an_error() {
        let d = tmp("trunc");
        let mut bytes = Vec::new();
        write_ply_to(&mut bytes, &prism_core::mesh::cube(), Encoding::BinaryLittleEndian).unwrap();
        for cut in [bytes.len() - 1, bytes.len() - 13, bytes.len() / 2] {
            let e = err(&d, &bytes[..cut]);
            assert!(e.contains("truncated") || e.contains("header declares"), "{e}");
        }
    }

    #[test]
    fn lying_header_is_rejected_without_allocating() {
        let d = tmp("lying");
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n\
            property float x\nproperty float y\nproperty float z\nelement face 1\n\
            property list uchar int vertex_indices\nend_header\n"
            .to_vec();
        bytes.extend([0u8; 60]);
        let t = Instant::now();
        let e = err(&d, &bytes);
        assert!(t.elapsed().as_secs_f64() < 0.5);
        assert!(e.contains("2000000000 'vertex' elements") && e.contains("60 bytes"), "{e}");
        let huge = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 18446744073709551615\nproperty list uchar int vertex_indices\nend_header\n";
        let e = err(&d, huge.as_bytes());
        assert!(e.contains("header"), "{e}");
        let empty = "ply\nformat binary_little_endian 1.0\nelement nothing 99999999999\nend_header\n";
        let e = err(&d, empty.as_bytes());
        assert!(e.contains("no properties"), "{e}");
    }

    #[test]
    fn bunny_matches_its_file() {
        let Some(p) = data_file("meshes/stanford_bunny/bun_zipper.ply") else { return };
        let t = Instant::now();
        let m = load_ply(&p).unwrap().mesh;
        eprintln!("bun_zipper.ply: {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(m.vertex_count(), 35_947);
        assert_eq!(m.triangle_count(), 69_451);
        // First face line "3 20399 21215 21216", last "3 17345 17346 17277".
        assert_eq!(m.indices[0], [20399, 21215, 21216]);
        assert_eq!(m.indices[69_450], [17345, 17346, 17277]);
        // Vertex lines (after the 13 header lines): the first, the first face's corners, the last.
        assert_eq!(m.positions[0], Vec3::new(-0.0378297, 0.12794, 0.00447467));
        assert_eq!(
            m.triangle(0),
            [
                Vec3::new(-0.0927674, 0.130992, 0.0172311),
                Vec3::new(-0.0921802, 0.132348, 0.0172238),
                Vec3::new(-0.0923144, 0.132364, 0.0182222)
            ]
        );
        assert_eq!(m.positions[35_946], Vec3::new(-0.0400442, 0.15362, -0.00816685));
        assert!(m.normals.is_empty() && m.uvs.is_empty() && m.colors.is_empty());
    }

    #[test]
    fn binary_real_files() {
        if let Some(p) = data_file("meshes/stanford_lucy/lucy_decimated_vtk.ply") {
            let m = load_ply(&p).unwrap().mesh;
            assert_eq!((m.vertex_count(), m.triangle_count()), (49_987, 99_970));
        }
        if let Some(p) = data_file("meshes/stanford_dragon/dragon_vrip_res3_vcg.ply") {
            let m = load_ply(&p).unwrap().mesh;
            assert_eq!((m.vertex_count(), m.triangle_count()), (22_998, 47_794));
            assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5), "normals are normalised");
        }
    }

    #[test]
    fn icosphere8_loads() {
        let Some(p) = data_file("meshes/generated/icosphere8.ply") else { return };
        let t = Instant::now();
        let m = load_ply(&p).unwrap().mesh;
        eprintln!("icosphere8.ply: {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
        assert_eq!((m.vertex_count(), m.triangle_count()), (655_362, 1_310_720));
        assert!(m.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-5));
    }
}
