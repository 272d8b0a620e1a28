//! Eight samples' Sobol points for one draw at once: the shuffle, both coordinates and their
//! scrambles of [`Sampler`](super::Sampler)'s Sobol draws, in AVX2 lanes (one sample per
//! lane), with the scalar code as the fallback. On the Cornell box the Sobol draws made
//! one at a time took 13% of a path-traced sample (`prism bench path --sampler sobol`, 1.15x
//! faster in a build without them); made in lanes, the render ran 1.12x faster at 40 and 64
//! samples per pixel. Every lane's bits equal the scalar draw's (tested), so a render's
//! numbers do not depend on the CPU.

use super::{ROUND_KEYS, bits_to_unit, laine_karras, shuffled, sobol_first, sobol_second_reversed};
use glam::Vec2;

/// The points of a Sobol draw (`h`: its hash, the sampler's `pixel_hash(draw, 9)`) for the sample
/// indices `idx` of `count` (`bits` = its base-2 logarithm rounded up), as the scalar
/// sampler draws them.
pub(super) fn points8(h: u64, idx: [u32; 8], count: u32, bits: u32) -> [Vec2; 8] {
    #[cfg(target_arch = "x86_64")]
    if bits <= 8 && idx.iter().all(|&i| i < count) && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present (checked just above).
        return unsafe { avx2::points8(h, idx, count, bits) };
    }
    idx.map(|i| scalar_point(h, i, count, bits))
}

/// One point, as `Sampler::next_2d` makes it for Sobol draws.
pub(super) fn scalar_point(h: u64, index: u32, count: u32, bits: u32) -> Vec2 {
    let i = shuffled(h, index, count, bits);
    let (sx, sy) = seeds(h);
    Vec2::new(
        bits_to_unit(sobol_first(i, sx)),
        bits_to_unit(laine_karras(sobol_second_reversed(i), sy).reverse_bits()),
    )
}

/// The two coordinates' scramble seeds, from the draw's hash.
#[inline(always)]
pub(super) fn seeds(h: u64) -> (u32, u32) {
    let sx = (h >> 32) as u32;
    (sx, (sx ^ h as u32).wrapping_mul(0x9e37_79b9))
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;

    /// `feistel_permute` for `m <= 8`, lane by lane. The rounds read a field of a 64-bit
    /// key at a shift of up to 63 bits that differs per lane: made from the key's two
    /// halves with 32-bit variable shifts (which give 0 for counts of 32 and over).
    #[inline(always)]
    unsafe fn feistel8(i: __m256i, m: u32, key: u64) -> __m256i {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`).
        unsafe {
            let (a, b) = (m / 2, m - m / 2);
            let (mask_a, mask_b) = (_mm256_set1_epi32((1 << a) - 1), _mm256_set1_epi32((1 << b) - 1));
            let mut l = _mm256_and_si256(_mm256_srl_epi32(i, _mm_cvtsi32_si128(b as i32)), mask_a);
            let mut r = _mm256_and_si256(i, mask_b);
            let folded = key ^ (key >> 32);
            let k = |j: usize| {
                let x = folded.wrapping_mul(ROUND_KEYS[j]);
                let x = x ^ (x >> 32);
                (_mm256_set1_epi32(x as u32 as i32), _mm256_set1_epi32((x >> 32) as u32 as i32))
            };
            let c32 = _mm256_set1_epi32(32);
            // Bits `sh..` of the key (lo, hi), per lane.
            let field = |(lo, hi): (__m256i, __m256i), sh: __m256i| {
                let low = _mm256_srlv_epi32(lo, sh);
                let mid = _mm256_sllv_epi32(hi, _mm256_sub_epi32(c32, sh));
                let high = _mm256_srlv_epi32(hi, _mm256_sub_epi32(sh, c32));
                _mm256_or_si256(low, _mm256_or_si256(mid, high))
            };
            // x * a for a <= 4 by shifts (a multiply's latency would sit in every round).
            let times = |x: __m256i, a: u32| match a {
                3 => _mm256_add_epi32(_mm256_slli_epi32::<1>(x), x),
                4 => _mm256_slli_epi32::<2>(x),
                2 => _mm256_slli_epi32::<1>(x),
                1 => x,
                _ => _mm256_setzero_si256(),
            };
            let keys: [(__m256i, __m256i); 6] = std::array::from_fn(k);
            for j in 0..3 {
                let f = field(keys[2 * j], times(r, a));
                l = _mm256_xor_si256(l, _mm256_and_si256(f, mask_a));
                let f = field(keys[2 * j + 1], times(l, b));
                r = _mm256_xor_si256(r, _mm256_and_si256(f, mask_b));
            }
            _mm256_or_si256(_mm256_sll_epi32(l, _mm_cvtsi32_si128(b as i32)), r)
        }
    }

    #[inline(always)]
    unsafe fn laine_karras8(v: __m256i, seed: u32) -> __m256i {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`).
        unsafe {
            let mut v = _mm256_add_epi32(v, _mm256_set1_epi32(seed as i32));
            for c in [0x6c50_b47cu32, 0xb82f_1e52, 0xc7af_e638, 0x8d22_f6e6] {
                v = _mm256_xor_si256(v, _mm256_mullo_epi32(v, _mm256_set1_epi32(c as i32)));
            }
            v
        }
    }

    /// Byte tables for [`reverse8`], the same for both 128-bit halves: each lane's bytes in
    /// reverse order, and each nibble's 4 bits reversed (in the high nibble, and in the
    /// low one).
    const BYTE_ORDER: [u8; 32] = halves([3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12]);
    const REV_LO: [u8; 32] = halves([0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15]);
    const REV_HI: [u8; 32] = {
        let mut t = REV_LO;
        let mut i = 0;
        while i < 32 {
            t[i] <<= 4;
            i += 1;
        }
        t
    };

    const fn halves(t: [u8; 16]) -> [u8; 32] {
        let mut out = [0; 32];
        let mut i = 0;
        while i < 32 {
            out[i] = t[i % 16];
            i += 1;
        }
        out
    }

    /// `u32::reverse_bits` per lane: bytes reversed by a shuffle, then each byte's bits by
    /// two nibble tables (the low nibble's reversal goes high, the high one's low).
    #[inline(always)]
    unsafe fn reverse8(v: __m256i) -> __m256i {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`); the loads read 32 bytes.
        unsafe {
            let table = |t: &[u8; 32]| _mm256_loadu_si256(t.as_ptr() as *const __m256i);
            let v = _mm256_shuffle_epi8(v, table(&BYTE_ORDER));
            let nib = _mm256_set1_epi8(0x0f);
            let lo = _mm256_and_si256(v, nib);
            let hi = _mm256_and_si256(_mm256_srli_epi16::<4>(v), nib);
            _mm256_or_si256(_mm256_shuffle_epi8(table(&REV_HI), lo), _mm256_shuffle_epi8(table(&REV_LO), hi))
        }
    }

    /// `sobol_second_reversed` for indices below 256: the xor of the bit-reversed direction
    /// numbers over the index's set bits.
    #[inline(always)]
    unsafe fn second_reversed8(i: __m256i) -> __m256i {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`).
        unsafe {
            let mut x = _mm256_setzero_si256();
            let mut v = 1u32 << 31;
            for k in 0..8 {
                let bit = _mm256_and_si256(i, _mm256_set1_epi32(1 << k));
                let set = _mm256_cmpeq_epi32(bit, _mm256_set1_epi32(1 << k));
                x = _mm256_xor_si256(x, _mm256_and_si256(set, _mm256_set1_epi32(v.reverse_bits() as i32)));
                v ^= v >> 1;
            }
            x
        }
    }

    /// `bits_to_unit` per lane.
    #[inline(always)]
    unsafe fn unit8(x: __m256i) -> [f32; 8] {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`).
        unsafe {
            let f = _mm256_mul_ps(
                _mm256_cvtepi32_ps(_mm256_srli_epi32::<8>(x)),
                _mm256_set1_ps(1.0 / (1u32 << 24) as f32),
            );
            let mut out = [0f32; 8];
            _mm256_storeu_ps(out.as_mut_ptr(), f);
            out
        }
    }

    /// [`super::points8`] for `bits <= 8` and every index below `count`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn points8(h: u64, idx: [u32; 8], count: u32, bits: u32) -> [Vec2; 8] {
        // SAFETY: only reached on CPUs with AVX2 (see `points8`).
        unsafe {
            let index = _mm256_loadu_si256(idx.as_ptr() as *const __m256i);
            let mut i = feistel8(index, bits, h);
            // Cycle-walk the lanes outside the count (as the scalar shuffle; indices < 256 and
            // counts <= 256, so signed comparison is exact).
            let last = _mm256_set1_epi32(count as i32 - 1);
            loop {
                let out = _mm256_cmpgt_epi32(i, last);
                if _mm256_movemask_ps(_mm256_castsi256_ps(out)) == 0 {
                    break;
                }
                i = _mm256_blendv_epi8(i, feistel8(i, bits, h), out);
            }
            let (sx, sy) = seeds(h);
            let x = unit8(reverse8(laine_karras8(i, sx)));
            let y = unit8(reverse8(laine_karras8(second_reversed8(i), sy)));
            std::array::from_fn(|k| Vec2::new(x[k], y[k]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every lane is the scalar point, bit for bit, for every count up to 256 (powers of
    /// two and cycle-walked ones), many draw hashes, and blocks of indices at every offset.
    #[test]
    fn lanes_are_the_scalar_points() {
        let mut h = 0x1234_5678_9abc_def0u64;
        for count in 1..=256u32 {
            let bits = 32 - (count - 1).leading_zeros();
            for _ in 0..4 {
                h = super::super::mix64(h);
                for first in (0..count).step_by(8) {
                    let idx: [u32; 8] = std::array::from_fn(|k| (first + k as u32).min(count - 1));
                    let got = points8(h, idx, count, bits);
                    for (k, &i) in idx.iter().enumerate() {
                        let want = scalar_point(h, i, count, bits);
                        assert_eq!(got[k].to_array().map(f32::to_bits), want.to_array().map(f32::to_bits));
                    }
                }
            }
        }
    }
}
