//! Error types. Every message is one line that names the file and says what is wrong.
//!
//! Each format has its own error type ([`RawError`], [`NrrdError`], ...); problems with the
//! sample data itself (sizes that do not match, bad compressed streams) are [`DataError`]s,
//! shared by all formats; [`VolumeError`] is what [`load_volume`](crate::load_volume)
//! returns and wraps all of them.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use crate::data::MAX_VOXELS;

/// Which file an error is about: the data file, and the header that named it when the two
/// differ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct At {
    pub file: PathBuf,
    pub header: Option<PathBuf>,
}

impl At {
    /// A file that is its own header (or has none).
    pub fn file(path: &Path) -> At {
        At { file: path.to_path_buf(), header: None }
    }

    /// A data file named by `header`.
    pub fn data(header: &Path, file: &Path) -> At {
        if header == file {
            At::file(file)
        } else {
            At { file: file.to_path_buf(), header: Some(header.to_path_buf()) }
        }
    }
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.header {
            None => write!(f, "{}", self.file.display()),
            Some(h) => write!(f, "{}: data file {}", h.display(), self.file.display()),
        }
    }
}

/// Problems with the sample data of a volume, whatever its format.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("{at}: {source}")]
    Io {
        at: At,
        #[source]
        source: io::Error,
    },
    #[error("{at}: dimensions {}x{}x{}: every size must be at least 1", dims[0], dims[1], dims[2])]
    ZeroSize { at: At, dims: [u64; 3] },
    #[error(
        "{at}: dimensions {}x{}x{} ({count} voxels) are over the limit of {MAX_VOXELS} voxels",
        dims[0], dims[1], dims[2]
    )]
    TooLarge { at: At, dims: [u64; 3], count: u128 },
    #[error("{at}: truncated: {what} needs {needed} bytes but only {available} are there")]
    Truncated { at: At, what: String, needed: u64, available: u64 },
    #[error("{at}: {what} needs {needed} bytes but {available} are there ({} too many)", available - needed)]
    TooLong { at: At, what: String, needed: u64, available: u64 },
    #[error(
        "{at}: {compressed} bytes of {codec} data cannot decompress to the {needed} bytes that {what} needs"
    )]
    Implausible { at: At, codec: &'static str, what: String, compressed: u64, needed: u64 },
    #[error("{at}: {codec} data is corrupt or truncated: {message}")]
    Compressed { at: At, codec: &'static str, message: String },
    #[error("{at}: {codec} data decompresses to more than the {needed} bytes that {what} needs")]
    CompressedTooLong { at: At, codec: &'static str, what: String, needed: u64 },
    #[error("{at}: text data: {message}")]
    Text { at: At, message: String },
    #[error("{at}: cannot allocate {bytes} bytes for the samples")]
    Alloc { at: At, bytes: u64 },
    #[error("{at}: {message}")]
    Invalid { at: At, message: String },
}

impl DataError {
    pub(crate) fn io(at: &At, source: io::Error) -> Self {
        DataError::Io { at: at.clone(), source }
    }
}

macro_rules! format_error {
    ($(#[$doc:meta])* $name:ident, $format:literal) => {
        $(#[$doc])*
        #[derive(Debug, thiserror::Error)]
        pub enum $name {
            #[error("{}: {source}", path.display())]
            Io {
                path: PathBuf,
                #[source]
                source: io::Error,
            },
            #[error("{}: not a {} file: {found}", path.display(), $format)]
            NotFormat { path: PathBuf, found: String },
            #[error("{}: line {line}: {message}", path.display())]
            Header { path: PathBuf, line: usize, message: String },
            #[error("{}: required field '{field}' is missing", path.display())]
            MissingField { path: PathBuf, field: &'static str },
            #[error("{}: not supported: {message}", path.display())]
            Unsupported { path: PathBuf, message: String },
            #[error("{}: {message}", path.display())]
            Invalid { path: PathBuf, message: String },
            #[error(transparent)]
            Data(#[from] DataError),
        }

        #[allow(dead_code)]
        impl $name {
            pub(crate) fn io(path: &Path, source: io::Error) -> Self {
                $name::Io { path: path.to_path_buf(), source }
            }
            pub(crate) fn not_format(path: &Path, found: impl Into<String>) -> Self {
                $name::NotFormat { path: path.to_path_buf(), found: found.into() }
            }
            pub(crate) fn header(path: &Path, line: usize, message: impl Into<String>) -> Self {
                $name::Header { path: path.to_path_buf(), line, message: message.into() }
            }
            pub(crate) fn missing(path: &Path, field: &'static str) -> Self {
                $name::MissingField { path: path.to_path_buf(), field }
            }
            pub(crate) fn unsupported(path: &Path, message: impl Into<String>) -> Self {
                $name::Unsupported { path: path.to_path_buf(), message: message.into() }
            }
            pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> Self {
                $name::Invalid { path: path.to_path_buf(), message: message.into() }
            }
        }
    };
}

format_error!(
    /// Errors of the raw reader ([`read_raw`](crate::formats::raw::read_raw)).
    RawError,
    "raw volume"
);
format_error!(
    /// Errors of the NRRD reader ([`read_nrrd`](crate::formats::nrrd::read_nrrd)).
    NrrdError,
    "NRRD"
);
format_error!(
    /// Errors of the MetaImage reader ([`read_metaimage`](crate::formats::metaimage::read_metaimage)).
    MetaImageError,
    "MetaImage"
);
format_error!(
    /// Errors of the NIfTI-1 reader ([`read_nifti`](crate::formats::nifti::read_nifti)).
    NiftiError,
    "NIfTI-1"
);
format_error!(
    /// Errors of the VTK legacy reader ([`read_vtk`](crate::formats::vtk::read_vtk)).
    VtkError,
    "VTK legacy"
);
format_error!(
    /// Errors of the DICOM reader ([`read_dicom_series`](crate::formats::dicom::read_dicom_series)).
    DicomError,
    "DICOM"
);

/// Any error of this crate.
#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    #[error(transparent)]
    Raw(#[from] RawError),
    #[error(transparent)]
    Nrrd(#[from] NrrdError),
    #[error(transparent)]
    MetaImage(#[from] MetaImageError),
    #[error(transparent)]
    Nifti(#[from] NiftiError),
    #[error(transparent)]
    Vtk(#[from] VtkError),
    #[error(transparent)]
    Dicom(#[from] DicomError),
    #[error(transparent)]
    Data(#[from] DataError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// A file whose format cannot be told or is not supported.
    #[error("{}: {message}", path.display())]
    Unsupported { path: PathBuf, message: String },
    /// An invalid argument with no file involved (dims that do not match the samples).
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = VolumeError> = std::result::Result<T, E>;
