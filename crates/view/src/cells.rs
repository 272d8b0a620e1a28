//! Acceleration-structure cells over the scene, at a chosen depth, drawn as lines not hidden
//! by the surfaces (so the cells the camera is inside and those behind walls show too): the
//! culler's object BVH (the hierarchy the frustum and z-pyramid tests walk) over the raster
//! frame, and the triangle BVH of `prism-accel` over the traversal-cost view.

use crate::lines::draw_lines;
use glam::Vec3;
use prism_core::{Aabb, Camera, HdrImage, Rgb};
use prism_raster::RasterOptions;
use prism_raster::cull::Culler;
use prism_raster::cull::bvh::ObjectBvh;

/// The cells' lines (linear radiance, bright at the default exposure).
const CELL_LINE: Rgb = Rgb::new(0.3, 1.0, 0.2);

/// The boxes `depth` levels down from the root (depth 1 is the root); leaves that end
/// sooner are kept at their own depth.
pub fn cells_at(bvh: &ObjectBvh, depth: u32) -> Vec<Aabb> {
    let mut out = Vec::new();
    if bvh.nodes.is_empty() || depth == 0 {
        return out;
    }
    let mut stack = vec![(0usize, 1u32)];
    while let Some((i, d)) = stack.pop() {
        let n = &bvh.nodes[i];
        if d == depth || n.is_leaf() {
            out.push(n.bounds);
        } else {
            let (l, r) = bvh.children(i);
            stack.push((r, d + 1));
            stack.push((l, d + 1));
        }
    }
    out
}

/// [`cells_at`] for `prism-accel`'s binary BVH (left child next, right at an offset).
pub fn accel_cells_at(bvh: &prism_accel::Bvh, depth: u32) -> Vec<Aabb> {
    let nodes = bvh.nodes();
    let mut out = Vec::new();
    if nodes.is_empty() || depth == 0 {
        return out;
    }
    let mut stack = vec![(0usize, 1u32)];
    while let Some((i, d)) = stack.pop() {
        let n = &nodes[i];
        if d == depth || n.is_leaf() {
            out.push(n.bounds());
        } else {
            stack.push((i + n.right_offset() as usize, d + 1));
            stack.push((i + 1, d + 1));
        }
    }
    out
}

/// Draw `boxes` over `image` seen through `rc`, in the cells' colour.
pub fn draw_boxes(image: &mut HdrImage, rc: &prism_raster::RasterCamera, boxes: &[Aabb], near: f32) {
    let segments: Vec<[Vec3; 2]> = boxes.iter().flat_map(edges).collect();
    draw_lines(image, None, rc, near, &segments, &|_| CELL_LINE);
}

/// A box's twelve edges.
fn edges(b: &Aabb) -> [[Vec3; 2]; 12] {
    let c = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        )
    };
    let pairs =
        [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)];
    pairs.map(|(a, b)| [c(a), c(b)])
}

/// Draw the cells at `depth` over `image` (seen from `camera`); how many boxes there are.
pub fn draw_cells(
    image: &mut HdrImage,
    culler: &Culler,
    camera: &Camera,
    depth: u32,
) -> Result<usize, String> {
    let boxes = cells_at(culler.bvh(), depth);
    let rc = culler.raster_camera(camera, &RasterOptions::default()).map_err(|e| e.to_string())?;
    let size = culler.scene().bounds.extent().length();
    let near = 1e-6 * if size.is_finite() { size.max(1e-3) } else { 1.0 };
    draw_boxes(image, &rc, &boxes, near);
    Ok(boxes.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_level_partitions_the_objects() {
        let bounds: Vec<Aabb> =
            (0..37).map(|i| Aabb::new(Vec3::splat(i as f32), Vec3::splat(i as f32 + 0.5))).collect();
        let bvh = ObjectBvh::build(&bounds, &vec![1; bounds.len()]);
        assert_eq!(cells_at(&bvh, 1).len(), 1);
        assert_eq!(cells_at(&bvh, 2).len(), 2);
        let mut last = 0;
        for d in 1..20 {
            let n = cells_at(&bvh, d).len();
            assert!(n >= last, "depth {d}: {n} cells after {last}");
            last = n;
        }
        let leaves = bvh.nodes.iter().filter(|n| n.is_leaf()).count();
        assert_eq!(last, leaves, "the deepest level is every leaf");
        assert!(cells_at(&bvh, 0).is_empty());
        // The same for the accel crate's BVH.
        let abvh = prism_accel::Bvh::build(&bounds);
        assert_eq!(accel_cells_at(&abvh, 1).len(), 1);
        assert_eq!(accel_cells_at(&abvh, 2).len(), 2);
        let leaves = abvh.nodes().iter().filter(|n| n.is_leaf()).count();
        assert_eq!(accel_cells_at(&abvh, 64).len(), leaves);
        let all = accel_cells_at(&abvh, 64).iter().fold(Aabb::EMPTY, |b, c| b.union(*c));
        assert_eq!(all, abvh.bounds(), "the leaves cover the root");
    }
}
