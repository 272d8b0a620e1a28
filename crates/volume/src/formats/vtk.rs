//! VTK legacy files (`.vtk`) holding `DATASET STRUCTURED_POINTS` with one scalar point array.
//!
//! Both `ASCII` and `BINARY` (big-endian, as VTK writes) are read. Keywords: `DIMENSIONS`,
//! `SPACING` (or the version-1 `ASPECT_RATIO`), `ORIGIN`, `POINT_DATA`, then `SCALARS name
//! type [1]` with an optional `LOOKUP_TABLE` line, after which the samples follow. Types:
//! `unsigned_char`, `short`, `unsigned_short` and `float`. Anything after the samples (more
//! arrays, a trailing newline) is ignored.

use std::path::Path;

use glam::{Mat3, Vec3};

use crate::data::{self, Encoding, Layout, Piece, clip};
use crate::error::{At, VtkError};
use crate::formats::{HeaderLines, n_numbers};
use crate::sample::{Endian, ScalarType};
use crate::volume::AnyVolume;

fn vtk_type(name: &str) -> Result<ScalarType, String> {
    Ok(match name.to_ascii_lowercase().as_str() {
        "unsigned_char" => ScalarType::U8,
        "short" => ScalarType::I16,
        "unsigned_short" => ScalarType::U16,
        "float" => ScalarType::F32,
        "bit" | "char" | "signed_char" | "int" | "unsigned_int" | "long" | "unsigned_long" | "double"
        | "vtkidtype" | "vtktypeint64" | "vtktypeuint64" => {
            return Err(format!(
                "scalar type '{name}' is not supported (supported: unsigned_char, short, unsigned_short, float)"
            ));
        }
        _ => return Err(format!("'{}' is not a VTK scalar type", clip(name))),
    })
}

/// Reads a VTK legacy structured-points file.
pub fn read_vtk(path: &Path) -> Result<AnyVolume, VtkError> {
    let mut lines = HeaderLines::open(path).map_err(|e| VtkError::io(path, e))?;
    let next = |lines: &mut HeaderLines| -> Result<Option<String>, VtkError> {
        lines.next_line().map_err(|e| VtkError::header(path, lines.line + 1, e.describe()))
    };
    let first = match lines.next_line() {
        Ok(Some(l)) => l,
        Ok(None) => return Err(VtkError::not_format(path, "the file is empty")),
        Err(_) => {
            return Err(VtkError::not_format(path, "the first line is not '# vtk DataFile Version x.x'"));
        }
    };
    if !first.trim_start().starts_with('#') || !first.to_ascii_lowercase().contains("vtk datafile") {
        return Err(VtkError::not_format(
            path,
            format!("first line is '{}' (expected '# vtk DataFile Version x.x')", clip(&first)),
        ));
    }
    if next(&mut lines)?.is_none() {
        return Err(VtkError::header(path, 2, "the file ends before the title line"));
    }
    let binary = loop {
        match next(&mut lines)?.map(|l| l.trim().to_ascii_uppercase()) {
            Some(l) if l.is_empty() => continue,
            Some(l) if l == "BINARY" => break true,
            Some(l) if l == "ASCII" => break false,
            Some(l) => {
                return Err(VtkError::header(
                    path,
                    lines.line,
                    format!("expected ASCII or BINARY, found '{}'", clip(&l)),
                ));
            }
            None => {
                return Err(VtkError::header(path, lines.line + 1, "the file ends before ASCII or BINARY"));
            }
        }
    };

    let mut dataset = false;
    let mut dims: Option<[u64; 3]> = None;
    let mut spacing = Vec3::ONE;
    let mut origin = Vec3::ZERO;
    let mut point_data: Option<u64> = None;
    let scalar: ScalarType;
    let header_end;
    loop {
        let Some(line) = next(&mut lines)? else {
            return Err(VtkError::invalid(path, "the file ends before any SCALARS point data"));
        };
        let l = lines.line;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        let Some(key) = words.first().map(|w| w.to_ascii_uppercase()) else { continue };
        let rest = line.trim_start()[words[0].len()..].trim();
        let vec3 = |what: &str| -> Result<Vec3, VtkError> {
            n_numbers::<f32>(rest, 3)
                .filter(|v| v.iter().all(|c| c.is_finite()))
                .map(|v| Vec3::new(v[0], v[1], v[2]))
                .ok_or_else(|| {
                    VtkError::header(path, l, format!("{what} '{}' is not three numbers", clip(rest)))
                })
        };
        match key.as_str() {
            "DATASET" => {
                let kind = words.get(1).copied().unwrap_or("");
                if !kind.eq_ignore_ascii_case("STRUCTURED_POINTS") {
                    return Err(VtkError::unsupported(
                        path,
                        format!("DATASET {} (only STRUCTURED_POINTS)", clip(kind)),
                    ));
                }
                dataset = true;
            }
            "DIMENSIONS" => {
                dims = Some(n_numbers::<u64>(rest, 3).map(|v| [v[0], v[1], v[2]]).ok_or_else(|| {
                    VtkError::header(
                        path,
                        l,
                        format!("DIMENSIONS '{}' are not three whole numbers", clip(rest)),
                    )
                })?);
            }
            "SPACING" | "ASPECT_RATIO" => {
                spacing = vec3(&key)?.abs();
                for i in 0..3 {
                    if spacing[i] == 0.0 {
                        spacing[i] = 1.0;
                    }
                }
            }
            "ORIGIN" => origin = vec3("ORIGIN")?,
            "POINT_DATA" => {
                point_data = Some(rest.parse().map_err(|_| {
                    VtkError::header(path, l, format!("POINT_DATA '{}' is not a whole number", clip(rest)))
                })?);
            }
            "CELL_DATA" => return Err(VtkError::unsupported(path, "CELL_DATA before any point SCALARS")),
            "FIELD" | "COLOR_SCALARS" | "VECTORS" | "NORMALS" | "TENSORS" | "TEXTURE_COORDINATES" => {
                return Err(VtkError::unsupported(path, format!("{key} data (only a SCALARS point array)")));
            }
            "SCALARS" => {
                if words.len() < 3 {
                    return Err(VtkError::header(path, l, "SCALARS needs a name and a type"));
                }
                scalar = vtk_type(words[2]).map_err(|m| VtkError::header(path, l, m))?;
                if let Some(c) = words.get(3) {
                    if *c != "1" {
                        return Err(VtkError::unsupported(path, format!("SCALARS with {c} components")));
                    }
                }
                // An optional LOOKUP_TABLE line, then the samples.
                let before = lines.consumed;
                let peek = lines.read_bytes(12).map_err(|e| VtkError::io(path, e))?;
                if peek.eq_ignore_ascii_case(b"LOOKUP_TABLE") {
                    next(&mut lines)?;
                    header_end = lines.consumed;
                } else {
                    header_end = before;
                }
                break;
            }
            _ => return Err(VtkError::header(path, l, format!("unexpected keyword '{}'", clip(words[0])))),
        }
    }
    if !dataset {
        return Err(VtkError::missing(path, "DATASET STRUCTURED_POINTS"));
    }
    let dims = dims.ok_or_else(|| VtkError::missing(path, "DIMENSIONS"))?;
    let dims = data::check_dims(&At::file(path), dims)?;
    let count = dims.iter().product::<usize>() as u64;
    match point_data {
        None => return Err(VtkError::missing(path, "POINT_DATA")),
        Some(n) if n != count => {
            return Err(VtkError::invalid(
                path,
                format!(
                    "POINT_DATA {n} does not match DIMENSIONS {}x{}x{} ({count} points)",
                    dims[0], dims[1], dims[2]
                ),
            ));
        }
        Some(_) => {}
    }
    let layout = Layout { dims, scalar, endian: Endian::Big };
    let encoding = if binary { Encoding::Raw } else { Encoding::Ascii };
    let piece = Piece { exact_end: false, ..Piece::whole(path, header_end) };
    let mut vol = data::load_single(path, layout, encoding, piece)?;
    vol.set_geometry(spacing, origin, Mat3::IDENTITY);
    Ok(vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types() {
        assert_eq!(vtk_type("unsigned_char"), Ok(ScalarType::U8));
        assert_eq!(vtk_type("FLOAT"), Ok(ScalarType::F32));
        assert!(vtk_type("double").unwrap_err().contains("not supported"));
        assert!(vtk_type("zork").unwrap_err().contains("not a VTK"));
    }
}
