//! A polygon-aligned BSP tree's cells to a chosen depth, for the cost view. A node's cell is
//! the scene's box cut by the planes of its ancestors, each keeping the side the node is on:
//! a convex polyhedron, not a box. So what is drawn is the splitting itself: each node above
//! the depth contributes its plane clipped to its own cell (a convex polygon), and those
//! polygons with the box's edges are the edges of every cell at that depth. A plane is never
//! drawn past the cell it splits, so a segment between two points crosses a drawn polygon
//! exactly when the points lie in different cells (the test checks this).

use glam::{Vec3, Vec3A};
use prism_accel::BspTree;
use prism_accel::bsp::split;
use prism_core::Aabb;
use prism_core::shape::Plane;

/// The splitting polygons of the cells at one depth, and how many cells there are.
#[derive(Clone, Debug, Default)]
pub struct BspCells {
    /// Each node's plane above the depth, clipped to the node's cell (at least 3 vertices).
    pub planes: Vec<Vec<Vec3>>,
    /// Cells at the depth: nodes at it, and the empty sides of nodes above it (1 for depth 1
    /// or an empty tree).
    pub cells: usize,
}

/// A half-space: the side of `plane` with this sign of the signed distance.
type Side = (Plane, f32);

/// The cells `depth` levels down (1: the root's cell, the box) of `tree` within `bounds`.
pub fn bsp_cells_at(tree: &BspTree, bounds: &Aabb, depth: u32) -> BspCells {
    let mut out = BspCells::default();
    if depth == 0 {
        return out;
    }
    let diag = bounds.extent().length();
    if !diag.is_finite() {
        return out;
    }
    let eps = 1e-5 * diag.max(1e-6);
    match tree.root() {
        None => out.cells = 1,
        Some(r) => {
            let mut path = Vec::new();
            walk(tree, r, 1, depth, bounds, eps, &mut path, &mut out);
        }
    }
    out
}

/// Visit node `n` at `level` below the half-spaces of `path` (its ancestors' sides).
#[allow(clippy::too_many_arguments)]
fn walk(
    tree: &BspTree,
    n: usize,
    level: u32,
    depth: u32,
    bounds: &Aabb,
    eps: f32,
    path: &mut Vec<Side>,
    out: &mut BspCells,
) {
    if level >= depth {
        out.cells += 1;
        return;
    }
    let node = &tree.nodes()[n];
    let mut poly = plane_in_box(&node.plane, bounds, eps);
    for side in path.iter() {
        poly = keep(&poly, side, eps);
    }
    if poly.len() >= 3 {
        out.planes.push(poly);
    }
    for (child, sign) in [(node.front, 1.0), (node.back, -1.0)] {
        match child {
            Some(c) => {
                path.push((node.plane, sign));
                walk(tree, c, level + 1, depth, bounds, eps, path, out);
                path.pop();
            }
            None => out.cells += 1,
        }
    }
}

/// The part of `plane` inside `bounds`: a square on the plane larger than the box, clipped
/// by the box's six faces.
fn plane_in_box(plane: &Plane, bounds: &Aabb, eps: f32) -> Vec<Vec3> {
    let n = plane.normal;
    let c = bounds.center();
    let c = c - n * plane.signed_distance(c);
    let r = bounds.extent().length().max(eps);
    let u = Vec3A::from(Vec3::from(n).any_orthonormal_vector());
    let v = n.cross(u);
    let mut poly: Vec<Vec3> =
        [c + (u + v) * r, c + (v - u) * r, c - (u + v) * r, c + (u - v) * r].map(Vec3::from).to_vec();
    for a in 0..3 {
        let mut e = Vec3A::ZERO;
        e[a] = 1.0;
        // Inside: x[a] >= min[a] and x[a] <= max[a].
        let lo = Plane { normal: e, d: -bounds.min[a] };
        let hi = Plane { normal: -e, d: bounds.max[a] };
        poly = keep(&poly, &(lo, 1.0), eps);
        poly = keep(&poly, &(hi, 1.0), eps);
    }
    poly
}

/// The part of a convex polygon on `side` (within `eps` counts as on it), by the BSP
/// tree's own polygon split.
fn keep(poly: &[Vec3], side: &Side, eps: f32) -> Vec<Vec3> {
    let (front, back) = split(poly, &side.0, eps);
    if side.1 > 0.0 { front } else { back }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_accel::BspConfig;

    /// A small random-looking scene of triangles (deterministic).
    fn triangles(n: usize) -> Vec<Vec<Vec3>> {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let p = Vec3::new(r(), r(), r()) * 10.0;
                vec![p, p + Vec3::new(r(), r(), r()) * 3.0, p + Vec3::new(r(), r(), r()) * 3.0]
            })
            .collect()
    }

    fn bounds(polys: &[Vec<Vec3>]) -> Aabb {
        polys.iter().flatten().fold(Aabb::EMPTY, |b, &p| b.union_point(p))
    }

    /// The cell at `depth` holding `p` (node, side of an empty child), or `None` within
    /// `margin` of a plane on the way (too close to call).
    fn locate(t: &BspTree, p: Vec3A, depth: u32, margin: f32) -> Option<(usize, i8)> {
        let Some(mut n) = t.root() else { return Some((usize::MAX, 0)) };
        let mut level = 1;
        loop {
            if level >= depth {
                return Some((n, 0));
            }
            let node = &t.nodes()[n];
            let s = node.plane.signed_distance(p);
            if s.abs() < margin {
                return None;
            }
            let (child, side) = if s > 0.0 { (node.front, 1) } else { (node.back, -1) };
            match child {
                Some(c) => (n, level) = (c, level + 1),
                None => return Some((n, side)),
            }
        }
    }

    /// Whether segment `a..b` crosses the interior of the convex polygon `poly`.
    fn crosses(a: Vec3A, b: Vec3A, poly: &[Vec3]) -> bool {
        let v: Vec<Vec3A> = poly.iter().map(|&p| p.into()).collect();
        let n = (1..v.len() - 1).map(|i| (v[i] - v[0]).cross(v[i + 1] - v[0])).sum::<Vec3A>();
        let Some(n) = n.try_normalize() else { return false };
        let (da, db) = ((a - v[0]).dot(n), (b - v[0]).dot(n));
        if da * db >= 0.0 {
            return false;
        }
        let x = a + (b - a) * (da / (da - db));
        (0..v.len()).all(|i| (v[(i + 1) % v.len()] - v[i]).cross(x - v[i]).dot(n) > 0.0)
    }

    /// Two points cross a drawn polygon exactly when they are in different cells at that
    /// depth, for random pairs at every depth; and the counts grow with the depth.
    #[test]
    fn drawn_planes_separate_exactly_the_cells() {
        let polys = triangles(40);
        let tree = BspTree::build(&polys, BspConfig::default());
        let b = bounds(&polys);
        let one = bsp_cells_at(&tree, &b, 1);
        assert!(one.planes.is_empty() && one.cells == 1, "{one:?}");
        assert_eq!(bsp_cells_at(&tree, &b, 0).cells, 0);
        let mut s = 12345u64;
        let mut r = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut point = || b.min + (b.max - b.min) * Vec3A::new(r(), r(), r());
        let (mut last, mut separated, mut together) = (1, 0, 0);
        for depth in 2..8 {
            let c = bsp_cells_at(&tree, &b, depth);
            assert!(c.cells > last, "depth {depth}: {} cells after {last}", c.cells);
            last = c.cells;
            for poly in &c.planes {
                let inside = |p: &Vec3| b.contains(Vec3A::from(*p) + (b.center() - Vec3A::from(*p)) * 1e-4);
                assert!(poly.iter().all(inside), "depth {depth}: a polygon outside the box");
            }
            for _ in 0..300 {
                let (p, q) = (point(), point());
                let (Some(cp), Some(cq)) = (locate(&tree, p, depth, 1e-3), locate(&tree, q, depth, 1e-3))
                else {
                    continue;
                };
                let crossed = c.planes.iter().any(|poly| crosses(p, q, poly));
                assert_eq!(crossed, cp != cq, "depth {depth}: cells {cp:?} and {cq:?}, crossed: {crossed}");
                if cp == cq { together += 1 } else { separated += 1 }
            }
        }
        assert!(separated > 100 && together > 100, "{separated} pairs apart, {together} together");
    }

    /// One plane through a box: the square cross-section, two cells.
    #[test]
    fn one_plane_cuts_the_box_in_two() {
        let quad = vec![Vec3::new(0.0, 0.0, 1.0), Vec3::new(2.0, 0.0, 1.0), Vec3::new(2.0, 2.0, 1.0)];
        let tree = BspTree::build(&[quad], BspConfig::default());
        let b = Aabb::new(Vec3::ZERO, Vec3::splat(2.0));
        let c = bsp_cells_at(&tree, &b, 2);
        assert_eq!(c.cells, 2);
        assert_eq!(c.planes.len(), 1);
        let area = prism_accel::bsp::polygon_area(&c.planes[0]);
        assert!((area - 4.0).abs() < 1e-4, "area {area}");
        assert!(c.planes[0].iter().all(|p| (p.z - 1.0).abs() < 1e-5), "{:?}", c.planes[0]);
    }
}
