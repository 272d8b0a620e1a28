//! Structure-aware inputs: files built from the fuzzer's bytes with [`arbitrary`], for the
//! formats where random bytes rarely get past the header. Each generator makes files that
//! are well-formed at the outer level (pbrt directives with parameter lists, NRRD and
//! MetaImage `key: value` headers, DICOM element lists) whose values range over the sizes,
//! types and names the readers branch on, including lying and absurd ones.

use arbitrary::{Result, Unstructured};
use std::fmt::Write;

/// Numbers that sit on the readers' edges.
const NUMBERS: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "4",
    "0.5",
    "-0.5",
    "8",
    "16",
    "255",
    "256",
    "65535",
    "65536",
    "1e30",
    "-1e30",
    "1e400",
    "nan",
    "inf",
    "-inf",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "1e-40",
    "-0",
    "100",
    "1000000",
];

fn number(u: &mut Unstructured) -> Result<String> {
    Ok(if u.ratio(3, 4)? {
        u.choose(NUMBERS)?.to_string()
    } else if u.arbitrary()? {
        format!("{}", u.int_in_range(-300i64..=300)?)
    } else {
        format!("{}", f32::from_bits(u.arbitrary()?))
    })
}

fn word<'a>(u: &mut Unstructured, words: &'a [&'a str]) -> Result<String> {
    Ok(if u.ratio(15, 16)? { u.choose(words)?.to_string() } else { short_text(u)? })
}

fn short_text(u: &mut Unstructured) -> Result<String> {
    let n = u.int_in_range(0..=12)?;
    let mut s = String::new();
    for _ in 0..n {
        let c: u8 = u.int_in_range(0x20..=0x7e)?;
        s.push(c as char);
    }
    Ok(s)
}

// ---------------------------------------------------------------------------------------
// pbrt-v4

const PBRT_DIRECTIVES: &[(&str, &[&str])] = &[
    ("Camera", &["perspective", "orthographic", "realistic", "spherical"]),
    ("Film", &["rgb", "gbuffer", "spectral"]),
    ("Sampler", &["halton", "independent", "stratified", "zsobol", "sobol"]),
    ("Integrator", &["path", "volpath", "bdpt", "ambientocclusion"]),
    ("PixelFilter", &["box", "triangle", "gaussian", "mitchell"]),
    (
        "Material",
        &[
            "diffuse",
            "coateddiffuse",
            "conductor",
            "dielectric",
            "interface",
            "mix",
            "thindielectric",
            "diffusetransmission",
            "coatedconductor",
            "measured",
        ],
    ),
    ("MakeNamedMaterial", &["m1", "m2"]),
    ("NamedMaterial", &["m1", "m2", "none"]),
    (
        "Shape",
        &["trianglemesh", "plymesh", "bilinearmesh", "sphere", "disk", "cylinder", "loopsubdiv", "curve"],
    ),
    ("AreaLightSource", &["diffuse"]),
    ("LightSource", &["point", "spot", "distant", "infinite", "goniometric", "projection"]),
    ("MakeNamedMedium", &["fog", "smoke"]),
    ("Attribute", &["shape", "light", "material"]),
    ("Option", &["disablepixeljitter"]),
    ("ColorSpace", &["srgb", "aces2065-1"]),
    ("Accelerator", &["bvh"]),
];
const PBRT_BARE: &[&str] = &[
    "WorldBegin",
    "AttributeBegin",
    "AttributeEnd",
    "TransformBegin",
    "TransformEnd",
    "Identity",
    "ReverseOrientation",
    "ObjectEnd",
    "WorldEnd",
];
const PBRT_PARAM_TYPES: &[&str] = &[
    "float",
    "integer",
    "point3",
    "point2",
    "normal",
    "normal3",
    "vector3",
    "rgb",
    "spectrum",
    "blackbody",
    "string",
    "bool",
    "texture",
    "point",
    "vector",
];
const PBRT_PARAM_NAMES: &[&str] = &[
    "fov",
    "xresolution",
    "yresolution",
    "pixelsamples",
    "maxdepth",
    "radius",
    "indices",
    "P",
    "N",
    "uv",
    "filename",
    "reflectance",
    "eta",
    "k",
    "roughness",
    "uroughness",
    "vroughness",
    "L",
    "scale",
    "twosided",
    "power",
    "from",
    "to",
    "coneangle",
    "conedeltaangle",
    "lensradius",
    "focaldistance",
    "xsamples",
    "ysamples",
    "zmin",
    "zmax",
    "phimax",
    "height",
    "innerradius",
    "thickness",
    "g",
    "sigma_a",
    "sigma_s",
    "amount",
    "materials",
    "mapping",
    "tex1",
    "tex2",
    "uscale",
    "vscale",
    "type",
    "I",
    "illuminance",
    "remaproughness",
    "albedo",
    "displacement",
    "density",
    "Le",
    "portal",
    "alpha",
    "faceIndices",
];
const PBRT_STRINGS: &[&str] = &[
    "inc.pbrt",
    "mesh.ply",
    "tex.png",
    "tex.pfm",
    "env.exr",
    "m1",
    "m2",
    "t1",
    "fog",
    "metal-Cu-eta",
    "metal-Au-k",
    "glass-BK7",
    "stdillum-D65",
    "diffuse",
    "",
    "uv",
    "spherical",
    "interface",
    "none",
];

fn pbrt_value(u: &mut Unstructured, ty: &str) -> Result<String> {
    Ok(match ty {
        "string" | "texture" => format!("\"{}\"", word(u, PBRT_STRINGS)?),
        "bool" => if u.arbitrary()? { "true" } else { "false" }.to_string(),
        _ => number(u)?,
    })
}

fn pbrt_params(u: &mut Unstructured, out: &mut String) -> Result<()> {
    for _ in 0..u.int_in_range(0..=4)? {
        let ty = word(u, PBRT_PARAM_TYPES)?;
        let name = word(u, PBRT_PARAM_NAMES)?;
        let n = if u.ratio(1, 8)? { u.int_in_range(0..=40)? } else { u.int_in_range(1..=3)? };
        write!(out, " \"{ty} {name}\" [").ok();
        for _ in 0..n {
            out.push(' ');
            out.push_str(&pbrt_value(u, &ty)?);
        }
        out.push_str(" ]");
    }
    Ok(())
}

/// One pbrt-v4 file of directives.
pub fn pbrt_text(u: &mut Unstructured) -> Result<String> {
    let mut out = String::new();
    for _ in 0..u.int_in_range(0..=24)? {
        match u.int_in_range(0..=9)? {
            0..=4 => {
                let (name, types) = u.choose(PBRT_DIRECTIVES)?;
                write!(out, "{name} \"{}\"", word(u, types)?).ok();
                if *name == "MakeNamedMaterial" || *name == "MakeNamedMedium" {
                    write!(
                        out,
                        " \"string type\" \"{}\"",
                        word(u, &["diffuse", "homogeneous", "conductor"])?
                    )
                    .ok();
                }
                pbrt_params(u, &mut out)?;
            }
            5 => out.push_str(u.choose(PBRT_BARE)?),
            6 => {
                let (name, n) = *u.choose(&[
                    ("Translate", 3),
                    ("Scale", 3),
                    ("Rotate", 4),
                    ("LookAt", 9),
                    ("Transform", 16),
                    ("ConcatTransform", 16),
                ])?;
                out.push_str(name);
                let bracket = n == 16;
                if bracket {
                    out.push_str(" [");
                }
                for _ in 0..n {
                    write!(out, " {}", number(u)?).ok();
                }
                if bracket {
                    out.push_str(" ]");
                }
            }
            7 => {
                let d =
                    u.choose(&["Include", "Import", "ObjectBegin", "ObjectInstance", "CoordinateSystem"])?;
                write!(out, "{d} \"{}\"", word(u, PBRT_STRINGS)?).ok();
            }
            8 => {
                write!(
                    out,
                    "Texture \"{}\" \"{}\" \"{}\"",
                    word(u, &["t1", "t2"])?,
                    word(u, &["spectrum", "float", "rgb"])?,
                    word(u, &["imagemap", "checkerboard", "constant", "scale", "mix", "bilerp"])?
                )
                .ok();
                pbrt_params(u, &mut out)?;
            }
            _ => {
                write!(out, "MediumInterface \"{}\" \"{}\"", word(u, &["fog", ""])?, word(u, &["smoke", ""])?)
                    .unwrap_or(())
            }
        }
        out.push('\n');
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------
// NRRD

const NRRD_FIELDS: &[(&str, &[&str])] = &[
    (
        "type",
        &[
            "uchar",
            "short",
            "ushort",
            "float",
            "int",
            "double",
            "unsigned char",
            "int16",
            "block",
            "quaternion",
        ],
    ),
    ("dimension", &["1", "2", "3", "4", "0", "17"]),
    ("encoding", &["raw", "gzip", "gz", "ascii", "text", "hex", "bzip2"]),
    ("endian", &["little", "big", "middle"]),
    ("spacings", &["1 1 1", "0.5 2 nan", "-1 0 1", "1 1"]),
    (
        "space directions",
        &[
            "(1,0,0) (0,1,0) (0,0,1)",
            "none (1,0,0) (0,1,0) (0,0,1)",
            "(0,0,0) (0,0,0) (0,0,0)",
            "(1,0) (0,1)",
        ],
    ),
    ("space origin", &["(0,0,0)", "(nan,0,0)", "(1,2)"]),
    ("space", &["RAS", "left-posterior-superior", "3D-right-handed", "scanner-xyz"]),
    ("data file", &["d.raw", "LIST", "d.%03d 1 3 1", "d.%d 0 2 1 2", "d.%d 1 1000000000 1", "nowhere.raw"]),
    ("byte skip", &["-1", "0", "1", "100", "99999999999"]),
    ("line skip", &["0", "1", "3", "1000000"]),
    ("kinds", &["domain domain domain", "space space space", "RGB-color domain domain domain"]),
    ("centers", &["cell cell cell", "node node node"]),
    ("min", &["0"]),
    ("old max", &["1"]),
    ("content", &["fuzz"]),
];

fn nrrd_sizes(u: &mut Unstructured) -> Result<String> {
    let n = u.int_in_range(0..=5)?;
    let mut v = Vec::new();
    for _ in 0..n {
        v.push(word(
            u,
            &["1", "2", "3", "4", "8", "16", "0", "255", "65536", "4294967296", "18446744073709551615"],
        )?);
    }
    Ok(v.join(" "))
}

/// A NRRD file (attached or detached), with data files beside it: `(name, bytes)` each,
/// the first being the header.
pub fn nrrd_files(u: &mut Unstructured) -> Result<Vec<(String, Vec<u8>)>> {
    let mut h = String::from(*u.choose(&["NRRD0004", "NRRD0005", "NRRD0001", "NRRD0009"])?);
    h.push('\n');
    let mut detached = false;
    let mut gzip = false;
    let mut fields: Vec<(String, String)> = Vec::new();
    // The fields a volume needs, each present with high probability.
    for key in ["type", "dimension", "sizes", "encoding", "endian"] {
        if u.ratio(7, 8)? {
            let value = if key == "sizes" {
                nrrd_sizes(u)?
            } else {
                let (_, values) = NRRD_FIELDS.iter().find(|(k, _)| *k == key).copied().unwrap_or(("", &[]));
                word(u, values)?
            };
            fields.push((key.into(), value));
        }
    }
    for _ in 0..u.int_in_range(0..=5)? {
        let (key, values) = *u.choose(NRRD_FIELDS)?;
        fields.push((key.into(), word(u, values)?));
    }
    if u.ratio(1, 8)? && !fields.is_empty() {
        let i = u.choose_index(fields.len())?;
        fields.swap(0, i);
    }
    for (k, v) in &fields {
        detached |= k == "data file";
        gzip |= k == "encoding" && v.starts_with("gz");
        if u.ratio(1, 16)? {
            writeln!(h, "# a comment").ok();
        }
        if u.ratio(1, 16)? {
            writeln!(h, "key:={v}").ok();
        }
        writeln!(h, "{k}: {v}").ok();
    }
    let list = fields.iter().any(|(k, v)| k == "data file" && v == "LIST");
    if list {
        for _ in 0..u.int_in_range(0..=3)? {
            writeln!(h, "{}", word(u, &["d.raw", "d.001", "d.002", "nowhere"])?).ok();
        }
    }
    let mut data: Vec<u8> = u.arbitrary::<&[u8]>()?.to_vec();
    if gzip && u.ratio(3, 4)? {
        use std::io::Write as _;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        let _ = e.write_all(&data);
        data = e.finish().unwrap_or_default();
    }
    let mut files = Vec::new();
    if detached {
        files.push(("volume.nhdr".to_string(), h.into_bytes()));
        let mut rest = data.chunks(data.len().div_ceil(3).max(1));
        for name in ["d.raw", "d.001", "d.002"] {
            files.push((name.to_string(), rest.next().unwrap_or(&[]).to_vec()));
        }
    } else {
        if !list && !h.ends_with("\n\n") {
            h.push('\n');
        }
        let mut bytes = h.into_bytes();
        bytes.extend_from_slice(&data);
        files.push(("volume.nrrd".to_string(), bytes));
    }
    Ok(files)
}

// ---------------------------------------------------------------------------------------
// MetaImage

const MHD_FIELDS: &[(&str, &[&str])] = &[
    ("ObjectType", &["Image", "Mesh"]),
    ("NDims", &["3", "2", "1", "4", "0"]),
    ("DimSize", &["4 4 4", "2 2", "0 1 1", "65536 65536 65536", "4294967296 1 1", "1 1 1 1", "3 3 3"]),
    ("ElementType", &["MET_UCHAR", "MET_USHORT", "MET_SHORT", "MET_FLOAT", "MET_DOUBLE", "MET_COMPLEX"]),
    ("ElementSpacing", &["1 1 1", "0 0 0", "nan 1 1", "1 1"]),
    ("ElementSize", &["1 1 1", "-2 1 1"]),
    ("Offset", &["0 0 0", "1e39 0 0", "1 2"]),
    ("TransformMatrix", &["1 0 0 0 1 0 0 0 1", "0 0 0 0 0 0 0 0 0", "1 0 0 1"]),
    ("ElementByteOrderMSB", &["False", "True", "maybe"]),
    ("BinaryDataByteOrderMSB", &["False", "True"]),
    ("CompressedData", &["False", "True"]),
    ("CompressedDataSize", &["0", "10", "4294967296"]),
    ("BinaryData", &["True", "False"]),
    ("HeaderSize", &["0", "-1", "10", "1000000000"]),
    ("ElementNumberOfChannels", &["1", "3", "0"]),
];

/// A MetaImage header (`.mha` with the data attached when `ElementDataFile = LOCAL`, else
/// `.mhd` beside its data files).
pub fn mhd_files(u: &mut Unstructured) -> Result<Vec<(String, Vec<u8>)>> {
    let mut h = String::new();
    for _ in 0..u.int_in_range(0..=8)? {
        let (key, values) = *u.choose(MHD_FIELDS)?;
        let sep = if u.ratio(15, 16)? { " = " } else { ":" };
        writeln!(h, "{key}{sep}{}", word(u, values)?).ok();
    }
    let compressed = h.contains("CompressedData = True");
    let df = word(u, &["LOCAL", "d.raw", "LIST", "d.%03d 1 3 1", "d.%d 1 1000000000000 1", "nowhere.raw"])?;
    if u.ratio(15, 16)? {
        writeln!(h, "ElementDataFile = {df}").ok();
    }
    if df == "LIST" {
        for _ in 0..u.int_in_range(0..=3)? {
            writeln!(h, "{}", word(u, &["d.raw", "d.001", "d.002", "nowhere"])?).ok();
        }
    }
    let mut data: Vec<u8> = u.arbitrary::<&[u8]>()?.to_vec();
    if compressed && u.ratio(3, 4)? {
        use std::io::Write as _;
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        let _ = e.write_all(&data);
        data = e.finish().unwrap_or_default();
    }
    Ok(if df == "LOCAL" {
        let mut bytes = h.into_bytes();
        bytes.extend_from_slice(&data);
        vec![("volume.mha".to_string(), bytes)]
    } else {
        let mut files = vec![("volume.mhd".to_string(), h.into_bytes())];
        let mut rest = data.chunks(data.len().div_ceil(3).max(1));
        for name in ["d.raw", "d.001", "d.002"] {
            files.push((name.to_string(), rest.next().unwrap_or(&[]).to_vec()));
        }
        files
    })
}

// ---------------------------------------------------------------------------------------
// DICOM

const SYNTAXES: &[&str] = &[
    "1.2.840.10008.1.2",
    "1.2.840.10008.1.2.1",
    "1.2.840.10008.1.2.2",
    "1.2.840.10008.1.2.1.99",
    "1.2.840.10008.1.2.4.70",
    "1.2.840.10008.1.2.5",
    "9.9",
];

/// (group, element, VR) of the elements the reader looks at, and some it skips.
const ELEMENTS: &[(u16, u16, &[u8; 2])] = &[
    (0x0028, 0x0010, b"US"),
    (0x0028, 0x0011, b"US"),
    (0x0028, 0x0002, b"US"),
    (0x0028, 0x0008, b"IS"),
    (0x0028, 0x0100, b"US"),
    (0x0028, 0x0101, b"US"),
    (0x0028, 0x0103, b"US"),
    (0x0028, 0x1053, b"DS"),
    (0x0028, 0x1052, b"DS"),
    (0x0028, 0x0030, b"DS"),
    (0x0020, 0x0032, b"DS"),
    (0x0020, 0x0037, b"DS"),
    (0x0018, 0x0050, b"DS"),
    (0x0020, 0x0013, b"IS"),
    (0x0020, 0x000E, b"UI"),
    (0x0008, 0x0060, b"CS"),
    (0x0010, 0x0010, b"PN"),
    (0x0008, 0x1140, b"SQ"),
    (0x7FE0, 0x0010, b"OW"),
    (0x0009, 0x0010, b"UN"),
];

const US_VALUES: &[u16] = &[0, 1, 2, 3, 4, 8, 12, 16, 32, 64, 255, 256, 512, 4096, 65535];
const TEXT_VALUES: &[&str] = &[
    "1",
    "0",
    "-1",
    "1\\1",
    "0.5\\0.5",
    "0\\0\\0",
    "0\\0\\1",
    "1\\0\\0\\0\\1\\0",
    "nan",
    "1e999",
    "",
    "abc",
    "2",
];

fn le16(out: &mut Vec<u8>, v: u16, big: bool) {
    out.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
}

fn le32(out: &mut Vec<u8>, v: u32, big: bool) {
    out.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
}

fn element(
    out: &mut Vec<u8>,
    tag: (u16, u16),
    vr: &[u8; 2],
    value: &[u8],
    explicit: bool,
    big: bool,
    len: u32,
) {
    le16(out, tag.0, big);
    le16(out, tag.1, big);
    if explicit {
        out.extend_from_slice(vr);
        if matches!(vr, b"OB" | b"OW" | b"SQ" | b"UN" | b"UT" | b"OF") {
            out.extend_from_slice(&[0, 0]);
            le32(out, len, big);
        } else {
            le16(out, len as u16, big);
        }
    } else {
        le32(out, len, big);
    }
    out.extend_from_slice(value);
}

/// One DICOM file: preamble, `DICM`, the meta group and a list of elements.
pub fn dicom_file(u: &mut Unstructured) -> Result<Vec<u8>> {
    let mut out = vec![0u8; 128];
    out.extend_from_slice(if u.ratio(31, 32)? { b"DICM" } else { b"DICX" });
    let syntax = word(u, SYNTAXES)?;
    let mut uid = syntax.clone().into_bytes();
    if uid.len() % 2 == 1 {
        uid.push(0);
    }
    element(&mut out, (0x0002, 0x0010), b"UI", &uid, true, false, uid.len() as u32);
    let explicit = syntax != "1.2.840.10008.1.2";
    let big = syntax == "1.2.840.10008.1.2.2";
    for _ in 0..u.int_in_range(0..=14)? {
        let &(g, e, vr) = u.choose(ELEMENTS)?;
        let mut value: Vec<u8> = match vr {
            b"US" => {
                let v = if u.ratio(7, 8)? { *u.choose(US_VALUES)? } else { u.arbitrary()? };
                if big { v.to_be_bytes().to_vec() } else { v.to_le_bytes().to_vec() }
            }
            b"OW" | b"UN" | b"SQ" => {
                let n = u.int_in_range(0..=4096usize)?;
                u.bytes(n.min(u.len()))?.to_vec()
            }
            _ => word(u, TEXT_VALUES)?.into_bytes(),
        };
        if vr != b"OW" && value.len() % 2 == 1 {
            value.push(b' ');
        }
        let len = match u.int_in_range(0..=15)? {
            0 => 0xFFFF_FFFF,
            1 => u.arbitrary()?,
            _ => value.len() as u32,
        };
        element(&mut out, (g, e), vr, &value, explicit, big, len);
        if len == 0xFFFF_FFFF && u.arbitrary()? {
            // An item and a sequence delimiter, as an undefined-length sequence has.
            element(&mut out, (0xFFFE, 0xE000), b"  ", &[], false, big, 0xFFFF_FFFF);
            element(&mut out, (0xFFFE, 0xE00D), b"  ", &[], false, big, 0);
            element(&mut out, (0xFFFE, 0xE0DD), b"  ", &[], false, big, 0);
        }
    }
    Ok(out)
}
