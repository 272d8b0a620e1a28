//! The nearest-first closest-hit traversal of the crate's binary trees (box and sphere
//! BVHs share the node layout: left child next, right child at an offset), written once
//! and given each tree's bounding-volume test.

use crate::build::MAX_DEPTH;
use crate::sphere_bvh::TraversalCounts;
use crate::wide::{Closest, widen_max, widen_min};
use prism_core::Ray;
use std::ops::Range;

/// A node of a binary tree in depth-first layout, as the traversal sees it.
pub(crate) trait BinaryNode {
    /// A leaf's range in the primitive order, or an inner node's offset to its right child
    /// (its left child comes next).
    fn layout(&self) -> Result<Range<usize>, u32>;
    /// Where the ray enters the node's volume within `ray.t_min..=ray.t_max` (a ray with
    /// the box margin already applied, and its reciprocal direction), if it does.
    fn enter(&self, ray: &Ray, inv_dir: glam::Vec3A) -> Option<f32>;
}

/// The nearest hit `(primitive, t)` with the contract of [`crate::Bvh::closest_hit`]:
/// children nearer first, subtrees beyond the best hit skipped, exact ties to the lowest
/// id. Counts volume and primitive tests into `counts` (the uncounted queries pass a local
/// that nothing reads: `prism bench accel --structure bvh` ran as fast as with their own
/// loop).
#[inline(always)]
pub(crate) fn closest_hit<N: BinaryNode, F>(
    nodes: &[N],
    prim_indices: &[u32],
    ray: &Ray,
    mut test: F,
    counts: &mut TraversalCounts,
) -> Option<(u32, f32)>
where
    F: FnMut(u32, &Ray) -> Option<f32>,
{
    let root = nodes.first()?;
    let inv = ray.dir.recip();
    let s = ray.origin.abs().max_element();
    // The volumes are tested over a slightly wider interval than the primitives, so that a
    // volume whose entry lies on the best hit is not culled (see `BOX_MARGIN`).
    let mut bray = Ray { t_min: widen_min(ray.t_min, s), t_max: widen_max(ray.t_max, s), ..*ray };
    counts.node_tests += 1;
    root.enter(&bray, inv)?;
    let mut st = Closest { ray: *ray, best: None };
    let mut stack = [(0u32, 0f32); MAX_DEPTH];
    let mut sp = 0;
    let mut idx = 0;
    loop {
        match nodes[idx].layout() {
            Ok(range) => {
                for &p in &prim_indices[range] {
                    counts.prim_tests += 1;
                    if let Some(t) = test(p, &st.ray)
                        && st.offer(p, t)
                    {
                        bray.t_max = widen_max(t, s);
                    }
                }
            }
            Err(offset) => {
                let (l, r) = (idx + 1, idx + offset as usize);
                counts.node_tests += 2;
                match (nodes[l].enter(&bray, inv), nodes[r].enter(&bray, inv)) {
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
        }
        // Pop the next subtree that can still hold a nearer hit.
        loop {
            if sp == 0 {
                return st.best;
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
