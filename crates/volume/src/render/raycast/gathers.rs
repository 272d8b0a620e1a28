//! The loads of the packet kernel, eight lanes at a time: portable loops of scalar loads,
//! or AVX2's gather instructions (one instruction for eight loads, where the loops cost a
//! load and an insert per lane).
//!
//! Voxel corners are read in pairs along x (a sample and its +x neighbour, adjacent in
//! memory): for `u8` and `u16`/`i16` samples one 32-bit gather brings both, so the eight
//! corners of eight cells take four gathers, not eight.
//!
//! Every function takes indices the caller has clamped into its slice (the kernel's cells
//! and table positions are), and reads nothing outside the slice.

use super::lanes::{F8, I8, W};
use crate::sample::{Sample, ScalarType};

/// A way of loading eight lanes.
pub(crate) trait Gathers: Copy {
    /// Table entries `s[idx]` per lane as four channels: one 16-byte load per lane and a
    /// transpose (measured faster than a load per channel and lane, and than four gathers).
    ///
    /// # Safety
    /// Every index is within `s`.
    #[inline(always)]
    unsafe fn rgba(s: &[glam::Vec4], idx: I8) -> [F8; 4] {
        let mut e = [F8::ZERO; 4];
        for l in 0..W {
            // SAFETY: the caller's guarantee.
            let v = unsafe { *s.get_unchecked(idx.0[l] as usize) };
            e[0].0[l] = v.x;
            e[1].0[l] = v.y;
            e[2].0[l] = v.z;
            e[3].0[l] = v.w;
        }
        e
    }

    /// `s[idx]` per lane.
    ///
    /// # Safety
    /// Every index is within `s`.
    unsafe fn i32s(s: &[i32], idx: I8) -> I8;

    /// `(s[idx], s[idx + 1])` per lane as floats.
    ///
    /// # Safety
    /// Every `idx + 1` is within `s`.
    #[inline(always)]
    unsafe fn pairs<T: Sample>(s: &[T], idx: I8) -> (F8, F8) {
        // SAFETY: the caller's guarantee.
        unsafe { scalar_pairs(s, idx) }
    }
}

/// Pairs by scalar loads: for 8- and 16-bit samples one load of both (16 or 32 bits,
/// unaligned) per lane, split in the lanes; two loads otherwise.
///
/// # Safety
/// Every `idx + 1` is within `s`.
#[inline(always)]
unsafe fn scalar_pairs<T: Sample>(s: &[T], idx: I8) -> (F8, F8) {
    let p = s.as_ptr();
    let mut w = I8::splat(0);
    match T::TYPE {
        ScalarType::U8 => {
            for l in 0..W {
                // SAFETY: bytes i and i + 1 are within `s`.
                w.0[l] = unsafe { (p.add(idx.0[l] as usize) as *const u16).read_unaligned() } as i32;
            }
            let (a, b) = (w.and(0xff), w.shr(8));
            (a.to_f32(), b.to_f32())
        }
        ScalarType::U16 | ScalarType::I16 => {
            for l in 0..W {
                // SAFETY: samples i and i + 1 are within `s`.
                w.0[l] = unsafe { (p.add(idx.0[l] as usize) as *const i32).read_unaligned() };
            }
            if T::TYPE == ScalarType::I16 {
                (w.shl(16).sar(16).to_f32(), w.sar(16).to_f32())
            } else {
                (w.and(0xffff).to_f32(), w.shr(16).to_f32())
            }
        }
        ScalarType::F32 => {
            let (mut a, mut b) = (F8::ZERO, F8::ZERO);
            for l in 0..W {
                let i = idx.0[l] as usize;
                // SAFETY: the caller's guarantee.
                unsafe {
                    a.0[l] = s.get_unchecked(i).to_f32();
                    b.0[l] = s.get_unchecked(i + 1).to_f32();
                }
            }
            (a, b)
        }
    }
}

/// Scalar loads in lane loops: any CPU.
#[derive(Clone, Copy)]
pub(crate) struct Portable;

impl Gathers for Portable {
    #[inline(always)]
    unsafe fn i32s(s: &[i32], idx: I8) -> I8 {
        // SAFETY: the caller's guarantee.
        I8(std::array::from_fn(|l| unsafe { *s.get_unchecked(idx.0[l] as usize) }))
    }
}

/// AVX2 gathers. Only used by the kernel instantiated inside a
/// `#[target_feature(enable = "avx2")]` function, on CPUs that have it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx2;

/// Whether the AVX2 kernel reads voxel pairs and brick flags with `vpgatherdd` rather than
/// scalar loads. Measured on the engine (AMD EPYC, `examples/raycast_lanes`): the gathers
/// made the packets 1.9x slower than scalar loads, so they are off; kept for other CPUs.
#[cfg(target_arch = "x86_64")]
const HW_GATHER_PAIRS: bool = false;
#[cfg(target_arch = "x86_64")]
const HW_GATHER_TABLES: bool = false;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::super::lanes::{F8, I8};
    use std::arch::x86_64::*;

    #[inline(always)]
    fn m(v: I8) -> __m256i {
        // SAFETY: I8 is 32 bytes, aligned to 32, of plain integers.
        unsafe { std::mem::transmute::<I8, __m256i>(v) }
    }

    #[inline(always)]
    fn i8_of(v: __m256i) -> I8 {
        // SAFETY: as above.
        unsafe { std::mem::transmute::<__m256i, I8>(v) }
    }

    #[inline(always)]
    fn f8_of(v: __m256) -> F8 {
        // SAFETY: F8 is 32 bytes, aligned to 32, of plain floats.
        unsafe { std::mem::transmute::<__m256, F8>(v) }
    }

    /// # Safety
    /// AVX2; every index within the slice of `p`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn f32s(p: *const f32, idx: I8) -> F8 {
        f8_of(unsafe { _mm256_i32gather_ps::<4>(p, m(idx)) })
    }

    /// # Safety
    /// AVX2; every index within the slice of `p`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn i32s(p: *const i32, idx: I8) -> I8 {
        i8_of(unsafe { _mm256_i32gather_epi32::<4>(p, m(idx)) })
    }

    /// The 32 bits at byte offsets `off`.
    ///
    /// # Safety
    /// AVX2; `off + 4` within the bytes of `p` for every lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn words(p: *const u8, off: I8) -> __m256i {
        unsafe { _mm256_i32gather_epi32::<1>(p as *const i32, m(off)) }
    }

    /// Bytes `i` and `i + 1` from 32-bit words read at `start <= i` (`shift = 8 (i - start)`).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn u8_pairs(w: __m256i, shift: __m256i) -> (F8, F8) {
        let w = _mm256_srlv_epi32(w, shift);
        let ff = _mm256_set1_epi32(0xff);
        let a = _mm256_and_si256(w, ff);
        let b = _mm256_and_si256(_mm256_srli_epi32::<8>(w), ff);
        (f8_of(_mm256_cvtepi32_ps(a)), f8_of(_mm256_cvtepi32_ps(b)))
    }

    /// The two 16-bit halves of each word, unsigned or signed.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn u16_pairs(w: __m256i, signed: bool) -> (F8, F8) {
        let (a, b) = if signed {
            (_mm256_srai_epi32::<16>(_mm256_slli_epi32::<16>(w)), _mm256_srai_epi32::<16>(w))
        } else {
            (_mm256_and_si256(w, _mm256_set1_epi32(0xffff)), _mm256_srli_epi32::<16>(w))
        };
        (f8_of(_mm256_cvtepi32_ps(a)), f8_of(_mm256_cvtepi32_ps(b)))
    }

    pub(super) fn to_m(v: I8) -> __m256i {
        m(v)
    }
}

#[cfg(target_arch = "x86_64")]
impl Gathers for Avx2 {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn i32s(s: &[i32], idx: I8) -> I8 {
        if !HW_GATHER_TABLES {
            // SAFETY: the caller's guarantee.
            return unsafe { Portable::i32s(s, idx) };
        }
        // SAFETY: as above.
        unsafe { avx2::i32s(s.as_ptr(), idx) }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn pairs<T: Sample>(s: &[T], idx: I8) -> (F8, F8) {
        if !HW_GATHER_PAIRS {
            // SAFETY: the caller's guarantee.
            return unsafe { scalar_pairs(s, idx) };
        }
        let bytes = s.as_ptr() as *const u8;
        match T::TYPE {
            ScalarType::U8 if s.len() >= 4 => {
                // Read the word at min(i, len - 4) so that it never runs past the end, and
                // shift the pair down from where it landed.
                let start = idx.min(I8::splat(s.len() as i32 - 4));
                let mut shift = I8::splat(0);
                for l in 0..W {
                    shift.0[l] = 8 * (idx.0[l] - start.0[l]);
                }
                // SAFETY: start + 4 <= len; AVX2 CPUs only.
                unsafe { avx2::u8_pairs(avx2::words(bytes, start), avx2::to_m(shift)) }
            }
            ScalarType::U16 | ScalarType::I16 => {
                let mut off = idx;
                for l in 0..W {
                    off.0[l] = 2 * idx.0[l];
                }
                // SAFETY: the word at 2 i holds samples i and i + 1, both within `s`.
                unsafe { avx2::u16_pairs(avx2::words(bytes, off), T::TYPE == ScalarType::I16) }
            }
            ScalarType::F32 => {
                // SAFETY: `T` is f32 here; indices i and i + 1 are within `s`.
                let f = unsafe { std::slice::from_raw_parts(s.as_ptr() as *const f32, s.len()) };
                let mut next = idx;
                for l in 0..W {
                    next.0[l] = idx.0[l] + 1;
                }
                // SAFETY: as above.
                unsafe { (avx2::f32s(f.as_ptr(), idx), avx2::f32s(f.as_ptr(), next)) }
            }
            _ => {
                // A volume of fewer than 4 u8 samples: scalar loads.
                // SAFETY: the caller's guarantee.
                unsafe { Portable::pairs(s, idx) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<T: Sample>(s: &[T]) {
        let n = s.len() as i32;
        let idx = I8([0, n - 2, 1, n / 2, n - 2, 0, 3.min(n - 2), n - 3]);
        // SAFETY: every index + 1 is below n.
        let (a, b) = unsafe { Portable::pairs(s, idx) };
        for l in 0..W {
            assert_eq!(a.0[l], s[idx.0[l] as usize].to_f32());
            assert_eq!(b.0[l], s[idx.0[l] as usize + 1].to_f32());
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as above, on an AVX2 CPU.
            let (c, d) = unsafe { Avx2::pairs(s, idx) };
            assert_eq!((a, b), (c, d), "{:?}", T::TYPE);
        }
    }

    #[test]
    fn pairs_read_a_sample_and_its_neighbour_up_to_the_end() {
        check(&(0..37u8).map(|i| i * 7).collect::<Vec<_>>());
        check(&(0..37u16).map(|i| i * 1777).collect::<Vec<_>>());
        check(&(0..37i16).map(|i| i * 900 - 20000).collect::<Vec<_>>());
        check(&(0..37).map(|i| i as f32 * 0.37 - 3.0).collect::<Vec<_>>());
        check(&[1u8, 200, 3]);
    }
}
