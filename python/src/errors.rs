//! Prism's errors as Python exceptions, keeping their one-line messages: failures to read
//! or write a file become `OSError` (`FileNotFoundError` when the file is not there), and
//! everything else, bad arguments and malformed contents, `ValueError`.

use pyo3::PyErr;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use std::error::Error;
use std::path::Path;

/// A Prism error as a Python exception: `OSError` when an I/O error is anywhere in its
/// chain of causes, else `ValueError`. The message is the error's own one line.
pub fn to_py<E: Error>(e: E) -> PyErr {
    let message = one_line(&e.to_string());
    let mut cause: Option<&(dyn Error + 'static)> = e.source();
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return if io.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(message)
            } else {
                PyOSError::new_err(message)
            };
        }
        cause = c.source();
    }
    PyValueError::new_err(message)
}

/// `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// `FileNotFoundError` unless `path` exists: loaders then name the file in one line before
/// any format guessing.
pub fn require_exists(path: &Path) -> Result<(), PyErr> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err(format!("{}: no such file or folder", path.display())))
    }
}

/// Collapses whitespace runs (newlines included) so every message stays on one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
