//! A fast binned-SAH builder of the binary tree the wide trees are collapsed from.
//!
//! The same algorithm as the crate's [`crate::Bvh`] builder (binned surface-area
//! heuristic, 32 bins per axis, object-median fallback, depth kept below 64), organised for
//! speed: it moves 32-byte primitive records (box and id) instead of indices into the box
//! array, so every pass over a node reads memory in order; it bins all three axes in one
//! pass; it computes the children's boxes while partitioning, so no pass is repeated; and
//! large nodes bin in parallel. The output has the [`Bvh`](crate::Bvh) node layout.

use crate::build::{MAX_DEPTH, is_valid};
use crate::node::BvhNode;
use glam::Vec3A;
use prism_core::Aabb;
use rayon::prelude::*;

const BINS: usize = 32;
/// Subtrees with at least this many primitives are built as parallel tasks.
pub(super) const PAR_TASK: usize = 4096;
/// Nodes with at least this many primitives bin in parallel chunks.
pub(super) const PAR_BIN: usize = 1 << 16;
/// A leaf holds at most this many primitives; the collapse may merge subtrees further.
pub(super) const MAX_LEAF: usize = 4;

/// A primitive's box and id, 32 bytes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(super) struct Prim {
    pub(super) lo: [f32; 3],
    pub(super) id: u32,
    pub(super) hi: [f32; 3],
    pub(super) _pad: u32,
}

impl Prim {
    #[inline(always)]
    pub(super) fn lo(&self) -> Vec3A {
        Vec3A::from_array(self.lo)
    }
    #[inline(always)]
    pub(super) fn hi(&self) -> Vec3A {
        Vec3A::from_array(self.hi)
    }
    /// The centroid (halves first, so boxes near `f32::MAX` do not overflow).
    #[inline(always)]
    fn centroid(&self) -> Vec3A {
        self.lo() * 0.5 + self.hi() * 0.5
    }
}

/// Box and centroid bounds of a set of primitives.
#[derive(Clone, Copy, Debug)]
pub(super) struct Extent {
    pub(super) lo: Vec3A,
    pub(super) hi: Vec3A,
    pub(super) clo: Vec3A,
    pub(super) chi: Vec3A,
}

impl Extent {
    pub(super) const EMPTY: Extent = Extent {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
        clo: Vec3A::INFINITY,
        chi: Vec3A::NEG_INFINITY,
    };

    #[inline(always)]
    fn add(&mut self, p: &Prim) {
        let (lo, hi) = (p.lo(), p.hi());
        self.lo = self.lo.min(lo);
        self.hi = self.hi.max(hi);
        let c = lo * 0.5 + hi * 0.5;
        self.clo = self.clo.min(c);
        self.chi = self.chi.max(c);
    }

    fn union(self, o: Extent) -> Extent {
        Extent {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            clo: self.clo.min(o.clo),
            chi: self.chi.max(o.chi),
        }
    }

    pub(super) fn aabb(&self) -> Aabb {
        Aabb { min: self.lo, max: self.hi }
    }

    pub(super) fn of(prims: &[Prim]) -> Extent {
        if prims.len() >= PAR_BIN {
            prims
                .par_chunks(PAR_BIN / 4)
                .map(|c| {
                    let mut e = Extent::EMPTY;
                    c.iter().for_each(|p| e.add(p));
                    e
                })
                .reduce(|| Extent::EMPTY, Extent::union)
        } else {
            let mut e = Extent::EMPTY;
            prims.iter().for_each(|p| e.add(p));
            e
        }
    }
}

/// Half surface areas measured in units of a node's half extent, so they stay in `0..=3`
/// in `f32`: the SAH only compares areas within one node, and a node near `f32::MAX` in
/// size neither overflows nor gives `inf * 0`.
#[derive(Clone, Copy)]
pub(super) struct AreaUnit(f32);

impl AreaUnit {
    pub(super) fn of(e: &Extent) -> AreaUnit {
        let half = (e.hi * 0.5 - e.lo * 0.5).max_element();
        let s = 1.0 / half;
        AreaUnit(if half > 0.0 && s.is_finite() { s } else { 1.0 })
    }

    /// Half the area of the box `lo..hi` (zero if empty), for boxes inside the node.
    #[inline(always)]
    pub(super) fn half_area(self, lo: Vec3A, hi: Vec3A) -> f32 {
        if lo.x > hi.x {
            return 0.0;
        }
        let d = (hi * 0.5 - lo * 0.5) * self.0;
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

/// Per-axis bins: box, centroid bounds and count. Only the first `n` of the `BINS` slots
/// are used (small nodes use fewer bins, so a node costs time in proportion to its
/// primitives). The children's extents after a split are unions of bins.
#[derive(Clone, Copy)]
pub(super) struct Bins {
    n: usize,
    e: [[Extent; BINS]; 3],
    count: [[u32; BINS]; 3],
}

impl Bins {
    pub(super) fn new() -> Bins {
        Bins { n: BINS, e: [[Extent::EMPTY; BINS]; 3], count: [[0; BINS]; 3] }
    }

    /// Empty the first `n` bins of each axis for reuse.
    fn reset(&mut self, n: usize) {
        self.n = n;
        for a in 0..3 {
            self.e[a][..n].fill(Extent::EMPTY);
            self.count[a][..n].fill(0);
        }
    }

    #[inline(always)]
    fn add(&mut self, p: &Prim, map: &BinMap) {
        let (lo, hi) = (p.lo(), p.hi());
        let c = lo * 0.5 + hi * 0.5;
        for (a, i) in map.bins(c).into_iter().enumerate() {
            let e = &mut self.e[a][i];
            e.lo = e.lo.min(lo);
            e.hi = e.hi.max(hi);
            e.clo = e.clo.min(c);
            e.chi = e.chi.max(c);
            self.count[a][i] += 1;
        }
    }

    fn merge(&mut self, o: &Bins) {
        for a in 0..3 {
            for i in 0..self.n {
                self.e[a][i] = self.e[a][i].union(o.e[a][i]);
                self.count[a][i] += o.count[a][i];
            }
        }
    }

    /// The extent of bins `range` on `axis`.
    fn extent(&self, axis: usize, range: std::ops::Range<usize>) -> Extent {
        self.e[axis][range].iter().fold(Extent::EMPTY, |acc, e| acc.union(*e))
    }
}

/// `bins / ext` per axis: bins per unit length over extents `ext`, 0 on an axis without
/// extent (or one so thin that the ratio is not finite).
pub(super) fn bins_per_unit(ext: Vec3A, bins: f32) -> Vec3A {
    let f = |x: f32| {
        let k = bins / x;
        if x > 0.0 && k.is_finite() { k } else { 0.0 }
    };
    Vec3A::new(f(ext.x), f(ext.y), f(ext.z))
}

/// Centroid to bin, per axis; an axis without spread maps everything to bin 0.
#[derive(Clone, Copy)]
struct BinMap {
    lo: Vec3A,
    scale: Vec3A,
    last: f32,
}

impl BinMap {
    fn new(e: &Extent, bins: usize) -> BinMap {
        let scale = bins_per_unit(e.chi - e.clo, bins as f32 * (1.0 - 1e-6));
        BinMap { lo: e.clo, scale, last: (bins - 1) as f32 }
    }

    #[inline(always)]
    fn bins(&self, c: Vec3A) -> [usize; 3] {
        let t = ((c - self.lo) * self.scale).max(Vec3A::ZERO).min(Vec3A::splat(self.last));
        let i = truncate(t);
        // (`min` proves the indices in range to the compiler.)
        [(i[0] as usize).min(BINS - 1), (i[1] as usize).min(BINS - 1), (i[2] as usize).min(BINS - 1)]
    }

    #[inline(always)]
    fn bin(&self, c: Vec3A, axis: usize) -> usize {
        self.bins(c)[axis]
    }
}

/// The lanes of `t` (each in `0..BINS`) truncated to integers, all at once: Rust's
/// saturating scalar casts cost more than the rest of a binning step.
#[inline(always)]
fn truncate(t: Vec3A) -> [u32; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128, __m128i, _mm_cvttps_epi32};
        // SAFETY: SSE2 is part of x86_64; `__m128i` is 16 plain bytes, as is `[u32; 4]`.
        unsafe { std::mem::transmute::<__m128i, [u32; 4]>(_mm_cvttps_epi32(__m128::from(t))) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        [t.x as u32, t.y as u32, t.z as u32, 0]
    }
}

/// Build the depth-first binary node array over `bounds` (invalid boxes left out) and the
/// primitive order its leaves refer to.
pub(crate) fn build(bounds: &[Aabb]) -> (Vec<BvhNode>, Vec<u32>) {
    assert!(bounds.len() < (u32::MAX / 2) as usize, "too many primitives for a BVH with u32 indices");
    let make = |(i, b): (usize, &Aabb)| {
        is_valid(b).then(|| Prim { lo: b.min.to_array(), id: i as u32, hi: b.max.to_array(), _pad: 0 })
    };
    let mut prims: Vec<Prim> = if bounds.len() >= PAR_TASK {
        bounds.par_iter().enumerate().with_min_len(1024).filter_map(make).collect()
    } else {
        bounds.iter().enumerate().filter_map(make).collect()
    };
    if prims.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let e = Extent::of(&prims);
    let chunks = node(&mut prims, 0, 0, e, &mut Bins::new());
    let mut nodes = Vec::with_capacity(chunks.iter().map(Vec::len).sum());
    for c in chunks {
        nodes.extend(c);
    }
    let ids = if prims.len() >= PAR_TASK {
        prims.par_iter().map(|p| p.id).collect()
    } else {
        prims.iter().map(|p| p.id).collect()
    };
    (nodes, ids)
}

/// `ceil(log2(n))` for `n >= 1`.
pub(super) fn ceil_log2(n: usize) -> usize {
    (usize::BITS - (n.max(1) - 1).leading_zeros()) as usize
}

/// The subtree over `prims` (whose extent is `e`) as node chunks whose concatenation is its
/// depth-first array; `first` is the position of `prims[0]` in the whole array.
fn node(prims: &mut [Prim], first: usize, depth: usize, e: Extent, bins: &mut Bins) -> Vec<Vec<BvhNode>> {
    if prims.len() < PAR_TASK {
        let mut out = Vec::with_capacity(2 * prims.len());
        node_serial(prims, first, depth, e, &mut out, bins);
        return vec![out];
    }
    match split(prims, depth, &e, bins) {
        None => vec![vec![BvhNode::leaf(e.aabb(), first, prims.len())]],
        Some((mid, axis, el, er)) => {
            let (lp, rp) = prims.split_at_mut(mid);
            let (l, r) = rayon::join(
                || node(lp, first, depth + 1, el, bins),
                || node(rp, first + mid, depth + 1, er, &mut Bins::new()),
            );
            let left_len: usize = l.iter().map(Vec::len).sum();
            let mut out = Vec::with_capacity(1 + l.len() + r.len());
            out.push(vec![BvhNode::interior(e.aabb(), axis, 1 + left_len)]);
            out.extend(l);
            out.extend(r);
            out
        }
    }
}

fn node_serial(
    prims: &mut [Prim],
    first: usize,
    depth: usize,
    e: Extent,
    out: &mut Vec<BvhNode>,
    bins: &mut Bins,
) {
    match split(prims, depth, &e, bins) {
        None => out.push(BvhNode::leaf(e.aabb(), first, prims.len())),
        Some((mid, axis, el, er)) => {
            let me = out.len();
            out.push(BvhNode::interior(e.aabb(), axis, 0));
            let (lp, rp) = prims.split_at_mut(mid);
            node_serial(lp, first, depth + 1, el, out, bins);
            let offset = out.len() - me;
            out[me].set_right_offset(offset);
            node_serial(rp, first + mid, depth + 1, er, out, bins);
        }
    }
}

/// Decide a node: `None` for a leaf, or the split `(mid, axis, left extent, right
/// extent)` with `prims` partitioned so `prims[..mid]` go left.
///
/// Keeps `depth + ceil_log2(n) < MAX_DEPTH`, so median splits from any node still fit.
fn split(
    prims: &mut [Prim],
    depth: usize,
    e: &Extent,
    scratch: &mut Bins,
) -> Option<(usize, u32, Extent, Extent)> {
    let object = if prims.len() <= MAX_LEAF { None } else { best_object_split(prims, e, scratch) };
    object_division(prims, depth, e, object.as_ref())
}

/// [`split`] with the node's best object split already found (`None` for a node of at most
/// [`MAX_LEAF`] primitives, or when no bin boundary separates them).
pub(super) fn object_division(
    prims: &mut [Prim],
    depth: usize,
    e: &Extent,
    object: Option<&ObjectSplit>,
) -> Option<(usize, u32, Extent, Extent)> {
    if prims.len() <= MAX_LEAF {
        return small_split(prims, depth, e);
    }
    Some(match object {
        Some(s) => apply_object_split(prims, depth, e, s),
        None => median(prims, e),
    })
}

/// The cheapest binned object split of a node of more than [`MAX_LEAF`] primitives: its SAH
/// cost (in the node's [`AreaUnit`]), axis and first right bin (`scratch` is the binning's
/// workspace). `None` when no bin boundary separates the centroids.
pub(super) fn best_object_split(prims: &[Prim], e: &Extent, scratch: &mut Bins) -> Option<ObjectSplit> {
    let n = prims.len();
    // Small nodes use fewer bins: about one per primitive.
    let nb = n.clamp(4, BINS);
    let map = BinMap::new(e, nb);
    if map.scale.cmpeq(Vec3A::ZERO).all() {
        // Coincident centroids: no bin separates them.
        return None;
    }
    if n >= PAR_BIN {
        *scratch = prims
            .par_chunks(PAR_BIN / 4)
            .map(|c| {
                let mut b = Bins::new();
                c.iter().for_each(|p| b.add(p, &map));
                b
            })
            .reduce(Bins::new, |mut a, b| {
                a.merge(&b);
                a
            });
    } else {
        scratch.reset(nb);
        prims.iter().for_each(|p| scratch.add(p, &map));
    }
    let bins: &Bins = scratch;
    // Sweep: the cheapest boundary over the three axes.
    let unit = AreaUnit::of(e);
    let mut best: Option<(f32, usize, usize)> = None;
    for a in 0..3 {
        if map.scale[a] == 0.0 {
            continue;
        }
        let mut right = [0.0f32; BINS];
        let (mut lo, mut hi, mut cnt) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0u32);
        for i in (1..nb).rev() {
            lo = lo.min(bins.e[a][i].lo);
            hi = hi.max(bins.e[a][i].hi);
            cnt += bins.count[a][i];
            right[i] = unit.half_area(lo, hi) * cnt as f32;
        }
        let (mut lo, mut hi, mut cnt) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0u32);
        for (i, &right_cost) in right.iter().enumerate().take(nb).skip(1) {
            lo = lo.min(bins.e[a][i - 1].lo);
            hi = hi.max(bins.e[a][i - 1].hi);
            cnt += bins.count[a][i - 1];
            if cnt == 0 || cnt as usize == n {
                continue;
            }
            let cost = unit.half_area(lo, hi) * cnt as f32 + right_cost;
            if best.is_none_or(|b| cost < b.0) {
                best = Some((cost, a, i));
            }
        }
    }
    let (cost, axis, bin) = best?;
    let left = bins.count[axis][..bin].iter().sum::<u32>() as usize;
    let (left_extent, right_extent) = (bins.extent(axis, 0..bin), bins.extent(axis, bin..nb));
    Some(ObjectSplit { cost, axis, bin, left, map, left_extent, right_extent })
}

/// A binned object split (see [`best_object_split`]).
pub(super) struct ObjectSplit {
    pub(super) cost: f32,
    axis: usize,
    bin: usize,
    /// Primitives on the left.
    left: usize,
    map: BinMap,
    pub(super) left_extent: Extent,
    pub(super) right_extent: Extent,
}

/// Partition `prims` by the object split `s` (by the median instead where the deeper
/// leaves would pass the depth bound).
fn apply_object_split(
    prims: &mut [Prim],
    depth: usize,
    e: &Extent,
    s: &ObjectSplit,
) -> (usize, u32, Extent, Extent) {
    let n = prims.len();
    // Nodes above the leaf size always split (the collapse merges them back where leaves
    // of several packets pay).
    let fits = depth + 1 + ceil_log2(s.left.max(n - s.left)) < MAX_DEPTH;
    if !fits {
        return median(prims, e);
    }
    let mid = partition(prims, |p| s.map.bin(p.centroid(), s.axis) < s.bin);
    debug_assert_eq!(mid, s.left);
    (mid, s.axis as u32, s.left_extent, s.right_extent)
}

/// A node of at most [`MAX_LEAF`] primitives is one packet to the collapse, which prices
/// it by its area. Splitting it only pays where the two halves' boxes together have less
/// area than the node's: a Cornell box's floor and side wall (two slabs whose common box
/// is the whole room, hit by every ray) but rarely neighbours on a mesh. So the split is
/// offered then (the best over the three axes, by centroid order), and the collapse decides
/// whether to use it.
fn small_split(prims: &mut [Prim], depth: usize, e: &Extent) -> Option<(usize, u32, Extent, Extent)> {
    let n = prims.len();
    if n < 2 {
        return None;
    }
    let unit = AreaUnit::of(e);
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if e.chi[axis] <= e.clo[axis] {
            continue;
        }
        let mut order = [0usize; MAX_LEAF];
        order.iter_mut().enumerate().for_each(|(i, o)| *o = i);
        order[..n].sort_by(|&a, &b| prims[a].centroid()[axis].total_cmp(&prims[b].centroid()[axis]));
        for k in 1..n {
            let side = |r: &[usize]| {
                let mut x = Extent::EMPTY;
                r.iter().for_each(|&i| x.add(&prims[i]));
                unit.half_area(x.lo, x.hi)
            };
            let cost = side(&order[..k]) + side(&order[k..n]);
            if best.is_none_or(|b| cost < b.0) {
                best = Some((cost, axis, k));
            }
        }
    }
    let (cost, axis, mid) = best?;
    // (And only while the deeper leaves stay within the depth bound, as `split` keeps it.)
    if cost >= unit.half_area(e.lo, e.hi) || depth + 1 + ceil_log2(mid.max(n - mid)) >= MAX_DEPTH {
        return None;
    }
    prims.sort_by(|a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
    let (l, r) = prims.split_at(mid);
    Some((mid, axis as u32, Extent::of(l), Extent::of(r)))
}

/// Object median along the widest centroid axis: always separates and halves the count.
fn median(prims: &mut [Prim], e: &Extent) -> (usize, u32, Extent, Extent) {
    let ext = e.chi - e.clo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = prims.len() / 2;
    prims.select_nth_unstable_by(mid, |a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
    let (l, r) = prims.split_at(mid);
    (mid, axis as u32, Extent::of(l), Extent::of(r))
}

/// Move the primitives satisfying `left` to the front; returns how many there are.
/// Branch-free (Lomuto with an unconditional swap): which side a primitive goes to is as
/// good as random, so a branch on it would mispredict half the time.
fn partition(prims: &mut [Prim], left: impl Fn(&Prim) -> bool) -> usize {
    let mut i = 0;
    for j in 0..prims.len() {
        let l = left(&prims[j]);
        prims.swap(i, j);
        i += l as usize;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Bvh;

    /// The same invariants as the crate's builder: every valid primitive in exactly one
    /// leaf, leaves covering the order, boxes nested, depth bounded.
    #[test]
    fn trees_are_well_formed() {
        let mut s = prism_core::sampling::Sampler::new(3, 0, 0);
        let mut v = || Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32());
        let random: Vec<Aabb> = (0..50_000).map(|_| Aabb::new(v() * 10.0, v() * 10.0 + v() * 0.2)).collect();
        let nan = Aabb { min: Vec3A::NAN, max: Vec3A::ONE };
        let line: Vec<Aabb> =
            (0..3000).map(|i| Aabb::new(Vec3A::splat(i as f32), Vec3A::splat(i as f32))).collect();
        let grow: Vec<Aabb> = (0..300)
            .map(|i| {
                let x = 1.1f32.powi(i % 150) * if i < 150 { 1.0 } else { -1.0 };
                Aabb::new(Vec3A::new(x, 0.0, 0.0), Vec3A::new(x * 1.01, x.abs(), 1.0))
            })
            .collect();
        for b in
            [random, line, grow, vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 100_000], vec![nan, Aabb::EMPTY]]
        {
            let (nodes, ids) = build(&b);
            let valid = b.iter().filter(|x| is_valid(x)).count();
            assert_eq!(ids.len(), valid);
            let mut seen = vec![false; b.len()];
            for &p in &ids {
                assert!(!std::mem::replace(&mut seen[p as usize], true));
            }
            if valid == 0 {
                assert!(nodes.is_empty());
                continue;
            }
            let inside = |o: &Aabb, i: &Aabb| o.min.cmple(i.min).all() && o.max.cmpge(i.max).all();
            let mut depth = vec![0usize; nodes.len()];
            let mut covered = 0;
            for (i, n) in nodes.iter().enumerate() {
                assert!(depth[i] < MAX_DEPTH);
                if n.is_leaf() {
                    assert_eq!(n.prim_range().start, covered);
                    covered = n.prim_range().end;
                    for &p in &ids[n.prim_range()] {
                        assert!(inside(&n.bounds(), &b[p as usize]));
                    }
                } else {
                    let r = i + n.right_offset() as usize;
                    assert!(
                        inside(&n.bounds(), &nodes[i + 1].bounds())
                            && inside(&n.bounds(), &nodes[r].bounds())
                    );
                    depth[i + 1] = depth[i] + 1;
                    depth[r] = depth[i] + 1;
                }
            }
            assert_eq!(covered, valid);
            // Deterministic despite the parallel parts.
            assert_eq!(build(&b).1, ids);
        }
        // About as good as the crate's builder by its own SAH measure.
        let b: Vec<Aabb> = (0..20_000).map(|_| Aabb::new(v() * 10.0, v() * 10.0 + v() * 0.3)).collect();
        let reference = Bvh::build(&b).stats().sah_cost as f64;
        let ours = sah_cost(&build(&b).0);
        assert!(ours < reference * 1.1, "{ours} vs {reference}");
    }

    /// Four primitives are split when their halves' boxes are smaller together than the
    /// node's (a room's floor and wall), and kept as one leaf when they are not (a strip of
    /// neighbouring mesh triangles).
    #[test]
    fn small_nodes_split_only_where_it_saves_area() {
        let slab = |lo: [f32; 3], hi: [f32; 3]| Aabb::new(Vec3A::from(lo), Vec3A::from(hi));
        let floor = slab([-1.0, -1.0, -1.0], [1.0, -1.0, 1.0]);
        let wall = slab([1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
        let (nodes, ids) = build(&[floor, wall, floor, wall]);
        assert_eq!(nodes.len(), 3, "{nodes:?}");
        let left = nodes[1].prim_range();
        let mut first: Vec<u32> = ids[left].to_vec();
        first.sort();
        assert!(first == [0, 2] || first == [1, 3], "{ids:?}");
        let strip: Vec<Aabb> = (0..4)
            .map(|i| {
                let x = i as f32 * 0.5;
                slab([x, 0.0, 0.0], [x + 1.0, 1.0, 0.1])
            })
            .collect();
        assert_eq!(build(&strip).0.len(), 1);
    }

    fn sah_cost(nodes: &[BvhNode]) -> f64 {
        let root = crate::build::area64(&nodes[0].bounds());
        nodes
            .iter()
            .map(|n| {
                crate::build::area64(&n.bounds()) * if n.is_leaf() { n.prim_count() as f64 } else { 1.0 }
            })
            .sum::<f64>()
            / root
    }
}
