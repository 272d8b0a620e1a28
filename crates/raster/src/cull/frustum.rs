//! View-frustum culling of boxes with plane masking.
//!
//! A box is outside the view volume if it is wholly outside one of the six planes (tested
//! at its corner furthest along the plane's inward normal), and wholly inside a plane if its
//! opposite corner is. In a hierarchy a child lies inside its parent's box, so a plane the
//! parent was wholly inside need not be tested again: the mask carried down the tree drops
//! it (and once no plane is left, the whole subtree is in view without further tests). The
//! corner selection and dot products are monotone in each coordinate, so the masked
//! hierarchical answer equals testing every box against all six planes, bit for bit.

use glam::Vec3A;
use prism_accel::Frustum;
use prism_core::Aabb;

/// Every plane of the frustum.
pub const ALL_PLANES: u8 = 0b11_1111;

/// Test `b` against the planes in `mask`: `None` if it is outside one of them, else the
/// planes it still crosses (0: wholly inside).
#[inline]
pub fn classify(f: &Frustum, b: &Aabb, mask: u8) -> Option<u8> {
    let mut out = 0;
    for (i, &(n, d)) in f.planes.iter().enumerate() {
        if mask & (1 << i) == 0 {
            continue;
        }
        let positive = n.cmpge(Vec3A::ZERO);
        if n.dot(Vec3A::select(positive, b.max, b.min)) + d < 0.0 {
            return None;
        }
        if n.dot(Vec3A::select(positive, b.min, b.max)) + d < 0.0 {
            out |= 1 << i;
        }
    }
    Some(out)
}

/// The reference: the indices of the boxes not outside any of the six planes.
pub fn flat(f: &Frustum, boxes: &[Aabb]) -> Vec<u32> {
    (0..boxes.len() as u32).filter(|&i| classify(f, &boxes[i as usize], ALL_PLANES).is_some()).collect()
}
