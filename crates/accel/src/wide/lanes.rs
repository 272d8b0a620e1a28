//! Four f32 lanes with the semantics of SSE: `min`/`max` return the second operand when
//! either is NaN, comparisons give all-ones or all-zero lanes, and `bits` packs the lanes'
//! sign bits like `movmskps`.
//!
//! x86_64 uses SSE (part of its baseline, so no runtime detection); other targets use plain
//! arrays with exactly the same per-lane arithmetic (IEEE single precision, no fused
//! multiply-add), so results are bit-identical across targets. The array version is always
//! compiled under `cfg(test)` and checked against SSE.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

/// The per-lane operations the box and triangle kernels need, at any width (four lanes
/// in [`Lanes`]; eight in `Avx`, the triangle test's AVX2 lanes).
pub(crate) trait LaneMath:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
{
    fn splat(x: f32) -> Self;
    /// `if self < o { self } else { o }` per lane.
    fn min(self, o: Self) -> Self;
    /// `if self > o { self } else { o }` per lane.
    fn max(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self;
    fn le(self, o: Self) -> Self;
    fn gt(self, o: Self) -> Self;
    fn eq(self, o: Self) -> Self;
    /// Lane `i`'s sign bit as bit `i` (comparison results: bit set where true).
    fn bits(self) -> u32;
}

/// Four lanes, loaded from and stored to arrays of four.
pub(crate) trait Lanes: LaneMath {
    fn load(a: &[f32; 4]) -> Self;
    fn store(self) -> [f32; 4];
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::{LaneMath, Lanes};
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub(crate) struct Sse(pub __m128);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Sse {
                type Output = Sse;
                #[inline(always)]
                fn $f(self, o: Sse) -> Sse {
                    // SAFETY: SSE is part of the x86_64 baseline.
                    Sse(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    binop!(Add, add, _mm_add_ps);
    binop!(Sub, sub, _mm_sub_ps);
    binop!(Mul, mul, _mm_mul_ps);
    binop!(Div, div, _mm_div_ps);
    binop!(BitAnd, bitand, _mm_and_ps);
    binop!(BitOr, bitor, _mm_or_ps);

    impl Lanes for Sse {
        #[inline(always)]
        fn load(a: &[f32; 4]) -> Sse {
            // SAFETY: `a` is four readable f32s; the load is unaligned.
            Sse(unsafe { _mm_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self) -> [f32; 4] {
            let mut a = [0.0f32; 4];
            // SAFETY: `a` has room for four f32s; the store is unaligned.
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
    }

    impl LaneMath for Sse {
        #[inline(always)]
        fn splat(x: f32) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_set1_ps(x) })
        }
        #[inline(always)]
        fn min(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_cmplt_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_cmple_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_cmpgt_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn eq(self, o: Sse) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_cmpeq_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            // SAFETY: SSE is part of the x86_64 baseline.
            unsafe { _mm_movemask_ps(self.0) as u32 }
        }
    }
}

#[cfg(any(test, not(target_arch = "x86_64")))]
mod scalar {
    use super::{LaneMath, Lanes};
    use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Scalar(pub [f32; 4]);

    const TRUE: f32 = f32::from_bits(u32::MAX);

    #[inline(always)]
    fn zip(a: Scalar, b: Scalar, f: impl Fn(f32, f32) -> f32) -> Scalar {
        Scalar([f(a.0[0], b.0[0]), f(a.0[1], b.0[1]), f(a.0[2], b.0[2]), f(a.0[3], b.0[3])])
    }

    #[inline(always)]
    fn cmp(a: Scalar, b: Scalar, f: impl Fn(f32, f32) -> bool) -> Scalar {
        zip(a, b, |x, y| if f(x, y) { TRUE } else { 0.0 })
    }

    macro_rules! binop {
        ($tr:ident, $f:ident, $e:expr) => {
            impl $tr for Scalar {
                type Output = Scalar;
                #[inline(always)]
                fn $f(self, o: Scalar) -> Scalar {
                    zip(self, o, $e)
                }
            }
        };
    }
    binop!(Add, add, |x, y| x + y);
    binop!(Sub, sub, |x, y| x - y);
    binop!(Mul, mul, |x, y| x * y);
    binop!(Div, div, |x, y| x / y);
    binop!(BitAnd, bitand, |x, y| f32::from_bits(x.to_bits() & y.to_bits()));
    binop!(BitOr, bitor, |x, y| f32::from_bits(x.to_bits() | y.to_bits()));

    impl Lanes for Scalar {
        #[inline(always)]
        fn load(a: &[f32; 4]) -> Scalar {
            Scalar(*a)
        }
        #[inline(always)]
        fn store(self) -> [f32; 4] {
            self.0
        }
    }

    impl LaneMath for Scalar {
        #[inline(always)]
        fn splat(x: f32) -> Scalar {
            Scalar([x; 4])
        }
        #[inline(always)]
        fn min(self, o: Scalar) -> Scalar {
            zip(self, o, |x, y| if x < y { x } else { y })
        }
        #[inline(always)]
        fn max(self, o: Scalar) -> Scalar {
            zip(self, o, |x, y| if x > y { x } else { y })
        }
        #[inline(always)]
        fn lt(self, o: Scalar) -> Scalar {
            cmp(self, o, |x, y| x < y)
        }
        #[inline(always)]
        fn le(self, o: Scalar) -> Scalar {
            cmp(self, o, |x, y| x <= y)
        }
        #[inline(always)]
        fn gt(self, o: Scalar) -> Scalar {
            cmp(self, o, |x, y| x > y)
        }
        #[inline(always)]
        fn eq(self, o: Scalar) -> Scalar {
            cmp(self, o, |x, y| x == y)
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            self.0.iter().enumerate().fold(0, |m, (i, x)| m | ((x.to_bits() >> 31) << i))
        }
    }
}

/// Eight lanes on AVX with the semantics of [`Lanes`]: the triangle test at twice the
/// width (two four-triangle packets, `wide::tri_avx`). The intrinsics are inlined into
/// callers compiled with `#[target_feature(enable = "avx2")]`, the only place this type
/// is made.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::LaneMath;
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub(crate) struct Avx(pub __m256);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Avx {
                type Output = Avx;
                #[inline(always)]
                fn $f(self, o: Avx) -> Avx {
                    // SAFETY: `Avx` values exist only on CPUs with AVX2 (see the type).
                    Avx(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    binop!(Add, add, _mm256_add_ps);
    binop!(Sub, sub, _mm256_sub_ps);
    binop!(Mul, mul, _mm256_mul_ps);
    binop!(Div, div, _mm256_div_ps);
    binop!(BitAnd, bitand, _mm256_and_ps);
    binop!(BitOr, bitor, _mm256_or_ps);

    /// A comparison with the quiet predicate (false where either lane is NaN, as the SSE
    /// comparisons give).
    macro_rules! cmp {
        ($f:ident, $pred:ident) => {
            #[inline(always)]
            fn $f(self, o: Avx) -> Avx {
                // SAFETY: as in `binop`.
                Avx(unsafe { _mm256_cmp_ps::<$pred>(self.0, o.0) })
            }
        };
    }

    impl Avx {
        /// Lanes 0-3 from `lo`, 4-7 from `hi`.
        #[inline(always)]
        pub(crate) fn load2(lo: &[f32; 4], hi: &[f32; 4]) -> Avx {
            // SAFETY: as in `binop`; both are four readable f32s (unaligned loads).
            Avx(unsafe { _mm256_set_m128(_mm_loadu_ps(hi.as_ptr()), _mm_loadu_ps(lo.as_ptr())) })
        }

        #[inline(always)]
        pub(crate) fn store(self) -> [f32; 8] {
            let mut a = [0.0f32; 8];
            // SAFETY: as in `binop`; `a` has room for eight f32s (unaligned store).
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
    }

    impl LaneMath for Avx {
        #[inline(always)]
        fn splat(x: f32) -> Avx {
            // SAFETY: as in `binop`.
            Avx(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn min(self, o: Avx) -> Avx {
            // SAFETY: as in `binop` (`vminps` returns the second operand on NaN, as `minps`).
            Avx(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Avx) -> Avx {
            // SAFETY: as in `min`.
            Avx(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        cmp!(lt, _CMP_LT_OQ);
        cmp!(le, _CMP_LE_OQ);
        cmp!(gt, _CMP_GT_OQ);
        cmp!(eq, _CMP_EQ_OQ);
        #[inline(always)]
        fn bits(self) -> u32 {
            // SAFETY: as in `binop`.
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx::Avx;
#[cfg(test)]
pub(crate) use scalar::Scalar;
#[cfg(target_arch = "x86_64")]
pub(crate) use sse::Sse;

/// The lanes the kernels run on for this target.
#[cfg(target_arch = "x86_64")]
pub(crate) type F4 = Sse;
#[cfg(not(target_arch = "x86_64"))]
pub(crate) type F4 = scalar::Scalar;

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    fn specials() -> Vec<f32> {
        vec![
            0.0,
            -0.0,
            1.0,
            -1.5,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-40,
            3.25,
        ]
    }

    #[test]
    fn sse_and_scalar_agree_bit_for_bit() {
        let v = specials();
        let n = v.len();
        for i in 0..n * n {
            let a = [v[i % n], v[(i / n) % n], v[(i * 7 + 3) % n], v[(i * 5 + 1) % n]];
            let b = [v[(i / n) % n], v[i % n], v[(i * 3 + 2) % n], v[(i + 4) % n]];
            let (sa, sb, ca, cb) = (Sse::load(&a), Sse::load(&b), Scalar::load(&a), Scalar::load(&b));
            let same = |x: Sse, y: Scalar| {
                let (x, y) = (x.store(), y.store());
                for k in 0..4 {
                    let both_nan = x[k].is_nan() && y[k].is_nan();
                    assert!(both_nan || x[k].to_bits() == y[k].to_bits(), "{a:?} {b:?}: {x:?} vs {y:?}");
                }
            };
            same(sa + sb, ca + cb);
            same(sa - sb, ca - cb);
            same(sa * sb, ca * cb);
            same(sa / sb, ca / cb);
            same(sa.min(sb), ca.min(cb));
            same(sa.max(sb), ca.max(cb));
            for (x, y) in [
                (sa.lt(sb), ca.lt(cb)),
                (sa.le(sb), ca.le(cb)),
                (sa.gt(sb), ca.gt(cb)),
                (sa.eq(sb), ca.eq(cb)),
                (sa.lt(sb) | sa.eq(sb), ca.lt(cb) | ca.eq(cb)),
                (sa.le(sb) & sa.gt(sa), ca.le(cb) & ca.gt(ca)),
            ] {
                assert_eq!(x.bits(), y.bits());
                same(x, y);
            }
        }
    }

    /// The eight AVX lanes compute what two SSE halves compute, bit for bit.
    #[test]
    fn avx_is_two_sse_halves() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // SAFETY: the CPU has AVX2 (checked above).
        unsafe { avx_halves() }
    }

    #[target_feature(enable = "avx2")]
    fn avx_halves() {
        let v = specials();
        let n = v.len();
        for i in 0..n * n {
            // Every pair of specials meets in lanes 0 and 1 of each half (equal ones too).
            let (x, y) = (v[i % n], v[(i / n) % n]);
            let a0 = [x, y, v[(i * 7 + 3) % n], v[(i * 5 + 1) % n]];
            let b0 = [y, x, v[(i * 3 + 2) % n], v[(i + 4) % n]];
            let (a1, b1) = ([y, x, b0[3], a0[2]], [x, y, a0[3], b0[2]]);
            let (a, b) = (Avx::load2(&a0, &a1), Avx::load2(&b0, &b1));
            let halves = [(Sse::load(&a0), Sse::load(&b0)), (Sse::load(&a1), Sse::load(&b1))];
            let check = |x: Avx, f: &dyn Fn(Sse, Sse) -> Sse| {
                let x = x.store();
                for (h, &(sa, sb)) in halves.iter().enumerate() {
                    let y = f(sa, sb).store();
                    for k in 0..4 {
                        let (p, q) = (x[4 * h + k], y[k]);
                        assert!(
                            p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()),
                            "{a0:?} {b0:?}: {p} vs {q}"
                        );
                    }
                }
            };
            check(a + b, &|x, y| x + y);
            check(a - b, &|x, y| x - y);
            check(a * b, &|x, y| x * y);
            check(a / b, &|x, y| x / y);
            check(a.min(b), &|x, y| x.min(y));
            check(a.max(b), &|x, y| x.max(y));
            check(a.lt(b), &|x, y| x.lt(y));
            check(a.le(b), &|x, y| x.le(y));
            check(a.gt(b), &|x, y| x.gt(y));
            check(a.eq(b), &|x, y| x.eq(y));
            check(a.lt(b) | a.eq(b), &|x, y| x.lt(y) | x.eq(y));
            check(a.le(b) & a.gt(a), &|x, y| x.le(y) & x.gt(x));
            let bits = |x: Sse, y: Sse| x.lt(y).bits();
            assert_eq!(a.lt(b).bits(), bits(halves[0].0, halves[0].1) | bits(halves[1].0, halves[1].1) << 4);
        }
    }
}
