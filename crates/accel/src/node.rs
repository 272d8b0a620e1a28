//! The flattened BVH node: 32 bytes so two share a cache line, and `Pod` so the array can be
//! uploaded or written out as raw bytes.

use bytemuck::{Pod, Zeroable};
use glam::Vec3A;
use prism_core::Aabb;

/// One node of the depth-first node array.
///
/// Layout (`#[repr(C)]`, 32 bytes, no padding):
///
/// | bytes  | field   | interior node                               | leaf                          |
/// |--------|---------|---------------------------------------------|-------------------------------|
/// | 0..12  | `min`   | box minimum                                 | box minimum                   |
/// | 12..16 | `index` | right child's index minus this node's index | first entry in `prim_indices` |
/// | 16..28 | `max`   | box maximum                                 | box maximum                   |
/// | 28..32 | `meta`  | split axis (0, 1, 2)                        | `count << 2`, count >= 1      |
///
/// The left child of an interior node is always the next node, so only the right one needs an
/// offset; offsets are relative so subtrees built apart can be concatenated unchanged.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct BvhNode {
    min: [f32; 3],
    index: u32,
    max: [f32; 3],
    meta: u32,
}

const _: () = assert!(size_of::<BvhNode>() == 32);

impl BvhNode {
    pub(crate) fn leaf(bounds: Aabb, first: usize, count: usize) -> Self {
        debug_assert!((1..1 << 30).contains(&count));
        BvhNode {
            min: bounds.min.to_array(),
            index: first as u32,
            max: bounds.max.to_array(),
            meta: (count as u32) << 2,
        }
    }

    pub(crate) fn interior(bounds: Aabb, axis: u32, right_offset: usize) -> Self {
        debug_assert!(axis < 3);
        BvhNode {
            min: bounds.min.to_array(),
            index: right_offset as u32,
            max: bounds.max.to_array(),
            meta: axis,
        }
    }

    pub(crate) fn set_right_offset(&mut self, offset: usize) {
        self.index = offset as u32;
    }

    pub(crate) fn set_bounds(&mut self, b: Aabb) {
        self.min = b.min.to_array();
        self.max = b.max.to_array();
    }

    #[inline]
    pub fn bounds(&self) -> Aabb {
        Aabb { min: Vec3A::from_array(self.min), max: Vec3A::from_array(self.max) }
    }

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.meta >= 4
    }

    /// Number of primitives of a leaf (0 for an interior node).
    #[inline]
    pub fn prim_count(&self) -> u32 {
        self.meta >> 2
    }

    /// A leaf's range in [`crate::Bvh::prim_indices`].
    #[inline]
    pub fn prim_range(&self) -> std::ops::Range<usize> {
        let first = self.index as usize;
        first..first + self.prim_count() as usize
    }

    /// An interior node's right child is at `own index + right_offset()`; the left is at
    /// `own index + 1`.
    #[inline]
    pub fn right_offset(&self) -> u32 {
        self.index
    }

    /// The axis an interior node was split on (the axis its children are ordered along).
    #[inline]
    pub fn axis(&self) -> u32 {
        self.meta & 3
    }
}

impl crate::ordered::BinaryNode for BvhNode {
    #[inline(always)]
    fn layout(&self) -> Result<std::ops::Range<usize>, u32> {
        if self.is_leaf() { Ok(self.prim_range()) } else { Err(self.right_offset()) }
    }

    #[inline(always)]
    fn enter(&self, ray: &prism_core::Ray, inv_dir: glam::Vec3A) -> Option<f32> {
        self.bounds().intersect(ray, inv_dir).map(|h| h.0)
    }
}
