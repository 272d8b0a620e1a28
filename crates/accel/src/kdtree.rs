//! A kd-tree: the axis-aligned binary space partition of section 11.4 of the notes, with the
//! split planes chosen by the surface-area heuristic instead of alternating axes.
//!
//! Construction follows Wald and Havran's O(N log N) event sweep: each primitive box gives a
//! start and an end event (or one planar event for a box flat along that axis) on each axis,
//! sorted once at the root; every node sweeps its three event lists to price each candidate
//! plane, then splits the lists in order. A primitive straddling the chosen plane is
//! referenced on both sides, its box clipped to each child cell; only those new events need
//! sorting. Nodes are flattened depth-first into 8-byte [`KdNode`]s (the "below" child follows
//! its parent). Rays walk the tree with the classic stack-based front-to-back traversal.

use crate::query::{IndexStats, Primitives, Region, SpatialIndex, box_distance, indexable, sort_hits};
use bytemuck::{Pod, Zeroable};
use glam::Vec3A;
use prism_core::{Aabb, Ray};
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;
use std::ops::Range;

/// Deepest tree the builder makes (and size of the traversal stack).
pub const KD_MAX_DEPTH: u32 = 60;

/// One node in 8 bytes. An interior node holds its split position and axis, and the index of
/// its "above" child (the "below" child is the next node); a leaf holds a range of
/// [`KdTree::prim_indices`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct KdNode {
    /// Interior: the split position's bits. Leaf: first primitive index.
    a: u32,
    /// Low two bits: axis (0..=2), or 3 for a leaf. The rest: above child or primitive count.
    b: u32,
}

const LEAF_TAG: u32 = 3;

impl KdNode {
    fn interior(axis: usize, split: f32, above: usize) -> Self {
        assert!(above < 1 << 30, "kd-tree too large");
        KdNode { a: split.to_bits(), b: ((above as u32) << 2) | axis as u32 }
    }

    fn leaf(first: usize, count: usize) -> Self {
        assert!(count < 1 << 30 && first <= u32::MAX as usize, "kd-tree leaf too large");
        KdNode { a: first as u32, b: ((count as u32) << 2) | LEAF_TAG }
    }

    /// This node moved into a tree whose nodes and primitive indices start `nodes` and
    /// `prims` further on.
    fn shifted(self, nodes: usize, prims: usize) -> Self {
        if self.is_leaf() {
            KdNode::leaf(self.a as usize + prims, self.prim_count())
        } else {
            KdNode::interior(self.axis(), self.split(), self.above_child() + nodes)
        }
    }

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.b & 3 == LEAF_TAG
    }

    /// Split axis of an interior node.
    #[inline]
    pub fn axis(&self) -> usize {
        (self.b & 3) as usize
    }

    /// Split position of an interior node: the below child is `x[axis] <= split`, the above
    /// child `x[axis] >= split`.
    #[inline]
    pub fn split(&self) -> f32 {
        f32::from_bits(self.a)
    }

    /// Index of the above child of an interior node (the below child is this index + 1).
    #[inline]
    pub fn above_child(&self) -> usize {
        (self.b >> 2) as usize
    }

    #[inline]
    pub fn prim_count(&self) -> usize {
        (self.b >> 2) as usize
    }

    /// The leaf's range in [`KdTree::prim_indices`].
    #[inline]
    pub fn prim_range(&self) -> Range<usize> {
        self.a as usize..self.a as usize + self.prim_count()
    }
}

/// Costs and limits of the SAH builder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KdConfig {
    /// Cost of one interior-node step, relative to `intersection_cost`.
    pub traversal_cost: f32,
    /// Cost of one primitive test.
    pub intersection_cost: f32,
    /// Fraction taken off the intersection part of a split's cost when one side is empty
    /// (rewards cutting away empty space). 0 disables it.
    pub empty_bonus: f32,
    /// Depth limit; `None` means `8 + 1.3 log2 N` (at most [`KD_MAX_DEPTH`]).
    pub max_depth: Option<u32>,
    /// Nodes with at most this many primitives become leaves without pricing a split.
    pub leaf_size: usize,
    /// Nodes with at least this many primitives build their two subtrees on two threads
    /// (the tree is the same as a serial build's).
    pub parallel_min: usize,
}

impl Default for KdConfig {
    fn default() -> Self {
        KdConfig {
            traversal_cost: 1.0,
            intersection_cost: 1.2,
            empty_bonus: 0.2,
            max_depth: None,
            leaf_size: 1,
            parallel_min: 16_384,
        }
    }
}

/// A kd-tree over primitive bounding boxes. Primitive ids are `0..prims.count()` of the
/// [`Primitives`] it was built from; primitives with empty or non-finite boxes are left out.
#[derive(Clone)]
pub struct KdTree {
    nodes: Vec<KdNode>,
    prim_indices: Vec<u32>,
    /// Per node, the union of the (unclipped) boxes of the primitives below it: a region
    /// query's bound that grows with the primitive boxes, as the frustum test needs.
    prim_bounds: Vec<Aabb>,
    bounds: Aabb,
    /// Position tolerance of traversal decisions, from the scene's magnitude.
    eps: f32,
    prim_count: usize,
    leaves: usize,
    max_depth: u32,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree")
            .field("nodes", &self.nodes.len())
            .field("leaves", &self.leaves)
            .field("references", &self.prim_indices.len())
            .field("max_depth", &self.max_depth)
            .field("bounds", &self.bounds)
            .finish()
    }
}

// ---------------------------------------------------------------------------------------
// Construction
// ---------------------------------------------------------------------------------------

const END: u8 = 0;
const PLANAR: u8 = 1;
const START: u8 = 2;

/// A sweep event: a primitive's (clipped) box starts, ends or lies flat at `pos` on an axis.
#[derive(Clone, Copy, Debug)]
struct Event {
    pos: f32,
    kind: u8,
    prim: u32,
}

/// Position, then end before planar before start (so a plane at `pos` sees boxes ending
/// there as left of it and boxes starting there as right of it), then id.
#[inline]
fn event_order(a: &Event, b: &Event) -> Ordering {
    a.pos.total_cmp(&b.pos).then(a.kind.cmp(&b.kind)).then(a.prim.cmp(&b.prim))
}

fn push_events(lists: &mut [Vec<Event>; 3], b: &Aabb, prim: u32) {
    for (k, list) in lists.iter_mut().enumerate() {
        // `+ 0.0` turns -0 into +0, so equal positions are equal under `total_cmp` too.
        let (lo, hi) = (b.min[k] + 0.0, b.max[k] + 0.0);
        if lo == hi {
            list.push(Event { pos: lo, kind: PLANAR, prim });
        } else {
            list.push(Event { pos: lo, kind: START, prim });
            list.push(Event { pos: hi, kind: END, prim });
        }
    }
}

fn merge(a: Vec<Event>, mut b: Vec<Event>) -> Vec<Event> {
    if b.is_empty() {
        return a;
    }
    b.sort_unstable_by(event_order);
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if event_order(&a[i], &b[j]) != Ordering::Greater {
            out.push(a[i]);
            i += 1;
        } else {
            out.push(b[j]);
            j += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

#[derive(Clone, Copy, Debug)]
struct Split {
    cost: f32,
    axis: usize,
    pos: f32,
    /// Whether primitives lying flat in the plane go to the below side.
    planar_below: bool,
}

const BOTH: u8 = 0;
const BELOW: u8 = 1;
const ABOVE: u8 = 2;

struct Builder<'a> {
    boxes: &'a [Aabb],
    cfg: KdConfig,
    max_depth: u32,
    side: Vec<u8>,
    nodes: Vec<KdNode>,
    prim_bounds: Vec<Aabb>,
    prim_indices: Vec<u32>,
    leaves: usize,
    deepest: u32,
}

impl<'a> Builder<'a> {
    /// The SAH cost of splitting `voxel` at `pos` on axis `k` with `counts` = (primitives
    /// only below, only above, flat in the plane), and where the flat ones go.
    fn price(
        &self,
        voxel: &Aabb,
        inv_area: f32,
        k: usize,
        pos: f32,
        counts: (usize, usize, usize),
    ) -> (f32, bool) {
        let (nb, na, np) = counts;
        let (mut below, mut above) = (*voxel, *voxel);
        below.max[k] = pos;
        above.min[k] = pos;
        let (pb, pa) = (below.surface_area() * inv_area, above.surface_area() * inv_area);
        let c = &self.cfg;
        let cost = |nb: usize, na: usize| {
            let bonus = if nb == 0 || na == 0 { 1.0 - c.empty_bonus } else { 1.0 };
            c.traversal_cost + c.intersection_cost * bonus * (pb * nb as f32 + pa * na as f32)
        };
        let (cb, ca) = (cost(nb + np, na), cost(nb, na + np));
        if cb <= ca { (cb, true) } else { (ca, false) }
    }

    /// The cheapest plane strictly inside the voxel, by one sweep per axis.
    fn best_split(&self, voxel: &Aabb, events: &[Vec<Event>; 3], n: usize) -> Option<Split> {
        let area = voxel.surface_area();
        if area <= 0.0 || !area.is_finite() {
            return None;
        }
        let inv_area = 1.0 / area;
        let mut best: Option<Split> = None;
        for (k, ev) in events.iter().enumerate() {
            let (lo, hi) = (voxel.min[k], voxel.max[k]);
            if lo >= hi {
                continue;
            }
            let (mut nb, mut na) = (0usize, n);
            let mut i = 0;
            while i < ev.len() {
                let pos = ev[i].pos;
                let (mut ends, mut planar, mut starts) = (0, 0, 0);
                while i < ev.len() && ev[i].pos == pos && ev[i].kind == END {
                    ends += 1;
                    i += 1;
                }
                while i < ev.len() && ev[i].pos == pos && ev[i].kind == PLANAR {
                    planar += 1;
                    i += 1;
                }
                while i < ev.len() && ev[i].pos == pos && ev[i].kind == START {
                    starts += 1;
                    i += 1;
                }
                na -= planar + ends;
                if pos > lo && pos < hi {
                    let (cost, planar_below) = self.price(voxel, inv_area, k, pos, (nb, na, planar));
                    if best.is_none_or(|b| cost < b.cost) {
                        best = Some(Split { cost, axis: k, pos, planar_below });
                    }
                }
                nb += starts + planar;
            }
        }
        best
    }

    fn leaf(&mut self, mut prims: Vec<u32>) {
        prims.sort_unstable();
        self.nodes.push(KdNode::leaf(self.prim_indices.len(), prims.len()));
        self.prim_indices.extend_from_slice(&prims);
        self.leaves += 1;
    }

    fn build(&mut self, voxel: Aabb, events: [Vec<Event>; 3], depth: u32) {
        self.deepest = self.deepest.max(depth);
        // Every primitive of the node has one planar or one start event on axis 0.
        let prims: Vec<u32> = events[0].iter().filter(|e| e.kind != END).map(|e| e.prim).collect();
        let n = prims.len();
        self.prim_bounds.push(prims.iter().fold(Aabb::EMPTY, |b, &p| b.union(self.boxes[p as usize])));
        if n <= self.cfg.leaf_size || depth >= self.max_depth {
            return self.leaf(prims);
        }
        let leaf_cost = self.cfg.intersection_cost * n as f32;
        let Some(split) = self.best_split(&voxel, &events, n).filter(|s| s.cost < leaf_cost) else {
            return self.leaf(prims);
        };
        let (k, pos) = (split.axis, split.pos);

        // Classify by the events of the split axis.
        for &p in &prims {
            self.side[p as usize] = BOTH;
        }
        for e in &events[k] {
            let s = &mut self.side[e.prim as usize];
            match e.kind {
                END if e.pos <= pos => *s = BELOW,
                START if e.pos >= pos => *s = ABOVE,
                PLANAR => {
                    *s = if e.pos < pos || (e.pos == pos && split.planar_below) { BELOW } else { ABOVE };
                }
                _ => {}
            }
        }
        let (mut below_voxel, mut above_voxel) = (voxel, voxel);
        below_voxel.max[k] = pos;
        above_voxel.min[k] = pos;

        // Events of one-sided primitives keep their order; straddlers get new, clipped ones.
        let [mut below, mut above]: [[Vec<Event>; 3]; 2] = Default::default();
        for (j, list) in events.into_iter().enumerate() {
            for e in list {
                match self.side[e.prim as usize] {
                    BELOW => below[j].push(e),
                    ABOVE => above[j].push(e),
                    _ => {}
                }
            }
        }
        let [mut new_below, mut new_above]: [[Vec<Event>; 3]; 2] = Default::default();
        for &p in prims.iter().filter(|&&p| self.side[p as usize] == BOTH) {
            let b = &self.boxes[p as usize];
            push_events(&mut new_below, &b.intersection(below_voxel), p);
            push_events(&mut new_above, &b.intersection(above_voxel), p);
        }
        drop(prims);
        for j in 0..3 {
            below[j] = merge(std::mem::take(&mut below[j]), std::mem::take(&mut new_below[j]));
            above[j] = merge(std::mem::take(&mut above[j]), std::mem::take(&mut new_above[j]));
        }

        let me = self.nodes.len();
        self.nodes.push(KdNode::leaf(0, 0)); // patched below
        if n >= self.cfg.parallel_min && rayon::current_num_threads() > 1 {
            // The above subtree in a builder of its own (its own scratch), appended after
            // the below one: the depth-first order of a serial build.
            let mut sub = self.fresh();
            rayon::join(
                || self.build(below_voxel, below, depth + 1),
                || sub.build(above_voxel, above, depth + 1),
            );
            self.nodes[me] = KdNode::interior(k, pos, self.nodes.len());
            self.append(sub);
            return;
        }
        self.build(below_voxel, below, depth + 1);
        self.nodes[me] = KdNode::interior(k, pos, self.nodes.len());
        self.build(above_voxel, above, depth + 1);
    }

    /// An empty builder over the same primitives and settings.
    fn fresh(&self) -> Self {
        Builder::new(self.boxes, self.cfg, self.max_depth)
    }

    fn new(boxes: &'a [Aabb], cfg: KdConfig, max_depth: u32) -> Self {
        Builder {
            boxes,
            cfg,
            max_depth,
            side: vec![BOTH; boxes.len()],
            nodes: Vec::new(),
            prim_bounds: Vec::new(),
            prim_indices: Vec::new(),
            leaves: 0,
            deepest: 0,
        }
    }

    /// Append a subtree that `fresh` started (its indices made relative to this tree).
    fn append(&mut self, sub: Builder<'_>) {
        let (nodes, prims) = (self.nodes.len(), self.prim_indices.len());
        self.nodes.extend(sub.nodes.into_iter().map(|n| n.shifted(nodes, prims)));
        self.prim_bounds.extend(sub.prim_bounds);
        self.prim_indices.extend(sub.prim_indices);
        self.leaves += sub.leaves;
        self.deepest = self.deepest.max(sub.deepest);
    }
}

impl KdTree {
    /// Build with the default [`KdConfig`].
    pub fn build(prims: &impl Primitives) -> KdTree {
        Self::build_with(prims, KdConfig::default())
    }

    /// Build over the boxes of `prims` with the given costs and limits.
    pub fn build_with(prims: &impl Primitives, cfg: KdConfig) -> KdTree {
        let boxes: Vec<Aabb> = (0..prims.count() as u32).map(|i| prims.bounds(i)).collect();
        Self::from_bounds(&boxes, cfg)
    }

    /// Build over one box per primitive (primitive `i` is `boxes[i]`).
    pub fn from_bounds(boxes: &[Aabb], cfg: KdConfig) -> KdTree {
        let mut tree = KdTree {
            nodes: Vec::new(),
            prim_indices: Vec::new(),
            prim_bounds: Vec::new(),
            bounds: Aabb::EMPTY,
            eps: 0.0,
            prim_count: boxes.len(),
            leaves: 0,
            max_depth: 0,
        };
        let mut events: [Vec<Event>; 3] = Default::default();
        let mut count = 0usize;
        for (i, b) in boxes.iter().enumerate() {
            if indexable(b) {
                push_events(&mut events, b, i as u32);
                tree.bounds = tree.bounds.union(*b);
                count += 1;
            }
        }
        if count == 0 {
            return tree;
        }
        for list in &mut events {
            list.sort_unstable_by(event_order);
        }
        let auto_depth = (8.0 + 1.3 * (count as f32).log2()).round() as u32;
        let max_depth = cfg.max_depth.unwrap_or(auto_depth).min(KD_MAX_DEPTH);
        let mut b = Builder::new(boxes, cfg, max_depth);
        b.build(tree.bounds, events, 0);
        let scale = tree.bounds.min.abs().max(tree.bounds.max.abs()).max_element();
        tree.eps = 1e-5 * scale + f32::MIN_POSITIVE;
        tree.nodes = b.nodes;
        tree.prim_bounds = b.prim_bounds;
        tree.prim_indices = b.prim_indices;
        tree.leaves = b.leaves;
        tree.max_depth = b.deepest;
        tree
    }

    /// The depth-first node array; node 0 is the root (empty when nothing is indexed).
    pub fn nodes(&self) -> &[KdNode] {
        &self.nodes
    }

    /// Primitive ids in leaf order; a straddling primitive appears in several leaves.
    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    /// The root cell: the box around every indexed primitive.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Walk the leaves the ray passes through, front to back. `visit` returns `None` to stop,
    /// or the distance beyond which nothing interests it any more (cells starting after it
    /// are skipped).
    ///
    /// Each split decision is widened by a tolerance of about 1e-5 of the scene's magnitude
    /// (converted to a distance along the ray), so a ray grazing a split plane visits both
    /// sides: primitives touching the plane are referenced on one side only.
    #[inline]
    fn traverse(&self, ray: &Ray, mut visit: impl FnMut(&[u32]) -> Option<f32>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = ray.dir.recip();
        let wide = Aabb {
            min: self.bounds.min - Vec3A::splat(self.eps),
            max: self.bounds.max + Vec3A::splat(self.eps),
        };
        let Some((t0, t1)) = wide.intersect(ray, inv) else {
            return;
        };
        let slack = (Vec3A::splat(self.eps) + ray.origin.abs() * 1e-6) * inv.abs();
        let mut stack = [(0u32, 0f32, 0f32); KD_MAX_DEPTH as usize + 2];
        let mut sp = 0;
        let (mut idx, mut tmin, mut tmax) = (0usize, t0, t1);
        let mut cutoff = f32::INFINITY;
        loop {
            let node = self.nodes[idx];
            if !node.is_leaf() {
                let k = node.axis();
                let split = node.split();
                let (below, above) = (idx + 1, node.above_child());
                let (o, d) = (ray.origin[k], ray.dir[k]);
                if d == 0.0 {
                    // Parallel to the plane: the side of the origin, or both when on it.
                    if o < split - self.eps {
                        idx = below;
                    } else if o > split + self.eps {
                        idx = above;
                    } else {
                        stack[sp] = (above as u32, tmin, tmax);
                        sp += 1;
                        idx = below;
                    }
                    continue;
                }
                let ts = (split - o) * inv[k];
                let sl = slack[k] + ts.abs() * 1e-6;
                // Along the ray, the side it is on before crossing the plane comes first.
                let (first, second) = if d > 0.0 { (below, above) } else { (above, below) };
                if ts >= tmax + sl {
                    idx = first;
                } else if ts <= tmin - sl {
                    idx = second;
                } else {
                    // NaN (a denormal direction exactly on the plane) lands here: both sides.
                    stack[sp] = (second as u32, (ts - sl).max(tmin), tmax);
                    sp += 1;
                    idx = first;
                    tmax = (ts + sl).min(tmax);
                }
                continue;
            }
            let prims = &self.prim_indices[node.prim_range()];
            if !prims.is_empty() {
                match visit(prims) {
                    None => return,
                    Some(c) => cutoff = c,
                }
            }
            // Pop the nearest pending cell that starts before the cutoff.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (i, a, b) = stack[sp];
                if a <= cutoff {
                    (idx, tmin, tmax) = (i as usize, a, b);
                    break;
                }
            }
        }
    }

    /// The nearest hit `(primitive, t)`. `test(prim, ray)` returns the primitive's hit
    /// distance within `ray.t_min..=ray.t_max`; the ray it gets has `t_max` shrunk to the
    /// best hit so far. Traversal stops once the best hit lies before the next cell. Exact
    /// ties go to the lower id.
    #[inline]
    pub fn closest_hit<F>(&self, ray: &Ray, mut test: F) -> Option<(u32, f32)>
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        let mut st = crate::wide::Closest { ray: *ray, best: None };
        self.traverse(ray, |prims| {
            for &p in prims {
                if let Some(t) = test(p, &st.ray) {
                    st.offer(p, t);
                }
            }
            Some(st.best.map_or(f32::INFINITY, |(_, t)| t))
        });
        st.best
    }

    /// Whether any primitive is hit within the ray's interval; stops at the first hit.
    #[inline]
    pub fn any_hit<F>(&self, ray: &Ray, mut test: F) -> bool
    where
        F: FnMut(u32, &Ray) -> bool,
    {
        let mut hit = false;
        self.traverse(ray, |prims| {
            hit = prims.iter().any(|&p| test(p, ray));
            (!hit).then_some(f32::INFINITY)
        });
        hit
    }

    /// Visit every node whose cell (clipped to its primitives' bounds) `enter` accepts, and
    /// the primitives of the accepted leaves (repeats included).
    fn walk(&self, mut enter: impl FnMut(&Aabb, &Aabb) -> bool, mut leaf: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![(0usize, self.bounds)];
        while let Some((i, cell)) = stack.pop() {
            if !enter(&cell, &self.prim_bounds[i]) {
                continue;
            }
            let node = self.nodes[i];
            if node.is_leaf() {
                for &p in &self.prim_indices[node.prim_range()] {
                    leaf(p);
                }
            } else {
                let (mut below, mut above) = (cell, cell);
                below.max[node.axis()] = node.split();
                above.min[node.axis()] = node.split();
                stack.push((node.above_child(), above));
                stack.push((i + 1, below));
            }
        }
    }
}

/// An f32 key ordered totally, for the heap.
#[derive(Clone, Copy, PartialEq, Debug)]
struct Key(f32);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl SpatialIndex for KdTree {
    #[inline]
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        KdTree::closest_hit(self, ray, |i, r| prims.intersect(i, r))
    }

    #[inline]
    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        KdTree::any_hit(self, ray, |i, r| prims.intersect(i, r).is_some())
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        out.clear();
        self.traverse(ray, |leaf| {
            out.extend(leaf.iter().filter_map(|&p| prims.intersect(p, ray).map(|t| (p, t))));
            Some(f32::INFINITY)
        });
        sort_hits(out);
    }

    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>) {
        out.clear();
        let mut seen = vec![false; self.prim_count];
        // Boxes and spheres are tested exactly, so the cell clipped to the primitives' bounds
        // may prune; the frustum's per-plane test is only monotone under growing boxes, so
        // it gets the primitives' bounds alone.
        let frustum = matches!(region, Region::Frustum(_));
        self.walk(
            |cell, pb| region.overlaps_box(&if frustum { *pb } else { cell.intersection(*pb) }),
            |p| {
                if !std::mem::replace(&mut seen[p as usize], true) && prims.overlaps(p, region) {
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
        // Best-first over cells and primitives in one heap keyed by distance from the eye.
        // Every point of a primitive's box lies in a cell of a leaf that references it, so
        // the cell (clipped to the primitives' bounds) is never farther than the primitive:
        // the order is exact. Cells pop before primitives at equal keys (and are lowered by a
        // hair for safety), so equidistant primitives are all queued before any is output.
        let mut seen = vec![false; self.prim_count];
        let mut cells = vec![self.bounds];
        let key = |cell: &Aabb, i: usize| {
            let d = box_distance(&cell.intersection(self.prim_bounds[i]), eye);
            Key((d - 1e-6 * d).max(0.0))
        };
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((key(&cells[0], 0), 0u8, 0u32, 0u32)));
        while let Some(Reverse((_, kind, i, c))) = heap.pop() {
            if kind == 1 {
                out.push(i);
                continue;
            }
            let node = self.nodes[i as usize];
            let cell = cells[c as usize];
            if node.is_leaf() {
                for &p in &self.prim_indices[node.prim_range()] {
                    if !std::mem::replace(&mut seen[p as usize], true) {
                        heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), 1, p, 0)));
                    }
                }
            } else {
                let (mut below, mut above) = (cell, cell);
                below.max[node.axis()] = node.split();
                above.min[node.axis()] = node.split();
                for (child, cell) in [(i as usize + 1, below), (node.above_child(), above)] {
                    if self.prim_bounds[child].is_empty() {
                        continue; // an empty leaf
                    }
                    cells.push(cell);
                    heap.push(Reverse((key(&cell, child), 0, child as u32, cells.len() as u32 - 1)));
                }
            }
        }
    }

    fn index_stats(&self) -> IndexStats {
        IndexStats {
            nodes: self.nodes.len(),
            leaves: self.leaves,
            max_depth: self.max_depth,
            bytes: self.nodes.len() * size_of::<KdNode>()
                + self.prim_bounds.len() * size_of::<Aabb>()
                + self.prim_indices.len() * size_of::<u32>(),
            references: self.prim_indices.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Boxes(Vec<Aabb>);
    impl Primitives for Boxes {
        fn count(&self) -> usize {
            self.0.len()
        }
        fn bounds(&self, i: u32) -> Aabb {
            self.0[i as usize]
        }
        fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
            self.0[i as usize].intersect(ray, ray.dir.recip()).map(|t| t.0)
        }
    }

    #[test]
    fn nodes_are_eight_bytes_and_round_trip() {
        assert_eq!(size_of::<KdNode>(), 8);
        let n = KdNode::interior(2, -1.5, 12345);
        assert!(!n.is_leaf());
        assert_eq!((n.axis(), n.split(), n.above_child()), (2, -1.5, 12345));
        let l = KdNode::leaf(77, 5);
        assert!(l.is_leaf());
        assert_eq!(l.prim_range(), 77..82);
    }

    #[test]
    fn two_separated_clusters_split_between_them() {
        let mut v = Vec::new();
        for i in 0..8 {
            let o = Vec3A::new(i as f32 * 0.1, 0.0, 0.0);
            v.push(Aabb::new(o, o + Vec3A::splat(0.05)));
            let o = o + Vec3A::new(10.0, 0.0, 0.0);
            v.push(Aabb::new(o, o + Vec3A::splat(0.05)));
        }
        let t = KdTree::build(&Boxes(v));
        let root = t.nodes()[0];
        assert!(!root.is_leaf());
        assert_eq!(root.axis(), 0);
        assert!(root.split() >= 0.75 && root.split() <= 10.0, "split {}", root.split());
        // Each primitive once: nothing straddles.
        assert_eq!(t.prim_indices().len(), 16);
    }

    #[test]
    fn straddlers_are_referenced_on_both_sides() {
        // Many small boxes left and right, one long box across both.
        let mut v: Vec<Aabb> = (0..20)
            .map(|i| {
                let x = if i % 2 == 0 { -5.0 } else { 5.0 } + (i / 2) as f32 * 0.01;
                Aabb::new(Vec3A::new(x, 0.0, 0.0), Vec3A::new(x + 0.1, 0.1, 0.1))
            })
            .collect();
        v.push(Aabb::new(Vec3A::new(-5.0, 0.0, 0.0), Vec3A::new(5.1, 0.1, 0.1)));
        let t = KdTree::build(&Boxes(v));
        let refs = t.prim_indices().iter().filter(|&&p| p == 20).count();
        assert!(refs >= 2, "the long box is in {refs} leaves");
    }
}
