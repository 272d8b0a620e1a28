//! Top-down binned-SAH construction (Wald 2007), parallel over subtrees with `rayon::join`.
//!
//! Each node bins its primitives' centroids into [`BINS`] slots per axis and evaluates the
//! surface-area heuristic only at bin boundaries: O(n) per level instead of a sort, and
//! within a few percent of a full sweep in tree quality.

use crate::node::BvhNode;
use glam::Vec3A;
use prism_core::Aabb;
use rayon::prelude::*;

/// Centroid bins per axis.
const BINS: usize = 32;
/// A leaf never holds more primitives than this (SAH may still stop earlier).
pub(crate) const MAX_LEAF: usize = 8;
/// No node is deeper than `MAX_DEPTH - 1` (root depth 0), so a traversal stack of `MAX_DEPTH`
/// entries never overflows.
pub(crate) const MAX_DEPTH: usize = 64;
/// Subtrees with at least this many primitives are built as parallel tasks; smaller ones
/// are not worth a task.
const PAR_THRESHOLD: usize = 4096;
/// Cost of visiting an interior node, relative to one primitive test.
pub(crate) const TRAVERSAL_COST: f64 = 1.0;

/// Whether a box can be put in the tree: finite and non-empty. NaN and infinite boxes cannot
/// be bounded meaningfully (and would poison the SAH), so the builder leaves them out.
#[inline]
pub(crate) fn is_valid(b: &Aabb) -> bool {
    b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all()
}

/// Surface area in f64, so boxes near `f32::MAX` neither overflow nor give `inf * 0`.
#[inline]
pub(crate) fn area64(b: &Aabb) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let e = b.max.as_dvec3() - b.min.as_dvec3();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

/// `ceil(log2(n))` for `n >= 1`: the depth a median-split subtree of `n` leaves needs.
#[inline]
fn ceil_log2(n: usize) -> usize {
    (usize::BITS - (n.max(1) - 1).leading_zeros()) as usize
}

/// Build the depth-first node array and the primitive order its leaves refer to.
pub(crate) fn build(bounds: &[Aabb]) -> (Vec<BvhNode>, Vec<u32>) {
    build_limited(bounds, MAX_DEPTH)
}

/// [`build`] with every node's depth below `max_depth` (lowered by tests to exercise the
/// limit, which real inputs seldom reach).
pub(crate) fn build_limited(bounds: &[Aabb], max_depth: usize) -> (Vec<BvhNode>, Vec<u32>) {
    assert!(bounds.len() <= (u32::MAX / 2) as usize, "too many primitives for a BVH with u32 indices");
    let centroid = |b: &Aabb| b.min * 0.5 + b.max * 0.5;
    let centroids: Vec<Vec3A> = if bounds.len() >= PAR_THRESHOLD {
        bounds.par_iter().with_min_len(1024).map(centroid).collect()
    } else {
        bounds.iter().map(centroid).collect()
    };
    let mut prims: Vec<u32> = (0..bounds.len() as u32).filter(|&i| is_valid(&bounds[i as usize])).collect();
    if prims.is_empty() {
        return (Vec::new(), prims);
    }
    assert!(ceil_log2(prims.len()) < max_depth, "depth limit too low for the primitive count");
    let builder = Builder { bounds, centroids: &centroids, max_depth };
    let nodes = builder.build_par(&mut prims, 0, 0).concat();
    (nodes, prims)
}

struct Builder<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Vec3A],
    max_depth: usize,
}

enum Plan {
    Leaf,
    /// `prims[..mid]` go left, `prims[mid..]` right.
    Split {
        mid: usize,
        axis: u32,
    },
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: u32,
}

struct SahSplit {
    axis: usize,
    /// Bins `< bin` go left.
    bin: usize,
    /// `sum(area * count)` over both sides, not yet divided by the parent's area.
    cost: f64,
}

impl Builder<'_> {
    /// Returns the subtree as a list of node chunks whose concatenation is its depth-first
    /// array: children are built into separate vectors in parallel, and joining them only
    /// moves vector headers (one copy of every node at the very end).
    fn build_par(&self, prims: &mut [u32], first: usize, depth: usize) -> Vec<Vec<BvhNode>> {
        if prims.len() < PAR_THRESHOLD {
            let mut out = Vec::with_capacity(prims.len());
            self.build_serial(prims, first, depth, &mut out);
            return vec![out];
        }
        let (bounds, plan) = self.plan(prims, depth);
        match plan {
            Plan::Leaf => vec![vec![BvhNode::leaf(bounds, first, prims.len())]],
            Plan::Split { mid, axis } => {
                let (lp, rp) = prims.split_at_mut(mid);
                let (left, right) = rayon::join(
                    || self.build_par(lp, first, depth + 1),
                    || self.build_par(rp, first + mid, depth + 1),
                );
                let left_len: usize = left.iter().map(Vec::len).sum();
                let mut out = Vec::with_capacity(1 + left.len() + right.len());
                out.push(vec![BvhNode::interior(bounds, axis, 1 + left_len)]);
                out.extend(left);
                out.extend(right);
                out
            }
        }
    }

    fn build_serial(&self, prims: &mut [u32], first: usize, depth: usize, out: &mut Vec<BvhNode>) {
        let (bounds, plan) = self.plan(prims, depth);
        match plan {
            Plan::Leaf => out.push(BvhNode::leaf(bounds, first, prims.len())),
            Plan::Split { mid, axis } => {
                let me = out.len();
                out.push(BvhNode::interior(bounds, axis, 0));
                let (lp, rp) = prims.split_at_mut(mid);
                self.build_serial(lp, first, depth + 1, out);
                let offset = out.len() - me;
                out[me].set_right_offset(offset);
                self.build_serial(rp, first + mid, depth + 1, out);
            }
        }
    }

    /// Decide how to split a node (reordering `prims` accordingly) and return its bounds.
    ///
    /// Invariant kept for the depth guarantee: a node at `depth` with `n` primitives has
    /// `depth + ceil_log2(n) < max_depth`, so median splits from here on always fit.
    fn plan(&self, prims: &mut [u32], depth: usize) -> (Aabb, Plan) {
        let mut bounds = Aabb::EMPTY;
        let mut cbounds = Aabb::EMPTY;
        for &p in prims.iter() {
            bounds = bounds.union(self.bounds[p as usize]);
            cbounds = cbounds.union_point(self.centroids[p as usize]);
        }
        let n = prims.len();
        if n <= 1 {
            return (bounds, Plan::Leaf);
        }
        let scale = bin_scale(&cbounds);
        let area = area64(&bounds);
        if let Some(s) = self.best_split(prims, &cbounds, scale).filter(|_| area > 0.0) {
            let split_cost = TRAVERSAL_COST + s.cost / area;
            if n <= MAX_LEAF && n as f64 <= split_cost {
                return (bounds, Plan::Leaf);
            }
            let (lo, k) = (cbounds.min[s.axis], scale[s.axis]);
            let mid = partition(prims, |p| bin_index(self.centroids[p as usize][s.axis], lo, k) < s.bin);
            let fits = depth + 1 + ceil_log2(mid.max(n - mid)) < self.max_depth;
            if mid > 0 && mid < n && fits {
                return (bounds, Plan::Split { mid, axis: s.axis as u32 });
            }
        } else if n <= MAX_LEAF {
            return (bounds, Plan::Leaf);
        }
        (bounds, self.median_split(prims, &cbounds))
    }

    /// The cheapest bin boundary over all three axes, if any separates the primitives.
    fn best_split(&self, prims: &[u32], cbounds: &Aabb, scale: Vec3A) -> Option<SahSplit> {
        let empty = Bin { bounds: Aabb::EMPTY, count: 0 };
        let mut bins = [[empty; BINS]; 3];
        for &p in prims {
            let c = self.centroids[p as usize];
            let b = &self.bounds[p as usize];
            for (axis, axis_bins) in bins.iter_mut().enumerate() {
                let bin = &mut axis_bins[bin_index(c[axis], cbounds.min[axis], scale[axis])];
                bin.bounds = bin.bounds.union(*b);
                bin.count += 1;
            }
        }
        let mut best: Option<SahSplit> = None;
        for (axis, axis_bins) in bins.iter().enumerate() {
            if scale[axis] == 0.0 {
                continue;
            }
            // right_cost[i]: area * count of bins i.. (the right side of boundary i).
            let mut right_cost = [0.0f64; BINS];
            let (mut acc, mut count) = (Aabb::EMPTY, 0u32);
            for i in (1..BINS).rev() {
                acc = acc.union(axis_bins[i].bounds);
                count += axis_bins[i].count;
                right_cost[i] = area64(&acc) * count as f64;
            }
            let (mut acc, mut count) = (Aabb::EMPTY, 0u32);
            for i in 1..BINS {
                acc = acc.union(axis_bins[i - 1].bounds);
                count += axis_bins[i - 1].count;
                if count == 0 || count as usize == prims.len() {
                    continue;
                }
                let cost = area64(&acc) * count as f64 + right_cost[i];
                if best.as_ref().is_none_or(|b| cost < b.cost) {
                    best = Some(SahSplit { axis, bin: i, cost });
                }
            }
        }
        best
    }

    /// Object median along the widest centroid axis: always separates, and halves the
    /// count, so it is the fallback for coincident centroids and the depth limit.
    fn median_split(&self, prims: &mut [u32], cbounds: &Aabb) -> Plan {
        let e = cbounds.extent();
        let axis = if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        };
        let mid = prims.len() / 2;
        let c = self.centroids;
        prims.select_nth_unstable_by(mid, |&a, &b| c[a as usize][axis].total_cmp(&c[b as usize][axis]));
        Plan::Split { mid, axis: axis as u32 }
    }
}

/// Per-axis factor mapping a centroid offset to a bin; 0 for an axis where the centroids do
/// not spread (every centroid then lands in bin 0 and the axis offers no split).
fn bin_scale(cbounds: &Aabb) -> Vec3A {
    let e = cbounds.extent();
    let f = |x: f32| {
        let k = BINS as f32 / x;
        if x > 0.0 && k.is_finite() { k } else { 0.0 }
    };
    Vec3A::new(f(e.x), f(e.y), f(e.z))
}

/// The bin of a centroid coordinate; used for both binning and partitioning, so the two
/// always agree.
#[inline]
fn bin_index(c: f32, lo: f32, k: f32) -> usize {
    (((c - lo) * k) as usize).min(BINS - 1)
}

/// Move the elements satisfying `left` to the front; returns how many there are.
fn partition(prims: &mut [u32], mut left: impl FnMut(u32) -> bool) -> usize {
    let (mut i, mut j) = (0, prims.len());
    while i < j {
        if left(prims[i]) {
            i += 1;
        } else {
            j -= 1;
            prims.swap(i, j);
        }
    }
    i
}
