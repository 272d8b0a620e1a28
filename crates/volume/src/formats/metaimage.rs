//! MetaImage (ITK/VTK): `.mhd` (header naming a data file) and `.mha` (data attached).
//!
//! Supported keys: `NDims` (2 or 3), `DimSize`, `ElementType` (`MET_UCHAR`, `MET_USHORT`,
//! `MET_SHORT`, `MET_FLOAT`), `ElementSpacing` (else `ElementSize`), `Offset` (or
//! `Position`, `Origin`), `TransformMatrix` (or `Rotation`, `Orientation`: nine numbers, the
//! direction of each axis in turn), `ElementByteOrderMSB` / `BinaryDataByteOrderMSB`,
//! `BinaryData` (`False` means text samples), `CompressedData` (zlib, as in `.zraw` files)
//! with `CompressedDataSize`, `HeaderSize` (bytes to skip in each data file, -1 for "at the
//! end"), `ElementNumberOfChannels` (must be 1) and `ElementDataFile`, which ends the header:
//! `LOCAL` (the data follows), a file name, `LIST` followed by file names, or a printf-style
//! pattern `name%03d.raw min max step`. Other keys are ignored.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Vec3};

use crate::data::{self, DataSpec, Encoding, Layout, Piece, Skip, clip};
use crate::error::{At, MetaImageError};
use crate::formats::{HeaderLines, beside, expand_pattern, numbers};
use crate::sample::{Endian, ScalarType};
use crate::volume::AnyVolume;

fn met_type(name: &str) -> Result<ScalarType, String> {
    Ok(match name.trim().to_ascii_uppercase().as_str() {
        "MET_UCHAR" => ScalarType::U8,
        "MET_USHORT" => ScalarType::U16,
        "MET_SHORT" => ScalarType::I16,
        "MET_FLOAT" => ScalarType::F32,
        "MET_CHAR" | "MET_INT" | "MET_UINT" | "MET_LONG" | "MET_ULONG" | "MET_LONG_LONG"
        | "MET_ULONG_LONG" | "MET_DOUBLE" => {
            return Err(format!(
                "ElementType {name} is not supported (supported: MET_UCHAR, MET_USHORT, MET_SHORT, MET_FLOAT)"
            ));
        }
        _ => return Err(format!("ElementType '{}' is not a MetaImage scalar type", clip(name))),
    })
}

fn parse_bool(v: &str) -> Option<bool> {
    match v.trim().to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" => Some(true),
        "false" | "0" | "no" => Some(false),
        _ => None,
    }
}

/// Reads a `.mhd` or `.mha` file.
pub fn read_metaimage(path: &Path) -> Result<AnyVolume, MetaImageError> {
    let mut lines = HeaderLines::open(path).map_err(|e| MetaImageError::io(path, e))?;
    let mut fields: HashMap<String, (usize, String)> = HashMap::new();
    let mut data_file: Option<(usize, String)> = None;
    loop {
        let line = match lines.next_line() {
            Ok(Some(l)) => l,
            Ok(None) => break,
            Err(e) => {
                if lines.line == 0 {
                    return Err(MetaImageError::not_format(path, "the first line is not 'Key = Value' text"));
                }
                return Err(MetaImageError::header(path, lines.line + 1, e.describe()));
            }
        };
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            if fields.is_empty() {
                return Err(MetaImageError::not_format(
                    path,
                    format!("first line is '{}' (expected 'Key = Value')", clip(&line)),
                ));
            }
            return Err(MetaImageError::header(
                path,
                lines.line,
                format!("expected 'Key = Value', found '{}'", clip(&line)),
            ));
        };
        let key = key.trim().to_ascii_lowercase();
        let value = value.trim().to_owned();
        if key == "elementdatafile" {
            data_file = Some((lines.line, value));
            break;
        }
        fields.insert(key, (lines.line, value));
    }
    if fields.is_empty() && data_file.is_none() {
        return Err(MetaImageError::not_format(path, "no 'Key = Value' lines"));
    }
    let header_len = lines.consumed;
    let get = |k: &str| fields.get(k).map(|(l, v)| (*l, v.as_str()));
    let need =
        |k: &'static str, name: &'static str| get(k).ok_or_else(|| MetaImageError::missing(path, name));

    if let Some((l, v)) = get("objecttype") {
        if !v.eq_ignore_ascii_case("image") {
            return Err(MetaImageError::header(path, l, format!("ObjectType '{}' is not Image", clip(v))));
        }
    }
    let (l, v) = need("ndims", "NDims")?;
    let ndims: usize = v
        .parse()
        .ok()
        .filter(|n| (2..=3).contains(n))
        .ok_or_else(|| MetaImageError::header(path, l, format!("NDims '{}' is not 2 or 3", clip(v))))?;
    let (l, v) = need("dimsize", "DimSize")?;
    let sizes: Vec<u64> = numbers(v).filter(|s: &Vec<u64>| s.len() == ndims).ok_or_else(|| {
        MetaImageError::header(path, l, format!("DimSize '{}' is not {ndims} whole numbers", clip(v)))
    })?;
    let mut dims = [1u64; 3];
    dims[..ndims].copy_from_slice(&sizes);
    let (l, v) = need("elementtype", "ElementType")?;
    let scalar = met_type(v).map_err(|m| MetaImageError::header(path, l, m))?;
    if let Some((l, v)) = get("elementnumberofchannels") {
        if v.trim() != "1" {
            return Err(MetaImageError::header(
                path,
                l,
                format!("ElementNumberOfChannels {}: only scalar images are supported", clip(v)),
            ));
        }
    }

    let flag = |k: &str, name: &str| -> Result<Option<bool>, MetaImageError> {
        match get(k) {
            None => Ok(None),
            Some((l, v)) => parse_bool(v).map(Some).ok_or_else(|| {
                MetaImageError::header(path, l, format!("{name} '{}' is not True or False", clip(v)))
            }),
        }
    };
    let msb = match flag("elementbyteordermsb", "ElementByteOrderMSB")? {
        Some(b) => Some(b),
        None => flag("binarydatabyteordermsb", "BinaryDataByteOrderMSB")?,
    };
    let endian = if msb == Some(true) { Endian::Big } else { Endian::Little };
    let compressed = flag("compresseddata", "CompressedData")?.unwrap_or(false);
    let binary = flag("binarydata", "BinaryData")?.unwrap_or(true);
    let encoding = match (binary, compressed) {
        (true, false) => Encoding::Raw,
        (true, true) => Encoding::Zlib,
        (false, false) => Encoding::Ascii,
        (false, true) => return Err(MetaImageError::unsupported(path, "compressed text data")),
    };
    let byte_skip = match get("headersize") {
        None => Skip::Bytes(0),
        Some((l, v)) => match v.parse::<i64>() {
            Ok(-1) => Skip::FromEnd,
            Ok(b) if b >= 0 => Skip::Bytes(b as u64),
            _ => {
                return Err(MetaImageError::header(
                    path,
                    l,
                    format!("HeaderSize '{}' is not -1 or more", clip(v)),
                ));
            }
        },
    };

    let vec3 = |keys: &[&str], default: Vec3| -> Result<Vec3, MetaImageError> {
        for k in keys {
            if let Some((l, v)) = get(k) {
                let n: Vec<f64> = numbers(v)
                    .filter(|n: &Vec<f64>| n.len() == ndims && n.iter().all(|c| c.is_finite()))
                    .ok_or_else(|| {
                        MetaImageError::header(path, l, format!("'{}' is not {ndims} numbers", clip(v)))
                    })?;
                let mut out = default;
                for (i, c) in n.iter().enumerate() {
                    out[i] = *c as f32;
                }
                return Ok(out);
            }
        }
        Ok(default)
    };
    let mut spacing = vec3(&["elementspacing", "elementsize"], Vec3::ONE)?.abs();
    for i in 0..3 {
        if spacing[i] == 0.0 {
            spacing[i] = 1.0;
        }
    }
    let origin = vec3(&["offset", "position", "origin"], Vec3::ZERO)?;
    let mut direction = Mat3::IDENTITY;
    for k in ["transformmatrix", "rotation", "orientation"] {
        if let Some((l, v)) = get(k) {
            let m: Vec<f32> = numbers(v)
                .filter(|m: &Vec<f32>| m.len() == ndims * ndims && m.iter().all(|c| c.is_finite()))
                .ok_or_else(|| {
                    MetaImageError::header(
                        path,
                        l,
                        format!("TransformMatrix '{}' is not {} numbers", clip(v), ndims * ndims),
                    )
                })?;
            let mut cols = [Vec3::X, Vec3::Y, Vec3::Z];
            for (a, col) in cols.iter_mut().enumerate().take(ndims) {
                let mut c = Vec3::ZERO;
                for r in 0..ndims {
                    c[r] = m[a * ndims + r];
                }
                *col = c
                    .try_normalize()
                    .ok_or_else(|| MetaImageError::header(path, l, "TransformMatrix has a zero axis"))?;
            }
            if ndims == 2 {
                cols[2] = cols[0].cross(cols[1]).try_normalize().unwrap_or(Vec3::Z);
            }
            direction = Mat3::from_cols(cols[0], cols[1], cols[2]);
            break;
        }
    }

    let dims = data::check_dims(&At::file(path), dims)?;
    let layout = Layout { dims, scalar, endian };

    let Some((l, df)) = data_file else { return Err(MetaImageError::missing(path, "ElementDataFile")) };
    let words: Vec<&str> = df.split_ascii_whitespace().collect();
    let files: Vec<PathBuf> = if df.eq_ignore_ascii_case("local") {
        Vec::new()
    } else if words.first().is_some_and(|w| w.eq_ignore_ascii_case("list")) {
        let mut names = Vec::new();
        loop {
            match lines.next_line() {
                Ok(Some(n)) if n.trim().is_empty() => continue,
                Ok(Some(n)) => names.push(beside(path, n.trim())),
                Ok(None) => break,
                Err(e) => return Err(MetaImageError::header(path, lines.line + 1, e.describe())),
            }
        }
        if names.is_empty() {
            return Err(MetaImageError::header(path, l, "ElementDataFile LIST is followed by no file names"));
        }
        names
    } else if df.contains('%') && (4..=5).contains(&words.len()) {
        let nums: Option<Vec<i64>> = words[1..4].iter().map(|w| w.parse().ok()).collect();
        let Some(nums) = nums else {
            return Err(MetaImageError::header(
                path,
                l,
                format!("ElementDataFile pattern '{}' needs min max step", clip(&df)),
            ));
        };
        expand_pattern(words[0], nums[0], nums[1], nums[2], dims[2])
            .map_err(|m| MetaImageError::header(path, l, m))?
            .iter()
            .map(|n| beside(path, n))
            .collect()
    } else if df.is_empty() {
        return Err(MetaImageError::header(path, l, "ElementDataFile is empty"));
    } else {
        vec![beside(path, &df)]
    };

    let pieces = if files.is_empty() {
        vec![Piece { byte_skip, ..Piece::whole(path, header_len) }]
    } else {
        files.into_iter().map(|f| Piece { byte_skip, ..Piece::whole(&f, 0) }).collect()
    };
    let mut vol = data::load(&DataSpec { layout, encoding, pieces, header: path.to_path_buf() })?;
    vol.set_geometry(spacing, origin, direction);
    Ok(vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_and_flags() {
        assert_eq!(met_type("MET_SHORT"), Ok(ScalarType::I16));
        assert!(met_type("MET_DOUBLE").unwrap_err().contains("not supported"));
        assert!(met_type("MET_COMPLEX").unwrap_err().contains("not a MetaImage"));
        assert_eq!(parse_bool("True"), Some(true));
        assert_eq!(parse_bool("FALSE"), Some(false));
        assert_eq!(parse_bool("maybe"), None);
    }
}
