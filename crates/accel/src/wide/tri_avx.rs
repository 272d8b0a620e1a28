//! The triangle BVH's queries on AVX2 (8-wide trees, CPUs that have it): the AVX2 box test,
//! and leaves tested two four-triangle packets per instruction (eight lanes of
//! [`hit_lanes`], the packets in the low and high halves), so a leaf of 5 to 8 triangles
//! takes one test instead of two. A lone last packet takes the four-lane test. Each lane does
//! the arithmetic of [`hit4`], and the hits are offered packet by packet in lane order, so
//! the answers are those of the four-lane traversal, bit for bit.
//!
//! The leaf tests are written inside the `#[target_feature(enable = "avx2")]` functions, so
//! they are compiled with VEX encoding and inlined into the traversal loop (as a leaf
//! closure passed from outside they were a call per leaf, in SSE encoding).

use super::avx::Avx8;
use super::lanes::{Avx, F4, LaneMath, Lanes};
use super::tri::{Tri4, TriRay, WideTriangleBvhN, hit_lanes, hit4, offer_lanes, zero_lanes_hit};
use super::{Closest, any_core, as8, closest_core, prefetch};
use prism_core::Ray;

/// [`WideTriangleBvhN::closest_hit`] on AVX2.
///
/// # Safety
/// The CPU must support AVX2, and `W` must be 8.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn closest_hit<const W: usize>(bvh: &WideTriangleBvhN<W>, ray: &Ray) -> Option<(u32, f32)> {
    let (tr, tr8) = rays(ray);
    closest_core::<Avx8, 8>(
        as8(&bvh.nodes),
        ray,
        |first, count, st| leaf_closest(&bvh.packets[first..first + count.div_ceil(4)], &tr, &tr8, st),
        |first, _| prefetch(bvh.packets.as_ptr().wrapping_add(first), 3),
    )
}

/// [`WideTriangleBvhN::any_hit`] on AVX2.
///
/// # Safety
/// As [`closest_hit`].
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn any_hit<const W: usize>(bvh: &WideTriangleBvhN<W>, ray: &Ray) -> bool {
    // Made at the first leaf: many shadow rays enter none.
    let mut tr = None;
    any_core::<Avx8, 8>(as8(&bvh.nodes), ray, |first, count| {
        let tr8 = tr.get_or_insert_with(|| TriRay::<Avx>::new(ray));
        leaf_any(&bvh.packets[first..first + count.div_ceil(4)], tr8)
    })
}

/// The ray prepared for the four- and the eight-lane test.
#[inline(always)]
fn rays(ray: &Ray) -> (TriRay<F4>, TriRay<Avx>) {
    let shear = prism_core::shape::watertight_shear(ray.dir);
    (TriRay::sheared(ray, shear), TriRay::sheared(ray, shear))
}

/// The eight-lane test of packets `a` (lanes 0-3) and `b` (lanes 4-7). A function of its
/// own with the AVX2 feature so that the intrinsics inside `Avx` are inlined into it (in
/// the large traversal function LLVM left some of them as calls).
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn hit8(a: &Tri4, b: &Tri4, tr8: &TriRay<Avx>, t_min: Avx, t_max: Avx) -> (u32, u32, Avx) {
    hit_lanes(|j, x| Avx::load2(&a.v[j][x], &b.v[j][x]), tr8, t_min, t_max)
}

/// A leaf's packets, two at a time, offered to `st`.
#[inline(always)]
fn leaf_closest(packets: &[Tri4], tr: &TriRay<F4>, tr8: &TriRay<Avx>, st: &mut Closest) {
    let mut pairs = packets.chunks_exact(2);
    for pair in &mut pairs {
        let (a, b) = (&pair[0], &pair[1]);
        let (t_min, t_max) = (Avx::splat(st.ray.t_min), Avx::splat(st.ray.t_max));
        // SAFETY: only called from the AVX2 traversals above.
        let (ok, zero, t) = unsafe { hit8(a, b, tr8, t_min, t_max) };
        if ok | zero != 0 {
            // `b`'s lanes were tested against the interval before `a`'s hits narrowed it;
            // `offer` takes only nearer hits, as the narrower test would have.
            let t = t.store();
            offer_lanes(a, ok, zero, &t[..4], &tr.ray, st);
            offer_lanes(b, ok >> 4, zero >> 4, &t[4..], &tr.ray, st);
        }
    }
    if let [p] = pairs.remainder() {
        let (ok, zero, t) = hit4(p, tr, F4::splat(st.ray.t_min), F4::splat(st.ray.t_max));
        if ok | zero != 0 {
            offer_lanes(p, ok, zero, &t.store(), &tr.ray, st);
        }
    }
}

/// Whether a triangle of a leaf's packets is hit, two packets at a time (a lone last packet
/// fills both halves: one ray set-up, the eight-lane one, serves every shadow ray).
#[inline(always)]
fn leaf_any(packets: &[Tri4], tr8: &TriRay<Avx>) -> bool {
    let ray = &tr8.ray;
    let (t_min, t_max) = (Avx::splat(ray.t_min), Avx::splat(ray.t_max));
    packets.chunks(2).any(|pair| {
        let (a, b) = (&pair[0], &pair[pair.len() - 1]);
        // SAFETY: as in `leaf_closest`.
        let (ok, zero, _) = unsafe { hit8(a, b, tr8, t_min, t_max) };
        ok != 0 || zero_lanes_hit(a, zero, ray) || (pair.len() == 2 && zero_lanes_hit(b, zero >> 4, ray))
    })
}
