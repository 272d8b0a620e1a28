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

/// The kd-tree's cells `depth` levels down (depth 1: its bounds): each interior node's
/// plane splits its cell into the below and above children's (leaves that end sooner are
/// kept at their own depth).
pub fn kd_cells_at(kd: &prism_accel::KdTree, depth: u32) -> Vec<Aabb> {
    let nodes = kd.nodes();
    let mut out = Vec::new();
    if nodes.is_empty() || depth == 0 || kd.is_empty() {
        return out;
    }
    let mut stack = vec![(0usize, 1u32, kd.bounds())];
    while let Some((i, d, b)) = stack.pop() {
        let n = &nodes[i];
        if d == depth || n.is_leaf() {
            out.push(b);
        } else {
            let (a, s) = (n.axis(), n.split());
            let (mut below, mut above) = (b, b);
            below.max[a] = s;
            above.min[a] = s;
            stack.push((n.above_child(), d + 1, above));
            stack.push((i + 1, d + 1, below));
        }
    }
    out
}

/// The octree's cubes `depth` levels down (depth 1: the root cube): the leaves that end
/// sooner, and for the deeper ones their ancestor at that depth (found from the leaf's place
/// in the root cube, since every level halves the cube), each once.
pub fn octree_cells_at(o: &prism_accel::Octree, depth: u32) -> Vec<Aabb> {
    let mut out = Vec::new();
    if o.is_empty() || depth == 0 {
        return out;
    }
    let root = o.bounds();
    let size = (root.max - root.min) / (1u64 << (depth - 1).min(62)) as f32;
    let mut seen = std::collections::BTreeSet::new();
    o.for_each_leaf(|b, d, _| {
        if d < depth {
            out.push(*b);
            return;
        }
        let c = (b.min + b.max) * 0.5 - root.min;
        let k = [0, 1, 2].map(|a| if size[a] > 0.0 { (c[a] / size[a]).floor() as i64 } else { 0 });
        if seen.insert(k) {
            let min = root.min + glam::Vec3A::new(k[0] as f32, k[1] as f32, k[2] as f32) * size;
            out.push(Aabb { min, max: min + size });
        }
    });
    out
}

/// A uniform grid's cells to a chosen depth. The grid has one level of cells, so depth
/// follows the implicit tree its region queries descend: the grid halved `depth - 1` times,
/// each time along the block's longest side in cells (depth 1: the whole grid), down to
/// single cells. Blocks that hold no primitive are left out, so deep enough the boxes are
/// exactly the occupied cells, the ones a ray's walk tests primitives in.
pub fn grid_cells_at(grid: &prism_accel::Grid, depth: u32) -> Vec<Aabb> {
    grid.occupied_blocks_at(depth)
}

/// Draw `boxes` over `image` seen through `rc`, in the cells' colour.
pub fn draw_boxes(image: &mut HdrImage, rc: &prism_raster::RasterCamera, boxes: &[Aabb], near: f32) {
    let segments: Vec<[Vec3; 2]> = boxes.iter().flat_map(edges).collect();
    draw_lines(image, None, rc, near, &segments, &|_| CELL_LINE);
}

/// Draw the outlines of convex polygons over `image`, in the cells' colour.
pub fn draw_polygons(
    image: &mut HdrImage,
    rc: &prism_raster::RasterCamera,
    polygons: &[Vec<Vec3>],
    near: f32,
) {
    let segments: Vec<[Vec3; 2]> =
        polygons.iter().flat_map(|p| (0..p.len()).map(move |i| [p[i], p[(i + 1) % p.len()]])).collect();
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

    /// Space-partitioning cells tile their root: at every depth the cells' volumes add up
    /// to the root's (kd-tree), and the octree's level d has at most 8^(d-1) cubes, none
    /// smaller than 2^(d-1) times below the root per side, that cover every leaf.
    #[test]
    fn kd_and_octree_cells_partition_their_root() {
        let tris = prism_accel::Triangles(
            (0..200)
                .map(|i| {
                    let p = Vec3::new((i * 37 % 101) as f32, (i * 53 % 89) as f32, (i * 71 % 97) as f32);
                    prism_core::shape::Triangle::from_array([p, p + Vec3::X, p + Vec3::Y])
                })
                .collect(),
        );
        let kd = prism_accel::KdTree::build(&tris);
        let vol = |b: &Aabb| (b.max - b.min).x * (b.max - b.min).y * (b.max - b.min).z;
        let root = vol(&kd.bounds());
        assert_eq!(kd_cells_at(&kd, 1), vec![kd.bounds()]);
        for d in 2..12 {
            let cells = kd_cells_at(&kd, d);
            let sum: f32 = cells.iter().map(vol).sum();
            assert!((sum / root - 1.0).abs() < 1e-3, "depth {d}: {} cells of {sum} for {root}", cells.len());
            let within = |c: &Aabb| kd.bounds().contains(c.min) && kd.bounds().contains(c.max);
            assert!(cells.iter().all(within), "depth {d}: a cell outside");
        }
        assert!(kd_cells_at(&kd, 12).len() > kd_cells_at(&kd, 2).len());
        let o = prism_accel::Octree::build(&tris, 4, 8);
        assert_eq!(octree_cells_at(&o, 1), vec![o.bounds()]);
        let mut leaves = Vec::new();
        o.for_each_leaf(|b, _, _| leaves.push(*b));
        for d in 2..6 {
            let cells = octree_cells_at(&o, d);
            assert!(cells.len() <= 8usize.pow(d - 1), "depth {d}: {} cubes", cells.len());
            let side = (o.bounds().max - o.bounds().min).x / (1 << (d - 1)) as f32;
            for l in &leaves {
                let c = (l.min + l.max) * 0.5;
                assert!(cells.iter().any(|b| b.contains(c)), "depth {d}: a leaf outside every cube");
            }
            // (Leaves that end sooner are larger; none is smaller than the level's cubes.)
            assert!(cells.iter().all(|b| (b.max - b.min).x >= side * 0.9999), "depth {d}: a cube too small");
        }
        assert!(kd_cells_at(&kd, 0).is_empty() && octree_cells_at(&o, 0).is_empty());
    }

    /// The grid's blocks: depth 1 the grid, at most 2^(d-1) blocks at depth d, each holding
    /// occupied cells and together holding all of them, each cell in one block; deep enough
    /// exactly the occupied cells (found here cell by cell).
    #[test]
    fn grid_blocks_hold_exactly_the_occupied_cells() {
        let tris = prism_accel::Triangles(
            (0..60)
                .map(|i| {
                    let p =
                        Vec3::new((i * 37 % 101) as f32, (i * 53 % 89) as f32 * 0.5, (i * 71 % 97) as f32);
                    prism_core::shape::Triangle::from_array([p, p + Vec3::X, p + Vec3::Y])
                })
                .collect(),
        );
        let g = prism_accel::Grid::build(&tris, 3.0);
        let r = g.resolution();
        let mut occupied = Vec::new();
        for z in 0..r[2] {
            for y in 0..r[1] {
                for x in 0..r[0] {
                    if !g.cell([x, y, z]).is_empty() {
                        occupied.push(g.cell_bounds([x, y, z]));
                    }
                }
            }
        }
        assert!(occupied.len() < g.cell_count(), "every cell occupied: nothing to leave out");
        assert_eq!(
            grid_cells_at(&g, 1),
            vec![Aabb { min: g.bounds().min, max: g.cell_bounds([r[0] - 1, r[1] - 1, r[2] - 1]).max }]
        );
        let mut last = 1;
        for d in 2..40 {
            let blocks = grid_cells_at(&g, d);
            assert!(
                blocks.len() >= last && blocks.len() <= 1 << (d - 1).min(30),
                "depth {d}: {}",
                blocks.len()
            );
            last = blocks.len();
            for c in &occupied {
                let mid = (c.min + c.max) * 0.5;
                let n = blocks.iter().filter(|b| b.contains(mid)).count();
                assert_eq!(n, 1, "depth {d}: an occupied cell in {n} blocks");
            }
            for b in &blocks {
                assert!(
                    occupied.iter().any(|c| b.contains((c.min + c.max) * 0.5)),
                    "depth {d}: an empty block"
                );
            }
        }
        let key = |b: &Aabb| [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(f32::to_bits);
        let mut deep: Vec<_> = grid_cells_at(&g, 40).iter().map(key).collect();
        let mut want: Vec<_> = occupied.iter().map(key).collect();
        deep.sort();
        want.sort();
        assert_eq!(deep, want, "the deepest blocks are the occupied cells");
        assert!(grid_cells_at(&g, 0).is_empty());
    }
}
