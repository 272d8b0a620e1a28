//! The nearest-first closest-hit traversal of the crate's binary trees (box and sphere
//! BVHs share the node layout: left child next, right child at an offset), written once
//! and given each tree's bounding-volume test.

use crate::build::MAX_DEPTH;
use crate::sphere_bvh::TraversalCounts;
use crate::wide::{widen_max, widen_min};
use prism_core::Ray;
use std::ops::Range;

/// A binary tree in depth-first layout, as the traversal sees it.
pub(crate) trait BinaryTree {
    fn node_count(&self) -> usize;
    fn is_leaf(&self, i: usize) -> bool;
    /// Index of an inner node's right child (its left child is `i + 1`).
    fn right(&self, i: usize) -> usize;
    /// A leaf's range in the primitive order.
    fn prim_range(&self, i: usize) -> Range<usize>;
    /// Where the ray enters node `i`'s volume within `ray.t_min..=ray.t_max` (a ray with
    /// the box margin already applied, and its reciprocal direction), if it does.
    fn enter(&self, i: usize, ray: &Ray, inv_dir: glam::Vec3A) -> Option<f32>;
}

/// The nearest hit `(primitive, t)` with the contract of [`crate::Bvh::closest_hit`]:
/// children nearer first, subtrees beyond the best hit skipped, exact ties to the lowest
/// id. Counts volume and primitive tests into `counts` (free when the caller drops them:
/// the increments inline into a local that nothing reads).
#[inline(always)]
pub(crate) fn closest_hit<T: BinaryTree, F>(
    tree: &T,
    prim_indices: &[u32],
    ray: &Ray,
    mut test: F,
    counts: &mut TraversalCounts,
) -> Option<(u32, f32)>
where
    F: FnMut(u32, &Ray) -> Option<f32>,
{
    if tree.node_count() == 0 {
        return None;
    }
    let inv = ray.dir.recip();
    let mut ray = *ray;
    let s = ray.origin.abs().max_element();
    // The volumes are tested over a slightly wider interval than the primitives, so that a
    // volume whose entry lies on the best hit is not culled (see `BOX_MARGIN`).
    let mut bray = Ray { t_min: widen_min(ray.t_min, s), t_max: widen_max(ray.t_max, s), ..ray };
    counts.node_tests += 1;
    tree.enter(0, &bray, inv)?;
    let mut best: Option<(u32, f32)> = None;
    let mut stack = [(0u32, 0f32); MAX_DEPTH];
    let mut sp = 0;
    let mut idx = 0;
    loop {
        if tree.is_leaf(idx) {
            for &p in &prim_indices[tree.prim_range(idx)] {
                counts.prim_tests += 1;
                if let Some(t) = test(p, &ray) {
                    let better = match best {
                        None => t >= ray.t_min && t <= ray.t_max,
                        Some((bp, bt)) => (t < bt && t >= ray.t_min) || (t == bt && p < bp),
                    };
                    if better {
                        best = Some((p, t));
                        ray.t_max = t;
                        bray.t_max = widen_max(t, s);
                    }
                }
            }
        } else {
            let (l, r) = (idx + 1, tree.right(idx));
            counts.node_tests += 2;
            match (tree.enter(l, &bray, inv), tree.enter(r, &bray, inv)) {
                (Some(tl), Some(tr)) => {
                    let (near, far, t_far) = if tl <= tr { (l, r, tr) } else { (r, l, tl) };
                    stack[sp] = (far as u32, t_far);
                    sp += 1;
                    idx = near;
                    continue;
                }
                (Some(_), None) => {
                    idx = l;
                    continue;
                }
                (None, Some(_)) => {
                    idx = r;
                    continue;
                }
                (None, None) => {}
            }
        }
        // Pop the next subtree that can still hold a nearer hit.
        loop {
            if sp == 0 {
                return best;
            }
            sp -= 1;
            let (n, t_enter) = stack[sp];
            if t_enter <= bray.t_max {
                idx = n as usize;
                break;
            }
        }
    }
}
