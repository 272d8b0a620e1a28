//! Eight `f32` or `i32` lanes as plain arrays with per-lane loops: the portable SIMD layer
//! of the packet ray caster.
//!
//! Why arrays and not a SIMD crate: crates such as `wide` choose their instructions when
//! they are compiled (`cfg(target_feature)`), so they cannot be switched to AVX2 at run
//! time on a baseline x86-64 build. Loops over `[f32; 8]` marked `#[inline(always)]` are
//! vectorised by LLVM for whatever the enclosing function enables: the kernel instantiated
//! inside a `#[target_feature(enable = "avx2")]` function becomes 256-bit code, the
//! baseline one pairs of SSE2 registers, from the same source. Arithmetic is IEEE single
//! precision per lane with no fused multiply-add (Rust never contracts `a * b + c`), and
//! `min`/`max` are `f32::min`/`f32::max`, so lanes compute exactly what the scalar
//! renderer computes.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Not, Sub};

/// Lanes per packet.
pub(crate) const W: usize = 8;

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct F8(pub [f32; W]);

/// Eight `i32` lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub(crate) struct I8(pub [i32; W]);

/// Eight lane flags, each all ones (true) or zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub(crate) struct M8(pub [i32; W]);

macro_rules! lanewise {
    ($ty:ident, $tr:ident, $f:ident, |$a:ident, $b:ident| $e:expr) => {
        impl $tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $f(self, o: $ty) -> $ty {
                let mut r = self;
                for i in 0..W {
                    let ($a, $b) = (self.0[i], o.0[i]);
                    r.0[i] = $e;
                }
                r
            }
        }
    };
}

lanewise!(F8, Add, add, |a, b| a + b);
lanewise!(F8, Sub, sub, |a, b| a - b);
lanewise!(F8, Mul, mul, |a, b| a * b);
lanewise!(F8, Div, div, |a, b| a / b);
lanewise!(I8, Add, add, |a, b| a.wrapping_add(b));
lanewise!(I8, Mul, mul, |a, b| a.wrapping_mul(b));
lanewise!(M8, BitAnd, bitand, |a, b| a & b);
lanewise!(M8, BitOr, bitor, |a, b| a | b);

impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(self.0.map(|a| !a))
    }
}

impl F8 {
    pub const ZERO: F8 = F8([0.0; W]);

    #[inline(always)]
    pub fn splat(x: f32) -> F8 {
        F8([x; W])
    }

    /// `if self < o { self } else { o }` per lane: one `minps`. Where `o` is a number (a
    /// clamp bound) this is `f32::min`, NaN giving `o`, as the scalar code.
    #[inline(always)]
    pub fn min_num(self, o: F8) -> F8 {
        let mut r = self;
        for i in 0..W {
            r.0[i] = if self.0[i] < o.0[i] { self.0[i] } else { o.0[i] };
        }
        r
    }

    /// `if self > o { self } else { o }` per lane: one `maxps`; `f32::max` where `o` is a
    /// number.
    #[inline(always)]
    pub fn max_num(self, o: F8) -> F8 {
        let mut r = self;
        for i in 0..W {
            r.0[i] = if self.0[i] > o.0[i] { self.0[i] } else { o.0[i] };
        }
        r
    }

    /// `f32::min` per lane (the other operand where one is NaN), as the scalar code.
    #[inline(always)]
    pub fn min(self, o: F8) -> F8 {
        let mut r = self;
        for i in 0..W {
            r.0[i] = self.0[i].min(o.0[i]);
        }
        r
    }

    /// `f32::max` per lane.
    #[inline(always)]
    pub fn max(self, o: F8) -> F8 {
        let mut r = self;
        for i in 0..W {
            r.0[i] = self.0[i].max(o.0[i]);
        }
        r
    }

    #[inline(always)]
    pub fn lt(self, o: F8) -> M8 {
        let mut r = M8([0; W]);
        for i in 0..W {
            r.0[i] = -((self.0[i] < o.0[i]) as i32);
        }
        r
    }

    #[inline(always)]
    pub fn ge(self, o: F8) -> M8 {
        let mut r = M8([0; W]);
        for i in 0..W {
            r.0[i] = -((self.0[i] >= o.0[i]) as i32);
        }
        r
    }

    #[inline(always)]
    pub fn gt(self, o: F8) -> M8 {
        o.lt(self)
    }

    #[inline(always)]
    pub fn eq(self, o: F8) -> M8 {
        let mut r = M8([0; W]);
        for i in 0..W {
            r.0[i] = -((self.0[i] == o.0[i]) as i32);
        }
        r
    }

    /// The ceiling of lanes within `i32` (no libm call, no SSE4.1).
    ///
    /// # Safety
    /// As [`trunc_i32`](Self::trunc_i32).
    #[inline(always)]
    pub unsafe fn ceil_small(self) -> F8 {
        // SAFETY: the caller's guarantee.
        let t = unsafe { self.trunc_i32() }.to_f32();
        F8::select(t.lt(self), t + F8::splat(1.0), t)
    }

    /// `m ? a : b` per lane.
    #[inline(always)]
    pub fn select(m: M8, a: F8, b: F8) -> F8 {
        let mut r = b;
        for i in 0..W {
            r.0[i] = f32::from_bits((a.0[i].to_bits() & m.0[i] as u32) | (b.0[i].to_bits() & !m.0[i] as u32));
        }
        r
    }

    /// Truncation toward zero of lanes that are finite and within `i32`.
    ///
    /// # Safety
    /// Every lane must be finite and within `i32` (clamped coordinates and table positions
    /// are); the unchecked conversion is what vectorises (`cvttps2dq`), the saturating `as`
    /// is not.
    #[inline(always)]
    pub unsafe fn trunc_i32(self) -> I8 {
        let mut r = I8([0; W]);
        for i in 0..W {
            // SAFETY: the caller's guarantee.
            r.0[i] = unsafe { self.0[i].to_int_unchecked::<i32>() };
        }
        r
    }
}

impl I8 {
    #[inline(always)]
    pub fn splat(x: i32) -> I8 {
        I8([x; W])
    }

    #[inline(always)]
    pub fn and(self, m: i32) -> I8 {
        I8(self.0.map(|a| a & m))
    }

    /// Logical shift right.
    #[inline(always)]
    pub fn shr(self, n: u32) -> I8 {
        I8(self.0.map(|a| ((a as u32) >> n) as i32))
    }

    /// Arithmetic shift right.
    #[inline(always)]
    pub fn sar(self, n: u32) -> I8 {
        I8(self.0.map(|a| a >> n))
    }

    #[inline(always)]
    pub fn shl(self, n: u32) -> I8 {
        I8(self.0.map(|a| a << n))
    }

    #[inline(always)]
    pub fn min(self, o: I8) -> I8 {
        let mut r = self;
        for i in 0..W {
            r.0[i] = self.0[i].min(o.0[i]);
        }
        r
    }

    /// Indices as `usize`, for the scalar work of single lanes.
    #[inline(always)]
    pub fn lane(self, i: usize) -> usize {
        self.0[i] as usize
    }

    #[inline(always)]
    pub fn to_f32(self) -> F8 {
        let mut r = F8::ZERO;
        for i in 0..W {
            r.0[i] = self.0[i] as f32;
        }
        r
    }
}

impl M8 {
    pub const NONE: M8 = M8([0; W]);

    /// Whether any lane is set (an OR of the lanes, which vectorises to one test).
    #[inline(always)]
    pub fn any(self) -> bool {
        let mut o = 0;
        for i in 0..W {
            o |= self.0[i];
        }
        o != 0
    }

    /// Lanes set.
    #[inline(always)]
    pub fn count(self) -> u32 {
        let mut n = 0;
        for i in 0..W {
            n += (self.0[i] & 1) as u32;
        }
        n
    }

    #[inline(always)]
    pub fn test(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_follow_scalar_semantics() {
        let a = F8([0.0, -1.0, f32::NAN, 3.5, 2.0, 1e9, -0.0, 7.0]);
        let b = F8::splat(1.0);
        let (mn, mx, mn2, mx2) = (a.min(b), a.max(b), a.min_num(b), a.max_num(b));
        for i in 0..W {
            assert_eq!(mn.0[i].to_bits(), a.0[i].min(1.0).to_bits());
            assert_eq!(mx.0[i].to_bits(), a.0[i].max(1.0).to_bits());
            if !(a.0[i] == 0.0 && a.0[i].is_sign_negative()) {
                assert_eq!(mn2.0[i].to_bits(), a.0[i].min(1.0).to_bits());
                assert_eq!(mx2.0[i].to_bits(), a.0[i].max(1.0).to_bits());
            }
        }
        let m = a.lt(b);
        assert_eq!(m.0, [-1, -1, 0, 0, 0, 0, -1, 0]);
        let s = F8::select(m, a, b);
        assert_eq!(s.0[1], -1.0);
        assert_eq!(s.0[3], 1.0);
        assert_eq!((!m).count(), 5);
        // SAFETY: every lane is small and finite.
        let t = unsafe { F8([1.9, -1.9, 0.0, 5.0, 0.5, 2.5, 3.0, 8.99]).trunc_i32() };
        assert_eq!(t.0, [1, -1, 0, 5, 0, 2, 3, 8]);
        assert_eq!(m.count(), 3);
        assert!(m.any() && !M8::NONE.any());
    }
}
