//! NIfTI-1 single files: `.nii` and gzip-compressed `.nii.gz`.
//!
//! The byte order is told by `sizeof_hdr` (348 in one order or the other). Read from the
//! header: `dim` (up to 3 axes; higher axes must have size 1), `datatype` (2 uint8, 4 int16,
//! 512 uint16, 16 float32) and `bitpix` (must agree), `vox_offset`, `pixdim` (spacing),
//! `scl_slope` / `scl_inter` (when the slope is neither 0 nor 1 or the intercept is not 0,
//! the samples are scaled and the volume becomes `f32`), and the orientation: the `sform`
//! when `sform_code > 0`, else the `qform` when `qform_code > 0` (origin and axis
//! directions; spacing stays `pixdim`). Uncompressed files of native byte order are
//! memory-mapped when large.
//!
//! Not supported: NIfTI-2, header/image pairs (`ni1`), and other data types (a clear error).

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use flate2::read::MultiGzDecoder;
use glam::{Mat3, Vec3};

use crate::data::{self, Encoding, Layout, Piece};
use crate::error::{At, DataError, NiftiError};
use crate::sample::{Endian, Sample, ScalarType, with_sample_type};
use crate::volume::{AnyVolume, Volume};

const HEADER: usize = 348;

/// The NIfTI-1 header fields this reader uses.
#[derive(Clone, Debug, PartialEq)]
pub struct NiftiHeader {
    pub endian: Endian,
    /// `dim[0..8]`.
    pub dim: [i16; 8],
    pub datatype: i16,
    pub bitpix: i16,
    /// `pixdim[0..8]` (`pixdim[0]` is qfac).
    pub pixdim: [f32; 8],
    pub vox_offset: f32,
    pub scl_slope: f32,
    pub scl_inter: f32,
    pub qform_code: i16,
    pub sform_code: i16,
    /// `quatern_b, c, d`.
    pub quatern: [f32; 3],
    /// `qoffset_x, y, z`.
    pub qoffset: [f32; 3],
    /// `srow_x`, `srow_y`, `srow_z`.
    pub srow: [[f32; 4]; 3],
    /// The 4-byte magic (`n+1\0` for a single file).
    pub magic: [u8; 4],
}

struct Bytes<'a> {
    b: &'a [u8],
    big: bool,
}

impl Bytes<'_> {
    fn i16(&self, at: usize) -> i16 {
        let v = [self.b[at], self.b[at + 1]];
        if self.big { i16::from_be_bytes(v) } else { i16::from_le_bytes(v) }
    }
    fn f32(&self, at: usize) -> f32 {
        let v = [self.b[at], self.b[at + 1], self.b[at + 2], self.b[at + 3]];
        if self.big { f32::from_be_bytes(v) } else { f32::from_le_bytes(v) }
    }
}

/// Parses the 348-byte header.
pub fn parse_nifti_header(path: &Path, b: &[u8]) -> Result<NiftiHeader, NiftiError> {
    if b.len() < HEADER {
        return Err(NiftiError::not_format(
            path,
            format!("only {} bytes, a NIfTI-1 header has 348", b.len()),
        ));
    }
    let le = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let be = i32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let endian = match (le, be) {
        (348, _) => Endian::Little,
        (_, 348) => Endian::Big,
        (540, _) | (_, 540) => return Err(NiftiError::unsupported(path, "NIfTI-2 (sizeof_hdr 540)")),
        _ => {
            return Err(NiftiError::not_format(
                path,
                format!("sizeof_hdr is {le} (expected 348 in either byte order)"),
            ));
        }
    };
    let r = Bytes { b, big: endian == Endian::Big };
    let mut dim = [0i16; 8];
    for (i, d) in dim.iter_mut().enumerate() {
        *d = r.i16(40 + 2 * i);
    }
    let mut pixdim = [0f32; 8];
    for (i, p) in pixdim.iter_mut().enumerate() {
        *p = r.f32(76 + 4 * i);
    }
    let mut srow = [[0f32; 4]; 3];
    for (row, s) in srow.iter_mut().enumerate() {
        for (c, v) in s.iter_mut().enumerate() {
            *v = r.f32(280 + 16 * row + 4 * c);
        }
    }
    Ok(NiftiHeader {
        endian,
        dim,
        datatype: r.i16(70),
        bitpix: r.i16(72),
        pixdim,
        vox_offset: r.f32(108),
        scl_slope: r.f32(112),
        scl_inter: r.f32(116),
        qform_code: r.i16(252),
        sform_code: r.i16(254),
        quatern: [r.f32(256), r.f32(260), r.f32(264)],
        qoffset: [r.f32(268), r.f32(272), r.f32(276)],
        srow,
        magic: [b[344], b[345], b[346], b[347]],
    })
}

impl NiftiHeader {
    fn scalar(&self, path: &Path) -> Result<ScalarType, NiftiError> {
        let (t, bits) = match self.datatype {
            2 => (ScalarType::U8, 8),
            4 => (ScalarType::I16, 16),
            512 => (ScalarType::U16, 16),
            16 => (ScalarType::F32, 32),
            d @ (1 | 8 | 32 | 64 | 128 | 256 | 768 | 1024 | 1280 | 1536 | 1792 | 2048 | 2304) => {
                let name = match d {
                    1 => "binary",
                    8 => "int32",
                    32 => "complex64",
                    64 => "float64",
                    128 => "rgb24",
                    256 => "int8",
                    768 => "uint32",
                    1024 => "int64",
                    1280 => "uint64",
                    1536 => "float128",
                    1792 => "complex128",
                    2048 => "complex256",
                    _ => "rgba32",
                };
                return Err(NiftiError::unsupported(
                    path,
                    format!("datatype {d} ({name}); supported: 2 uint8, 4 int16, 512 uint16, 16 float32"),
                ));
            }
            d => return Err(NiftiError::invalid(path, format!("datatype {d} is not a NIfTI-1 data type"))),
        };
        if self.bitpix != bits {
            return Err(NiftiError::invalid(
                path,
                format!("bitpix is {} but datatype {} has {bits} bits", self.bitpix, self.datatype),
            ));
        }
        Ok(t)
    }

    fn dims(&self, path: &Path) -> Result<[u64; 3], NiftiError> {
        let n = self.dim[0];
        if !(1..=7).contains(&n) {
            return Err(NiftiError::invalid(path, format!("dim[0] is {n} (expected 1 to 7)")));
        }
        let n = n as usize;
        let mut dims = [1u64; 3];
        for i in 1..=n {
            let d = self.dim[i];
            if d < 1 {
                return Err(NiftiError::invalid(path, format!("dim[{i}] is {d}")));
            }
            if i <= 3 {
                dims[i - 1] = d as u64;
            } else if d != 1 {
                return Err(NiftiError::unsupported(
                    path,
                    format!("a {n}-D image (dim[{i}] = {d}): only 3-D volumes"),
                ));
            }
        }
        Ok(dims)
    }

    /// Spacing, origin and axis directions.
    fn geometry(&self) -> (Vec3, Vec3, Mat3) {
        let mut spacing = Vec3::ONE;
        for i in 0..3 {
            let s = self.pixdim[i + 1].abs();
            if s.is_finite() && s > 0.0 {
                spacing[i] = s;
            }
        }
        let finite = |v: &[f32]| v.iter().all(|c| c.is_finite());
        if self.sform_code > 0 && self.srow.iter().all(|r| finite(r)) {
            let col = |c: usize| Vec3::new(self.srow[0][c], self.srow[1][c], self.srow[2][c]);
            if let (Some(x), Some(y), Some(z)) =
                (col(0).try_normalize(), col(1).try_normalize(), col(2).try_normalize())
            {
                let origin = Vec3::new(self.srow[0][3], self.srow[1][3], self.srow[2][3]);
                return (spacing, origin, Mat3::from_cols(x, y, z));
            }
        }
        if self.qform_code > 0 && finite(&self.quatern) && finite(&self.qoffset) {
            let [b, c, d] = self.quatern;
            let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
            let r = Mat3::from_cols(
                Vec3::new(a * a + b * b - c * c - d * d, 2.0 * (b * c + a * d), 2.0 * (b * d - a * c)),
                Vec3::new(2.0 * (b * c - a * d), a * a + c * c - b * b - d * d, 2.0 * (c * d + a * b)),
                Vec3::new(2.0 * (b * d + a * c), 2.0 * (c * d - a * b), a * a + d * d - c * c - b * b),
            );
            let qfac = if self.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
            let r = Mat3::from_cols(r.x_axis, r.y_axis, r.z_axis * qfac);
            return (spacing, Vec3::from(self.qoffset), r);
        }
        (spacing, Vec3::ZERO, Mat3::IDENTITY)
    }

    /// `(slope, intercept)` when the samples must be scaled.
    fn scaling(&self) -> Option<(f32, f32)> {
        let (s, i) = (self.scl_slope, self.scl_inter);
        let i = if i.is_finite() { i } else { 0.0 };
        (s.is_finite() && s != 0.0 && (s != 1.0 || i != 0.0)).then_some((s, i))
    }
}

/// Reads a `.nii` or `.nii.gz` file (gzip is recognised by its magic, whatever the name).
pub fn read_nifti(path: &Path) -> Result<AnyVolume, NiftiError> {
    let file = File::open(path).map_err(|e| NiftiError::io(path, e))?;
    let file_len = file.metadata().map_err(|e| NiftiError::io(path, e))?.len();
    let mut reader = BufReader::new(file);
    let mut magic = [0u8; 2];
    let got = data::read_full(&mut reader, &mut magic).map_err(|e| NiftiError::io(path, e))?;
    let gz = got == 2 && magic == [0x1f, 0x8b];
    drop(reader);
    let file = File::open(path).map_err(|e| NiftiError::io(path, e))?;
    let at = At::file(path);
    if gz {
        let mut dec = MultiGzDecoder::new(BufReader::new(file));
        let mut h = vec![0u8; HEADER];
        let got = data::read_full(&mut dec, &mut h).map_err(|e| DataError::Compressed {
            at: at.clone(),
            codec: "gzip",
            message: e.to_string(),
        })?;
        h.truncate(got);
        let header = parse_nifti_header(path, &h)?;
        let (layout, offset) = check(path, &header)?;
        data::check_plausible(&at, "gzip", &layout.to_string(), file_len, offset + layout.bytes())?;
        let vol = with_sample_type!(layout.scalar, T => {
            let mut v = data::alloc_samples::<T>(&at, layout.count())?;
            data::fill_decompressed(&at, "gzip", &mut dec, offset - HEADER as u64, &mut v, layout.endian, &layout.to_string())?;
            Volume::new(layout.dims, v).expect("sample count checked").into_any()
        });
        Ok(finish(vol, &header))
    } else {
        let mut h = vec![0u8; HEADER];
        let got = data::read_full(&mut BufReader::new(file), &mut h).map_err(|e| NiftiError::io(path, e))?;
        h.truncate(got);
        let header = parse_nifti_header(path, &h)?;
        let (layout, offset) = check(path, &header)?;
        let vol = data::load_single(path, layout, Encoding::Raw, Piece::whole(path, offset))?;
        Ok(finish(vol, &header))
    }
}

/// Validates the header: the layout of the samples and where they start.
fn check(path: &Path, h: &NiftiHeader) -> Result<(Layout, u64), NiftiError> {
    match &h.magic {
        b"n+1\0" => {}
        b"ni1\0" => return Err(NiftiError::unsupported(path, "a NIfTI-1 header/image pair (magic ni1)")),
        m => {
            return Err(NiftiError::not_format(
                path,
                format!("magic is {:?}, not \"n+1\" (an Analyze 7.5 file?)", String::from_utf8_lossy(m)),
            ));
        }
    }
    let scalar = h.scalar(path)?;
    let dims = data::check_dims(&At::file(path), h.dims(path)?)?;
    let v = h.vox_offset;
    if !v.is_finite() || v < HEADER as f32 || v.fract() != 0.0 || v > (1u64 << 40) as f32 {
        return Err(NiftiError::invalid(
            path,
            format!("vox_offset {v} is not a whole number of bytes of at least 348"),
        ));
    }
    Ok((Layout { dims, scalar, endian: h.endian }, v as u64))
}

/// Applies geometry and scaling.
fn finish(mut vol: AnyVolume, h: &NiftiHeader) -> AnyVolume {
    if let Some((slope, inter)) = h.scaling() {
        vol = AnyVolume::F32(match &vol {
            AnyVolume::U8(v) => v.map(|s| s.to_f32() * slope + inter),
            AnyVolume::U16(v) => v.map(|s| s.to_f32() * slope + inter),
            AnyVolume::I16(v) => v.map(|s| s.to_f32() * slope + inter),
            AnyVolume::F32(v) => v.map(|s| s * slope + inter),
        });
    }
    let (spacing, origin, direction) = h.geometry();
    vol.set_geometry(spacing, origin, direction);
    vol
}
