//! Point location in a surface's quadtree, splitting on the way down.

use glam::Vec3;

use crate::hierarchy::{Hierarchy, MAX_DEPTH, NONE};
use crate::surface::Polygon;

/// Relative slack on size comparisons, the same as [`Hierarchy::split_to`]'s.
pub(crate) const SIZE_SLACK: f32 = 1.0001;

/// How deep inside `poly` the point `p` lies: its smallest signed distance to the edges in
/// the plane of normal `n` (positive inside, for counter-clockwise polygons).
pub(crate) fn inside_depth(poly: &Polygon, n: Vec3, p: Vec3) -> f32 {
    let v = poly.vertices();
    let mut d = f32::INFINITY;
    for i in 0..v.len() {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        let len = a.distance(b);
        if len > 0.0 {
            d = d.min((b - a).cross(p - a).dot(n) / len);
        }
    }
    d
}

/// The root node of surface `s`. [`Hierarchy::new`] makes node `s` that root; the search is
/// only a fallback should that ever change.
pub(crate) fn root_of(h: &Hierarchy, s: u32) -> Option<u32> {
    match h.nodes.get(s as usize) {
        Some(n) if n.parent == NONE && n.surface == s => Some(s),
        _ => h.nodes.iter().position(|n| n.parent == NONE && n.surface == s).map(|i| i as u32),
    }
}

/// Walks from `root` down to the leaf holding `p`, splitting every leaf on the way whose
/// longest edge exceeds `min_size`: only the one child that holds `p` is split further, so
/// elements get small around the point and stay large beside it. At each level the child
/// `p` is deepest inside is taken, which is robust to `p` lying on a shared edge or a
/// rounding error outside. Returns the leaf reached and how many leaves were split.
pub(crate) fn split_towards(h: &mut Hierarchy, root: u32, p: Vec3, min_size: f32) -> (u32, usize) {
    let n = h.surfaces[h.nodes[root as usize].surface as usize].normal;
    let (mut node, mut splits) = (root, 0);
    loop {
        let nd = h.nodes[node as usize];
        if nd.is_leaf() {
            if nd.polygon.longest_edge() <= min_size * SIZE_SLACK || nd.depth >= MAX_DEPTH {
                return (node, splits);
            }
            if h.subdivide(node).is_empty() {
                return (node, splits);
            }
            splits += 1;
        }
        let kids = h.nodes[node as usize].children();
        let mut best = (f32::NEG_INFINITY, kids.start);
        for k in kids {
            let depth = inside_depth(&h.nodes[k as usize].polygon, n, p);
            if depth > best.0 {
                best = (depth, k);
            }
        }
        node = best.1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn inside_depth_is_the_distance_to_the_nearest_edge() {
        let q = Polygon {
            corners: [
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            uvs: [Vec2::ZERO; 4],
            count: 4,
        };
        assert!((inside_depth(&q, Vec3::Z, Vec3::new(1.0, 0.25, 0.0)) - 0.25).abs() < 1e-6);
        assert!((inside_depth(&q, Vec3::Z, Vec3::new(2.5, 0.5, 0.0)) + 0.5).abs() < 1e-6);
    }
}
