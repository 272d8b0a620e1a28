//! Volume data for direct volume rendering (sections 9 and 10 of the course notes).
//!
//! * [`Volume<T>`]: a regular grid of `u8`, `u16`, `i16` or `f32` samples (x fastest, then
//!   y, then z) with spacing, origin and axis directions; trilinear sampling and gradients
//!   by central differences, both clamped at the borders. Large raw data is memory-mapped,
//!   not copied. [`AnyVolume`] holds a volume of whichever type a file had.
//! * Readers, one module each under [`formats`]: headerless raw, NRRD (`.nrrd`, `.nhdr`,
//!   multi-file), MetaImage (`.mhd`, `.mha`), NIfTI-1 (`.nii`, `.nii.gz`), VTK legacy
//!   structured points and DICOM series. [`load_volume`] picks one by extension (or by
//!   contents, or a folder for DICOM).
//! * [`Histogram`] with peak detection, and [`Classification`] into materials.
//!
//! Errors are one line naming the file and what is wrong. Headers are checked against the
//! data before any sample memory is allocated: sizes that do not match the file,
//! dimensions over [`MAX_VOXELS`], compressed data too small for what the header promises,
//! missing data files, unknown types.

mod data;
pub mod error;
pub mod formats;
pub mod histogram;
pub mod iso;
pub mod render;
pub mod sample;
pub mod transfer;
pub mod volume;

use std::path::Path;

pub use data::{MAX_VOXELS, MMAP_THRESHOLD};
pub use error::{
    At, DataError, DicomError, MetaImageError, NiftiError, NrrdError, RawError, Result, VolumeError, VtkError,
};
pub use formats::raw::RawHint;
pub use histogram::{AsVoxels, Classification, Histogram, Material, Peak, PeakOptions, Scale};
pub use sample::{Endian, Sample, ScalarType, VoxelSlice};
pub use volume::{AnyVolume, Volume};

/// The file formats [`load_volume`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VolumeFormat {
    /// Headerless samples (`.raw`, `.raw.gz`, `.bin`, `.dat`).
    Raw,
    /// `.nrrd`, `.nhdr`.
    Nrrd,
    /// `.mhd`, `.mha`.
    MetaImage,
    /// `.nii`, `.nii.gz`.
    Nifti,
    /// `.vtk` (legacy, structured points).
    Vtk,
    /// One DICOM slice (`.dcm`, `.dicom`, `.ima`).
    Dicom,
    /// A folder of DICOM slices.
    DicomSeries,
}

/// Extensions [`load_volume`] knows (lower case, without the dot).
pub const EXTENSIONS: &[&str] = &[
    "raw", "raw.gz", "bin", "dat", "nrrd", "nhdr", "mhd", "mha", "nii", "nii.gz", "vtk", "dcm", "dicom",
    "ima",
];

/// Tells the format of `path`: a folder is a DICOM series; files go by extension, and a
/// file with another extension (or none) by its first bytes, or as raw when `hint` gives
/// dimensions.
pub fn detect_format(path: &Path, hint: &RawHint) -> Result<VolumeFormat> {
    let meta =
        std::fs::metadata(path).map_err(|e| VolumeError::Io { path: path.to_path_buf(), source: e })?;
    if meta.is_dir() {
        return Ok(VolumeFormat::DicomSeries);
    }
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let by_ext = if name.ends_with(".nii.gz") || name.ends_with(".nii") {
        Some(VolumeFormat::Nifti)
    } else if name.ends_with(".raw.gz") {
        Some(VolumeFormat::Raw)
    } else {
        match path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
            Some("raw" | "bin" | "dat") => Some(VolumeFormat::Raw),
            Some("nrrd" | "nhdr") => Some(VolumeFormat::Nrrd),
            Some("mhd" | "mha") => Some(VolumeFormat::MetaImage),
            Some("vtk") => Some(VolumeFormat::Vtk),
            Some("dcm" | "dicom" | "ima") => Some(VolumeFormat::Dicom),
            _ => None,
        }
    };
    if let Some(f) = by_ext {
        return Ok(f);
    }
    let prefix = formats::read_prefix(path, 352)
        .map_err(|e| VolumeError::Io { path: path.to_path_buf(), source: e })?;
    if prefix.starts_with(b"NRRD000") {
        return Ok(VolumeFormat::Nrrd);
    }
    if prefix.starts_with(b"# vtk") {
        return Ok(VolumeFormat::Vtk);
    }
    if prefix.len() >= 132 && &prefix[128..132] == b"DICM" {
        return Ok(VolumeFormat::Dicom);
    }
    if prefix.len() >= 348 && &prefix[344..347] == b"n+1" {
        return Ok(VolumeFormat::Nifti);
    }
    if hint.dims.is_some() {
        return Ok(VolumeFormat::Raw);
    }
    let known = EXTENSIONS.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ");
    let message = match path.extension() {
        Some(ext) => format!(
            "unknown volume extension '.{}' and the contents are not NRRD, VTK, NIfTI or DICOM (known: {known})",
            ext.to_string_lossy()
        ),
        None => format!("no extension, and the contents are not NRRD, VTK, NIfTI or DICOM (known: {known})"),
    };
    Err(VolumeError::Unsupported { path: path.to_path_buf(), message })
}

/// Loads a volume from a file or a folder of DICOM slices; see [`detect_format`]. `hint`
/// is used for raw files (dimensions, type, byte order, spacing) and, for DICOM, to pick a
/// series; elsewhere the file's header says all.
pub fn load_volume(path: &Path, hint: &RawHint) -> Result<AnyVolume> {
    Ok(match detect_format(path, hint)? {
        VolumeFormat::Raw => formats::raw::read_raw(path, hint)?,
        VolumeFormat::Nrrd => formats::nrrd::read_nrrd(path)?,
        VolumeFormat::MetaImage => formats::metaimage::read_metaimage(path)?,
        VolumeFormat::Nifti => formats::nifti::read_nifti(path)?,
        VolumeFormat::Vtk => formats::vtk::read_vtk(path)?,
        VolumeFormat::Dicom => formats::dicom::read_dicom_file_of(path, hint.series.as_deref())?,
        VolumeFormat::DicomSeries => formats::dicom::read_dicom_series_of(path, hint.series.as_deref())?,
    })
}
