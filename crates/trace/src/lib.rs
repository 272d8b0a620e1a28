//! Prism's ray tracers: a [`World`] of intersectable primitives built from a scene, the
//! tiled, deterministic render loop ([`render`]), and the integrators (`raycast` so far).

pub mod emitters;
pub mod raycast;
pub mod render;
pub mod stats;
pub mod world;

pub use emitters::Emitters;
pub use render::{RenderOptions, RenderOutput, render};
pub use stats::RayStats;
pub use world::{Hit, World};
