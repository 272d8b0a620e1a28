//! Test-only writers for the formats that are simple to write, and a scratch folder.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::write::{GzEncoder, ZlibEncoder};
use prism_volume::{Endian, Sample, ScalarType, Volume};

/// A fresh, empty scratch folder under `target/` for one test.
pub fn scratch(name: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("volume/{name}"))
}

/// The samples of `v` as bytes in the given order.
pub fn sample_bytes<T: Sample>(v: &Volume<T>, endian: Endian) -> Vec<u8> {
    let mut out = Vec::with_capacity(v.data_bytes());
    for &s in v.as_slice() {
        let s = if endian.is_native() { s } else { s.swap_bytes() };
        out.extend_from_slice(bytemuck::bytes_of(&s));
    }
    out
}

pub fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = GzEncoder::new(Vec::new(), Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

pub fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = ZlibEncoder::new(Vec::new(), Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// Writes `v` headerless, after `header_bytes` bytes of padding.
pub fn write_raw<T: Sample>(path: &Path, v: &Volume<T>, endian: Endian, header_bytes: usize) {
    let mut b = vec![0xAB; header_bytes];
    b.extend(sample_bytes(v, endian));
    std::fs::write(path, b).unwrap();
}

fn nrrd_type(t: ScalarType) -> &'static str {
    match t {
        ScalarType::U8 => "unsigned char",
        ScalarType::U16 => "ushort",
        ScalarType::I16 => "short",
        ScalarType::F32 => "float",
    }
}

/// How [`write_nrrd`] lays out a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NrrdLayout {
    /// `.nrrd` with the data after the header.
    Attached,
    /// `.nhdr` naming one data file.
    Detached,
    /// `.nhdr` with one file per z slice named by a `%03d` pattern.
    Pattern,
    /// `.nhdr` with one file per z slice listed after `data file: LIST`.
    List,
}

pub struct NrrdOptions {
    pub layout: NrrdLayout,
    pub gzip: bool,
    pub ascii: bool,
    pub endian: Endian,
    /// Use `space directions` (else `spacings`).
    pub directions: bool,
    /// Extra lines at the start of (each) data file, skipped with `line skip`.
    pub line_skip: usize,
    /// Extra bytes before the samples of each data file (raw only), skipped with `byte skip`.
    pub byte_skip: usize,
}

impl Default for NrrdOptions {
    fn default() -> Self {
        NrrdOptions {
            layout: NrrdLayout::Attached,
            gzip: false,
            ascii: false,
            endian: Endian::Little,
            directions: false,
            line_skip: 0,
            byte_skip: 0,
        }
    }
}

fn encode_samples<T: Sample>(v: &[T], o: &NrrdOptions) -> Vec<u8> {
    if o.ascii {
        let mut s = String::new();
        for (i, x) in v.iter().enumerate() {
            s.push_str(&format!("{}{}", x.to_f32(), if i % 8 == 7 { '\n' } else { ' ' }));
        }
        return s.into_bytes();
    }
    let mut out = Vec::new();
    for &s in v {
        let s = if o.endian.is_native() { s } else { s.swap_bytes() };
        out.extend_from_slice(bytemuck::bytes_of(&s));
    }
    if o.gzip { gzip(&out) } else { out }
}

fn data_file_prefix(o: &NrrdOptions) -> Vec<u8> {
    let mut p = Vec::new();
    for i in 0..o.line_skip {
        p.extend_from_slice(format!("skipped line {i}\n").as_bytes());
    }
    p.extend(std::iter::repeat_n(0xEEu8, o.byte_skip));
    p
}

/// Writes a NRRD file named `stem.nrrd` or `stem.nhdr` in `dir`; returns the header path.
pub fn write_nrrd<T: Sample>(dir: &Path, stem: &str, v: &Volume<T>, o: &NrrdOptions) -> PathBuf {
    let [nx, ny, nz] = v.dims();
    let mut h = String::from("NRRD0004\n# written by the prism-volume tests\n");
    h += &format!("type: {}\ndimension: 3\nsizes: {nx} {ny} {nz}\n", nrrd_type(T::TYPE));
    if o.directions {
        let d = v.direction;
        let c = |i: usize| {
            let a = d.col(i) * v.spacing[i];
            format!("({},{},{})", a.x, a.y, a.z)
        };
        h += &format!("space: right-anterior-superior\nspace directions: {} {} {}\n", c(0), c(1), c(2));
        h += &format!("space origin: ({},{},{})\n", v.origin.x, v.origin.y, v.origin.z);
    } else {
        h += &format!("spacings: {} {} {}\n", v.spacing.x, v.spacing.y, v.spacing.z);
    }
    let enc = if o.ascii {
        "ascii"
    } else if o.gzip {
        "gzip"
    } else {
        "raw"
    };
    h += &format!("encoding: {enc}\n");
    if T::TYPE.size() > 1 {
        h += &format!("endian: {}\n", if o.endian == Endian::Big { "big" } else { "little" });
    }
    h += "key:=value pairs are skipped\n";
    if o.line_skip > 0 {
        h += &format!("line skip: {}\n", o.line_skip);
    }
    if o.byte_skip > 0 {
        h += &format!("byte skip: {}\n", o.byte_skip);
    }
    let per_slice = nx * ny;
    match o.layout {
        NrrdLayout::Attached => {
            let path = dir.join(format!("{stem}.nrrd"));
            let mut b = h.into_bytes();
            b.push(b'\n');
            b.extend(data_file_prefix(o));
            b.extend(encode_samples(v.as_slice(), o));
            std::fs::write(&path, b).unwrap();
            path
        }
        NrrdLayout::Detached => {
            let data = format!("{stem}.data");
            h += &format!("data file: {data}\n");
            let mut b = data_file_prefix(o);
            b.extend(encode_samples(v.as_slice(), o));
            std::fs::write(dir.join(&data), b).unwrap();
            let path = dir.join(format!("{stem}.nhdr"));
            std::fs::write(&path, h).unwrap();
            path
        }
        NrrdLayout::Pattern | NrrdLayout::List => {
            std::fs::create_dir_all(dir.join("slices")).unwrap();
            let names: Vec<String> = (0..nz).map(|z| format!("slices/{stem}.{:03}", z + 1)).collect();
            if o.layout == NrrdLayout::Pattern {
                h += &format!("data file: slices/{stem}.%03d 1 {nz} 1\n");
            } else {
                h += "data file: LIST 2\n";
                for n in &names {
                    h += &format!("{n}\n");
                }
            }
            for (z, n) in names.iter().enumerate() {
                let mut b = data_file_prefix(o);
                b.extend(encode_samples(&v.as_slice()[z * per_slice..(z + 1) * per_slice], o));
                std::fs::write(dir.join(n), b).unwrap();
            }
            let path = dir.join(format!("{stem}.nhdr"));
            std::fs::write(&path, h).unwrap();
            path
        }
    }
}

fn met_type(t: ScalarType) -> &'static str {
    match t {
        ScalarType::U8 => "MET_UCHAR",
        ScalarType::U16 => "MET_USHORT",
        ScalarType::I16 => "MET_SHORT",
        ScalarType::F32 => "MET_FLOAT",
    }
}

/// Writes MetaImage: `.mha` with the data attached, else `.mhd` + `.raw`/`.zraw`.
pub fn write_metaimage<T: Sample>(
    dir: &Path,
    stem: &str,
    v: &Volume<T>,
    attached: bool,
    compressed: bool,
    endian: Endian,
) -> PathBuf {
    let [nx, ny, nz] = v.dims();
    let bytes = sample_bytes(v, endian);
    let data = if compressed { zlib(&bytes) } else { bytes };
    let d = v.direction;
    let mut h = format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = {}\nCompressedData = {}\n",
        if endian == Endian::Big { "True" } else { "False" },
        if compressed { "True" } else { "False" }
    );
    if compressed {
        h += &format!("CompressedDataSize = {}\n", data.len());
    }
    h += &format!(
        "TransformMatrix = {} {} {} {} {} {} {} {} {}\n",
        d.x_axis.x,
        d.x_axis.y,
        d.x_axis.z,
        d.y_axis.x,
        d.y_axis.y,
        d.y_axis.z,
        d.z_axis.x,
        d.z_axis.y,
        d.z_axis.z
    );
    h += &format!("Offset = {} {} {}\n", v.origin.x, v.origin.y, v.origin.z);
    h += &format!("ElementSpacing = {} {} {}\n", v.spacing.x, v.spacing.y, v.spacing.z);
    h += &format!("DimSize = {nx} {ny} {nz}\nElementType = {}\n", met_type(T::TYPE));
    if attached {
        h += "ElementDataFile = LOCAL\n";
        let path = dir.join(format!("{stem}.mha"));
        let mut b = h.into_bytes();
        b.extend(data);
        std::fs::write(&path, b).unwrap();
        path
    } else {
        let name = format!("{stem}.{}", if compressed { "zraw" } else { "raw" });
        h += &format!("ElementDataFile = {name}\n");
        std::fs::write(dir.join(&name), data).unwrap();
        let path = dir.join(format!("{stem}.mhd"));
        std::fs::write(&path, h).unwrap();
        path
    }
}

/// Writes a single-file NIfTI-1 (`.nii`, or `.nii.gz` when `gz`) with an sform from the
/// volume's geometry and the given scaling.
pub fn write_nifti<T: Sample>(path: &Path, v: &Volume<T>, endian: Endian, gz: bool, slope: f32, inter: f32) {
    let big = endian == Endian::Big;
    let mut h = vec![0u8; 352];
    let put_i32 = |h: &mut Vec<u8>, at: usize, x: i32| {
        h[at..at + 4].copy_from_slice(&if big { x.to_be_bytes() } else { x.to_le_bytes() })
    };
    let put_i16 = |h: &mut Vec<u8>, at: usize, x: i16| {
        h[at..at + 2].copy_from_slice(&if big { x.to_be_bytes() } else { x.to_le_bytes() })
    };
    let put_f32 = |h: &mut Vec<u8>, at: usize, x: f32| {
        h[at..at + 4].copy_from_slice(&if big { x.to_be_bytes() } else { x.to_le_bytes() })
    };
    put_i32(&mut h, 0, 348);
    let [nx, ny, nz] = v.dims();
    for (i, d) in [3, nx as i16, ny as i16, nz as i16, 1, 1, 1, 1].iter().enumerate() {
        put_i16(&mut h, 40 + 2 * i, *d);
    }
    let (datatype, bitpix) = match T::TYPE {
        ScalarType::U8 => (2, 8),
        ScalarType::I16 => (4, 16),
        ScalarType::U16 => (512, 16),
        ScalarType::F32 => (16, 32),
    };
    put_i16(&mut h, 70, datatype);
    put_i16(&mut h, 72, bitpix);
    for (i, p) in [1.0, v.spacing.x, v.spacing.y, v.spacing.z, 1.0, 0.0, 0.0, 0.0].iter().enumerate() {
        put_f32(&mut h, 76 + 4 * i, *p);
    }
    put_f32(&mut h, 108, 352.0);
    put_f32(&mut h, 112, slope);
    put_f32(&mut h, 116, inter);
    put_i16(&mut h, 254, 1); // sform_code
    for row in 0..3 {
        for c in 0..3 {
            put_f32(&mut h, 280 + 16 * row + 4 * c, v.direction.col(c)[row] * v.spacing[c]);
        }
        put_f32(&mut h, 280 + 16 * row + 12, v.origin[row]);
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(sample_bytes(v, endian));
    std::fs::write(path, if gz { gzip(&h) } else { h }).unwrap();
}

fn vtk_type(t: ScalarType) -> &'static str {
    match t {
        ScalarType::U8 => "unsigned_char",
        ScalarType::U16 => "unsigned_short",
        ScalarType::I16 => "short",
        ScalarType::F32 => "float",
    }
}

/// Writes a VTK legacy structured-points file, binary (big-endian) or ASCII.
pub fn write_vtk<T: Sample>(path: &Path, v: &Volume<T>, binary: bool) {
    let [nx, ny, nz] = v.dims();
    let mut b = format!(
        "# vtk DataFile Version 3.0\nprism-volume test\n{}\nDATASET STRUCTURED_POINTS\nDIMENSIONS {nx} {ny} {nz}\nSPACING {} {} {}\nORIGIN {} {} {}\nPOINT_DATA {}\nSCALARS density {} 1\nLOOKUP_TABLE default\n",
        if binary { "BINARY" } else { "ASCII" },
        v.spacing.x,
        v.spacing.y,
        v.spacing.z,
        v.origin.x,
        v.origin.y,
        v.origin.z,
        v.voxel_count(),
        vtk_type(T::TYPE)
    )
    .into_bytes();
    if binary {
        b.extend(sample_bytes(v, Endian::Big));
        b.push(b'\n');
    } else {
        for (i, s) in v.as_slice().iter().enumerate() {
            b.extend(format!("{}{}", s.to_f32(), if i % 9 == 8 { "\n" } else { " " }).as_bytes());
        }
        b.extend(b"\n");
    }
    std::fs::write(path, b).unwrap();
}

// ---------------------------------------------------------------------------------------
// A tiny DICOM writer: copies the elements of a real slice, replacing a few.

/// One element of an explicit-VR little-endian file: tag, VR, value.
#[derive(Clone, Debug)]
pub struct Element {
    pub group: u16,
    pub elem: u16,
    pub vr: [u8; 2],
    pub value: Vec<u8>,
}

fn long_vr(vr: &[u8; 2]) -> bool {
    matches!(
        vr,
        b"OB" | b"OD" | b"OF" | b"OL" | b"OV" | b"OW" | b"SQ" | b"SV" | b"UC" | b"UN" | b"UR" | b"UT" | b"UV"
    )
}

/// Splits an explicit-VR little-endian file (with preamble) into its preamble and elements.
/// Only for files without undefined-length elements, such as the pydicom CT slice.
pub fn parse_dicom(b: &[u8]) -> (Vec<u8>, Vec<Element>) {
    assert_eq!(&b[128..132], b"DICM");
    let mut pos = 132;
    let mut out = Vec::new();
    while pos < b.len() {
        let group = u16::from_le_bytes([b[pos], b[pos + 1]]);
        let elem = u16::from_le_bytes([b[pos + 2], b[pos + 3]]);
        let vr = [b[pos + 4], b[pos + 5]];
        let (len, start) = if long_vr(&vr) {
            (u32::from_le_bytes([b[pos + 8], b[pos + 9], b[pos + 10], b[pos + 11]]) as usize, pos + 12)
        } else {
            (u16::from_le_bytes([b[pos + 6], b[pos + 7]]) as usize, pos + 8)
        };
        assert_ne!(len, 0xFFFF_FFFF, "undefined lengths are not handled by this test writer");
        out.push(Element { group, elem, vr, value: b[start..start + len].to_vec() });
        pos = start + len;
    }
    (b[..128].to_vec(), out)
}

/// A text value padded to even length (UI with NUL, others with a space).
pub fn text_value(vr: &[u8; 2], s: &str) -> Vec<u8> {
    let mut v = s.as_bytes().to_vec();
    if v.len() % 2 == 1 {
        v.push(if vr == b"UI" { 0 } else { b' ' });
    }
    v
}

/// Writes elements back out. Group 0002 stays explicit VR; the rest is explicit or
/// implicit VR as asked. The group 0002 length is recomputed.
pub fn write_dicom(path: &Path, preamble: &[u8], elements: &[Element], implicit: bool) {
    let encode = |e: &Element, implicit: bool| -> Vec<u8> {
        let mut o = Vec::new();
        o.extend(e.group.to_le_bytes());
        o.extend(e.elem.to_le_bytes());
        if implicit {
            o.extend((e.value.len() as u32).to_le_bytes());
        } else {
            o.extend(e.vr);
            if long_vr(&e.vr) {
                o.extend([0, 0]);
                o.extend((e.value.len() as u32).to_le_bytes());
            } else {
                o.extend((e.value.len() as u16).to_le_bytes());
            }
        }
        o.extend(&e.value);
        o
    };
    let meta: Vec<u8> =
        elements.iter().filter(|e| e.group == 2 && e.elem != 0).flat_map(|e| encode(e, false)).collect();
    let mut b = preamble.to_vec();
    b.extend(b"DICM");
    let group_len =
        Element { group: 2, elem: 0, vr: *b"UL", value: (meta.len() as u32).to_le_bytes().to_vec() };
    b.extend(encode(&group_len, false));
    b.extend(meta);
    for e in elements.iter().filter(|e| e.group != 2) {
        b.extend(encode(e, implicit));
    }
    std::fs::write(path, b).unwrap();
}

/// Replaces (or adds, in tag order) an element's value.
pub fn set_element(elements: &mut Vec<Element>, group: u16, elem: u16, vr: [u8; 2], value: Vec<u8>) {
    match elements.iter_mut().find(|e| e.group == group && e.elem == elem) {
        Some(e) => e.value = value,
        None => {
            let at =
                elements.iter().position(|e| (e.group, e.elem) > (group, elem)).unwrap_or(elements.len());
            elements.insert(at, Element { group, elem, vr, value });
        }
    }
}
