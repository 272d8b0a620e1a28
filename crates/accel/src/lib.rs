//! Prism's acceleration structures: given one bounding box per primitive, answer "which
//! primitive does this ray hit first" and "does it hit anything" without testing them all.
//!
//! The structures only know boxes; the caller supplies the exact primitive test as a closure,
//! so one BVH serves triangles, analytic shapes or instances, and the test is inlined into the
//! traversal loop (no dynamic dispatch per ray).
//!
//! * [`Bvh`]: a binary BVH built with a binned surface-area heuristic, in parallel, flattened
//!   into a depth-first array of 32-byte [`BvhNode`]s.

pub mod bsp;
mod build;
pub mod bvh;
mod bvh_queries;
pub mod dynamic;
pub mod grid;
pub mod kdtree;
mod node;
pub mod octree;
mod ordered;
pub mod packet;
pub mod query;
pub mod sphere_bvh;
pub mod triangles;
pub mod wide;

pub use bsp::{BspConfig, BspNode, BspStats, BspTree, Piece, PieceId, SplitChoice};
pub use bvh::{Bvh, BvhStats};
pub use dynamic::{DynamicBvh, DynamicStats, RebuildPolicy, Update};
pub use grid::Grid;
pub use kdtree::{KdConfig, KdNode, KdTree};
pub use node::BvhNode;
pub use octree::Octree;
pub use query::{BruteForce, Frustum, IndexStats, Primitives, Region, SpatialIndex};
pub use sphere_bvh::{SphereBvh, SphereNode, TraversalCounts};
pub use triangles::Triangles;
pub use wide::{
    WideBvh, WideBvh8, WideBvhN, WideChild, WideNode, WideNode8, WideNodeN, WideStats, WideTriangleBvh,
    WideTriangleBvh8, WideTriangleBvhN,
};
