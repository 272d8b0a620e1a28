//! The file readers of the `prism` command that live in no library crate: `.npy` ray files
//! ([`npy`]) and render checkpoints ([`progressive`]). A library so that the fuzz targets
//! (`fuzz/`) and the corpus replay test call exactly what the command calls.

pub mod npy;
pub mod progressive;
