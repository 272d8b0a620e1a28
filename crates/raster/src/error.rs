//! The rasterizer's errors: only a camera or options that cannot describe an image; a
//! scene that tessellates to nothing simply draws the background.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum RasterError {
    #[error("camera: {0}")]
    Camera(String),
    #[error("raster options: {0}")]
    Options(String),
}

pub type Result<T> = std::result::Result<T, RasterError>;
