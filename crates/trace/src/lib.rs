//! Prism's ray tracers: a [`World`] of intersectable primitives built from a scene, the
//! tiled, deterministic render loop ([`render`]), and the integrators: `raycast` (primary
//! rays and local illumination) and `whitted` (recursive reflection and refraction).

pub mod bdpt;
pub mod bsdf;
pub mod emitters;
pub mod envmap;
pub mod grid_tracking;
pub mod local;
pub mod material_bsdf;
pub mod media;
pub mod medium_stack;
pub mod normal_map;
pub mod optics;
pub mod path;
pub mod raycast;
pub mod render;
pub mod renderer;
pub mod sppm;
pub mod stats;
pub mod tiles;
pub mod wavefront;
pub mod whitted;
pub mod world;

pub use emitters::Emitters;
pub use render::{PixelSampling, RenderOptions, RenderOutput, render, render_selected};
pub use renderer::{Method, Renderer, RendererOptions};
pub use stats::RayStats;
pub use world::{AccelKind, Hit, TraversalClock, World};
