//! Finding the shared real-data folder (`../shared/data`) for tests and built-in scenes.
//!
//! One place decides where the data lives: the `PRISM_DATA` environment variable if set,
//! else `../shared/data` beside the workspace root. The default is taken from the workspace
//! root, not the current folder, because cargo runs each crate's tests in that crate's folder.

use std::path::PathBuf;

/// The data folder, if it exists.
pub fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("PRISM_DATA") {
        Some(d) => PathBuf::from(d),
        None => workspace_root().join("../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// The workspace root, as known when this crate was compiled.
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file under the data folder, or `None` after printing why the caller should skip.
///
/// Tests call this and return early on `None`; CI sets `PRISM_DATA` and checks that the
/// folder exists, so there the tests always run.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    match data_dir() {
        None => {
            eprintln!("skipped: test data folder not found (set PRISM_DATA); needed {rel}");
            None
        }
        Some(d) => {
            let p = d.join(rel);
            if p.exists() {
                Some(p)
            } else {
                eprintln!("skipped: {} is missing", p.display());
                None
            }
        }
    }
}

/// A fresh scratch folder for a test, `target/test-scratch/NAME` under the workspace root
/// (emptied if it was there): tests write nowhere else, so nothing lands in the data folder
/// (read-only in CI) or in the system's temporary folder, and a failed test's files stay
/// to be looked at. `NAME` may have several parts (`"ply/round"`).
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = workspace_root().join("target/test-scratch").join(name);
    // (A folder that is not there is not an error; one that cannot be made is.)
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("cannot make {}: {e}", d.display()));
    d
}
