//! Prism's acceleration structures: given one bounding box per primitive, answer "which
//! primitive does this ray hit first" and "does it hit anything" without testing them all.
//!
//! The structures only know boxes; the caller supplies the exact primitive test as a closure,
//! so one BVH serves triangles, analytic shapes or instances, and the test is inlined into the
//! traversal loop (no dynamic dispatch per ray).
//!
//! * [`Bvh`]: a binary BVH built with a binned surface-area heuristic, in parallel, flattened
//!   into a depth-first array of 32-byte [`BvhNode`]s.

mod build;
pub mod bvh;
mod bvh_queries;
mod node;
pub mod query;
pub mod triangles;

pub use bvh::{Bvh, BvhStats};
pub use node::BvhNode;
pub use query::{BruteForce, Frustum, IndexStats, Primitives, Region, SpatialIndex};
pub use triangles::Triangles;
