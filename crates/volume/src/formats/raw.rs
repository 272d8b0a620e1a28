//! Headerless raw volumes (`.raw`, and gzip-compressed `.raw.gz`).
//!
//! Nothing in the file says how big the grid is: the dimensions, sample type, byte order
//! and spacing come from a [`RawHint`], or from a file name in the common
//! `NAME_XxYxZ_type.raw` form (`engine_256x256x128_uint8.raw`). The file must hold exactly
//! the samples (after [`RawHint::header_bytes`]); uncompressed files of at least
//! [`MMAP_THRESHOLD`](crate::data::MMAP_THRESHOLD) bytes are memory-mapped.

use std::path::Path;

use glam::Vec3;

use crate::data::{self, Encoding, Layout, Piece};
use crate::error::{At, RawError};
use crate::sample::{Endian, ScalarType};
use crate::volume::AnyVolume;

/// What to assume about a raw file. Fields left `None` are taken from the file name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawHint {
    /// Samples along x, y and z.
    pub dims: Option<[usize; 3]>,
    pub scalar: Option<ScalarType>,
    /// Byte order of multi-byte samples (little-endian unless told).
    pub endian: Endian,
    /// Spacing between samples; 1 along every axis unless told.
    pub spacing: Option<Vec3>,
    /// World position of the first sample; 0 unless told.
    pub origin: Option<Vec3>,
    /// Bytes to skip at the start of the file.
    pub header_bytes: u64,
    /// DICOM: the SeriesInstanceUID to read from a folder of several series (not a raw
    /// setting, but carried with the other reading hints).
    pub series: Option<String>,
}

impl RawHint {
    /// A hint giving the dimensions and sample type.
    pub fn new(dims: [usize; 3], scalar: ScalarType) -> RawHint {
        RawHint { dims: Some(dims), scalar: Some(scalar), ..RawHint::default() }
    }

    pub fn with_endian(mut self, endian: Endian) -> RawHint {
        self.endian = endian;
        self
    }

    pub fn with_spacing(mut self, spacing: Vec3) -> RawHint {
        self.spacing = Some(spacing);
        self
    }

    pub fn with_header_bytes(mut self, bytes: u64) -> RawHint {
        self.header_bytes = bytes;
        self
    }
}

/// What a raw file's name says about it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawName {
    pub dims: [u64; 3],
    /// `None` when the name has dimensions but no type after them.
    pub scalar: Option<ScalarType>,
}

/// Reads `_XxYxZ_type` (or `_XxY_type`, z = 1) from the end of a file name such as
/// `engine_256x256x128_uint8.raw` or `tooth_103x94x161_uint8.raw.gz`. `Ok(None)` when the
/// name has no dimensions; an error when it names a type that is not supported.
pub fn parse_raw_name(file_name: &str) -> Result<Option<RawName>, String> {
    let mut stem = file_name;
    if let Some(s) = stem.strip_suffix(".gz").or_else(|| stem.strip_suffix(".GZ")) {
        stem = s;
    }
    if let Some(dot) = stem.rfind('.') {
        stem = &stem[..dot];
    }
    let tokens: Vec<&str> = stem.split(['_', '-']).collect();
    for (i, tok) in tokens.iter().enumerate().rev() {
        let Some(dims) = parse_dims_token(tok) else { continue };
        let scalar = match tokens.get(i + 1) {
            None => None,
            Some(t) => Some(ScalarType::from_name(t).ok_or_else(|| {
                format!("type '{t}' in the file name is not a supported sample type (uint8, uint16, int16, float32)")
            })?),
        };
        return Ok(Some(RawName { dims, scalar }));
    }
    Ok(None)
}

/// `256x256x128` or `256x256` (then z = 1).
fn parse_dims_token(tok: &str) -> Option<[u64; 3]> {
    let parts: Vec<&str> = tok.split(['x', 'X']).collect();
    if !(2..=3).contains(&parts.len())
        || parts.iter().any(|p| p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()))
    {
        return None;
    }
    let mut d = [1u64; 3];
    for (slot, p) in d.iter_mut().zip(&parts) {
        *slot = p.parse().ok()?;
    }
    Some(d)
}

/// Reads a raw volume (gzip-compressed when the name ends in `.gz`).
pub fn read_raw(path: &Path, hint: &RawHint) -> Result<AnyVolume, RawError> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let from_name = parse_raw_name(&name).map_err(|m| RawError::invalid(path, m))?;
    let dims = match (hint.dims, from_name) {
        (Some(d), _) => d.map(|v| v as u64),
        (None, Some(n)) => n.dims,
        (None, None) => {
            return Err(RawError::invalid(
                path,
                "cannot tell the dimensions of a raw volume: name it like NAME_256x256x128_uint8.raw or give them",
            ));
        }
    };
    let Some(scalar) = hint.scalar.or(from_name.and_then(|n| n.scalar)) else {
        return Err(RawError::invalid(
            path,
            "cannot tell the sample type of a raw volume: name it like NAME_256x256x128_uint8.raw or give it",
        ));
    };
    let dims = data::check_dims(&At::file(path), dims)?;
    let layout = Layout { dims, scalar, endian: hint.endian };
    let gz = name.to_ascii_lowercase().ends_with(".gz");
    let encoding = if gz { Encoding::Gzip } else { Encoding::Raw };
    let mut vol = data::load_single(path, layout, encoding, Piece::whole(path, hint.header_bytes))?;
    vol.set_geometry(
        hint.spacing.unwrap_or(Vec3::ONE),
        hint.origin.unwrap_or(Vec3::ZERO),
        glam::Mat3::IDENTITY,
    );
    Ok(vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        let n = parse_raw_name("engine_256x256x128_uint8.raw").unwrap().unwrap();
        assert_eq!(n, RawName { dims: [256, 256, 128], scalar: Some(ScalarType::U8) });
        let n = parse_raw_name("my_volume_10x20x30_int16.raw.gz").unwrap().unwrap();
        assert_eq!(n, RawName { dims: [10, 20, 30], scalar: Some(ScalarType::I16) });
        let n = parse_raw_name("slice_64x32_float32.raw").unwrap().unwrap();
        assert_eq!(n.dims, [64, 32, 1]);
        assert_eq!(parse_raw_name("head_8x8x8.raw").unwrap().unwrap().scalar, None);
        assert_eq!(parse_raw_name("plain.raw").unwrap(), None);
        assert_eq!(parse_raw_name("x_box_1.raw").unwrap(), None);
        assert!(parse_raw_name("a_4x4x4_complex64.raw").unwrap_err().contains("complex64"));
    }
}
