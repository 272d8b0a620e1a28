//! The gridcell (section 11.1 of the notes): a uniform 3D grid over the scene, each cell
//! listing the primitives whose boxes overlap it.
//!
//! * **Resolution** (Cleary and Wyvill): about `density * N` cells for `N` primitives, the
//!   per-axis counts proportional to the scene's extents, so cells are roughly cubes. An axis
//!   whose extent is negligible (a flat scene) gets one cell and the others share the budget.
//!   At least one cell per axis and at most [`Grid::MAX_CELLS`] in all.
//! * **Storage**: compressed rows. `offsets[c]..offsets[c + 1]` indexes one flat `Vec<u32>`
//!   of primitive ids, filled in two passes (count, then place), so there is no `Vec` per cell.
//!   Ids are placed in increasing order, so every cell's list is sorted.
//! * **Rays**: 3D-DDA (Amanatides and Woo 1987) from the cell where the ray enters the grid
//!   (or starts, when it starts inside), stepping to the neighbour across the nearest of the
//!   three next cell planes (`t_max`), each advanced by `t_delta` per step.
//! * **Mailboxing without a mailbox**: a primitive covers a box of cells and the DDA's walk is
//!   6-connected and monotone along each axis, so the cells of the walk that hold a given
//!   primitive are consecutive. A primitive in the current cell was therefore already tested
//!   exactly when it is also in the previous cell of the walk; both lists are sorted, so one
//!   merge pass skips those. Each primitive is tested at most once per ray, with no per-ray
//!   memory and no shared state: safe under any amount of rayon parallelism, and reentrant.
//!
//! Primitive boxes are widened by a small pad (about 2^-16 of the scene's size, or 2^-10 of a
//! cell, whichever is larger) before they are binned, so that the rounding of the walk (which
//! cell a ray passing within an ulp of a cell edge visits) never loses a hit.

use crate::query::{IndexStats, Primitives, Region, SpatialIndex, box_distance, indexable, sort_hits};
use glam::Vec3A;
use prism_core::{Aabb, Ray};
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A uniform grid of cells over the primitives' bounds.
#[derive(Clone)]
pub struct Grid {
    /// The grid box: the primitives' bounds widened by `pad` ([`Aabb::EMPTY`] when empty).
    bounds: Aabb,
    res: [u32; 3],
    cell_size: Vec3A,
    inv_cell_size: Vec3A,
    pad: f32,
    /// `cells + 1` entries: cell `c` lists `ids[offsets[c]..offsets[c + 1]]` (empty grid: none).
    offsets: Vec<u32>,
    ids: Vec<u32>,
    loose: LooseRegions,
    prim_count: usize,
}

/// One event of a ray walk: a primitive to test, or the distance at which the ray enters
/// the next cell (for the grid, where it leaves the current one). The callback returns
/// `true` to stop the walk.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Step {
    Prim(u32),
    NextCell(f32),
}

/// Relative widening of ray intervals and distance comparisons (as in the BVH).
pub(crate) const MARGIN: f32 = 1.0 / 262_144.0;

/// The ray's interval widened for box tests, relative to its distances and origin.
#[inline]
pub(crate) fn widened(ray: &Ray, origin_scale: f32) -> Ray {
    Ray {
        t_min: ray.t_min - (ray.t_min.abs() + origin_scale) * MARGIN,
        t_max: ray.t_max + (ray.t_max.abs() + origin_scale) * MARGIN,
        ..*ray
    }
}

/// Whether hit `(p, t)` beats the best so far (nearer, ties to the lower id), as the BVH and
/// brute force decide it.
#[inline]
pub(crate) fn better(best: Option<(u32, f32)>, p: u32, t: f32, ray: &Ray) -> bool {
    match best {
        None => t >= ray.t_min && t <= ray.t_max,
        Some((bp, bt)) => (t < bt && t >= ray.t_min) || (t == bt && p < bp),
    }
}

/// A structure that walks a ray through its cells in order (the grid by 3D-DDA, the octree
/// front to back), so the ray queries can be written once for both.
pub(crate) trait RayWalk {
    /// Call `f` for each primitive and each cell boundary along `ray`; `f` returns `true` to
    /// stop. For `Step::NextCell(t)`, no primitive met after it has a hit nearer than `t`.
    fn walk_ray(&self, ray: &Ray, f: impl FnMut(Step) -> bool);
}

/// The closest hit along a cell walk: a hit found in one cell may lie beyond it (the primitive
/// spans cells), so the walk stops only once the next cell starts past the best hit.
pub(crate) fn walk_closest<W: RayWalk, P: Primitives>(w: &W, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
    let mut r = *ray;
    let scale = ray.origin.abs().max_element();
    let mut best: Option<(u32, f32)> = None;
    w.walk_ray(ray, |s| match s {
        Step::Prim(p) => {
            if let Some(t) = prims.intersect(p, &r)
                && better(best, p, t, &r)
            {
                best = Some((p, t));
                r.t_max = t;
            }
            false
        }
        Step::NextCell(t) => best.is_some_and(|(_, bt)| t > bt + (bt.abs() + scale) * MARGIN),
    });
    best
}

/// Whether anything is hit along a cell walk; stops at the first hit.
pub(crate) fn walk_any<W: RayWalk, P: Primitives>(w: &W, prims: &P, ray: &Ray) -> bool {
    let mut hit = false;
    w.walk_ray(ray, |s| match s {
        Step::Prim(p) => {
            hit = prims.intersect(p, ray).is_some();
            hit
        }
        Step::NextCell(_) => false,
    });
    hit
}

/// Every hit along a cell walk, sorted, each primitive once.
pub(crate) fn walk_all<W: RayWalk, P: Primitives>(w: &W, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
    out.clear();
    w.walk_ray(ray, |s| {
        if let Step::Prim(p) = s
            && let Some(t) = prims.intersect(p, ray)
        {
            out.push((p, t));
        }
        false
    });
    sort_hits(out);
}

/// An f32 ordered totally, for heaps.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) struct Key(pub f32);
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

/// A lower bound key for a cell or node box: its distance lowered by a hair, so that a cell
/// whose box holds a primitive's nearest point never sorts after that primitive by rounding.
#[inline]
pub(crate) fn cell_key(b: &Aabb, eye: Vec3A) -> Key {
    let d = box_distance(b, eye);
    Key((d - 1e-5 * (1.0 + d)).max(0.0))
}

/// The pad added around primitive boxes: relative to the scene's magnitude, never zero.
#[inline]
pub(crate) fn magnitude_pad(scene: &Aabb) -> f32 {
    let mag = scene.min.abs().max(scene.max.abs()).max_element() + scene.extent().max_element();
    (mag * (1.0 / 65_536.0)).max(1e-30)
}

/// The indexable primitives' boxes (`None` for the others) and their union.
pub(crate) fn prim_boxes(prims: &impl Primitives) -> (Vec<Option<Aabb>>, Aabb, usize) {
    let boxes: Vec<Option<Aabb>> = (0..prims.count() as u32)
        .into_par_iter()
        .map(|i| {
            let b = prims.bounds(i);
            indexable(&b).then_some(b)
        })
        .collect();
    let scene = boxes.iter().flatten().fold(Aabb::EMPTY, |a, b| a.union(*b));
    let n = boxes.iter().flatten().count();
    (boxes, scene, n)
}

/// What region queries need beyond the cells when the region's box test is only
/// conservative (frusta).
///
/// `Region::overlaps_box` is exact for boxes and spheres, so a primitive passing it meets the
/// region at a point, which lies in a cell listing it: testing cells finds it. For a frustum
/// the test can pass a box that misses the frustum (each plane is met by another corner),
/// and brute force's default `overlaps` reports such primitives, so an index must too; but
/// the cells they overlap may all fail. The cure: test cell boxes grown by the largest
/// primitive extent, which then contain every box that overlaps them; and keep the largest
/// 1% of the primitives (by largest extent) out of that maximum, in a list tested directly,
/// so one huge primitive does not grow every cell to the whole scene.
#[derive(Clone, Debug, Default)]
pub(crate) struct LooseRegions {
    big: Vec<u32>,
    small_extent: Vec3A,
}

impl LooseRegions {
    pub(crate) fn new(boxes: &[Option<Aabb>]) -> Self {
        let mut r = LooseRegions::default();
        let mut sizes: Vec<f32> = boxes.iter().flatten().map(|b| b.extent().max_element()).collect();
        if sizes.is_empty() {
            return r;
        }
        let k = sizes.len() - 1 - sizes.len() / 100;
        let limit = *sizes.select_nth_unstable_by(k, f32::total_cmp).1;
        for (i, b) in boxes.iter().enumerate() {
            if let Some(b) = b {
                let e = b.extent();
                if e.max_element() > limit {
                    r.big.push(i as u32);
                } else {
                    r.small_extent = r.small_extent.max(e);
                }
            }
        }
        r
    }

    /// How much to grow cell boxes by for `region`, and the primitives to add directly.
    pub(crate) fn for_region(&self, region: &Region) -> (Vec3A, &[u32]) {
        match region {
            Region::Frustum(_) => (self.small_extent, &self.big),
            _ => (Vec3A::ZERO, &[]),
        }
    }

    pub(crate) fn bytes(&self) -> usize {
        self.big.len() * size_of::<u32>()
    }
}

/// `b` grown by `g` on every side.
#[inline]
pub(crate) fn grown(b: &Aabb, g: Vec3A) -> Aabb {
    Aabb { min: b.min - g, max: b.max + g }
}

/// A set of primitive ids, for queries that meet duplicated references.
pub(crate) struct Seen(Vec<u64>);
impl Seen {
    pub(crate) fn new(n: usize) -> Self {
        Seen(vec![0; n.div_ceil(64)])
    }
    /// Insert `i`; whether it was new.
    #[inline]
    pub(crate) fn insert(&mut self, i: u32) -> bool {
        let (w, b) = (i as usize / 64, 1u64 << (i % 64));
        let new = self.0[w] & b == 0;
        self.0[w] |= b;
        new
    }
}

impl Grid {
    /// Cells per primitive when the caller has no better idea.
    pub const DEFAULT_DENSITY: f32 = 3.0;
    /// The most cells a grid gets, whatever the density (64 MiB of offsets).
    pub const MAX_CELLS: usize = 1 << 24;

    /// Build over the primitives: about `density * N` cells for the `N` primitives with valid
    /// boxes (empty, NaN or infinite boxes are left out, as in the BVH). A non-positive or NaN
    /// density gives a single cell.
    pub fn build(prims: &impl Primitives, density: f32) -> Grid {
        let (boxes, scene, n) = prim_boxes(prims);
        if n == 0 {
            return Grid {
                bounds: Aabb::EMPTY,
                res: [0; 3],
                cell_size: Vec3A::ZERO,
                inv_cell_size: Vec3A::ZERO,
                pad: 0.0,
                offsets: Vec::new(),
                ids: Vec::new(),
                loose: LooseRegions::default(),
                prim_count: prims.count(),
            };
        }
        let res = resolution(scene.extent(), n, density);
        let extent = scene.extent();
        let finest = (0..3)
            .filter(|&a| res[a] > 1)
            .map(|a| extent[a] / res[a] as f32)
            .fold(extent.max_element(), f32::min);
        let pad = magnitude_pad(&scene).max(finest * (1.0 / 1024.0));
        let bounds = Aabb { min: scene.min - Vec3A::splat(pad), max: scene.max + Vec3A::splat(pad) };
        let cell_size = bounds.extent() / Vec3A::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let mut grid = Grid {
            bounds,
            res,
            cell_size,
            inv_cell_size: cell_size.recip(),
            pad,
            offsets: Vec::new(),
            ids: Vec::new(),
            loose: LooseRegions::new(&boxes),
            prim_count: prims.count(),
        };
        // The box of cells each primitive covers.
        let ranges: Vec<Option<([u32; 3], [u32; 3])>> = boxes
            .par_iter()
            .map(|b| {
                b.map(|b| (grid.cell_of(b.min - Vec3A::splat(pad)), grid.cell_of(b.max + Vec3A::splat(pad))))
            })
            .collect();
        let cells = grid.cell_count();
        let total: u64 = ranges
            .iter()
            .flatten()
            .map(|(lo, hi)| (0..3).map(|a| u64::from(hi[a] - lo[a] + 1)).product::<u64>())
            .sum();
        assert!(total < u64::from(u32::MAX), "grid: {total} cell references do not fit in u32 offsets");
        // Pass 1: count per cell; prefix sums give the offsets.
        let mut offsets = vec![0u32; cells + 1];
        for (lo, hi) in ranges.iter().flatten() {
            grid.for_cells(*lo, *hi, |c| offsets[c + 1] += 1);
        }
        for c in 0..cells {
            offsets[c + 1] += offsets[c];
        }
        // Pass 2: place ids, in increasing order so every cell's list is sorted.
        let mut cursor = offsets[..cells].to_vec();
        let mut ids = vec![0u32; total as usize];
        for (i, r) in ranges.iter().enumerate() {
            if let Some((lo, hi)) = r {
                grid.for_cells(*lo, *hi, |c| {
                    ids[cursor[c] as usize] = i as u32;
                    cursor[c] += 1;
                });
            }
        }
        grid.offsets = offsets;
        grid.ids = ids;
        grid
    }

    /// Cells along x, y and z (all zero for an empty grid).
    pub fn resolution(&self) -> [u32; 3] {
        self.res
    }

    pub fn cell_count(&self) -> usize {
        self.res.iter().map(|&r| r as usize).product()
    }

    /// The grid box: the primitives' bounds plus a small pad ([`Aabb::EMPTY`] if empty).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    pub fn cell_size(&self) -> Vec3A {
        self.cell_size
    }

    /// Whether no primitive is in the grid (every query then misses).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The cell holding `p`, clamped to the grid (points outside map to a boundary cell).
    ///
    /// # Panics
    /// On an empty grid.
    #[inline]
    pub fn cell_of(&self, p: Vec3A) -> [u32; 3] {
        assert!(self.res[0] > 0, "cell_of on an empty grid");
        let f = ((p - self.bounds.min) * self.inv_cell_size).floor();
        std::array::from_fn(|a| f[a].max(0.0).min((self.res[a] - 1) as f32) as u32)
    }

    /// The ids of the primitives whose (padded) boxes overlap cell `c`, in increasing order.
    pub fn cell(&self, c: [u32; 3]) -> &[u32] {
        self.cell_ids(self.linear(c))
    }

    /// The box of cell `c`.
    pub fn cell_bounds(&self, c: [u32; 3]) -> Aabb {
        self.block_box(c, [c[0] + 1, c[1] + 1, c[2] + 1], 0.0)
    }

    #[inline]
    fn linear(&self, c: [u32; 3]) -> usize {
        c[0] as usize + self.res[0] as usize * (c[1] as usize + self.res[1] as usize * c[2] as usize)
    }

    #[inline]
    fn cell_ids(&self, c: usize) -> &[u32] {
        &self.ids[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }

    /// Call `f` with the linear index of every cell in the inclusive range `lo..=hi`.
    fn for_cells(&self, lo: [u32; 3], hi: [u32; 3], mut f: impl FnMut(usize)) {
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.linear([0, y, z]);
                for x in lo[0]..=hi[0] {
                    f(row + x as usize);
                }
            }
        }
    }

    /// The box of the cells `lo..hi` (exclusive), widened by `pad`.
    fn block_box(&self, lo: [u32; 3], hi: [u32; 3], pad: f32) -> Aabb {
        let at = |c: [u32; 3]| {
            self.bounds.min + Vec3A::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell_size
        };
        Aabb { min: at(lo) - Vec3A::splat(pad), max: at(hi) + Vec3A::splat(pad) }
    }

    /// Walk the cells the ray crosses within its interval, front to back, by 3D-DDA. Each
    /// primitive is reported once (see the module notes on mailboxing); after each cell comes
    /// `Step::NextCell(its exit distance)`.
    #[inline]
    pub(crate) fn walk(&self, ray: &Ray, mut f: impl FnMut(Step) -> bool) {
        if self.ids.is_empty() {
            return;
        }
        let inv = ray.dir.recip();
        let wide = widened(ray, ray.origin.abs().max_element());
        let Some((t0, t1)) = self.bounds.intersect(&wide, inv) else { return };
        let mut c = self.cell_of(ray.at(t0));
        let mut step = [0i32; 3];
        let mut t_max = [f32::INFINITY; 3];
        let mut t_first = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        let mut steps = [0u32; 3];
        for a in 0..3 {
            let d = ray.dir[a];
            if d == 0.0 || !inv[a].is_finite() {
                continue; // never crosses a plane of this axis: t_max and t_delta stay infinite
            }
            let next = if d > 0.0 { c[a] + 1 } else { c[a] };
            let plane = self.bounds.min[a] + next as f32 * self.cell_size[a];
            step[a] = if d > 0.0 { 1 } else { -1 };
            t_first[a] = (plane - ray.origin[a]) * inv[a];
            t_max[a] = t_first[a];
            t_delta[a] = self.cell_size[a] * inv[a].abs();
        }
        let mut prev: &[u32] = &[];
        loop {
            let ids = self.cell_ids(self.linear(c));
            // Skip the ids also in the previous cell: they were reported there.
            let mut j = 0;
            for &id in ids {
                while j < prev.len() && prev[j] < id {
                    j += 1;
                }
                if j < prev.len() && prev[j] == id {
                    continue;
                }
                if f(Step::Prim(id)) {
                    return;
                }
            }
            let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            let t_exit = t_max[a];
            if f(Step::NextCell(t_exit)) || t_exit > t1 || step[a] == 0 {
                return;
            }
            let next = c[a] as i64 + step[a] as i64;
            if next < 0 || next >= self.res[a] as i64 {
                return;
            }
            c[a] = next as u32;
            steps[a] += 1;
            t_max[a] = t_first[a] + steps[a] as f32 * t_delta[a];
            prev = ids;
        }
    }

    /// The blocks of the implicit tree [`Grid::blocks`] descends, `depth` levels down
    /// (depth 1: the whole grid; blocks of one cell stop early), leaving out blocks that
    /// hold no primitive: deep enough, exactly the occupied cells (for drawing the grid).
    pub fn occupied_blocks_at(&self, depth: u32) -> Vec<Aabb> {
        let mut out = Vec::new();
        if self.is_empty() || depth == 0 {
            return out;
        }
        let occupied = |lo: [u32; 3], hi: [u32; 3]| {
            (lo[2]..hi[2])
                .any(|z| (lo[1]..hi[1]).any(|y| (lo[0]..hi[0]).any(|x| !self.cell([x, y, z]).is_empty())))
        };
        let mut stack = vec![([0u32; 3], self.res, 1u32)];
        while let Some((lo, hi, d)) = stack.pop() {
            if d == depth || (0..3).all(|a| hi[a] - lo[a] == 1) {
                if occupied(lo, hi) {
                    out.push(self.block_box(lo, hi, 0.0));
                }
                continue;
            }
            let ((l1, h1), (l2, h2)) = split_block(lo, hi);
            stack.push((l2, h2, d + 1));
            stack.push((l1, h1, d + 1));
        }
        out
    }

    /// Visit every cell whose box `enter` accepts, by halving blocks of cells (an implicit
    /// tree over the grid), so a small region costs a few box tests, not one per cell.
    fn blocks(&self, mut enter: impl FnMut(&Aabb) -> bool, mut cell: impl FnMut(usize)) {
        if self.ids.is_empty() {
            return;
        }
        let mut stack = vec![([0u32; 3], self.res)];
        while let Some((lo, hi)) = stack.pop() {
            if !enter(&self.block_box(lo, hi, self.pad)) {
                continue;
            }
            let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
            if size == [1, 1, 1] {
                cell(self.linear(lo));
                continue;
            }
            let (a1, a2) = split_block(lo, hi);
            stack.push(a2);
            stack.push(a1);
        }
    }
}

/// A block of cells `lo..hi` (exclusive).
type Block = ([u32; 3], [u32; 3]);

/// Halve a block of cells along its longest axis (in cells).
#[inline]
fn split_block(lo: [u32; 3], hi: [u32; 3]) -> (Block, Block) {
    let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let a = if size[0] >= size[1] && size[0] >= size[2] {
        0
    } else if size[1] >= size[2] {
        1
    } else {
        2
    };
    let mid = lo[a] + size[a] / 2;
    let (mut h1, mut l2) = (hi, lo);
    h1[a] = mid;
    l2[a] = mid;
    ((lo, h1), (l2, hi))
}

/// Cells per axis: `density * n` in all, proportional to the extents (Cleary and Wyvill),
/// one cell along negligible extents, at least one per axis and at most `MAX_CELLS` in all.
fn resolution(extent: Vec3A, n: usize, density: f32) -> [u32; 3] {
    let max_cells = Grid::MAX_CELLS as f64;
    let density = if density.is_nan() { 0.0 } else { f64::from(density) };
    let target = (density * n as f64).clamp(1.0, max_cells);
    let e = [f64::from(extent.x), f64::from(extent.y), f64::from(extent.z)];
    let emax = e[0].max(e[1]).max(e[2]);
    let axes: Vec<usize> = (0..3).filter(|&a| e[a] > emax * 1e-6 && e[a] > 0.0).collect();
    let mut res = [1u32; 3];
    if axes.is_empty() || target <= 1.0 {
        return res;
    }
    let volume: f64 = axes.iter().map(|&a| e[a]).product();
    let k = axes.len() as f64;
    let s = (target / volume).powf(1.0 / k);
    for &a in &axes {
        res[a] = (e[a] * s).round().clamp(1.0, max_cells) as u32;
    }
    let product = |r: &[u32; 3]| r.iter().map(|&x| x as f64).product::<f64>();
    while product(&res) > max_cells {
        let f = (max_cells / product(&res)).powf(1.0 / k) * 0.999;
        for &a in &axes {
            res[a] = ((res[a] as f64 * f).floor() as u32).max(1);
        }
    }
    res
}

impl std::fmt::Debug for Grid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Grid")
            .field("resolution", &self.res)
            .field("bounds", &self.bounds)
            .field("references", &self.ids.len())
            .finish()
    }
}

impl RayWalk for Grid {
    fn walk_ray(&self, ray: &Ray, f: impl FnMut(Step) -> bool) {
        self.walk(ray, f)
    }
}

impl SpatialIndex for Grid {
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
        self.blocks(|b| region.overlaps_box(&grown(b, grow)), |c| out.extend_from_slice(self.cell_ids(c)));
        out.extend_from_slice(big);
        out.sort_unstable();
        out.dedup();
        out.retain(|&p| prims.overlaps(p, region));
    }

    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>) {
        out.clear();
        if self.ids.is_empty() {
            return;
        }
        // Best-first over blocks of cells and primitives in one heap, keyed by box distance.
        // A primitive's nearest point to the eye lies in a cell that lists it, whose block
        // keys are all no greater, and blocks go before primitives at equal keys: so every
        // primitive is in the heap before anything farther (or equal with a higher id) pops.
        let mut seen = Seen::new(self.prim_count);
        let mut heap = BinaryHeap::new();
        let block = |lo: [u32; 3], hi: [u32; 3]| {
            Reverse((cell_key(&self.block_box(lo, hi, self.pad), eye), 0u8, 0u32, [lo, hi]))
        };
        heap.push(block([0; 3], self.res));
        while let Some(Reverse((_, kind, id, [lo, hi]))) = heap.pop() {
            if kind == 1 {
                out.push(id);
                continue;
            }
            let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
            if size == [1, 1, 1] {
                for &p in self.cell_ids(self.linear(lo)) {
                    if seen.insert(p) {
                        heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), 1, p, [[0; 3]; 2])));
                    }
                }
                continue;
            }
            let (a, b) = split_block(lo, hi);
            for (l, h) in [a, b] {
                let single = (0..3).all(|k| h[k] - l[k] == 1);
                if !single || !self.cell_ids(self.linear(l)).is_empty() {
                    heap.push(block(l, h));
                }
            }
        }
    }

    fn index_stats(&self) -> IndexStats {
        let cells = self.cell_count();
        IndexStats {
            nodes: cells,
            leaves: (0..cells).filter(|&c| self.offsets[c + 1] > self.offsets[c]).count(),
            max_depth: 0,
            bytes: size_of::<Grid>()
                + (self.offsets.len() + self.ids.len()) * size_of::<u32>()
                + self.loose.bytes(),
            references: self.ids.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_follows_extents_and_budget() {
        let r = resolution(Vec3A::new(4.0, 2.0, 1.0), 1000, 8.0);
        assert_eq!(r, [40, 20, 10]);
        // Flat along z: the budget goes to x and y.
        let r = resolution(Vec3A::new(1.0, 1.0, 0.0), 100, 4.0);
        assert_eq!(r, [20, 20, 1]);
        // A line, a point, no density, a huge density.
        assert_eq!(resolution(Vec3A::new(0.0, 3.0, 0.0), 10, 2.0), [1, 20, 1]);
        assert_eq!(resolution(Vec3A::ZERO, 10, 2.0), [1, 1, 1]);
        assert_eq!(resolution(Vec3A::ONE, 10, 0.0), [1, 1, 1]);
        assert_eq!(resolution(Vec3A::ONE, 10, f32::NAN), [1, 1, 1]);
        let r = resolution(Vec3A::ONE, 1 << 30, f32::INFINITY);
        assert!(r.iter().map(|&x| x as usize).product::<usize>() <= Grid::MAX_CELLS);
        assert!(r.iter().all(|&x| x > 200));
    }

    #[test]
    fn blocks_split_down_to_cells() {
        assert_eq!(split_block([0; 3], [5, 2, 1]), (([0; 3], [2, 2, 1]), ([2, 0, 0], [5, 2, 1])));
    }
}
