//! Four f32 lanes with the semantics of SSE: `min`/`max` return the second operand when
//! either is NaN, comparisons give all-ones or all-zero lanes, and `bits` packs the lanes'
//! sign bits like `movmskps`.
//!
//! x86_64 uses SSE (part of its baseline, so no runtime detection); other targets use plain
//! arrays with exactly the same per-lane arithmetic (IEEE single precision, no fused
//! multiply-add), so results are bit-identical across targets. The array version is always
//! compiled under `cfg(test)` and checked against SSE.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Sub};

/// The operations the box and triangle kernels need, over four lanes.
pub(crate) trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
{
    fn splat(x: f32) -> Self;
    fn load(a: &[f32; 4]) -> Self;
    fn store(self) -> [f32; 4];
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

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::Lanes;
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
        fn splat(x: f32) -> Sse {
            // SAFETY: SSE is part of the x86_64 baseline.
            Sse(unsafe { _mm_set1_ps(x) })
        }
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
    use super::Lanes;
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
        fn splat(x: f32) -> Scalar {
            Scalar([x; 4])
        }
        #[inline(always)]
        fn load(a: &[f32; 4]) -> Scalar {
            Scalar(*a)
        }
        #[inline(always)]
        fn store(self) -> [f32; 4] {
            self.0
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
}
