//! The query API for the binary BVH: rays through its closure interface, regions and
//! front-to-back order by walking its nodes.

use crate::bvh::Bvh;
use crate::query::{IndexStats, Primitives, Region, SpatialIndex, box_distance, sort_hits};
use glam::Vec3A;
use prism_core::Ray;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// An f32 key ordered totally, for the heap.
#[derive(Clone, Copy, PartialEq, Debug)]
struct Key(f32);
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

impl Bvh {
    /// Visit the primitives of every leaf whose box `enter(box)` accepts.
    fn walk(&self, mut enter: impl FnMut(&prism_core::Aabb) -> bool, mut leaf: impl FnMut(u32)) {
        if self.nodes().is_empty() {
            return;
        }
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = &self.nodes()[i];
            if !enter(&node.bounds()) {
                continue;
            }
            if node.is_leaf() {
                for &p in &self.prim_indices()[node.prim_range()] {
                    leaf(p);
                }
            } else {
                stack.push(i + node.right_offset() as usize);
                stack.push(i + 1);
            }
        }
    }
}

impl SpatialIndex for Bvh {
    #[inline]
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        Bvh::closest_hit(self, ray, |i, r| prims.intersect(i, r))
    }

    #[inline]
    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        Bvh::any_hit(self, ray, |i, r| prims.intersect(i, r).is_some())
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        out.clear();
        let inv = ray.dir.recip();
        // Boxes are tested on a slightly widened interval so hits on box faces are kept.
        let mut wide = *ray;
        wide.t_min -= 1e-5 * (1.0 + ray.t_min.abs());
        wide.t_max += 1e-5 * (1.0 + ray.t_max.abs());
        self.walk(
            |b| b.intersect(&wide, inv).is_some(),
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
            |b| region.overlaps_box(b),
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
        if self.nodes().is_empty() {
            return;
        }
        // Best-first search: nodes and primitives in one heap keyed by box distance. A node's
        // box contains its primitives' boxes, so its key is a lower bound and the order is
        // exact. Nodes sort before primitives at equal distance (a node may still hold a
        // lower id at that distance), primitives then by id.
        // Node boxes are stored in f32 and may not contain their primitives' boxes to the
        // last bit, so node keys are lowered by a hair: popping a node early is harmless.
        let node_key = |i: usize| {
            let d = box_distance(&self.nodes()[i].bounds(), eye);
            Key((d - 1e-5 * (1.0 + d)).max(0.0))
        };
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((node_key(0), 0u8, 0u32)));
        while let Some(Reverse((_, kind, i))) = heap.pop() {
            if kind == 1 {
                out.push(i);
                continue;
            }
            let node = &self.nodes()[i as usize];
            if node.is_leaf() {
                for &p in &self.prim_indices()[node.prim_range()] {
                    heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), 1, p)));
                }
            } else {
                for c in [i as usize + 1, i as usize + node.right_offset() as usize] {
                    heap.push(Reverse((node_key(c), 0, c as u32)));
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
            references: self.prim_indices().len(),
        }
    }
}
