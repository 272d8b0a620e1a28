//! The octree (section 11.2 of the notes): an adaptive subdivision of a cube around the scene
//! into eight octants, recursively, where the primitives are.
//!
//! * **Subdivision**: a cell splits into its 8 octants while it holds more than
//!   `max_per_leaf` primitives and is shallower than `max_depth`. A split is not made when
//!   it would separate nothing (every non-empty octant would receive all of the cell's
//!   primitives, e.g. a pile of coincident primitives) or when the octants would receive
//!   more than [`Octree::SPLIT_GROWTH_LIMIT`] (4) times the cell's references (primitives as
//!   big as the octants): both keep overlapping boxes from subdividing to `max_depth` along
//!   their faces, which costs 4^depth cells.
//! * **Duplication**: a primitive whose box overlaps several octants is referenced in each of
//!   them; interior nodes hold no primitives. A primitive's leaves along a ray need not be
//!   consecutive (a small leaf can sit between two big ones), so the grid's trick does not
//!   apply: primitives referenced by several leaves (one bit each, set at build) go through
//!   a per-ray cache of recently tested ids (64 hashed slots on the stack, no shared state),
//!   and are tested again only if the cache has forgotten them; results are exact either way.
//! * **Layout**: one flat array of 8-byte nodes; the 8 children of a node are consecutive.
//!   Node boxes are not stored: they follow from the root cube by halving.
//! * **Rays**: front to back by the parametric method: the ray's distances to a node's three
//!   mid planes, sorted, cut its interval inside the node into the pieces inside each child
//!   it crosses, nearest first (Revelles et al. 2000 in spirit). A stack of pending children
//!   is ordered by entry distance, so a closest-hit query stops as soon as the next entry
//!   lies beyond the best hit.
//!
//! The root is a cube anchored at the scene's minimum corner (side: the largest extent), so
//! a flat scene lies on the low side of the mid planes rather than on them.

use crate::grid::{
    Key, LooseRegions, RayWalk, Seen, Step, cell_key, grown, magnitude_pad, prim_boxes, walk_all, walk_any,
    walk_closest, widened,
};
use crate::query::{IndexStats, Primitives, Region, SpatialIndex, box_distance};
use glam::Vec3A;
use prism_core::{Aabb, Ray};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// An adaptive octree over the primitives' bounds.
#[derive(Clone)]
pub struct Octree {
    /// Minimum corner and side of the root cube.
    min: Vec3A,
    size: f32,
    pad: f32,
    nodes: Vec<OctNode>,
    refs: Vec<u32>,
    /// One bit per primitive: whether it is referenced by more than one leaf (only those
    /// need the per-ray cache).
    shared: Vec<u64>,
    loose: LooseRegions,
    prim_count: usize,
    depth: u32,
    leaves: usize,
}

/// A node: a leaf lists `refs[start..start + count]`; an interior node (`count ==
/// INTERIOR`) has its 8 children at `start..start + 8`, child `k` being the octant on the
/// high side along x if `k & 1`, along y if `k & 2`, along z if `k & 4`.
#[derive(Clone, Copy, Debug, Default)]
struct OctNode {
    start: u32,
    count: u32,
}

const INTERIOR: u32 = u32::MAX;

impl OctNode {
    #[inline]
    fn is_leaf(&self) -> bool {
        self.count != INTERIOR
    }
    #[inline]
    fn range(&self) -> std::ops::Range<usize> {
        self.start as usize..(self.start + self.count) as usize
    }
}

/// The minimum corner of child `k` of the cube at `min` with half side `half`: the same
/// expression at build and query time, so both agree on every plane to the bit.
#[inline]
fn child_min(min: Vec3A, half: f32, k: usize) -> Vec3A {
    let off = |bit: usize| if k & bit != 0 { half } else { 0.0 };
    min + Vec3A::new(off(1), off(2), off(4))
}

#[inline]
fn cube(min: Vec3A, size: f32, pad: f32) -> Aabb {
    Aabb { min: min - Vec3A::splat(pad), max: min + Vec3A::splat(size + pad) }
}

/// A pending child of a ray walk: its node, cube and the ray's interval inside it.
#[derive(Clone, Copy, Default)]
struct Entry {
    node: u32,
    t0: f32,
    t1: f32,
    min: Vec3A,
    size: f32,
}

/// Slots of the per-ray cache of tested ids.
const RECENT: usize = 64;

/// Recently tested ids of one ray: a direct-mapped cache (hashed), so never a false
/// "already tested"; an evicted id is merely tested again.
struct RecentIds([u32; RECENT]);
impl RecentIds {
    #[inline]
    fn first_time(&mut self, id: u32) -> bool {
        let slot = &mut self.0[(id.wrapping_mul(0x9e37_79b1) >> 26) as usize];
        let new = *slot != id;
        *slot = id;
        new
    }
}

struct Builder<'a> {
    boxes: &'a [Option<Aabb>],
    max_per_leaf: usize,
    max_depth: u32,
    nodes: Vec<OctNode>,
    refs: Vec<u32>,
    depth: u32,
    leaves: usize,
}

impl Builder<'_> {
    fn leaf(&mut self, node: usize, ids: &[u32]) {
        assert!(self.refs.len() + ids.len() < u32::MAX as usize, "octree: too many references");
        self.nodes[node] = OctNode { start: self.refs.len() as u32, count: ids.len() as u32 };
        self.refs.extend_from_slice(ids);
        self.leaves += 1;
    }

    fn split(&mut self, node: usize, ids: Vec<u32>, min: Vec3A, size: f32, depth: u32) {
        self.depth = self.depth.max(depth);
        if ids.len() <= self.max_per_leaf || depth >= self.max_depth {
            return self.leaf(node, &ids);
        }
        let half = size * 0.5;
        let mid = child_min(min, half, 7);
        let mut children: [Vec<u32>; 8] = Default::default();
        for &i in &ids {
            let b = self.boxes[i as usize].expect("only indexable primitives are placed");
            let lo = b.min.cmple(mid).bitmask() as usize;
            let hi = b.max.cmpge(mid).bitmask() as usize;
            for (k, child) in children.iter_mut().enumerate() {
                // Octant k takes the high side on the axes of its bits, the low side elsewhere.
                if hi & k == k && lo | k == 7 {
                    child.push(i);
                }
            }
        }
        // Refuse splits that separate nothing or mostly copy: primitives as big as the
        // octants would be copied into most of them at every further level.
        let copies: usize = children.iter().map(Vec::len).sum();
        if copies > Octree::SPLIT_GROWTH_LIMIT * ids.len()
            || children.iter().all(|c| c.is_empty() || c.len() == ids.len())
        {
            return self.leaf(node, &ids);
        }
        drop(ids);
        let first = self.nodes.len();
        assert!(first + 8 < INTERIOR as usize, "octree: too many nodes");
        self.nodes.resize(first + 8, OctNode::default());
        self.nodes[node] = OctNode { start: first as u32, count: INTERIOR };
        for (k, child) in children.into_iter().enumerate() {
            self.split(first + k, child, child_min(min, half, k), half, depth + 1);
        }
    }
}

impl Octree {
    pub const DEFAULT_MAX_PER_LEAF: usize = 8;
    pub const DEFAULT_MAX_DEPTH: u32 = 10;
    /// Deeper requests are clamped to this (the ray walk's stack is sized for it).
    pub const MAX_DEPTH: u32 = 24;
    /// A split is refused when the octants would hold more than this many times the cell's
    /// references between them.
    pub const SPLIT_GROWTH_LIMIT: usize = 4;

    /// Build over the primitives with valid boxes (empty, NaN or infinite boxes are left
    /// out): cells split while they hold more than `max_per_leaf` (at least 1) primitives and
    /// are less than `max_depth` (at most [`Octree::MAX_DEPTH`]) levels below the root, unless
    /// the split would separate nothing or copy more than [`Octree::SPLIT_GROWTH_LIMIT`] times
    /// the cell's references into its octants. Without those two guards a few overlapping
    /// boxes subdivide along their faces down to `max_depth`, 4^depth cells.
    pub fn build(prims: &impl Primitives, max_per_leaf: usize, max_depth: u32) -> Octree {
        let (mut boxes, scene, n) = prim_boxes(prims);
        let mut tree = Octree {
            min: Vec3A::ZERO,
            size: 0.0,
            pad: 0.0,
            nodes: Vec::new(),
            refs: Vec::new(),
            shared: Vec::new(),
            loose: LooseRegions::default(),
            prim_count: prims.count(),
            depth: 0,
            leaves: 0,
        };
        if n == 0 {
            return tree;
        }
        let pad = magnitude_pad(&scene);
        for b in boxes.iter_mut().flatten() {
            *b = Aabb { min: b.min - Vec3A::splat(pad), max: b.max + Vec3A::splat(pad) };
        }
        tree.pad = pad;
        tree.min = scene.min - Vec3A::splat(pad);
        tree.size = scene.extent().max_element() + 2.0 * pad;
        tree.loose = LooseRegions::new(&boxes);
        let ids: Vec<u32> = (0..boxes.len() as u32).filter(|&i| boxes[i as usize].is_some()).collect();
        let mut b = Builder {
            boxes: &boxes,
            max_per_leaf: max_per_leaf.max(1),
            max_depth: max_depth.min(Self::MAX_DEPTH),
            nodes: vec![OctNode::default()],
            refs: Vec::new(),
            depth: 0,
            leaves: 0,
        };
        b.split(0, ids, tree.min, tree.size, 0);
        tree.nodes = b.nodes;
        tree.refs = b.refs;
        let mut once = Seen::new(tree.prim_count);
        tree.shared = vec![0; tree.prim_count.div_ceil(64)];
        for &p in &tree.refs {
            if !once.insert(p) {
                tree.shared[p as usize / 64] |= 1 << (p % 64);
            }
        }
        tree.depth = b.depth;
        tree.leaves = b.leaves;
        tree
    }

    /// Whether no primitive is in the tree (every query then misses).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The root cube ([`Aabb::EMPTY`] if empty).
    pub fn bounds(&self) -> Aabb {
        if self.is_empty() { Aabb::EMPTY } else { cube(self.min, self.size, 0.0) }
    }

    /// Call `f(cell, depth, ids)` for every leaf, in node order.
    pub fn for_each_leaf(&self, mut f: impl FnMut(&Aabb, u32, &[u32])) {
        self.walk_nodes(|_| true, |b, d, ids| f(b, d, ids), false);
    }

    /// Depth-first over the nodes whose cubes (widened by the pad when `padded`) `enter`
    /// accepts, calling `leaf` on the leaves.
    fn walk_nodes(
        &self,
        mut enter: impl FnMut(&Aabb) -> bool,
        mut leaf: impl FnMut(&Aabb, u32, &[u32]),
        padded: bool,
    ) {
        if self.is_empty() {
            return;
        }
        let pad = if padded { self.pad } else { 0.0 };
        let mut stack = vec![(0usize, self.min, self.size, 0u32)];
        while let Some((i, min, size, depth)) = stack.pop() {
            let b = cube(min, size, pad);
            if !enter(&b) {
                continue;
            }
            let node = self.nodes[i];
            if node.is_leaf() {
                leaf(&b, depth, &self.refs[node.range()]);
            } else {
                let half = size * 0.5;
                for k in (0..8).rev() {
                    stack.push((node.start as usize + k, child_min(min, half, k), half, depth + 1));
                }
            }
        }
    }

    /// Walk the leaves the ray crosses within its interval, front to back. Every node taken
    /// from the stack is announced by `Step::NextCell(entry distance)` (the pending nodes are
    /// ordered by entry, so stopping there skips all the rest); a leaf then reports its
    /// primitives.
    #[inline]
    fn walk(&self, ray: &Ray, mut f: impl FnMut(Step) -> bool) {
        if self.is_empty() {
            return;
        }
        let inv = ray.dir.recip();
        let wide = widened(ray, ray.origin.abs().max_element());
        let Some((t0, t1)) = cube(self.min, self.size, 0.0).intersect(&wide, inv) else { return };
        let moving = [0, 1, 2].map(|a| ray.dir[a] != 0.0 && inv[a].is_finite());
        let mut recent = RecentIds([u32::MAX; RECENT]);
        const STACK: usize = 3 * Octree::MAX_DEPTH as usize + 4;
        let mut stack = [Entry::default(); STACK];
        stack[0] = Entry { node: 0, t0, t1, min: self.min, size: self.size };
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let e = stack[sp];
            if f(Step::NextCell(e.t0)) {
                return;
            }
            let node = self.nodes[e.node as usize];
            if node.is_leaf() {
                for &p in &self.refs[node.range()] {
                    let shared = self.shared[p as usize / 64] & 1 << (p % 64) != 0;
                    if (!shared || recent.first_time(p)) && f(Step::Prim(p)) {
                        return;
                    }
                }
                continue;
            }
            let half = e.size * 0.5;
            let mid = child_min(e.min, half, 7);
            // The child the ray is in at t0, and the mid-plane crossings inside (t0, t1).
            let mut k = 0usize;
            let mut cross = [(f32::INFINITY, 0usize); 3];
            let mut n = 0;
            for a in 0..3 {
                let high = if moving[a] {
                    let tm = (mid[a] - ray.origin[a]) * inv[a];
                    if tm > e.t0 && tm < e.t1 {
                        cross[n] = (tm, a);
                        n += 1;
                    }
                    // Still before the plane: on the side it comes from.
                    if tm > e.t0 { ray.dir[a] < 0.0 } else { ray.dir[a] > 0.0 }
                } else {
                    ray.origin[a] >= mid[a]
                };
                if high {
                    k |= 1 << a;
                }
            }
            let cross = &mut cross[..n];
            cross.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
            // Pieces [t0, c1], [c1, c2], ..., [cn, t1], one child each; pushed far first.
            let mut pieces = [(0usize, 0f32, 0f32); 4];
            let mut t = e.t0;
            for (i, &(tc, a)) in cross.iter().enumerate() {
                pieces[i] = (k, t, tc);
                k ^= 1 << a;
                t = tc;
            }
            pieces[n] = (k, t, e.t1);
            for &(k, a, b) in pieces[..=n].iter().rev() {
                let c = node.start + k as u32;
                let child = self.nodes[c as usize];
                if child.is_leaf() && child.count == 0 {
                    continue;
                }
                stack[sp] = Entry { node: c, t0: a, t1: b, min: child_min(e.min, half, k), size: half };
                sp += 1;
            }
        }
    }
}

impl std::fmt::Debug for Octree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Octree").field("bounds", &self.bounds()).field("stats", &self.index_stats()).finish()
    }
}

impl RayWalk for Octree {
    fn walk_ray(&self, ray: &Ray, f: impl FnMut(Step) -> bool) {
        self.walk(ray, f)
    }
}

impl SpatialIndex for Octree {
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        walk_closest(self, prims, ray)
    }

    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        walk_any(self, prims, ray)
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        walk_all(self, prims, ray, out)
    }

    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>) {
        out.clear();
        let (grow, big) = self.loose.for_region(region);
        self.walk_nodes(
            |b| region.overlaps_box(&grown(b, grow)),
            |_, _, ids| out.extend_from_slice(ids),
            true,
        );
        out.extend_from_slice(big);
        out.sort_unstable();
        out.dedup();
        out.retain(|&p| prims.overlaps(p, region));
    }

    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>) {
        out.clear();
        if self.is_empty() {
            return;
        }
        // Best-first over nodes and primitives in one heap keyed by box distance; nodes go
        // before primitives at equal keys and their keys are lowered a hair, so the order is
        // exact (see the grid's version). Each primitive enters once, from its first leaf.
        let mut seen = Seen::new(self.prim_count);
        let mut heap = BinaryHeap::new();
        let node = |i: u32, min: Vec3A, size: f32| {
            let key = cell_key(&cube(min, size, self.pad), eye);
            Reverse((key, 0u8, i, [min.x.to_bits(), min.y.to_bits(), min.z.to_bits(), size.to_bits()]))
        };
        heap.push(node(0, self.min, self.size));
        while let Some(Reverse((_, kind, i, b))) = heap.pop() {
            if kind == 1 {
                out.push(i);
                continue;
            }
            let (min, size) = (
                Vec3A::new(f32::from_bits(b[0]), f32::from_bits(b[1]), f32::from_bits(b[2])),
                f32::from_bits(b[3]),
            );
            let n = self.nodes[i as usize];
            if n.is_leaf() {
                for &p in &self.refs[n.range()] {
                    if seen.insert(p) {
                        heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), 1, p, [0; 4])));
                    }
                }
            } else {
                let half = size * 0.5;
                for k in 0..8 {
                    let c = n.start + k as u32;
                    let child = self.nodes[c as usize];
                    if !(child.is_leaf() && child.count == 0) {
                        heap.push(node(c, child_min(min, half, k), half));
                    }
                }
            }
        }
    }

    fn index_stats(&self) -> IndexStats {
        IndexStats {
            nodes: self.nodes.len(),
            leaves: self.leaves,
            max_depth: self.depth,
            bytes: size_of::<Octree>()
                + self.nodes.len() * size_of::<OctNode>()
                + (self.refs.len() + 2 * self.shared.len()) * size_of::<u32>()
                + self.loose.bytes(),
            references: self.refs.len(),
        }
    }
}
