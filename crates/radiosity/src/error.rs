//! What can go wrong in a radiosity solution.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum RadiosityError {
    /// The scene cannot be solved as given (no polygons, a bad material reference, ...).
    #[error("radiosity: {0}")]
    Input(String),
    /// A setting out of range (a zero patch size, a resolution of 0, ...).
    #[error("radiosity: {0}")]
    Settings(String),
    /// The problem is too large for the chosen method (e.g. a full matrix over 100,000 elements).
    #[error("radiosity: {0}")]
    TooLarge(String),
}

pub type Result<T> = std::result::Result<T, RadiosityError>;
