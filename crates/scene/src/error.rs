//! The error type of `prism-scene`: the file and what is wrong with it, in one line.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file parses but is not a valid scene or mesh; `message` says where and why.
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error(transparent)]
    Core(#[from] prism_core::CoreError),
    /// A built-in scene that needs `../shared/data` when it is missing, or an unknown name.
    #[error("{0}")]
    NotFound(String),
}

pub type Result<T, E = SceneError> = std::result::Result<T, E>;

impl SceneError {
    /// A refusal of `path`. Control characters in `message` (a line break quoted from the
    /// file) are escaped, so the error stays one line.
    pub fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        let message: String = message.into();
        let message = if message.contains(char::is_control) {
            message
                .chars()
                .map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() })
                .collect()
        } else {
            message
        };
        SceneError::Invalid { path: path.into(), message }
    }
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SceneError::Io { path: path.into(), source }
    }
}
