//! The extractor's first pass: the sign bit (`sample >= level`) of every sample, 64 to a
//! word, a row at a time.
//!
//! Integer samples are compared as integers with `ceil(level)` (their conversion to `f32` is
//! exact, so `v as f32 >= level` exactly when `v >= ceil(level)`); floats as floats, NaN
//! below every level. On x86-64 the comparisons run 4 floats or 8 to 16 integers at a time
//! with SSE2 (part of the x86-64 baseline, so no detection is needed) and the compare masks
//! are packed with `movmsk`; elsewhere, and for the last `len % 64` samples of a row, a
//! scalar loop does the same.

use std::mem::MaybeUninit;

use crate::sample::{Sample, VoxelSlice};

/// Writes every word of `dst`, rows of `w` words for the rows of `nx` samples of `src`: the
/// sign bits of a row (`v >= level`, bit `x % 64` of word `x / 64`), the unused high bits of
/// its last word 0, then 0 in the rest of its `w` words. `src` and `dst` must hold the same
/// number of rows, `nx` must be at least 1 and at most `64 w`, and `level` not NaN.
#[inline]
pub(super) fn sign_bits<T: Sample>(src: &[T], nx: usize, level: f32, dst: &mut [MaybeUninit<u64>], w: usize) {
    debug_assert!(!level.is_nan());
    assert!(nx >= 1 && nx.div_ceil(64) <= w && src.len() / nx == dst.len() / w);
    assert!(src.len() % nx == 0 && dst.len() % w == 0);
    match T::voxels(src) {
        VoxelSlice::U8(s) => match threshold(level, u8::MIN as f32, u8::MAX as f32) {
            Threshold::All(b) => by_rows(s, nx, dst, w, |_, d| fill(nx, b, d)),
            Threshold::AtLeast(t) => by_rows(s, nx, dst, w, |r, d| bits_u8(r, t as u8, d)),
        },
        VoxelSlice::U16(s) => match threshold(level, u16::MIN as f32, u16::MAX as f32) {
            Threshold::All(b) => by_rows(s, nx, dst, w, |_, d| fill(nx, b, d)),
            Threshold::AtLeast(t) => by_rows(s, nx, dst, w, |r, d| bits_u16(r, t as u16, d)),
        },
        VoxelSlice::I16(s) => match threshold(level, i16::MIN as f32, i16::MAX as f32) {
            Threshold::All(b) => by_rows(s, nx, dst, w, |_, d| fill(nx, b, d)),
            Threshold::AtLeast(t) => by_rows(s, nx, dst, w, |r, d| bits_i16(r, t as i16, d)),
        },
        VoxelSlice::F32(s) => by_rows(s, nx, dst, w, |r, d| bits_f32(r, level, d)),
    }
}

/// Runs `row` on each row of samples and the first `nx.div_ceil(64)` words of its row of
/// bits, and zeroes the other words.
#[inline(always)]
fn by_rows<V>(
    src: &[V],
    nx: usize,
    dst: &mut [MaybeUninit<u64>],
    w: usize,
    row: impl Fn(&[V], &mut [MaybeUninit<u64>]),
) {
    for (s, d) in src.chunks_exact(nx).zip(dst.chunks_exact_mut(w)) {
        let (d, pad) = d.split_at_mut(nx.div_ceil(64));
        for p in pad {
            p.write(0);
        }
        row(s, d);
    }
}

/// How integer samples in `[min, max]` compare with `level`.
enum Threshold {
    /// Every sample is at or above the level (`true`), or every one below (`false`).
    All(bool),
    /// A sample is at or above the level exactly when it is at least this integer, which
    /// lies in `(min, max]`.
    AtLeast(i32),
}

#[inline]
fn threshold(level: f32, min: f32, max: f32) -> Threshold {
    let t = level.ceil();
    if t <= min {
        Threshold::All(true)
    } else if t > max {
        Threshold::All(false)
    } else {
        // An integer in (min, max], exactly representable.
        Threshold::AtLeast(t as i32)
    }
}

/// All `n` bits set or clear.
fn fill(n: usize, inside: bool, dst: &mut [MaybeUninit<u64>]) {
    for (i, w) in dst.iter_mut().enumerate() {
        let valid = (n - 64 * i).min(64);
        w.write(if !inside {
            0
        } else if valid == 64 {
            u64::MAX
        } else {
            (1u64 << valid) - 1
        });
    }
}

/// The scalar loop: bits of `src` by `inside` into `dst`, from word 0.
#[inline(always)]
fn scalar<V: Copy>(src: &[V], dst: &mut [MaybeUninit<u64>], inside: impl Fn(V) -> bool) {
    for (word, chunk) in dst.iter_mut().zip(src.chunks(64)) {
        word.write(chunk.iter().enumerate().fold(0u64, |acc, (b, &v)| acc | (inside(v) as u64) << b));
    }
}

#[cfg(target_arch = "x86_64")]
mod simd {
    //! SSE2 kernels: 64 samples to one word.
    use std::arch::x86_64::*;

    // SAFETY (all four): SSE2 is part of the x86-64 baseline, so the intrinsics are always
    // available; each load reads 16 bytes inside the 64-sample chunk it is given.

    #[inline(always)]
    pub fn word_u8(c: &[u8; 64], t: u8) -> u64 {
        unsafe {
            let t = _mm_set1_epi8(t as i8);
            let mut acc = 0u64;
            for k in 0..4 {
                let v = _mm_loadu_si128(c.as_ptr().add(16 * k) as *const __m128i);
                // v >= t (unsigned) exactly when max(v, t) == v.
                let ge = _mm_cmpeq_epi8(_mm_max_epu8(v, t), v);
                acc |= (_mm_movemask_epi8(ge) as u32 as u64) << (16 * k);
            }
            acc
        }
    }

    /// `bias` maps the samples' order onto signed 16-bit order (0x8000 for u16, 0 for i16);
    /// `tm1` is the biased threshold minus one (no overflow: the threshold is above the
    /// type's minimum).
    #[inline(always)]
    pub fn word_16(c: &[u16; 64], bias: u16, tm1: i16) -> u64 {
        unsafe {
            let b = _mm_set1_epi16(bias as i16);
            let t = _mm_set1_epi16(tm1);
            let mut acc = 0u64;
            for k in 0..4 {
                let p = c.as_ptr().add(16 * k) as *const __m128i;
                let lo = _mm_xor_si128(_mm_loadu_si128(p), b);
                let hi = _mm_xor_si128(_mm_loadu_si128(p.add(1)), b);
                // Each 16-bit mask is 0 or -1, which signed saturation packs to 0 or -1.
                let ge = _mm_packs_epi16(_mm_cmpgt_epi16(lo, t), _mm_cmpgt_epi16(hi, t));
                acc |= (_mm_movemask_epi8(ge) as u32 as u64) << (16 * k);
            }
            acc
        }
    }

    #[inline(always)]
    pub fn word_f32(c: &[f32; 64], level: f32) -> u64 {
        unsafe {
            let l = _mm_set1_ps(level);
            // Ordered compare: false for NaN. The 0 / -1 masks of 16 floats are packed with
            // signed saturation to 16 bytes, then to 16 bits.
            let ge = |k: usize| _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(c.as_ptr().add(4 * k)), l));
            let mut acc = 0u64;
            for k in 0..4 {
                let ab = _mm_packs_epi32(ge(4 * k), ge(4 * k + 1));
                let cd = _mm_packs_epi32(ge(4 * k + 2), ge(4 * k + 3));
                acc |= (_mm_movemask_epi8(_mm_packs_epi16(ab, cd)) as u32 as u64) << (16 * k);
            }
            acc
        }
    }
}

/// Runs `word` on each full 64-sample chunk and the scalar loop on the rest.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn by_words<V: Copy>(
    src: &[V],
    dst: &mut [MaybeUninit<u64>],
    word: impl Fn(&[V; 64]) -> u64,
    inside: impl Fn(V) -> bool,
) {
    let mut chunks = src.chunks_exact(64);
    for (w, c) in dst.iter_mut().zip(&mut chunks) {
        w.write(word(c.try_into().expect("chunks of 64")));
    }
    let full = src.len() / 64;
    scalar(chunks.remainder(), &mut dst[full..], inside);
}

fn bits_u8(src: &[u8], t: u8, dst: &mut [MaybeUninit<u64>]) {
    #[cfg(target_arch = "x86_64")]
    by_words(src, dst, |c| simd::word_u8(c, t), |v| v >= t);
    #[cfg(not(target_arch = "x86_64"))]
    scalar(src, dst, |v| v >= t);
}

fn bits_u16(src: &[u16], t: u16, dst: &mut [MaybeUninit<u64>]) {
    #[cfg(target_arch = "x86_64")]
    by_words(src, dst, |c| simd::word_16(c, 0x8000, ((t ^ 0x8000) as i16) - 1), |v| v >= t);
    #[cfg(not(target_arch = "x86_64"))]
    scalar(src, dst, |v| v >= t);
}

fn bits_i16(src: &[i16], t: i16, dst: &mut [MaybeUninit<u64>]) {
    #[cfg(target_arch = "x86_64")]
    {
        let words: &[u16] = bytemuck::cast_slice(src);
        by_words(words, dst, |c| simd::word_16(c, 0, t - 1), |v| v as i16 >= t);
    }
    #[cfg(not(target_arch = "x86_64"))]
    scalar(src, dst, |v| v >= t);
}

fn bits_f32(src: &[f32], level: f32, dst: &mut [MaybeUninit<u64>]) {
    #[cfg(target_arch = "x86_64")]
    by_words(src, dst, |c| simd::word_f32(c, level), |v| v >= level);
    #[cfg(not(target_arch = "x86_64"))]
    scalar(src, dst, |v| v >= level);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference<T: Sample>(src: &[T], level: f32) -> Vec<u64> {
        let mut out = vec![0u64; src.len().div_ceil(64)];
        for (i, v) in src.iter().enumerate() {
            if v.to_f32() >= level {
                out[i / 64] |= 1 << (i % 64);
            }
        }
        out
    }

    fn check<T: Sample>(src: &[T], levels: &[f32]) {
        // One row of n samples, and rows of 1, 63 and 70 samples.
        let cases = [1, 63, 64, 65, 127, 128, 200, src.len()].map(|n| (n, n)).into_iter().chain([
            (300, 1),
            (252, 63),
            (280, 70),
        ]);
        for (n, nx) in cases {
            let s = &src[..n];
            for &level in levels {
                // Each row with two words of padding, which must come out 0.
                let w = nx.div_ceil(64) + 2;
                let mut got = vec![MaybeUninit::new(!0u64); n / nx * w];
                sign_bits(s, nx, level, &mut got, w);
                // SAFETY: `sign_bits` writes every word (and they were initialised anyway).
                let got: Vec<u64> = got.iter().map(|w| unsafe { w.assume_init() }).collect();
                let want: Vec<u64> = s
                    .chunks(nx)
                    .flat_map(|r| {
                        let mut row = reference(r, level);
                        row.extend([0, 0]);
                        row
                    })
                    .collect();
                assert_eq!(got, want, "{:?} n {n} nx {nx} level {level}", T::TYPE);
            }
        }
    }

    /// A few hundred pseudo-random values from a small generator.
    fn noise(n: usize) -> impl Iterator<Item = u32> {
        let mut s = 0x2545_f491u32;
        (0..n).map(move |_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s
        })
    }

    #[test]
    fn sign_bits_match_float_comparison() {
        let special = [f32::NEG_INFINITY, -1e30, -70000.0, -32769.0, -32768.5, -32768.0, -32767.5, -1.0];
        let more = [-0.5, 0.0, 0.25, 1.0, 71.22, 127.5, 128.0, 254.5, 255.0, 255.5, 256.0];
        let big = [32767.0, 32767.5, 32768.0, 65534.5, 65535.0, 65535.5, 1e30, f32::INFINITY];
        let levels: Vec<f32> = special.iter().chain(&more).chain(&big).copied().collect();

        let mut u8s: Vec<u8> = noise(300).map(|r| r as u8).collect();
        u8s[..4].copy_from_slice(&[0, 255, 71, 72]);
        check(&u8s, &levels);
        let mut u16s: Vec<u16> = noise(300).map(|r| r as u16).collect();
        u16s[..6].copy_from_slice(&[0, 65535, 32767, 32768, 255, 256]);
        check(&u16s, &levels);
        let mut i16s: Vec<i16> = noise(300).map(|r| r as i16).collect();
        i16s[..6].copy_from_slice(&[i16::MIN, i16::MAX, -1, 0, 1, -32767]);
        check(&i16s, &levels);
        let mut f32s: Vec<f32> = noise(300).map(|r| (r as f32 / u32::MAX as f32) * 300.0 - 20.0).collect();
        f32s[..8].copy_from_slice(&[
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            71.22,
            255.0,
            1.0,
        ]);
        check(&f32s, &levels);
    }
}
