//! Wide BVHs: the binary SAH tree collapsed so every node holds up to 4 or 8 children,
//! whose boxes are stored structure-of-arrays and tested against a ray at once.
//!
//! * [`WideBvh`] / [`WideBvh8`] ([`WideBvhN`]): over primitive boxes, with the closure
//!   interface of [`Bvh`] (`closest_hit(ray, |prim, ray| -> Option<f32>)`, `any_hit`) and
//!   every [`SpatialIndex`](crate::SpatialIndex) query.
//! * [`WideTriangleBvh`] / [`WideTriangleBvh8`] ([`WideTriangleBvhN`]): the same trees with
//!   the triangles copied into leaf order, four to a structure-of-arrays packet, and tested
//!   four at a time by a vectorised form of the watertight test (bit-identical to
//!   [`Triangle::intersect_watertight`]). The fastest single-ray path; see
//!   [`crate::packet`] for coherent rays.
//!
//! **Construction.** [`WideBvhN::build`] runs this module's own binned-SAH builder (the
//! same heuristic as [`Bvh::build`], several times faster: it moves primitive records
//! rather than indices and never repeats a pass) and then collapses the binary tree. The
//! collapse is by the surface-area heuristic: of all ways to group binary nodes into wide
//! nodes and leaves, the cheapest by dynamic programming over the binary tree (after
//! Ylitie, Karras and Laine 2017), which fills 8-wide nodes (7.9 children on average) where
//! the greedy collapse ([`WideBvhN::from_bvh_greedy`]: pull up the grandchild with the
//! largest area until full) leaves them half empty above small leaves.
//! [`WideTriangleBvhN::build_spatial`] adds spatial splits (SBVH) to the binary build: a
//! triangle straddling a splitting plane goes into both children with the box of its
//! clipped piece. It costs build time and pays where long triangles overlap (Sponza's
//! incoherent rays 1.3x faster); the ray tracers' `World` uses it.
//!
//! **Traversal** is ordered: the children a ray enters are pushed far to near by entry
//! distance (and prefetched), so the nearest is visited first, and popped entries farther
//! than the best hit are skipped. Exact ties go to the lowest primitive id, as in [`Bvh`],
//! so all trees give the same answers. The box test runs on four lanes: SSE on x86_64
//! (baseline there), plain arrays with identical arithmetic elsewhere; 8-wide nodes take two
//! such tests, or one AVX2 test where the CPU has it (detected when the tree is built).

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx;
mod build;
pub(crate) mod collapse;
pub(crate) mod lanes;
mod queries;
mod spatial;
pub(crate) mod tri;
#[cfg(target_arch = "x86_64")]
mod tri_avx;

use crate::bvh::Bvh;
use bytemuck::{Pod, Zeroable};
use glam::Vec3A;
use lanes::{F4, Lanes};
use prism_core::shape::Triangle;
use prism_core::shape::WatertightRay;
use prism_core::{Aabb, Ray};

pub(crate) use queries::Key;
pub use tri::{WideTriangleBvh, WideTriangleBvh8, WideTriangleBvhN, triangle_bounds};

/// Children per node of the default (4-wide) tree.
pub const WIDTH: usize = 4;

/// A child slot of a [`WideNode`], decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WideChild {
    /// An unused slot (its box is empty, so no ray enters it).
    Empty,
    /// An interior node: its index in [`WideBvh::nodes`].
    Node(u32),
    /// A leaf: `count` primitives starting at `first` in [`WideBvh::prim_indices`].
    Leaf { first: u32, count: u32 },
}

/// Bits of a child reference holding the leaf's primitive count (0 for an interior node).
const COUNT_SHIFT: u32 = 28;
const INDEX_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// The reference of an empty slot.
pub(crate) const EMPTY_REF: u32 = u32::MAX;
/// Most primitives a wide leaf may hold (15 fit the count bits).
pub const MAX_WIDE_LEAF: usize = 15;
/// Most primitives (or leaf packets) the 28-bit indices can address, leaving `EMPTY_REF`
/// distinct from every leaf.
pub(crate) const MAX_ITEMS: usize = (1 << COUNT_SHIFT) - 16;

#[inline(always)]
pub(crate) fn leaf_ref(first: usize, count: usize) -> u32 {
    debug_assert!((1..=MAX_WIDE_LEAF).contains(&count) && first < MAX_ITEMS);
    ((count as u32) << COUNT_SHIFT) | first as u32
}

#[inline(always)]
pub(crate) fn is_leaf_ref(r: u32) -> bool {
    r >> COUNT_SHIFT != 0
}

#[inline(always)]
pub(crate) fn leaf_parts(r: u32) -> (usize, usize) {
    ((r & INDEX_MASK) as usize, (r >> COUNT_SHIFT) as usize)
}

/// One node: the boxes of up to `W` children, structure-of-arrays, and their references.
///
/// Layout for `W = 4` (`#[repr(C, align(64))]`, 128 bytes = two cache lines, no padding;
/// `W = 8` doubles every row: 256 bytes, four lines):
///
/// | bytes    | field         | contents                                                |
/// |----------|---------------|---------------------------------------------------------|
/// | 0..48    | `bounds[0..3]`| `min_x[4]`, `min_y[4]`, `min_z[4]`                      |
/// | 48..96   | `bounds[3..6]`| `max_x[4]`, `max_y[4]`, `max_z[4]`                      |
/// | 96..112  | `refs[4]`     | per child: node index, or `count << 28 \| first` for a leaf (`count` 1..=15), or `u32::MAX` |
/// | 112..128 | `prims[4]`    | primitive references under each child (statistics)      |
///
/// A leaf's `first` indexes [`WideBvhN::prim_indices`] (or, in a [`WideTriangleBvhN`], its
/// triangle packets). Unused slots come last and have an empty box (`min = +inf`,
/// `max = -inf`), which the slab test rejects for every ray, so the traversal never needs
/// to check them.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideNodeN<const W: usize> {
    /// `bounds[axis]` = minima, `bounds[3 + axis]` = maxima, one lane per child.
    pub(crate) bounds: [[f32; W]; 6],
    pub(crate) refs: [u32; W],
    pub(crate) prims: [u32; W],
}

/// The 4-wide node.
pub type WideNode = WideNodeN<4>;
/// The 8-wide node: 256 bytes, four cache lines, the same layout with eight lanes per row.
pub type WideNode8 = WideNodeN<8>;

const _: () = assert!(size_of::<WideNode>() == 128 && size_of::<WideNode8>() == 256);

// SAFETY: for W = 4 and 8 the struct is 32 * W bytes of f32 and u32 fields, a multiple of
// its alignment, so it has no padding; every bit pattern is a valid value.
unsafe impl Zeroable for WideNodeN<4> {}
unsafe impl Pod for WideNodeN<4> {}
unsafe impl Zeroable for WideNodeN<8> {}
unsafe impl Pod for WideNodeN<8> {}

/// The lanes `4 * c .. 4 * c + 4` of a row.
#[inline(always)]
pub(crate) fn quad<const W: usize>(row: &[f32; W], c: usize) -> &[f32; 4] {
    row[4 * c..4 * c + 4].try_into().unwrap()
}

impl<const W: usize> WideNodeN<W> {
    pub(crate) const EMPTY: Self = {
        assert!(W == 4 || W == 8, "wide nodes are 4 or 8 wide");
        WideNodeN {
            bounds: [
                [f32::INFINITY; W],
                [f32::INFINITY; W],
                [f32::INFINITY; W],
                [f32::NEG_INFINITY; W],
                [f32::NEG_INFINITY; W],
                [f32::NEG_INFINITY; W],
            ],
            refs: [EMPTY_REF; W],
            prims: [0; W],
        }
    };

    pub(crate) fn set_child(&mut self, slot: usize, b: &Aabb, r: u32, prims: u32) {
        for a in 0..3 {
            self.bounds[a][slot] = b.min[a];
            self.bounds[3 + a][slot] = b.max[a];
        }
        self.refs[slot] = r;
        self.prims[slot] = prims;
    }

    /// The box of child `slot` ([`Aabb::EMPTY`]-like for an unused slot).
    #[inline]
    pub fn child_bounds(&self, slot: usize) -> Aabb {
        let b = &self.bounds;
        Aabb {
            min: Vec3A::new(b[0][slot], b[1][slot], b[2][slot]),
            max: Vec3A::new(b[3][slot], b[4][slot], b[5][slot]),
        }
    }

    #[inline]
    pub fn child(&self, slot: usize) -> WideChild {
        let r = self.refs[slot];
        if r == EMPTY_REF {
            WideChild::Empty
        } else if is_leaf_ref(r) {
            let (first, count) = leaf_parts(r);
            WideChild::Leaf { first: first as u32, count: count as u32 }
        } else {
            WideChild::Node(r)
        }
    }

    /// Number of used slots (they come first).
    #[inline]
    pub fn child_count(&self) -> usize {
        self.refs.iter().take_while(|&&r| r != EMPTY_REF).count()
    }

    /// The box around all children.
    pub fn bounds(&self) -> Aabb {
        (0..self.child_count()).fold(Aabb::EMPTY, |acc, i| acc.union(self.child_bounds(i)))
    }
}

/// Size and shape of a wide tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideStats {
    pub nodes: usize,
    pub leaves: usize,
    /// Depth of the deepest node; the root has depth 0.
    pub max_depth: u32,
    /// Mean used slots per node (the width for a full tree).
    pub mean_children: f32,
    /// Mean primitive references per leaf (a spatial-split tree names some twice).
    pub mean_leaf_size: f32,
    /// Memory of the node and primitive arrays.
    pub bytes: usize,
}

/// A `W`-wide BVH over primitives known by their boxes (see the [module docs](self));
/// use it as [`WideBvh`] (4-wide) or [`WideBvh8`].
///
/// Primitive ids are positions in the `bounds` slice given to [`WideBvh::build`]; invalid
/// boxes (empty, NaN, infinite) are left out, as in [`Bvh`].
#[derive(Clone, Default)]
pub struct WideBvhN<const W: usize> {
    nodes: Vec<WideNodeN<W>>,
    prim_indices: Vec<u32>,
    /// Whether traversals use the AVX2 box test (8-wide trees on CPUs with AVX2).
    avx2: bool,
}

/// The 4-wide BVH.
pub type WideBvh = WideBvhN<4>;
/// The 8-wide BVH (box tests as two SSE halves, or one AVX2 test where available).
pub type WideBvh8 = WideBvhN<8>;

/// The SAH collapse's cost model for leaves whose primitives are tested `group` at a time
/// (1: one by one through a closure; 4: triangle packets), in units of one wide-node box
/// test. Tuned with the `accel_speed` example on the bunny and icosphere(8): the 8-wide
/// triangle tree prefers leaves of four to eight triangles (one or two packets).
pub(crate) fn costs<const W: usize>(group: u32) -> collapse::Costs {
    let (leaf, per_group) = match (W, group) {
        (_, 1) => (0.3, 0.35),
        (4, _) => (0.2, 0.8),
        _ => (0.1, 0.5),
    };
    collapse::Costs { leaf, per_group, group, max_leaf: if group == 1 { 8 } else { 12 } }
}

/// Relative widening of the ray interval for box tests (the binary BVH's margin): box entry
/// distances and the caller's hit distances round differently, and a box whose entry lies on
/// the current best hit must not be culled, or a tie with a lower id could be missed.
pub(crate) const BOX_MARGIN: f32 = 1.0 / 262_144.0;
/// Growth of a box's exit distance against rounding in the slab divisions (as in
/// [`Aabb::intersect`]): rays grazing a face are not lost.
pub(crate) const EXIT_GROWTH: f32 = 1.0 + 4.0 * f32::EPSILON;
/// Traversal stack entries: each node pushes at most `W - 1` and the depth is below 64.
pub(crate) const STACK: usize = 7 * crate::build::MAX_DEPTH + 8;

/// A fixed-capacity traversal stack that is not initialised up front (a few KiB per ray
/// would otherwise be zeroed for every query).
pub(crate) struct Stack<T: Copy> {
    items: [std::mem::MaybeUninit<T>; STACK],
    len: usize,
}

impl<T: Copy> Stack<T> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Stack { items: [std::mem::MaybeUninit::uninit(); STACK], len: 0 }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, x: T) {
        self.items[self.len] = std::mem::MaybeUninit::new(x);
        self.len += 1;
    }

    #[inline(always)]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: every entry below `len` was written by `push`.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

/// `t_max` widened for box tests.
#[inline(always)]
pub(crate) fn widen_max(t_max: f32, origin_scale: f32) -> f32 {
    t_max + (t_max.abs() + origin_scale) * BOX_MARGIN
}

#[inline(always)]
pub(crate) fn widen_min(t_min: f32, origin_scale: f32) -> f32 {
    t_min - (t_min.abs() + origin_scale) * BOX_MARGIN
}

/// A ray prepared for slab tests against four boxes at once.
#[derive(Clone, Copy)]
pub(crate) struct BoxRay<L> {
    pub(crate) org: [L; 3],
    pub(crate) inv: [L; 3],
    /// Which row of `WideNode::bounds` holds the entry (`near`) and exit plane per axis.
    pub(crate) near: [usize; 3],
    pub(crate) far: [usize; 3],
    pub(crate) t_min: L,
    pub(crate) t_max: L,
    /// Scalar copy of the (widened) `t_max`, for culling popped entries.
    pub(crate) t_max_s: f32,
    pub(crate) origin_scale: f32,
}

impl<L: Lanes> BoxRay<L> {
    /// `ray` with its interval widened by [`BOX_MARGIN`].
    #[inline(always)]
    pub(crate) fn new(ray: &Ray) -> Self {
        let origin_scale = ray.origin.abs().max_element();
        Self::with_interval(
            ray,
            widen_min(ray.t_min, origin_scale),
            widen_max(ray.t_max, origin_scale),
            origin_scale,
        )
    }

    #[inline(always)]
    pub(crate) fn with_interval(ray: &Ray, t_min: f32, t_max: f32, origin_scale: f32) -> Self {
        let inv = ray.dir.recip();
        // The sign bit decides, so -0.0 (inverse -inf) takes the max plane first.
        let neg = |a: usize| inv[a].is_sign_negative() as usize;
        BoxRay {
            org: [L::splat(ray.origin.x), L::splat(ray.origin.y), L::splat(ray.origin.z)],
            inv: [L::splat(inv.x), L::splat(inv.y), L::splat(inv.z)],
            near: [3 * neg(0), 1 + 3 * neg(1), 2 + 3 * neg(2)],
            far: [3 - 3 * neg(0), 4 - 3 * neg(1), 5 - 3 * neg(2)],
            t_min: L::splat(t_min),
            t_max: L::splat(t_max),
            t_max_s: t_max,
            origin_scale,
        }
    }

    /// Shrink the box interval to a new best hit at `t`.
    #[inline(always)]
    pub(crate) fn set_t_max(&mut self, t: f32) {
        let w = widen_max(t, self.origin_scale);
        self.t_max_s = w;
        self.t_max = L::splat(w);
    }

    /// Slab test against four children (the rows' lanes `4c..4c + 4`): bit `i` of the mask
    /// is set if the ray's interval meets child `4c + i`'s box; the lanes hold the entry
    /// distances.
    ///
    /// A zero direction component gives `0 * inf = NaN` when the origin lies on that slab's
    /// plane; `max`/`min` then return their second operand, which treats the slab as
    /// unbounded (the ray runs inside the closed box's face). Off the plane the products are
    /// `+-inf`, which decide the slab exactly.
    #[inline(always)]
    pub(crate) fn intersect4<const W: usize>(&self, node: &WideNodeN<W>, c: usize) -> (u32, L) {
        let b = &node.bounds;
        let tn = |a: usize| (L::load(quad(&b[self.near[a]], c)) - self.org[a]) * self.inv[a];
        let tf = |a: usize| (L::load(quad(&b[self.far[a]], c)) - self.org[a]) * self.inv[a];
        let enter = tn(2).max(tn(1).max(tn(0).max(self.t_min)));
        let exit = tf(2).min(tf(1).min(tf(0).min(L::splat(f32::INFINITY))));
        let exit = (exit * L::splat(EXIT_GROWTH)).min(self.t_max);
        (enter.le(exit).bits(), enter)
    }

    /// Slab test against all children: the mask of those the ray enters, and the entry
    /// distances.
    #[inline(always)]
    pub(crate) fn intersect<const W: usize>(&self, node: &WideNodeN<W>) -> (u32, [f32; W]) {
        let mut mask = 0;
        let mut enter = [0.0; W];
        for c in 0..W / 4 {
            let (m, e) = self.intersect4(node, c);
            mask |= m << (4 * c);
            enter[4 * c..4 * c + 4].copy_from_slice(&e.store());
        }
        (mask, enter)
    }
}

/// A ray prepared for slab tests against the children of `W`-wide nodes.
pub(crate) trait BoxTest<const W: usize>: Sized {
    fn new(ray: &Ray) -> Self;
    /// Shrink the interval to a new best hit at `t` (widened by [`BOX_MARGIN`]).
    fn set_t_max(&mut self, t: f32);
    /// The widened `t_max`, for culling popped entries.
    fn t_max_s(&self) -> f32;
    /// The mask of children the ray enters, and the entry distances.
    fn intersect(&self, node: &WideNodeN<W>) -> (u32, [f32; W]);
}

impl<L: Lanes, const W: usize> BoxTest<W> for BoxRay<L> {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        BoxRay::new(ray)
    }
    #[inline(always)]
    fn set_t_max(&mut self, t: f32) {
        BoxRay::set_t_max(self, t)
    }
    #[inline(always)]
    fn t_max_s(&self) -> f32 {
        self.t_max_s
    }
    #[inline(always)]
    fn intersect(&self, node: &WideNodeN<W>) -> (u32, [f32; W]) {
        BoxRay::intersect(self, node)
    }
}

/// Whether the slab test is meaningful for the ray: a non-finite origin or direction would
/// give NaN in every slab, which the test reads as "inside" (such rays miss everything).
#[inline(always)]
pub(crate) fn traceable(ray: &Ray) -> bool {
    ray.origin.is_finite() && ray.dir.is_finite()
}

/// The state of a closest-hit query: the ray with `t_max` at the best hit so far.
pub(crate) struct Closest {
    pub(crate) ray: Ray,
    pub(crate) best: Option<(u32, f32)>,
}

impl Closest {
    /// Take `(p, t)` if it is nearer, or as near with a lower id (the binary BVH's rule).
    #[inline(always)]
    pub(crate) fn offer(&mut self, p: u32, t: f32) -> bool {
        let better = crate::grid::better(self.best, p, t, &self.ray);
        if better {
            self.best = Some((p, t));
            self.ray.t_max = t;
        }
        better
    }
}

/// Sort up to `W` `(ref, t)` by decreasing `t` (insertion sort).
#[inline(always)]
fn sort_far_to_near<const W: usize>(items: &mut [(u32, f32); W], n: usize) {
    for i in 1..n {
        let x = items[i];
        let mut j = i;
        while j > 0 && items[j - 1].1 < x.1 {
            items[j] = items[j - 1];
            j -= 1;
        }
        items[j] = x;
    }
}

/// Ask for the cache lines at `p` (a hint; nothing on targets without one).
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T, lines: usize) {
    #[cfg(target_arch = "x86_64")]
    for k in 0..lines {
        // SAFETY: prefetching is a hint; it never faults, whatever the address.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                (p as *const i8).wrapping_add(64 * k),
            )
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, lines);
}

/// Ordered closest-hit traversal over `nodes`; `leaf(first, count, state)` tests a leaf's
/// primitives and offers them to `state`; `fetch(first, count)` prefetches a leaf's data
/// when the leaf is about to be visited or pushed for later.
#[inline(always)]
pub(crate) fn closest_core<B: BoxTest<W>, const W: usize>(
    nodes: &[WideNodeN<W>],
    ray: &Ray,
    mut leaf: impl FnMut(usize, usize, &mut Closest),
    fetch: impl Fn(usize, usize),
) -> Option<(u32, f32)> {
    if nodes.is_empty() || !traceable(ray) {
        return None;
    }
    let mut bray = B::new(ray);
    let mut state = Closest { ray: *ray, best: None };
    let mut stack = Stack::<(u32, f32)>::new();
    let mut cur = 0u32;
    loop {
        if is_leaf_ref(cur) {
            let (first, count) = leaf_parts(cur);
            let before = state.ray.t_max;
            leaf(first, count, &mut state);
            if state.ray.t_max != before {
                bray.set_t_max(state.ray.t_max);
            }
        } else {
            let node = &nodes[cur as usize];
            let (mask, enter) = bray.intersect(node);
            if mask != 0 {
                if mask & (mask - 1) == 0 {
                    cur = node.refs[mask.trailing_zeros() as usize];
                    continue;
                }
                let mut items = [(0u32, 0f32); W];
                let mut n = 0;
                let mut m = mask;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    let r = node.refs[i];
                    if is_leaf_ref(r) {
                        let (first, count) = leaf_parts(r);
                        fetch(first, count);
                    } else {
                        prefetch(nodes.as_ptr().wrapping_add(r as usize), W / 2);
                    }
                    items[n] = (r, enter[i]);
                    n += 1;
                    m &= m - 1;
                }
                sort_far_to_near(&mut items, n);
                for &it in &items[..n - 1] {
                    stack.push(it);
                }
                cur = items[n - 1].0;
                continue;
            }
        }
        loop {
            let Some((r, t)) = stack.pop() else { return state.best };
            if t <= bray.t_max_s() {
                cur = r;
                break;
            }
        }
    }
}

/// Any-hit traversal: children in slot order, stops at the first leaf that reports a hit.
#[inline(always)]
pub(crate) fn any_core<B: BoxTest<W>, const W: usize>(
    nodes: &[WideNodeN<W>],
    ray: &Ray,
    mut leaf: impl FnMut(usize, usize) -> bool,
) -> bool {
    if nodes.is_empty() || !traceable(ray) {
        return false;
    }
    let bray = B::new(ray);
    let mut stack = Stack::<u32>::new();
    let mut cur = 0u32;
    loop {
        if is_leaf_ref(cur) {
            let (first, count) = leaf_parts(cur);
            if leaf(first, count) {
                return true;
            }
        } else {
            let node = &nodes[cur as usize];
            let (mut mask, _) = bray.intersect(node);
            if mask != 0 {
                // Any order will do: go on with the first child, push the others.
                cur = node.refs[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                while mask != 0 {
                    stack.push(node.refs[mask.trailing_zeros() as usize]);
                    mask &= mask - 1;
                }
                continue;
            }
        }
        let Some(r) = stack.pop() else { return false };
        cur = r;
    }
}

/// `nodes` as 8-wide nodes (`W` must be 8).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn as8<const W: usize>(nodes: &[WideNodeN<W>]) -> &[WideNodeN<8>] {
    assert_eq!(W, 8);
    // SAFETY: with W = 8 the two types are the same.
    unsafe { &*(nodes as *const [WideNodeN<W>] as *const [WideNodeN<8>]) }
}

/// Whether trees of width `W` built now should use the AVX2 box test.
pub(crate) fn use_avx2<const W: usize>() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        W == 8 && avx::available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`closest_core`] with the best box test for the width: AVX2 for 8-wide trees when
/// `avx2` (decided at build time), else SSE (or the portable lanes).
#[inline(always)]
pub(crate) fn closest_dispatch<const W: usize>(
    nodes: &[WideNodeN<W>],
    avx2: bool,
    ray: &Ray,
    leaf: impl FnMut(usize, usize, &mut Closest),
    fetch: impl Fn(usize, usize),
) -> Option<(u32, f32)> {
    #[cfg(target_arch = "x86_64")]
    if W == 8 && avx2 {
        // SAFETY: `avx2` is only set when the CPU has AVX2 (`use_avx2`).
        return unsafe { avx::closest8(as8(nodes), ray, leaf, fetch) };
    }
    let _ = avx2;
    closest_core::<BoxRay<F4>, W>(nodes, ray, leaf, fetch)
}

/// [`any_core`] with the best box test for the width (see [`closest_dispatch`]).
#[inline(always)]
pub(crate) fn any_dispatch<const W: usize>(
    nodes: &[WideNodeN<W>],
    avx2: bool,
    ray: &Ray,
    leaf: impl FnMut(usize, usize) -> bool,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if W == 8 && avx2 {
        // SAFETY: as in `closest_dispatch`.
        return unsafe { avx::any8(as8(nodes), ray, leaf) };
    }
    let _ = avx2;
    any_core::<BoxRay<F4>, W>(nodes, ray, leaf)
}

impl<const W: usize> WideBvhN<W> {
    /// Build a binary SAH tree over the boxes (with this module's fast builder, which
    /// makes leaves of up to four primitives) and collapse it by the SAH (see
    /// [`WideBvhN::from_bvh`]). Invalid boxes are left out.
    pub fn build(bounds: &[Aabb]) -> Self {
        let (nodes, ids) = build::build(bounds);
        Self::from_binary(&nodes, ids, collapse::Plan::Sah(costs::<W>(1)))
    }

    /// Collapse a binary tree into a `W`-wide one by the surface-area heuristic: of all
    /// ways to group the binary nodes into wide nodes and leaves (leaves are whole binary
    /// subtrees of up to 8 primitives), the one with the least expected cost per ray, by
    /// dynamic programming over the binary tree. This fills nodes far better than the
    /// greedy collapse ([`WideBvhN::from_bvh_greedy`]) where leaves are small.
    pub fn from_bvh(bvh: &Bvh) -> Self {
        Self::collapse(bvh, collapse::Plan::Sah(costs::<W>(1)))
    }

    /// The greedy collapse: each wide node takes a binary node's two children and, while it
    /// has fewer than `W`, replaces the interior child with the largest surface area by
    /// that child's own two children. Every subtree of at most `merge` primitives becomes a
    /// single leaf (capped at [`MAX_WIDE_LEAF`]); `0` keeps the binary leaves.
    pub fn from_bvh_greedy(bvh: &Bvh, merge: usize) -> Self {
        Self::collapse(bvh, collapse::Plan::Greedy { merge })
    }

    pub(crate) fn collapse(bvh: &Bvh, plan: collapse::Plan) -> Self {
        Self::from_binary(bvh.nodes(), bvh.prim_indices().to_vec(), plan)
    }

    pub(crate) fn from_binary(
        bin: &[crate::node::BvhNode],
        prim_indices: Vec<u32>,
        plan: collapse::Plan,
    ) -> Self {
        let nodes = collapse::collapse::<W>(bin, prim_indices.len(), plan);
        WideBvhN { nodes, prim_indices, avx2: use_avx2::<W>() }
    }

    /// Whether traversals use the AVX2 box test (8-wide trees on CPUs that have it).
    pub fn uses_avx2(&self) -> bool {
        self.avx2
    }

    /// Turn the AVX2 box test off (or back on, where available): the answers are the same,
    /// only the speed differs.
    pub fn with_avx2(mut self, on: bool) -> Self {
        self.avx2 = on && use_avx2::<W>();
        self
    }

    /// The node array; node 0 is the root (empty when nothing is in the tree).
    pub fn nodes(&self) -> &[WideNodeN<W>] {
        &self.nodes
    }

    /// Primitive ids in leaf order: a leaf covers `prim_indices()[first..first + count]`.
    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The box around everything in the tree ([`Aabb::EMPTY`] if nothing).
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, WideNodeN::bounds)
    }

    /// The nearest hit `(primitive, t)`, with the contract of [`Bvh::closest_hit`]: `test`
    /// gets the ray with `t_max` shrunk to the best hit so far, and exact ties go to the
    /// lowest id.
    #[inline]
    pub fn closest_hit<F>(&self, ray: &Ray, mut test: F) -> Option<(u32, f32)>
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        let ids = &self.prim_indices;
        closest_dispatch(
            &self.nodes,
            self.avx2,
            ray,
            |first, count, st| {
                for &p in &ids[first..first + count] {
                    if let Some(t) = test(p, &st.ray) {
                        st.offer(p, t);
                    }
                }
            },
            |_, _| {},
        )
    }

    /// Whether anything is hit in the ray's interval; stops at the first hit.
    #[inline]
    pub fn any_hit<F>(&self, ray: &Ray, mut test: F) -> bool
    where
        F: FnMut(u32, &Ray) -> bool,
    {
        let ids = &self.prim_indices;
        any_dispatch(&self.nodes, self.avx2, ray, |first, count| {
            ids[first..first + count].iter().any(|&p| test(p, ray))
        })
    }

    /// Closest hit over triangles indexed by primitive id (`tris[id]`, as given to the build)
    /// with the watertight test, prepared once per ray. The triangles are read where they
    /// lie; [`WideTriangleBvh`] copies them into leaf order instead.
    #[inline]
    pub fn closest_hit_triangles(&self, tris: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
        let wr = WatertightRay::new(ray);
        self.closest_hit(ray, |p, r| {
            let mut w = wr;
            w.t_max = r.t_max;
            tris[p as usize].intersect_watertight(&w).map(|h| h.t)
        })
    }

    /// [`WideBvh::any_hit`] over triangles indexed by primitive id.
    #[inline]
    pub fn any_hit_triangles(&self, tris: &[Triangle], ray: &Ray) -> bool {
        let wr = WatertightRay::new(ray);
        self.any_hit(ray, |p, _| tris[p as usize].intersect_watertight(&wr).is_some())
    }

    pub fn stats(&self) -> WideStats {
        let extra = self.prim_indices.len() * size_of::<u32>();
        node_stats(&self.nodes, extra)
    }
}

/// Shape figures of a node array; `extra` bytes of leaf data are added to the memory.
pub(crate) fn node_stats<const W: usize>(nodes: &[WideNodeN<W>], extra: usize) -> WideStats {
    let mut depth = vec![0u32; nodes.len()];
    let (mut leaves, mut slots, mut in_leaves, mut max_depth) = (0usize, 0usize, 0usize, 0u32);
    for (i, n) in nodes.iter().enumerate() {
        max_depth = max_depth.max(depth[i]);
        for s in 0..W {
            match n.child(s) {
                WideChild::Empty => {}
                WideChild::Node(c) => {
                    slots += 1;
                    depth[c as usize] = depth[i] + 1;
                }
                WideChild::Leaf { count, .. } => {
                    slots += 1;
                    leaves += 1;
                    in_leaves += count as usize;
                }
            }
        }
    }
    WideStats {
        nodes: nodes.len(),
        leaves,
        max_depth,
        mean_children: slots as f32 / nodes.len().max(1) as f32,
        mean_leaf_size: in_leaves as f32 / leaves.max(1) as f32,
        bytes: size_of_val(nodes) + extra,
    }
}

impl<const W: usize> std::fmt::Debug for WideBvhN<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct(if W == 8 { "WideBvh8" } else { "WideBvh" })
            .field("prims", &self.prim_indices.len())
            .field("stats", &self.stats())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lanes::Scalar;

    fn boxes(seed: u64, n: usize) -> Vec<Aabb> {
        let mut s = prism_core::sampling::Sampler::new(seed, 0, 0);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0;
                let h = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 0.3;
                Aabb::new(c - h, c + h)
            })
            .collect()
    }

    /// Every primitive of the binary tree in exactly one wide leaf, leaves in primitive
    /// order, child boxes containing their subtrees, children after parents.
    pub(crate) fn check<const W: usize>(w: &WideBvhN<W>, bvh: &Bvh) {
        assert_eq!(w.prim_indices(), bvh.prim_indices());
        if bvh.is_empty() {
            assert!(w.is_empty());
            return;
        }
        let mut covered = vec![false; w.prim_indices().len()];
        let mut reached = vec![false; w.nodes().len()];
        reached[0] = true;
        let inside = |o: &Aabb, i: &Aabb| o.min.cmple(i.min).all() && o.max.cmpge(i.max).all();
        for (i, n) in w.nodes().iter().enumerate() {
            assert!(reached[i]);
            let k = n.child_count();
            assert!(k >= 1 && (i == 0 || k >= 2), "node {i} has {k} children");
            for s in 0..W {
                let b = n.child_bounds(s);
                match n.child(s) {
                    WideChild::Empty => assert!(s >= k && b.is_empty()),
                    WideChild::Node(c) => {
                        let c = c as usize;
                        assert!(c > i && !reached[c]);
                        reached[c] = true;
                        assert!(inside(&b, &w.nodes()[c].bounds()));
                        assert_eq!(n.prims[s], w.nodes()[c].prims.iter().sum::<u32>());
                    }
                    WideChild::Leaf { first, count } => {
                        assert_eq!(n.prims[s], count);
                        for c in &mut covered[first as usize..(first + count) as usize] {
                            assert!(!std::mem::replace(c, true));
                        }
                    }
                }
            }
        }
        assert!(covered.iter().all(|&c| c) && reached.iter().all(|&r| r));
        assert_eq!(w.bounds(), bvh.bounds());
    }

    #[test]
    fn collapse_keeps_the_invariants() {
        for (seed, n) in [(1, 1), (2, 2), (3, 5), (4, 100), (5, 5000), (6, 30_000)] {
            let b = boxes(seed, n);
            let bvh = Bvh::build(&b);
            for merge in [0, 4, 8, 15] {
                let w = WideBvh::from_bvh_greedy(&bvh, merge);
                check(&w, &bvh);
                let st = w.stats();
                assert!(st.max_depth <= bvh.stats().max_depth, "{st:?}");
                let w8 = WideBvh8::from_bvh_greedy(&bvh, merge);
                check(&w8, &bvh);
                let st8 = w8.stats();
                assert!(st8.max_depth <= st.max_depth, "{st8:?}");
                if n > 100 {
                    assert!(st.mean_children > 2.5, "{merge} {st:?}");
                    assert!(st.nodes * 2 < bvh.stats().nodes, "{st:?}");
                    assert!(st8.mean_children > if merge == 0 { 3.5 } else { 3.0 }, "{merge} {st8:?}");
                    assert!(merge > 0 || st8.nodes < st.nodes, "{st8:?} {st:?}");
                }
            }
        }
        assert!(WideBvh::build(&[]).is_empty());
    }

    /// The SSE kernel and the array fallback give the same masks and entry distances,
    /// including zero direction components with origins on box planes.
    #[test]
    fn box_kernels_agree() {
        let b = boxes(7, 2000);
        kernels_agree(&WideBvh::build(&b));
        kernels_agree(&WideBvh8::build(&b));
    }

    fn kernels_agree<const W: usize>(w: &WideBvhN<W>) {
        let mut s = prism_core::sampling::Sampler::new(8, 0, 0);
        for i in 0..10_000 {
            let mut o = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 12.0 - 1.0;
            let mut d = prism_core::sampling::uniform_sphere(s.next_2d());
            if i % 3 == 0 {
                let axis = (i / 3) % 3;
                d[axis] = if i % 2 == 0 { 0.0 } else { -0.0 };
                let n = &w.nodes()[i % w.nodes().len()];
                o[axis] = n.bounds[axis + 3 * (i % 2)][i % n.child_count()];
            }
            let ray = Ray { origin: o, dir: d, t_min: 0.0, t_max: 30.0, time: 0.0 };
            let (a, c) = (BoxRay::<F4>::new(&ray), BoxRay::<Scalar>::new(&ray));
            for n in w.nodes() {
                let (ma, ea) = a.intersect(n);
                let (mc, ec) = c.intersect(n);
                assert_eq!(ma, mc);
                for k in 0..W {
                    if ma >> k & 1 == 1 {
                        assert_eq!(ea[k].to_bits(), ec[k].to_bits());
                    }
                }
                #[cfg(target_arch = "x86_64")]
                if W == 8 && avx::available() {
                    // SAFETY: AVX2 is available.
                    let (mv, ev) = unsafe { avx::intersect8(&ray, &as8(std::slice::from_ref(n))[0]) };
                    assert_eq!(mv, ma);
                    for k in 0..W {
                        if ma >> k & 1 == 1 {
                            assert_eq!(ev[k].to_bits(), ea[k].to_bits());
                        }
                    }
                }
                for k in 0..n.child_count() {
                    let hit = n.child_bounds(k).intersect(&ray, ray.dir.recip()).is_some();
                    // The wide test is at least as generous (it widens the interval).
                    assert!(!hit || ma >> k & 1 == 1, "ray {ray:?} child {k}");
                }
            }
        }
    }
}
