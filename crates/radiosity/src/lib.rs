//! Radiosity (section 8 of the notes).

pub mod adaptive;
pub mod display;
pub mod error;
pub mod formfactor;
pub mod hierarchy;
pub mod lightmap;
pub mod output;
pub mod pipeline;
pub mod solve;
pub mod surface;
pub mod transport;

pub use error::{RadiosityError, Result};
pub use hierarchy::{Discrete, Hierarchy, Node, Sizes};
pub use surface::{Polygon, SceneSurfaces, Surface, scene_surfaces};
