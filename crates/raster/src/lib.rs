//! Software rasterization and culling (sections 11 and 12 of the notes).
//!
//! A [`RasterScene`] is a scene tessellated once into world-space triangles ([`tessellate`]),
//! kept as per-object ranges for culling. [`render`] draws it through a classic pipeline:
//!
//! 1. vertex transform to clip space with matrices that reproduce the ray tracer's camera
//!    exactly ([`RasterCamera`]);
//! 2. homogeneous clipping against the near and far planes, with a guard band for the sides
//!    ([`clip`]);
//! 3. setup in fixed point with the top-left fill rule and perspective-correct
//!    interpolation planes ([`setup`]);
//! 4. binning into screen tiles rendered in parallel, deterministically ([`tiles`]);
//! 5. a z-buffer per tile ([`raster`]), then deferred shading of each visible pixel with
//!    Appendix C's model, flat, Gouraud or Phong, textures filtered by their screen
//!    footprint ([`shade`]).
//!
//! [`BspPainter`] draws the same scene without a z-buffer: the polygon-aligned BSP tree of
//! sections 11.5-11.6 orders the (split) triangles back to front for the painter's algorithm.
//!
//! [`cull`] is section 12's culling pipeline in front of the z-buffer (detail, backface,
//! hierarchical frustum, hierarchical z-buffer occlusion, potentially visible sets, portals
//! and mirrors), and [`worlds`] the built-in test worlds it is measured on.

pub mod camera;
pub mod clip;
pub mod cull;
pub mod error;
pub mod lights;
pub mod options;
pub mod painter;
pub mod pipeline;
pub mod raster;
pub mod scene;
pub mod setup;
pub mod shade;
pub mod stats;
pub mod tessellate;
pub mod tiles;
pub mod worlds;

pub use camera::{Projection, RasterCamera};
pub use cull::{Backface, CullOptions, CullStats, Culler, render_culled};
pub use error::{RasterError, Result};
pub use lights::{Emitter, RasterLight};
pub use options::{DebugView, RasterOptions, Shading};
pub use painter::BspPainter;
pub use pipeline::{RasterOutput, render, render_cancellable, render_objects};
pub use scene::{RasterObject, RasterScene, Triangle, Vertex};
pub use stats::RasterStats;
pub use tessellate::Tessellation;
pub use worlds::{WORLDS, World, world};
