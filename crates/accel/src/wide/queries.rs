//! The query API for the wide BVH: rays through the SIMD traversal, regions and
//! front-to-back order by walking its nodes.

use super::{BoxRay, WideBvhN, WideChild, WideNodeN, lanes::F4};
use crate::query::{IndexStats, Primitives, Region, SpatialIndex, box_distance, sort_hits};
use glam::Vec3A;
use prism_core::{Aabb, Ray};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// An f32 key ordered totally, for the heap.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) struct Key(pub(crate) f32);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl<const W: usize> WideBvhN<W> {
    /// Visit the primitives of every leaf whose box `enter(box)` accepts.
    fn walk(&self, mut enter: impl FnMut(&WideNodeN<W>) -> u32, mut leaf: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            let mut mask = enter(node);
            while mask != 0 {
                let s = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                match node.child(s) {
                    WideChild::Empty => {}
                    WideChild::Node(c) => stack.push(c),
                    WideChild::Leaf { first, count } => {
                        for &p in &self.prim_indices[first as usize..(first + count) as usize] {
                            leaf(p);
                        }
                    }
                }
            }
        }
    }
}

/// Bit `s` set for every used slot whose box `f` accepts.
#[inline]
fn slot_mask<const W: usize>(node: &WideNodeN<W>, mut f: impl FnMut(&Aabb) -> bool) -> u32 {
    (0..W)
        .filter(|&s| node.child(s) != WideChild::Empty && f(&node.child_bounds(s)))
        .fold(0, |m, s| m | 1 << s)
}

impl<const W: usize> SpatialIndex for WideBvhN<W> {
    #[inline]
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        WideBvhN::closest_hit(self, ray, |i, r| prims.intersect(i, r))
    }

    #[inline]
    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        WideBvhN::any_hit(self, ray, |i, r| prims.intersect(i, r).is_some())
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        out.clear();
        // Boxes are tested on a slightly widened interval so hits on box faces are kept.
        let s = ray.origin.abs().max_element();
        let t_min = ray.t_min - 1e-5 * (1.0 + ray.t_min.abs() + s);
        let t_max = ray.t_max + 1e-5 * (1.0 + ray.t_max.abs() + s);
        let bray = BoxRay::<F4>::with_interval(ray, t_min, t_max, s);
        self.walk(
            |n| bray.intersect(n).0,
            |p| {
                if let Some(t) = prims.intersect(p, ray) {
                    out.push((p, t));
                }
            },
        );
        sort_hits(out);
    }

    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>) {
        out.clear();
        self.walk(
            |n| slot_mask(n, |b| region.overlaps_box(b)),
            |p| {
                if prims.overlaps(p, region) {
                    out.push(p);
                }
            },
        );
        out.sort_unstable();
    }

    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        // Best-first search over nodes, leaves and primitives in one heap keyed by box
        // distance; a child's box contains its primitives' boxes, so the order is exact.
        // Boxes are f32 and may miss their contents by a bit, so their keys are lowered by a
        // hair (popping a box early is harmless). At equal keys boxes are opened before
        // primitives are emitted (a lower id at the same distance may be inside one: keys
        // clamp to 0 for every box around the eye), and primitives come out by id.
        let key = |b: &Aabb| {
            let d = box_distance(b, eye);
            Key((d - 1e-5 * (1.0 + d)).max(0.0))
        };
        const NODE: u8 = 0;
        const LEAF: u8 = 1;
        const PRIM: u8 = 2;
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((Key(0.0), NODE, 0u32, 0u32)));
        while let Some(Reverse((_, kind, a, b))) = heap.pop() {
            match kind {
                PRIM => out.push(a),
                LEAF => {
                    for &p in &self.prim_indices[a as usize..(a + b) as usize] {
                        heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), PRIM, p, 0)));
                    }
                }
                _ => {
                    let node = &self.nodes[a as usize];
                    for s in 0..W {
                        match node.child(s) {
                            WideChild::Empty => {}
                            WideChild::Node(c) => {
                                heap.push(Reverse((key(&node.child_bounds(s)), NODE, c, 0)))
                            }
                            WideChild::Leaf { first, count } => {
                                heap.push(Reverse((key(&node.child_bounds(s)), LEAF, first, count)))
                            }
                        }
                    }
                }
            }
        }
    }

    fn index_stats(&self) -> IndexStats {
        let s = self.stats();
        IndexStats {
            nodes: s.nodes,
            leaves: s.leaves,
            max_depth: s.max_depth,
            bytes: s.bytes,
            references: self.prim_indices.len(),
        }
    }
}
