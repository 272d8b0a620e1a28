//! NRRD: `.nrrd` (header and data in one file) and `.nhdr` (detached header naming its
//! data files).
//!
//! Supported: format versions NRRD0001 to NRRD0005; 2-D and 3-D scalar arrays (leading axes
//! of size 1 are dropped, so a 4-D `1 X Y Z` array is a volume); types `uchar`/`uint8`,
//! `short`/`int16`, `ushort`/`uint16` and `float` with all their NRRD spellings; encodings
//! `raw`, `gzip` (`gz`) and `ascii` (`text`, `txt`); `endian`; `spacings` or `space
//! directions` (spacing = vector length, direction = unit vector) and `space origin`;
//! `byte skip` (including -1, "the data ends where the file does") and `line skip`; `data
//! file` as one name, as `LIST` followed by one name per line, or as a printf-style pattern
//! `name.%03d min max step`, each file holding an equal share of the samples. Key/value
//! pairs (`key:=value`) and comments are skipped, as are fields that do not change how
//! the samples are read (`kinds`, `labels`, `units`...).
//!
//! Not supported (a clear error): `bzip2` and `hex` encodings, `block` and 8-, 32- and 64-bit
//! integer and `double` types, and arrays with more than three axes of size above 1.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Vec3};

use crate::data::{self, DataSpec, Encoding, Layout, Piece, Skip, clip};
use crate::error::{At, NrrdError};
use crate::formats::{HeaderLines, beside, expand_pattern};
use crate::sample::{Endian, ScalarType};
use crate::volume::AnyVolume;

/// The sample type of a NRRD `type:` value, `Err` with a message when it is not one we read.
fn nrrd_type(name: &str) -> Result<ScalarType, String> {
    let t = name.trim().to_ascii_lowercase();
    Ok(match t.as_str() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => ScalarType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => ScalarType::I16,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => ScalarType::U16,
        "float" => ScalarType::F32,
        "signed char"
        | "int8"
        | "int8_t"
        | "int"
        | "signed int"
        | "int32"
        | "int32_t"
        | "uint"
        | "unsigned int"
        | "uint32"
        | "uint32_t"
        | "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t"
        | "ulonglong"
        | "unsigned long long"
        | "unsigned long long int"
        | "uint64"
        | "uint64_t"
        | "double"
        | "block" => {
            return Err(format!(
                "type '{name}' is not supported (supported: uchar/uint8, short/int16, ushort/uint16, float)"
            ));
        }
        _ => return Err(format!("type '{}' is not a NRRD type", clip(name))),
    })
}

/// Parses `(x,y,z)` into its numbers.
fn parse_vector(s: &str) -> Option<Vec<f64>> {
    let inner = s.trim().strip_prefix('(')?.strip_suffix(')')?;
    inner.split(',').map(|t| t.trim().parse().ok()).collect()
}

/// Parses a `space directions` value: one `(x,y,z)` vector or `none` per axis.
fn parse_directions(s: &str) -> Option<Vec<Option<Vec<f64>>>> {
    let mut out = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
        } else if rest.starts_with('(') {
            let end = rest.find(')')?;
            out.push(Some(parse_vector(&rest[..=end])?));
            rest = rest[end + 1..].trim_start();
        } else {
            return None;
        }
    }
    Some(out)
}

/// Reads a `.nrrd` or `.nhdr` file.
pub fn read_nrrd(path: &Path) -> Result<AnyVolume, NrrdError> {
    let mut lines = HeaderLines::open(path).map_err(|e| NrrdError::io(path, e))?;
    let line_err = |lines: &HeaderLines, e: crate::formats::LineError| {
        NrrdError::header(path, lines.line + 1, e.describe())
    };
    let first = match lines.next_line() {
        Ok(Some(l)) => l,
        Ok(None) => return Err(NrrdError::not_format(path, "the file is empty")),
        Err(_) => return Err(NrrdError::not_format(path, "the first line is not a NRRD magic")),
    };
    let version_ok = first.len() == 8
        && first.starts_with("NRRD000")
        && first.as_bytes()[7].is_ascii_digit()
        && (b'1'..=b'5').contains(&first.as_bytes()[7]);
    if !version_ok {
        return Err(NrrdError::not_format(
            path,
            format!("first line is '{}' (expected NRRD0001 to NRRD0005)", clip(&first)),
        ));
    }

    // Fields (lower case) with the line they were on.
    let mut fields: HashMap<String, (usize, String)> = HashMap::new();
    let mut list: Option<Vec<String>> = None;
    let mut blank_line = false;
    loop {
        let line = match lines.next_line() {
            Ok(Some(l)) => l,
            Ok(None) => break,
            Err(e) => return Err(line_err(&lines, e)),
        };
        if let Some(names) = list.as_mut() {
            if line.trim().is_empty() {
                blank_line = true;
                break;
            }
            names.push(line.trim().to_owned());
            continue;
        }
        if line.is_empty() {
            blank_line = true;
            break;
        }
        if line.starts_with('#') {
            continue;
        }
        if line.contains(":=") && line.find(":=") < line.find(": ").or(Some(usize::MAX)) {
            continue; // key/value pair
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(NrrdError::header(
                path,
                lines.line,
                format!("expected 'field: value', found '{}'", clip(&line)),
            ));
        };
        let key = key.trim().to_ascii_lowercase();
        let value = value.trim().to_owned();
        let key = match key.as_str() {
            "datafile" => "data file".to_owned(),
            "byteskip" => "byte skip".to_owned(),
            "lineskip" => "line skip".to_owned(),
            "centerings" => "centers".to_owned(),
            _ => key,
        };
        if key == "data file" {
            let first_word = value.split_ascii_whitespace().next().unwrap_or("");
            if first_word == "LIST" {
                list = Some(Vec::new());
            }
        }
        if fields.insert(key.clone(), (lines.line, value)).is_some() {
            return Err(NrrdError::header(path, lines.line, format!("field '{key}' given twice")));
        }
    }
    let header_len = lines.consumed;

    let get = |k: &'static str| fields.get(k).map(|(l, v)| (*l, v.as_str()));
    let need = |k: &'static str| get(k).ok_or_else(|| NrrdError::missing(path, k));

    let (l, v) = need("dimension")?;
    let dimension: usize = v.parse().ok().filter(|d| (1..=16).contains(d)).ok_or_else(|| {
        NrrdError::header(path, l, format!("dimension '{}' is not a number from 1 to 16", clip(v)))
    })?;
    let (l, v) = need("sizes")?;
    let sizes: Vec<u64> =
        crate::formats::numbers(v).filter(|s: &Vec<u64>| s.len() == dimension).ok_or_else(|| {
            NrrdError::header(path, l, format!("sizes '{}' are not {dimension} whole numbers", clip(v)))
        })?;
    // Drop leading axes of size 1 until at most three remain.
    let mut first_axis = 0;
    while dimension - first_axis > 3 && sizes[first_axis] == 1 {
        first_axis += 1;
    }
    if dimension - first_axis > 3 {
        return Err(NrrdError::unsupported(
            path,
            format!("a {dimension}-D array of sizes {} (only scalar volumes of up to three axes)", v),
        ));
    }
    let axes: Vec<usize> = (first_axis..dimension).collect();
    let mut dims = [1u64; 3];
    for (slot, &a) in dims.iter_mut().zip(&axes) {
        *slot = sizes[a];
    }

    let (l, v) = need("type")?;
    let scalar = nrrd_type(v).map_err(|m| NrrdError::header(path, l, m))?;
    let (l, v) = need("encoding")?;
    let encoding = match v.to_ascii_lowercase().as_str() {
        "raw" => Encoding::Raw,
        "gzip" | "gz" => Encoding::Gzip,
        "ascii" | "text" | "txt" => Encoding::Ascii,
        "bzip2" | "bz2" | "hex" => {
            return Err(NrrdError::unsupported(
                path,
                format!("encoding '{v}' (supported: raw, gzip, ascii)"),
            ));
        }
        _ => {
            return Err(NrrdError::header(path, l, format!("encoding '{}' is not a NRRD encoding", clip(v))));
        }
    };
    let endian = match get("endian") {
        Some((_, v)) if v.eq_ignore_ascii_case("little") => Endian::Little,
        Some((_, v)) if v.eq_ignore_ascii_case("big") => Endian::Big,
        Some((l, v)) => {
            return Err(NrrdError::header(
                path,
                l,
                format!("endian '{}' is neither little nor big", clip(v)),
            ));
        }
        None if scalar.size() > 1 && encoding != Encoding::Ascii => {
            return Err(NrrdError::missing(path, "endian"));
        }
        None => Endian::NATIVE,
    };

    let byte_skip = match get("byte skip") {
        None => Skip::Bytes(0),
        Some((l, v)) => match v.parse::<i64>() {
            Ok(-1) => Skip::FromEnd,
            Ok(b) if b >= 0 => Skip::Bytes(b as u64),
            _ => {
                return Err(NrrdError::header(path, l, format!("byte skip '{}' is not -1 or more", clip(v))));
            }
        },
    };
    let line_skip = match get("line skip") {
        None => 0,
        Some((l, v)) => v.parse::<usize>().ok().filter(|&n| n <= 1 << 20).ok_or_else(|| {
            NrrdError::header(path, l, format!("line skip '{}' is not a whole number", clip(v)))
        })?,
    };

    // Geometry.
    let mut spacing = Vec3::ONE;
    let mut direction = Mat3::IDENTITY;
    if let Some((l, v)) = get("space directions") {
        let dirs = parse_directions(v).filter(|d| d.len() == dimension).ok_or_else(|| {
            NrrdError::header(
                path,
                l,
                format!("space directions '{}' are not {dimension} vectors or 'none'", clip(v)),
            )
        })?;
        let mut cols = [Vec3::X, Vec3::Y, Vec3::Z];
        let mut all = true;
        for (i, &a) in axes.iter().enumerate() {
            match &dirs[a] {
                Some(d) if (2..=3).contains(&d.len()) && d.iter().all(|c| c.is_finite()) => {
                    let vec = Vec3::new(d[0] as f32, d[1] as f32, d.get(2).copied().unwrap_or(0.0) as f32);
                    let len = vec.length();
                    if len <= 0.0 || !len.is_finite() {
                        return Err(NrrdError::header(
                            path,
                            l,
                            format!("space direction of axis {a} has length 0"),
                        ));
                    }
                    spacing[i] = len;
                    cols[i] = vec / len;
                }
                Some(_) => {
                    return Err(NrrdError::header(
                        path,
                        l,
                        format!("space direction of axis {a} is not a finite 2- or 3-vector"),
                    ));
                }
                None => all = false,
            }
        }
        if axes.len() == 2 {
            cols[2] = cols[0].cross(cols[1]).try_normalize().unwrap_or(Vec3::Z);
        }
        if all {
            direction = Mat3::from_cols(cols[0], cols[1], cols[2]);
        }
    } else if let Some((l, v)) = get("spacings") {
        let sp: Vec<f64> =
            crate::formats::numbers(v).filter(|s: &Vec<f64>| s.len() == dimension).ok_or_else(|| {
                NrrdError::header(path, l, format!("spacings '{}' are not {dimension} numbers", clip(v)))
            })?;
        for (i, &a) in axes.iter().enumerate() {
            let s = sp[a].abs() as f32;
            spacing[i] = if s.is_finite() && s > 0.0 { s } else { 1.0 };
        }
    }
    let origin = match get("space origin") {
        None => Vec3::ZERO,
        Some((l, v)) => {
            let o = parse_vector(v)
                .filter(|o| (2..=3).contains(&o.len()) && o.iter().all(|c| c.is_finite()))
                .ok_or_else(|| {
                    NrrdError::header(
                        path,
                        l,
                        format!("space origin '{}' is not a vector like (x,y,z)", clip(v)),
                    )
                })?;
            Vec3::new(o[0] as f32, o[1] as f32, o.get(2).copied().unwrap_or(0.0) as f32)
        }
    };

    let dims = data::check_dims(&At::file(path), dims)?;
    let layout = Layout { dims, scalar, endian };

    // Where the samples are.
    let is_nhdr = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("nhdr"));
    let files: Vec<PathBuf> = match get("data file") {
        None if is_nhdr => return Err(NrrdError::missing(path, "data file")),
        None => {
            if !blank_line {
                return Err(NrrdError::invalid(
                    path,
                    "the header is not ended by a blank line, so there is no attached data",
                ));
            }
            Vec::new()
        }
        Some((l, v)) => {
            let words: Vec<&str> = v.split_ascii_whitespace().collect();
            let slowest = dims[2].max(1);
            if words.first() == Some(&"LIST") {
                let names = list.unwrap_or_default();
                if names.is_empty() {
                    return Err(NrrdError::header(path, l, "data file LIST is followed by no file names"));
                }
                names.iter().map(|n| beside(path, n)).collect()
            } else if v.contains('%') && (4..=5).contains(&words.len()) {
                let nums: Option<Vec<i64>> = words[1..4].iter().map(|w| w.parse().ok()).collect();
                let Some(nums) = nums else {
                    return Err(NrrdError::header(
                        path,
                        l,
                        format!("data file pattern '{}' needs integer min max step", clip(v)),
                    ));
                };
                let names = expand_pattern(words[0], nums[0], nums[1], nums[2], slowest)
                    .map_err(|m| NrrdError::header(path, l, m))?;
                names.iter().map(|n| beside(path, n)).collect()
            } else {
                vec![beside(path, v)]
            }
        }
    };
    let pieces: Vec<Piece> = if files.is_empty() {
        vec![Piece { line_skip, byte_skip, ..Piece::whole(path, header_len) }]
    } else {
        if layout.count() % files.len() != 0 {
            return Err(NrrdError::invalid(
                path,
                format!("{} data files cannot each hold an equal share of {layout}", files.len()),
            ));
        }
        files.into_iter().map(|f| Piece { line_skip, byte_skip, ..Piece::whole(&f, 0) }).collect()
    };

    let mut vol = data::load(&DataSpec { layout, encoding, pieces, header: path.to_path_buf() })?;
    vol.set_geometry(spacing, origin, direction);
    Ok(vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names() {
        assert_eq!(nrrd_type("unsigned char"), Ok(ScalarType::U8));
        assert_eq!(nrrd_type("short"), Ok(ScalarType::I16));
        assert_eq!(nrrd_type("uint16_t"), Ok(ScalarType::U16));
        assert_eq!(nrrd_type("float"), Ok(ScalarType::F32));
        assert!(nrrd_type("double").unwrap_err().contains("not supported"));
        assert!(nrrd_type("quaternion").unwrap_err().contains("not a NRRD type"));
    }

    #[test]
    fn directions() {
        let d = parse_directions("(1,0,0) none (0, 2.5,0)").unwrap();
        assert_eq!(d, vec![Some(vec![1.0, 0.0, 0.0]), None, Some(vec![0.0, 2.5, 0.0])]);
        assert!(parse_directions("(1,0,0) x").is_none());
    }
}
