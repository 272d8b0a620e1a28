//! Spatial splits (SBVH, Stich, Friedrich and Dietrich 2009) for the triangle trees.
//!
//! An object split puts each triangle on one side, so where long triangles cross (the
//! columns, arches and floors of a building) the two children's boxes overlap and a ray
//! entering the overlap visits both. A spatial split cuts the node's box by a plane and
//! the triangles that straddle it into two references, each with the box of its piece
//! (the triangle clipped to its side). Where a node's best object split leaves an overlap
//! of more than [`ALPHA`] of the root's area, the builder also bins such planes and takes
//! the cheaper of the two by the surface-area heuristic, within a budget of duplicated
//! references. Leaves then name whole triangles whose boxes may lie partly outside the
//! leaf, which is harmless: a triangle's hit point lies inside the box of one of its
//! pieces, so the traversal cannot cull the leaf that finds it, and a hit found early
//! from another leaf is still a hit on the triangle.
//!
//! The result has the layout of [`super::build::build`]'s binary tree (duplicated ids in
//! the leaf order), which the wide trees collapse as before. Child budgets are shares of
//! the parent's, fixed before the parallel recursion, so the tree is the same on any
//! number of threads.

use super::build::{
    AreaUnit, Bins, Extent, MAX_LEAF, PAR_BIN, PAR_TASK, Prim, best_object_split, bins_per_unit, ceil_log2,
    object_division,
};
use crate::build::{MAX_DEPTH, area64, is_valid};
use crate::node::BvhNode;
use glam::Vec3A;
use prism_core::Aabb;
use prism_core::shape::Triangle;
use rayon::prelude::*;

/// Spatial splits are tried where the object split's children overlap by more than this
/// fraction of the root's surface area (the paper's alpha: near the root, where overlap
/// costs most, and rarely deep down, where binning would only cost build time).
const ALPHA: f64 = 1e-5;
/// ... and by more than this fraction of the node's own area. A fine mesh's object splits
/// overlap by thin slabs, where binning planes cost build time and seldom win: on a
/// 1.3M-triangle sphere this bound took the build from 4.8x to 1.3x the object-split
/// build's time, with the same speed on Sponza within noise.
const BETA: f64 = 0.3;
/// Nodes of fewer references are left to object splits. Small subtrees collapse into one
/// or two wide nodes, whose one SIMD test covers what a spatial split would separate;
/// splitting there only adds triangle packets (the Cornell box traced 10% slower).
const MIN_SPATIAL: usize = 64;
/// Extra references the whole tree may make, as a fraction of the triangles.
const BUDGET: f64 = 0.3;
/// Bins per axis for spatial splits: on Sponza, 16 built 1.27x faster than 32 (clipping is
/// most of the binning) and traced as fast.
const SBINS: usize = 16;
/// Relative growth of clipped boxes, against the rounding of the clip points.
const PAD: f32 = 1.0 / 1_048_576.0;

/// Build the binary tree over `tris` (triangles with non-finite vertices left out) with
/// spatial splits, and the reference order its leaves refer to (ids may repeat).
pub(crate) fn build_spatial(tris: &[Triangle]) -> (Vec<BvhNode>, Vec<u32>) {
    assert!(tris.len() < (u32::MAX / 2) as usize, "too many primitives for a BVH with u32 indices");
    let refs: Vec<Prim> = tris
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let b = super::tri::triangle_bounds(t);
            is_valid(&b).then(|| Prim { lo: b.min.to_array(), id: i as u32, hi: b.max.to_array(), _pad: 0 })
        })
        .collect();
    if refs.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let e = Extent::of(&refs);
    let ctx = Ctx { tris, root_area: area64(&e.aabb()) };
    // (The wide tree holds at most `MAX_ITEMS` references.)
    let budget = ((refs.len() as f64 * BUDGET) as usize).min(super::MAX_ITEMS.saturating_sub(refs.len()));
    let sub = ctx.node(refs, 0, e, budget, &mut Bins::new());
    // Leaves cover the reference order depth first: number them in one pass.
    let mut nodes = Vec::with_capacity(sub.nodes.iter().map(Vec::len).sum());
    sub.nodes.into_iter().for_each(|c| nodes.extend(c));
    let mut first = 0;
    for n in &mut nodes {
        if n.is_leaf() {
            let count = n.prim_count() as usize;
            *n = BvhNode::leaf(n.bounds(), first, count);
            first += count;
        }
    }
    let mut ids = Vec::with_capacity(first);
    sub.ids.into_iter().for_each(|c| ids.extend(c));
    debug_assert_eq!(ids.len(), first);
    (nodes, ids)
}

/// A built subtree: node chunks and id chunks whose concatenations are its depth-first
/// node array (leaf `first` fields not yet set) and its reference order.
struct Subtree {
    nodes: Vec<Vec<BvhNode>>,
    ids: Vec<Vec<u32>>,
}

struct Ctx<'a> {
    tris: &'a [Triangle],
    root_area: f64,
}

/// How a node is divided.
enum Division {
    Leaf(Vec<Prim>),
    Split { axis: u32, left: (Vec<Prim>, Extent, usize), right: (Vec<Prim>, Extent, usize) },
}

impl Ctx<'_> {
    fn node(&self, refs: Vec<Prim>, depth: usize, e: Extent, budget: usize, bins: &mut Bins) -> Subtree {
        let big = refs.len() >= PAR_TASK;
        match self.divide(refs, depth, &e, budget, bins) {
            Division::Leaf(refs) => Subtree {
                nodes: vec![vec![BvhNode::leaf(e.aabb(), 0, refs.len())]],
                ids: vec![refs.iter().map(|p| p.id).collect()],
            },
            Division::Split { axis, left: (lr, le, lb), right: (rr, re, rb) } => {
                let (l, r) = if big {
                    rayon::join(
                        || self.node(lr, depth + 1, le, lb, bins),
                        || self.node(rr, depth + 1, re, rb, &mut Bins::new()),
                    )
                } else {
                    (self.node(lr, depth + 1, le, lb, bins), self.node(rr, depth + 1, re, rb, bins))
                };
                let left_len: usize = l.nodes.iter().map(Vec::len).sum();
                let mut nodes = Vec::with_capacity(1 + l.nodes.len() + r.nodes.len());
                nodes.push(vec![BvhNode::interior(e.aabb(), axis, 1 + left_len)]);
                nodes.extend(l.nodes);
                nodes.extend(r.nodes);
                let mut ids = l.ids;
                ids.extend(r.ids);
                // Small subtrees merge their chunks, so chunks stay few.
                if !big {
                    return Subtree { nodes: vec![nodes.concat()], ids: vec![ids.concat()] };
                }
                Subtree { nodes, ids }
            }
        }
    }

    fn divide(
        &self,
        mut refs: Vec<Prim>,
        depth: usize,
        e: &Extent,
        budget: usize,
        bins: &mut Bins,
    ) -> Division {
        let n = refs.len();
        let object = if n <= MAX_LEAF { None } else { best_object_split(&refs, e, bins) };
        if n >= MIN_SPATIAL && budget > 0 {
            let overlap = object.as_ref().map_or(f64::INFINITY, |s| {
                let both = s.left_extent.aabb().intersection(s.right_extent.aabb());
                if both.is_empty() { 0.0 } else { area64(&both) }
            });
            if overlap > ALPHA * self.root_area
                && overlap > BETA * area64(&e.aabb())
                && let Some((cost, axis, pos)) = self.best_spatial_split(&refs, e)
                && object.as_ref().is_none_or(|s| cost < s.cost)
                && let Some((left, right)) = self.spatial_partition(&refs, e, axis, pos)
            {
                let extra = left.len() + right.len() - n;
                let deep = depth + 1 + ceil_log2(left.len().max(right.len())) >= MAX_DEPTH;
                if left.len() < n && right.len() < n && extra <= budget && !deep {
                    let (lb, rb) = share(budget - extra, left.len(), right.len());
                    let (le, re) = (Extent::of(&left), Extent::of(&right));
                    return Division::Split {
                        axis: axis as u32,
                        left: (left, le, lb),
                        right: (right, re, rb),
                    };
                }
            }
        }
        match object_division(&mut refs, depth, e, object.as_ref()) {
            None => Division::Leaf(refs),
            Some((mid, axis, le, re)) => {
                let right = refs.split_off(mid);
                let (lb, rb) = share(budget, mid, right.len());
                Division::Split { axis, left: (refs, le, lb), right: (right, re, rb) }
            }
        }
    }

    /// The cheapest plane `(SAH cost in the node's area unit, axis, position)` among the
    /// bin boundaries of the node's box, with straddling triangles clipped into the bins
    /// they cross.
    fn best_spatial_split(&self, refs: &[Prim], e: &Extent) -> Option<(f32, usize, f32)> {
        let nb = SBINS;
        let grid = Grid::new(e, nb);
        let bins = if refs.len() >= PAR_BIN {
            refs.par_chunks(PAR_BIN / 4)
                .map(|c| self.bin(c, &grid))
                .reduce(SpatialBins::new, |a, b| a.merge(&b, nb))
        } else {
            self.bin(refs, &grid)
        };
        let unit = AreaUnit::of(e);
        let mut best: Option<(f32, usize, f32)> = None;
        for axis in 0..3 {
            if grid.inv[axis] == 0.0 {
                continue;
            }
            let (boxes, entry, exit) = (&bins.boxes[axis], &bins.entry[axis], &bins.exit[axis]);
            let mut right_cost = [0.0f32; SBINS];
            let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
            for i in (1..nb).rev() {
                acc = acc.union(boxes[i]);
                cnt += exit[i];
                right_cost[i] = unit.half_area(acc.min, acc.max) * cnt as f32;
            }
            let (mut acc, mut cnt, mut right_cnt) = (Aabb::EMPTY, 0u32, refs.len() as u32);
            for i in 1..nb {
                acc = acc.union(boxes[i - 1]);
                cnt += entry[i - 1];
                right_cnt -= exit[i - 1];
                if cnt == 0 || right_cnt == 0 {
                    continue;
                }
                let cost = unit.half_area(acc.min, acc.max) * cnt as f32 + right_cost[i];
                if best.is_none_or(|b| cost < b.0) {
                    best = Some((cost, axis, grid.plane(axis, i)));
                }
            }
        }
        best
    }

    /// Bin `refs` on the three axes of `grid`: each reference's pieces go into the bins
    /// they fall in; it enters at its first bin and leaves at its last.
    fn bin(&self, refs: &[Prim], grid: &Grid) -> SpatialBins {
        let mut bins = SpatialBins::new();
        for r in refs {
            for axis in 0..3 {
                if grid.inv[axis] == 0.0 {
                    continue;
                }
                let (b0, b1) = (grid.bin(axis, r.lo[axis]), grid.bin(axis, r.hi[axis]));
                let mut rest = Aabb { min: r.lo(), max: r.hi() };
                let boxes = &mut bins.boxes[axis];
                for (b, piece) in boxes.iter_mut().enumerate().take(b1).skip(b0) {
                    let (l, right) = clip(&self.tris[r.id as usize], &rest, axis, grid.plane(axis, b + 1));
                    if is_valid(&l) {
                        *piece = piece.union(l);
                    }
                    rest = right;
                }
                if is_valid(&rest) {
                    boxes[b1] = boxes[b1].union(rest);
                }
                bins.entry[axis][b0] += 1;
                bins.exit[axis][b1] += 1;
            }
        }
        bins
    }

    /// The references on each side of the plane: straddling triangles are clipped into
    /// both, unless moving one whole to a side costs less (the paper's reference
    /// unsplitting). `None` if the plane leaves a side empty.
    fn spatial_partition(
        &self,
        refs: &[Prim],
        e: &Extent,
        axis: usize,
        pos: f32,
    ) -> Option<(Vec<Prim>, Vec<Prim>)> {
        let unit = AreaUnit::of(e);
        let (mut left, mut right) = (Vec::with_capacity(refs.len()), Vec::with_capacity(refs.len()));
        let mut straddling = Vec::new();
        let (mut lbox, mut rbox) = (Aabb::EMPTY, Aabb::EMPTY);
        let b = |p: &Prim| Aabb { min: p.lo(), max: p.hi() };
        for r in refs {
            if r.hi[axis] <= pos {
                lbox = lbox.union(b(r));
                left.push(*r);
            } else if r.lo[axis] >= pos {
                rbox = rbox.union(b(r));
                right.push(*r);
            } else {
                let (l, rr) = clip(&self.tris[r.id as usize], &b(r), axis, pos);
                // (A piece with no area here, from rounding, goes to neither box.)
                if is_valid(&l) {
                    lbox = lbox.union(l);
                }
                if is_valid(&rr) {
                    rbox = rbox.union(rr);
                }
                straddling.push((*r, l, rr));
            }
        }
        let half = |a: &Aabb| unit.half_area(a.min, a.max);
        let (mut nl, mut nr) =
            ((left.len() + straddling.len()) as f32, (right.len() + straddling.len()) as f32);
        for (r, l, rr) in straddling {
            let whole = b(&r);
            let (l_ok, r_ok) = (is_valid(&l), is_valid(&rr));
            let split = half(&lbox) * nl + half(&rbox) * nr;
            let to_left = half(&lbox.union(whole)) * nl + half(&rbox) * (nr - 1.0);
            let to_right = half(&lbox) * (nl - 1.0) + half(&rbox.union(whole)) * nr;
            let piece = |p: &Aabb| Prim { lo: p.min.to_array(), hi: p.max.to_array(), ..r };
            if !r_ok || (l_ok && to_left < split && to_left <= to_right) {
                lbox = lbox.union(whole);
                nr -= 1.0;
                left.push(r);
            } else if !l_ok || to_right < split {
                rbox = rbox.union(whole);
                nl -= 1.0;
                right.push(r);
            } else {
                left.push(piece(&l));
                right.push(piece(&rr));
            }
        }
        (!left.is_empty() && !right.is_empty()).then_some((left, right))
    }
}

/// The children's shares of a budget, by their reference counts; a child too small for
/// spatial splits gets none.
fn share(budget: usize, left: usize, right: usize) -> (usize, usize) {
    match (left >= MIN_SPATIAL, right >= MIN_SPATIAL) {
        (false, false) => (0, 0),
        (true, false) => (budget, 0),
        (false, true) => (0, budget),
        (true, true) => {
            let l = budget * left / (left + right);
            (l, budget - l)
        }
    }
}

/// Uniform bins over a node's box, per axis (an axis without extent has `inv` 0).
struct Grid {
    lo: Vec3A,
    ext: Vec3A,
    inv: Vec3A,
    nb: usize,
}

impl Grid {
    fn new(e: &Extent, nb: usize) -> Grid {
        let ext = e.hi - e.lo;
        Grid { lo: e.lo, ext, inv: bins_per_unit(ext, nb as f32), nb }
    }

    #[inline(always)]
    fn bin(&self, axis: usize, x: f32) -> usize {
        (((x - self.lo[axis]) * self.inv[axis]) as usize).min(self.nb - 1)
    }

    /// The boundary between bins `k - 1` and `k`.
    #[inline(always)]
    fn plane(&self, axis: usize, k: usize) -> f32 {
        self.lo[axis] + self.ext[axis] * (k as f32 / self.nb as f32)
    }
}

/// Per axis: the boxes of the pieces in each bin, and how many references enter and leave
/// there.
#[derive(Clone)]
struct SpatialBins {
    boxes: [[Aabb; SBINS]; 3],
    entry: [[u32; SBINS]; 3],
    exit: [[u32; SBINS]; 3],
}

impl SpatialBins {
    fn new() -> SpatialBins {
        SpatialBins { boxes: [[Aabb::EMPTY; SBINS]; 3], entry: [[0; SBINS]; 3], exit: [[0; SBINS]; 3] }
    }

    fn merge(mut self, o: &SpatialBins, nb: usize) -> SpatialBins {
        for a in 0..3 {
            for i in 0..nb {
                self.boxes[a][i] = self.boxes[a][i].union(o.boxes[a][i]);
                self.entry[a][i] += o.entry[a][i];
                self.exit[a][i] += o.exit[a][i];
            }
        }
        self
    }
}

/// The boxes of the parts of triangle `t` inside `within` on either side of the plane
/// `x[axis] = pos`, grown by [`PAD`] where an edge crosses the plane so that rounding
/// cannot leave a sliver of the triangle outside both. A part with no area in `within`
/// comes out invalid (minimum above maximum).
fn clip(t: &Triangle, within: &Aabb, axis: usize, pos: f32) -> (Aabb, Aabb) {
    let (mut l, mut r) = (Aabb::EMPTY, Aabb::EMPTY);
    for i in 0..3 {
        let (a, b) = (t.v[i], t.v[(i + 1) % 3]);
        let (pa, pb) = (a[axis], b[axis]);
        if pa <= pos {
            l = l.union_point(a);
        }
        if pa >= pos {
            r = r.union_point(a);
        }
        if (pa < pos && pos < pb) || (pb < pos && pos < pa) {
            let mut x = a + (b - a) * ((pos - pa) / (pb - pa));
            x[axis] = pos;
            // (An overflowing crossing point is replaced by the whole box it lies in.)
            let pad = a.abs().max(b.abs()) * PAD + Vec3A::splat(f32::MIN_POSITIVE);
            let grown = if x.is_finite() { Aabb { min: x - pad, max: x + pad } } else { *within };
            l = l.union(grown);
            r = r.union(grown);
        }
    }
    l.max[axis] = l.max[axis].min(pos);
    r.min[axis] = r.min[axis].max(pos);
    (l.intersection(*within), r.intersection(*within))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of triangle `t` on a grid of barycentric coordinates, in f64 (so they are on
    /// the triangle up to 1e-16, far below the boxes' padding).
    fn points(t: &Triangle) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..66).map(move |k| {
            let (u, w) = ((k % 11) as f64 / 10.0, (k / 11) as f64 / 5.0);
            let (b1, b2) = (u * (1.0 - w), u * w);
            std::array::from_fn(|a| {
                let v = |j: usize| t.v[j][a] as f64;
                v(0) + (v(1) - v(0)) * b1 + (v(2) - v(0)) * b2
            })
        })
    }

    /// Whether `b` holds `p`, up to 1e-12 relative (the rounding of `p` in f64).
    fn holds(b: &Aabb, p: [f64; 3]) -> bool {
        (0..3).all(|a| {
            let tol = p[a].abs() * 1e-12;
            b.min[a] as f64 - tol <= p[a] && p[a] <= b.max[a] as f64 + tol
        })
    }

    /// A building-like soup: long beams and slabs across the whole box, and small
    /// triangles among them.
    pub(crate) fn beams(seed: u64, long: usize, small: usize) -> Vec<Triangle> {
        let mut s = prism_core::sampling::Sampler::new(seed, 0, 0);
        let mut v = || Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0;
        let mut tris = Vec::new();
        for i in 0..long {
            let (a, mut b) = (v(), v());
            let axis = i % 3;
            (b[axis], b[(axis + 1) % 3]) = (if a[axis] < 5.0 { 10.0 } else { 0.0 }, a[(axis + 1) % 3]);
            let c = a + (v() - Vec3A::splat(5.0)) * 0.04;
            tris.push(Triangle { v: [a, b, c] });
        }
        for _ in 0..small {
            let a = v();
            tris.push(Triangle {
                v: [a, a + (v() - Vec3A::splat(5.0)) * 0.05, a + (v() - Vec3A::splat(5.0)) * 0.05],
            });
        }
        tris
    }

    /// The property the traversal relies on: every point of every triangle lies in the
    /// box of a leaf that names it. Spatial splits are taken on the beams (references are
    /// duplicated, within the budget) and lower the tree's SAH cost; a fine mesh gets
    /// almost no duplicates, and a scene below [`MIN_SPATIAL`] the object-split tree.
    #[test]
    fn leaves_cover_every_triangle_and_splits_pay() {
        let tris = beams(1, 300, 3000);
        let (nodes, ids) = build_spatial(&tris);
        assert!(ids.len() > tris.len() + 300 && ids.len() as f64 <= tris.len() as f64 * (1.0 + BUDGET));
        let mut leaves_of = vec![Vec::new(); tris.len()];
        for n in nodes.iter().filter(|n| n.is_leaf()) {
            for &id in &ids[n.prim_range()] {
                leaves_of[id as usize].push(n.bounds());
            }
        }
        for (t, boxes) in tris.iter().zip(&leaves_of) {
            for p in points(t) {
                assert!(boxes.iter().any(|b| holds(b, p)), "{p:?} of {t:?}");
            }
        }
        let sah = |nodes: &[BvhNode]| {
            nodes
                .iter()
                .map(|n| area64(&n.bounds()) * if n.is_leaf() { n.prim_count() as f64 } else { 1.0 })
                .sum::<f64>()
        };
        let boxes: Vec<Aabb> = tris.iter().map(super::super::tri::triangle_bounds).collect();
        let (object, _) = super::super::build::build(&boxes);
        let (with, without) = (sah(&nodes), sah(&object));
        assert!(with < 0.8 * without, "SAH {with} against {without}");
        let mesh = prism_core::mesh::icosphere(4);
        let fine: Vec<Triangle> =
            (0..mesh.triangle_count()).map(|i| Triangle::from_array(mesh.triangle(i))).collect();
        assert!((build_spatial(&fine).1.len() as f64) < fine.len() as f64 * 1.02);
        let small = beams(2, 20, 30);
        assert_eq!(build_spatial(&small).1.len(), small.len());
        assert!(build_spatial(&[]).0.is_empty());
    }

    /// Clipping at successive planes, as the binning does, keeps every point of the
    /// triangle in the box of its slab, and nothing beyond the triangle's own box; so do
    /// triangles with vertices on the planes, flat in the clipping axis or across it, and
    /// far from the origin.
    #[test]
    fn clipped_boxes_cover_the_triangle() {
        let mut s = prism_core::sampling::Sampler::new(9, 0, 0);
        let mut v = || Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 20.0 - 10.0;
        for i in 0..3000 {
            let mut t = Triangle { v: [v(), v(), v()] };
            let axis = i % 3;
            let whole = super::super::tri::triangle_bounds(&t);
            let planes: Vec<f32> = (1..8)
                .map(|k| whole.min[axis] + (whole.max[axis] - whole.min[axis]) * k as f32 / 8.0)
                .collect();
            match i % 5 {
                1 => t.v[1][axis] = planes[3],
                2 => t.v.iter_mut().for_each(|p| p[axis] = planes[2]),
                3 => t.v[2][(axis + 1) % 3] = t.v[0][(axis + 1) % 3],
                4 => t.v.iter_mut().for_each(|p| *p += Vec3A::splat(1e6)),
                _ => {}
            }
            let whole = super::super::tri::triangle_bounds(&t);
            let planes: Vec<f32> = match i % 5 {
                4 => (1..8)
                    .map(|k| whole.min[axis] + (whole.max[axis] - whole.min[axis]) * k as f32 / 8.0)
                    .collect(),
                _ => planes,
            };
            // Slabs between successive planes, as `bin` cuts them.
            let mut slabs = Vec::new();
            let mut rest = whole;
            for &pos in &planes {
                let (l, r) = clip(&t, &rest, axis, pos);
                slabs.push((pos, l));
                rest = r;
            }
            for p in points(&t) {
                let k = planes.iter().take_while(|&&pos| (pos as f64) < p[axis]).count();
                let b = if k < planes.len() { &slabs[k].1 } else { &rest };
                // (A point exactly on a plane may be in either neighbour.)
                let on_plane = k > 0 && planes[k - 1] as f64 == p[axis];
                assert!(holds(b, p) || (on_plane && holds(&slabs[k - 1].1, p)), "{p:?} outside {b:?}, {t:?}");
            }
            for (_, b) in &slabs {
                assert!(!is_valid(b) || (whole.min.cmple(b.min).all() && whole.max.cmpge(b.max).all()));
            }
        }
    }

    /// The parallel parts (subtrees and binning of 65,536 references or more) give the
    /// tree of a single thread.
    #[test]
    fn the_tree_does_not_depend_on_the_thread_count() {
        let tris = beams(3, 2000, 70_000);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let serial = one.install(|| build_spatial(&tris));
        let four = rayon::ThreadPoolBuilder::new().num_threads(4).build().expect("pool");
        let parallel = four.install(|| build_spatial(&tris));
        assert!(serial.1.len() > tris.len());
        assert_eq!(serial, parallel);
    }
}
