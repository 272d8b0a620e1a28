//! What to draw and how: the shading model, debug views, tiles and clip planes.

use crate::error::{RasterError, Result};

/// Where the lighting model (see [`crate::shade`]) is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shading {
    /// Once per triangle, at its centroid with its face normal.
    Flat,
    /// At the triangle's corners with their vertex normals, colours interpolated (Gouraud).
    Gouraud,
    /// At every pixel with the interpolated normal (Phong).
    #[default]
    Phong,
}

/// Instead of the shaded image, write one of the pipeline's intermediate quantities.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugView {
    /// How many triangles cover each pixel centre, with no depth test: 1 everywhere inside a
    /// mesh without overlaps is the fill rule's promise.
    Coverage,
    /// 1 + the index of the scene triangle seen at the pixel (0 for background), in every
    /// channel (exact up to 2^24 triangles).
    TriangleId,
    /// Distance along the view axis of the surface seen (0 for background).
    Depth,
    /// The shading normal, facing the viewer, as RGB in [-1, 1].
    Normal,
    /// The interpolated texture coordinates (u, v, 0).
    Uv,
}

/// Everything a frame needs besides the scene and the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterOptions {
    pub shading: Shading,
    pub debug: Option<DebugView>,
    /// Side of the square screen tiles that threads work on, in pixels: a power of two.
    pub tile_size: u32,
    /// Near and far plane distances; `None` fits them to the scene (see
    /// [`crate::RasterCamera::fitted`]).
    pub near: Option<f32>,
    pub far: Option<f32>,
    /// Light the scene with its emissive objects too, each as a point source (see
    /// [`crate::lights`]).
    pub emitters_as_lights: bool,
    /// Filter textures over each pixel's footprint (mip-mapping); off: point lookups.
    pub filter_textures: bool,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            shading: Shading::Phong,
            debug: None,
            tile_size: 64,
            near: None,
            far: None,
            emitters_as_lights: true,
            filter_textures: true,
        }
    }
}

impl RasterOptions {
    pub fn with_shading(shading: Shading) -> Self {
        RasterOptions { shading, ..Default::default() }
    }

    pub fn with_debug(view: DebugView) -> Self {
        RasterOptions { debug: Some(view), ..Default::default() }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        if !self.tile_size.is_power_of_two() || self.tile_size > 4096 {
            return Err(RasterError::Options(format!(
                "tile size {} is not a power of two up to 4096",
                self.tile_size
            )));
        }
        Ok(())
    }
}
