//! Ray packets: coherent rays (primary rays of one camera, shadow rays toward one light)
//! traced together through the 4-wide BVH, so one traversal serves them all.
//!
//! A packet of up to 64 rays goes down the tree with a mask of the rays that may still
//! need each subtree. At a node:
//!
//! 1. **Interval test.** The packet's origins and inverse directions are bounded per axis
//!    (all rays share direction signs; a packet that does not is split into classes that
//!    do), and one slab test in interval arithmetic against the four child boxes rejects
//!    children that no ray can enter. Rounding is monotone, so the bounds hold for the
//!    *computed* single-ray slab values, not just the exact ones: nothing a ray would
//!    enter is rejected.
//! 2. **First active ray.** Above the leaves, a child is entered by every ray from the
//!    first one that hits its box on (the rays are not tested further, as in Wald's
//!    packet traversal): coherent rays mostly agree, so this costs about one single-ray
//!    node test per node for the whole packet.
//! 3. **Exact masks at the bottom.** A node with leaf children tests every active ray, so
//!    leaf primitives are only tested against rays that enter the leaf's box.
//!
//! Children are visited near to far by their interval entry distance, and popped subtrees
//! that start beyond every ray's best hit are skipped. Primitive tests and the tie rule are
//! those of single rays, over a superset of the primitives a single ray visits, so every
//! ray gets exactly the answer of [`WideTriangleBvhN::closest_hit`] /
//! [`WideBvhN::closest_hit`].

use crate::query::Primitives;
use crate::wide::lanes::{F4, LaneMath, Lanes};
use crate::wide::{
    BoxRay, BoxTest, Closest, EXIT_GROWTH, Stack, WideBvhN, WideNodeN, WideTriangleBvhN, is_leaf_ref,
    leaf_parts, quad, widen_min,
};
use prism_core::Ray;
use prism_core::shape::WatertightRay;

/// The packet size the timing favoured for primary rays (4x4 pixels); any size up to
/// [`MAX_PACKET`] works.
pub const PACKET: usize = 16;
/// The largest packet (the ray masks are `u64`).
pub const MAX_PACKET: usize = 64;

/// Iterate the set bits of a mask, lowest first.
#[inline(always)]
fn bits(mut m: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (m != 0).then(|| {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            i
        })
    })
}

/// Per-axis bounds of a packet's origins and inverse directions, for the interval slab test.
struct Interval {
    near: [usize; 3],
    far: [usize; 3],
    o_lo: [F4; 3],
    o_hi: [F4; 3],
    i_lo: [F4; 3],
    i_hi: [F4; 3],
    /// False for an axis where some ray's inverse direction is infinite (a zero component:
    /// its single-ray slab values may be NaN, which that test ignores); the axis is then
    /// left out, which only makes the test more generous.
    axis_ok: [bool; 3],
    t_min: F4,
    t_max: F4,
    t_max_s: f32,
}

impl Interval {
    fn new<const N: usize, const W: usize>(rays: &[Ray; N], br: &[impl BoxTest<W>; N], class: u64) -> Self {
        let k0 = class.trailing_zeros() as usize;
        let (mut o_lo, mut o_hi) = (rays[k0].origin, rays[k0].origin);
        let inv0 = rays[k0].dir.recip();
        let (mut i_lo, mut i_hi) = (inv0, inv0);
        let (mut t_min, mut t_max) = (f32::INFINITY, f32::NEG_INFINITY);
        for k in bits(class) {
            let inv = rays[k].dir.recip();
            o_lo = o_lo.min(rays[k].origin);
            o_hi = o_hi.max(rays[k].origin);
            i_lo = i_lo.min(inv);
            i_hi = i_hi.max(inv);
            t_min = t_min.min(widen_min(rays[k].t_min, rays[k].origin.abs().max_element()));
            t_max = t_max.max(br[k].t_max_s());
        }
        let neg = |a: usize| inv0[a].is_sign_negative() as usize;
        let split = |v: glam::Vec3A| [F4::splat(v.x), F4::splat(v.y), F4::splat(v.z)];
        Interval {
            near: [3 * neg(0), 1 + 3 * neg(1), 2 + 3 * neg(2)],
            far: [3 - 3 * neg(0), 4 - 3 * neg(1), 5 - 3 * neg(2)],
            o_lo: split(o_lo),
            o_hi: split(o_hi),
            i_lo: split(i_lo),
            i_hi: split(i_hi),
            axis_ok: [0, 1, 2].map(|a| i_lo[a].is_finite() && i_hi[a].is_finite()),
            t_min: F4::splat(t_min),
            t_max: F4::splat(t_max),
            t_max_s: t_max,
        }
    }

    fn set_t_max(&mut self, t: f32) {
        self.t_max_s = t;
        self.t_max = F4::splat(t);
    }

    /// Children `4c..4c + 4` that some ray of the packet may enter, and a lower bound on
    /// their entry distances.
    #[inline(always)]
    fn intersect4<const W: usize>(&self, node: &WideNodeN<W>, c: usize) -> (u32, F4) {
        let b = &node.bounds;
        // The products of an interval of `plane - origin` by an interval of inverses: the
        // extremes are at corners, since rounded products are monotone in each factor.
        let prod = |a: usize, row: usize| {
            let p = F4::load(quad(&b[row], c));
            let (x0, x1) = (p - self.o_hi[a], p - self.o_lo[a]);
            let (c0, c1, c2, c3) =
                (x0 * self.i_lo[a], x0 * self.i_hi[a], x1 * self.i_lo[a], x1 * self.i_hi[a]);
            (c0.min(c1).min(c2.min(c3)), c0.max(c1).max(c2.max(c3)))
        };
        let lo =
            |a: usize| if self.axis_ok[a] { prod(a, self.near[a]).0 } else { F4::splat(f32::NEG_INFINITY) };
        let hi = |a: usize| if self.axis_ok[a] { prod(a, self.far[a]).1 } else { F4::splat(f32::INFINITY) };
        let enter = lo(2).max(lo(1).max(lo(0).max(self.t_min)));
        let exit = hi(2).min(hi(1).min(hi(0).min(F4::splat(f32::INFINITY))));
        let exit = (exit * F4::splat(EXIT_GROWTH)).min(self.t_max);
        (enter.le(exit).bits(), enter)
    }

    #[inline(always)]
    fn intersect<const W: usize>(&self, node: &WideNodeN<W>) -> (u32, [f32; W]) {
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

/// Whether a ray can join a packet (finite origin and direction; others go alone, and
/// miss everything).
#[inline]
fn packable(r: &Ray) -> bool {
    crate::wide::traceable(r) && !r.t_min.is_nan() && !r.t_max.is_nan()
}

/// The classes of rays sharing direction signs (the sign bits of the inverse directions),
/// and the rays that cannot be packed.
fn classes<const N: usize>(rays: &[Ray; N]) -> ([u64; 8], u64) {
    let mut cls = [0u64; 8];
    let mut lone = 0u64;
    for (k, r) in rays.iter().enumerate() {
        if !packable(r) {
            lone |= 1 << k;
            continue;
        }
        let inv = r.dir.recip();
        let key = inv.x.is_sign_negative() as usize
            | (inv.y.is_sign_negative() as usize) << 1
            | (inv.z.is_sign_negative() as usize) << 2;
        cls[key] |= 1 << k;
    }
    (cls, lone)
}

/// The packet traversal over the rays of `class`. `leaf(first, count, rays, states)` tests a
/// leaf against the rays in the mask and returns those whose state took a new hit (for
/// `any`, those that hit: they leave the packet).
#[inline(always)]
pub(crate) fn packet_core<B: BoxTest<W>, const N: usize, const W: usize>(
    nodes: &[WideNodeN<W>],
    rays: &[Ray; N],
    st: &mut [Closest; N],
    class: u64,
    any: bool,
    mut leaf: impl FnMut(usize, usize, u64, &mut [Closest; N]) -> u64,
) -> u64 {
    // Rays outside `class` are prepared too (cheap; packets seldom split).
    let mut br: [B; N] = std::array::from_fn(|k| B::new(&st[k].ray));
    let mut iv = Interval::new(rays, &br, class);
    let mut alive = class;
    let mut stack = Stack::<(u32, u64, f32)>::new();
    let (mut cur, mut cmask) = (0u32, class);
    loop {
        if is_leaf_ref(cur) {
            let (first, count) = leaf_parts(cur);
            let got = leaf(first, count, cmask, st);
            if got != 0 {
                if any {
                    alive &= !got;
                    if alive == 0 {
                        return class;
                    }
                } else {
                    for k in bits(got) {
                        br[k].set_t_max(st[k].ray.t_max);
                    }
                }
                let t = bits(alive).map(|k| br[k].t_max_s()).fold(f32::NEG_INFINITY, f32::max);
                iv.set_t_max(t);
            }
        } else {
            let node = &nodes[cur as usize];
            let (cand, enter) = iv.intersect(node);
            if cand != 0 {
                let mut masks = [0u64; W];
                let leafy = (0..W).filter(|&s| is_leaf_ref(node.refs[s])).fold(0u32, |m, s| m | 1 << s);
                if cand & leafy != 0 {
                    for k in bits(cmask) {
                        let h = br[k].intersect(node).0 & cand;
                        for c in bits(h as u64) {
                            masks[c] |= 1 << k;
                        }
                    }
                } else {
                    let mut remaining = cand;
                    for k in bits(cmask) {
                        let h = br[k].intersect(node).0 & remaining;
                        if h != 0 {
                            let from_k = cmask & !((1u64 << k) - 1);
                            for c in bits(h as u64) {
                                masks[c] = from_k;
                            }
                            remaining &= !h;
                            if remaining == 0 {
                                break;
                            }
                        }
                    }
                }
                let mut items = [(0u32, 0u64, 0f32); W];
                let mut n = 0;
                for c in 0..W {
                    if masks[c] != 0 {
                        items[n] = (node.refs[c], masks[c], enter[c]);
                        n += 1;
                    }
                }
                if n > 0 {
                    // Far to near, so the nearest is popped first.
                    items[..n].sort_unstable_by(|a, b| b.2.total_cmp(&a.2));
                    for &it in &items[..n - 1] {
                        stack.push(it);
                    }
                    (cur, cmask) = (items[n - 1].0, items[n - 1].1);
                    continue;
                }
            }
        }
        loop {
            let Some((r, m, t)) = stack.pop() else { return class & !alive };
            let m = m & alive;
            if m != 0 && t <= iv.t_max_s {
                (cur, cmask) = (r, m);
                break;
            }
        }
    }
}

/// [`packet_core`] with the best box test for the width (see `closest_dispatch`).
#[inline(always)]
fn packet_dispatch<const N: usize, const W: usize>(
    nodes: &[WideNodeN<W>],
    avx2: bool,
    rays: &[Ray; N],
    st: &mut [Closest; N],
    class: u64,
    any: bool,
    leaf: impl FnMut(usize, usize, u64, &mut [Closest; N]) -> u64,
) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if W == 8 && avx2 {
        // SAFETY: `avx2` is only set when the CPU has AVX2.
        return unsafe { crate::wide::avx::packet8(crate::wide::as8(nodes), rays, st, class, any, leaf) };
    }
    let _ = avx2;
    packet_core::<BoxRay<F4>, N, W>(nodes, rays, st, class, any, leaf)
}

impl<const W: usize> WideTriangleBvhN<W> {
    /// The closest hit of each ray of a packet: exactly [`WideTriangleBvhN::closest_hit`] of
    /// each, traced together (see the [module docs](self)). `N` is at most [`MAX_PACKET`].
    pub fn closest_hit_packet<const N: usize>(&self, rays: &[Ray; N]) -> [Option<(u32, f32)>; N] {
        const { assert!(N <= MAX_PACKET, "packets hold at most 64 rays") };
        if self.nodes.is_empty() {
            return [None; N];
        }
        let (cls, lone) = classes(rays);
        let mut st: [Closest; N] = std::array::from_fn(|k| Closest { ray: rays[k], best: None });
        let tr: [crate::wide::tri::TriRay<F4>; N] =
            std::array::from_fn(|k| crate::wide::tri::TriRay::new(&rays[k]));
        for class in cls.into_iter().filter(|&c| c != 0) {
            packet_dispatch(&self.nodes, self.avx2, rays, &mut st, class, false, |first, count, m, st| {
                let mut got = 0;
                for k in bits(m) {
                    let before = st[k].best;
                    self.leaf_closest(first, count, &tr[k], &mut st[k]);
                    if st[k].best != before {
                        got |= 1 << k;
                    }
                }
                got
            });
        }
        for k in bits(lone) {
            st[k].best = self.closest_hit(&rays[k]);
        }
        st.map(|s| s.best)
    }

    /// Whether each ray of a packet hits anything in its interval (shadow rays toward one
    /// light): bit `k` of the result for ray `k`. Rays leave the packet at their first hit.
    pub fn any_hit_packet<const N: usize>(&self, rays: &[Ray; N]) -> u64 {
        const { assert!(N <= MAX_PACKET, "packets hold at most 64 rays") };
        if self.nodes.is_empty() {
            return 0;
        }
        let (cls, lone) = classes(rays);
        let mut st: [Closest; N] = std::array::from_fn(|k| Closest { ray: rays[k], best: None });
        let tr: [crate::wide::tri::TriRay<F4>; N] =
            std::array::from_fn(|k| crate::wide::tri::TriRay::new(&rays[k]));
        let mut hit = 0u64;
        for class in cls.into_iter().filter(|&c| c != 0) {
            hit |=
                packet_dispatch(&self.nodes, self.avx2, rays, &mut st, class, true, |first, count, m, _| {
                    bits(m).filter(|&k| self.leaf_any(first, count, &tr[k])).fold(0, |g, k| g | 1 << k)
                });
        }
        for k in bits(lone) {
            hit |= (self.any_hit(&rays[k]) as u64) << k;
        }
        hit
    }
}

impl<const W: usize> WideBvhN<W> {
    /// The closest hit of each ray of a packet over primitives tested by `test(prim, ray)`
    /// (the contract of [`WideBvhN::closest_hit`]); exactly the single-ray answers.
    pub fn closest_hit_packet_with<const N: usize, F>(
        &self,
        rays: &[Ray; N],
        mut test: F,
    ) -> [Option<(u32, f32)>; N]
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        self.packet_indexed(rays, |p, _, r| test(p, r))
    }

    /// [`WideBvhN::closest_hit_packet_with`] over a [`Primitives`] set.
    pub fn closest_hit_packet<P: Primitives, const N: usize>(
        &self,
        prims: &P,
        rays: &[Ray; N],
    ) -> [Option<(u32, f32)>; N] {
        self.packet_indexed(rays, |p, _, r| prims.intersect(p, r))
    }

    /// [`WideBvhN::closest_hit_packet_with`] over triangles indexed by primitive id, with the
    /// watertight test (its per-ray prelude computed once per ray).
    pub fn closest_hit_triangles_packet<const N: usize>(
        &self,
        tris: &[prism_core::shape::Triangle],
        rays: &[Ray; N],
    ) -> [Option<(u32, f32)>; N] {
        let wr: [WatertightRay; N] = std::array::from_fn(|k| WatertightRay::new(&rays[k]));
        self.packet_indexed(rays, |p, k, r| {
            let mut w = wr[k];
            w.t_max = r.t_max;
            tris[p as usize].intersect_watertight(&w).map(|h| h.t)
        })
    }

    /// The packet closest hit with `test(prim, ray index, ray)`.
    fn packet_indexed<const N: usize, F>(&self, rays: &[Ray; N], mut test: F) -> [Option<(u32, f32)>; N]
    where
        F: FnMut(u32, usize, &Ray) -> Option<f32>,
    {
        const { assert!(N <= MAX_PACKET, "packets hold at most 64 rays") };
        if self.is_empty() {
            return [None; N];
        }
        let (cls, lone) = classes(rays);
        let mut st: [Closest; N] = std::array::from_fn(|k| Closest { ray: rays[k], best: None });
        let ids = self.prim_indices();
        for class in cls.into_iter().filter(|&c| c != 0) {
            packet_dispatch(
                self.nodes(),
                self.uses_avx2(),
                rays,
                &mut st,
                class,
                false,
                |first, count, m, st| {
                    let mut got = 0;
                    for k in bits(m) {
                        for &p in &ids[first..first + count] {
                            if let Some(t) = test(p, k, &st[k].ray)
                                && st[k].offer(p, t)
                            {
                                got |= 1 << k;
                            }
                        }
                    }
                    got
                },
            );
        }
        for k in bits(lone) {
            st[k].best = self.closest_hit(&rays[k], |p, r| test(p, k, r));
        }
        st.map(|s| s.best)
    }
}
