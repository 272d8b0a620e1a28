//! The 8-wide box test in one AVX2 pass (x86_64 with AVX2, detected when a tree is built):
//! the same arithmetic as two SSE halves, with the same NaN conventions (`vmaxps`/`vminps`
//! return the second operand when either is NaN), so the masks and entry distances are
//! identical to the portable kernel's.

use super::{BoxTest, Closest, EXIT_GROWTH, WideNodeN, any_core, closest_core, widen_max, widen_min};
use prism_core::Ray;
use std::arch::x86_64::*;

/// Whether this CPU can run the AVX2 kernel.
pub(crate) fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

/// A ray prepared for the 8-lane slab test (see [`super::BoxRay`]). Only made and used
/// inside the `#[target_feature(enable = "avx2")]` traversals below.
#[derive(Clone, Copy)]
pub(crate) struct Avx8 {
    org: [__m256; 3],
    inv: [__m256; 3],
    near: [usize; 3],
    far: [usize; 3],
    t_min: __m256,
    t_max: __m256,
    t_max_s: f32,
    origin_scale: f32,
}

impl BoxTest<8> for Avx8 {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let s = ray.origin.abs().max_element();
        let (t_min, t_max) = (widen_min(ray.t_min, s), widen_max(ray.t_max, s));
        let inv = ray.dir.recip();
        // The three sign bits at once (`movmskps`), not one extraction per axis and array.
        let signs = inv.is_negative_bitmask() as usize;
        let neg = |a: usize| signs >> a & 1;
        // SAFETY: `Avx8` is only used by the traversals below, which run on CPUs with AVX2.
        unsafe {
            Avx8 {
                org: [
                    _mm256_set1_ps(ray.origin.x),
                    _mm256_set1_ps(ray.origin.y),
                    _mm256_set1_ps(ray.origin.z),
                ],
                inv: [_mm256_set1_ps(inv.x), _mm256_set1_ps(inv.y), _mm256_set1_ps(inv.z)],
                near: [3 * neg(0), 1 + 3 * neg(1), 2 + 3 * neg(2)],
                far: [3 - 3 * neg(0), 4 - 3 * neg(1), 5 - 3 * neg(2)],
                t_min: _mm256_set1_ps(t_min),
                t_max: _mm256_set1_ps(t_max),
                t_max_s: t_max,
                origin_scale: s,
            }
        }
    }

    #[inline(always)]
    fn set_t_max(&mut self, t: f32) {
        let w = widen_max(t, self.origin_scale);
        self.t_max_s = w;
        // SAFETY: as in `new`.
        self.t_max = unsafe { _mm256_set1_ps(w) };
    }

    #[inline(always)]
    fn t_max_s(&self) -> f32 {
        self.t_max_s
    }

    #[inline(always)]
    fn intersect(&self, node: &WideNodeN<8>) -> (u32, [f32; 8]) {
        let b = &node.bounds;
        // SAFETY: as in `new`; the loads read the node's eight-float rows.
        unsafe {
            let t = |row: usize, a: usize| {
                _mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(b[row].as_ptr()), self.org[a]), self.inv[a])
            };
            let enter = _mm256_max_ps(
                t(self.near[2], 2),
                _mm256_max_ps(t(self.near[1], 1), _mm256_max_ps(t(self.near[0], 0), self.t_min)),
            );
            let exit = _mm256_min_ps(
                t(self.far[2], 2),
                _mm256_min_ps(
                    t(self.far[1], 1),
                    _mm256_min_ps(t(self.far[0], 0), _mm256_set1_ps(f32::INFINITY)),
                ),
            );
            let exit = _mm256_min_ps(_mm256_mul_ps(exit, _mm256_set1_ps(EXIT_GROWTH)), self.t_max);
            let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, exit)) as u32;
            let mut e = [0f32; 8];
            _mm256_storeu_ps(e.as_mut_ptr(), enter);
            (mask, e)
        }
    }
}

/// [`closest_core`] with the AVX2 box test.
///
/// # Safety
/// The CPU must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn closest8(
    nodes: &[WideNodeN<8>],
    ray: &Ray,
    leaf: impl FnMut(usize, usize, &mut Closest),
    fetch: impl Fn(usize, usize),
) -> Option<(u32, f32)> {
    closest_core::<Avx8, 8>(nodes, ray, leaf, fetch)
}

/// [`any_core`] with the AVX2 box test.
///
/// # Safety
/// The CPU must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn any8(nodes: &[WideNodeN<8>], ray: &Ray, leaf: impl FnMut(usize, usize) -> bool) -> bool {
    any_core::<Avx8, 8>(nodes, ray, leaf)
}

/// [`crate::packet::packet_core`] with the AVX2 box test for the per-ray tests.
///
/// # Safety
/// The CPU must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn packet8<const N: usize>(
    nodes: &[WideNodeN<8>],
    rays: &[Ray; N],
    st: &mut [Closest; N],
    class: u64,
    any: bool,
    leaf: impl FnMut(usize, usize, u64, &mut [Closest; N]) -> u64,
) -> u64 {
    crate::packet::packet_core::<Avx8, N, 8>(nodes, rays, st, class, any, leaf)
}

/// The AVX2 kernel's answer for one node (for tests).
///
/// # Safety
/// The CPU must support AVX2 ([`available`]).
#[cfg(test)]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn intersect8(ray: &Ray, node: &WideNodeN<8>) -> (u32, [f32; 8]) {
    Avx8::new(ray).intersect(node)
}
