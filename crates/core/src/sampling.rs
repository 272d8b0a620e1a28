//! Random numbers and the warps that turn them into samples.
//!
//! Numbers come from a counter-based hash of (seed, pixel, sample index, dimension), not from
//! a stream that threads share or split: the value a pixel sees never depends on which thread
//! rendered it or in what order, so images are identical at any thread count.

use glam::{Vec2, Vec3A};
use std::f32::consts::{FRAC_PI_4, TAU};

mod sobol8;
mod solid_angle;

pub use solid_angle::{SphericalRect, SphericalTri, sphere_cone, sphere_cone_pdf};

/// A strong 64-bit mix (the SplitMix64 finaliser).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// How the numbers of a pixel's samples are spread.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamplerKind {
    /// Independent uniform numbers in every dimension.
    #[default]
    Independent,
    /// Each pair of dimensions is stratified over the pixel's n samples (a sqrt(n) x sqrt(n)
    /// grid, or n strata along the first axis with Latin-hypercube pairing when n is not a
    /// square), with the strata shuffled independently per dimension pair (padding).
    Stratified,
    /// The Halton sequence (a prime base per dimension, the first 32 primes), Owen-scrambled
    /// per pixel and dimension (each digit permuted by a key of the digits before it): a
    /// base smaller than the sample count spreads its points like a Latin hypercube, and a
    /// larger one no worse than independent numbers.
    /// Dimensions past the 32nd reuse the bases with the samples shuffled (padding).
    Halton,
    /// Padded Sobol: every 1D or 2D draw takes the first one or two dimensions of the
    /// Sobol sequence (a (0, 2)-sequence: its first 2^m points are a net), Owen-scrambled
    /// with its own seeds per pixel and draw (Burley 2020, "Practical Hash-based Owen
    /// Scrambling"), the pixel's samples shuffled per draw so draws do not correlate (as
    /// pbrt-v4's padded Sobol sampler). Unlike Halton's large bases, no draw is poorly spread
    /// at small counts. Best with a power-of-two sample count. Only a sample's first
    /// [`SOBOL_DRAWS`] draws (the camera's and the first bounces') take Sobol points.
    Sobol,
}

const PRIMES: [u32; 32] = [
    2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97, 101, 103,
    107, 109, 113, 127, 131,
];

/// The random numbers of one camera sample: pixel `pixel` (a linear index), sample `index`
/// of `count`. Each call to `next_*` uses the next dimension.
#[derive(Clone, Debug)]
pub struct Sampler {
    /// This sample's key: independent numbers (every kind's integers and jitters).
    key: u64,
    /// The pixel's key, shared by its samples: the structured kinds' shuffles, scrambles and
    /// rotations (0 for independent samplers, which have none).
    pixel_key: u64,
    dim: u64,
    kind: SamplerKind,
    index: u32,
    count: u32,
    /// Bits of the indices below `count` (its base-2 logarithm, rounded up).
    bits: u32,
    /// Sobol samplers made by [`Sampler::sobol_batch`]: the points of the first
    /// `SOBOL_DRAWS` draws, made eight samples at a time (other samplers make each draw's
    /// point when it is drawn).
    points: Option<[Vec2; SOBOL_DRAWS as usize]>,
}

impl Sampler {
    /// An independent sampler (every dimension its own hash).
    #[inline]
    pub fn new(seed: u64, pixel: u64, index: u64) -> Self {
        PixelStream::new(seed, pixel).sampler(index)
    }

    /// Sample `index` of `count` of a pixel, spread by `kind`.
    pub fn with_kind(kind: SamplerKind, seed: u64, pixel: u64, index: u32, count: u32) -> Self {
        let mut s = Sampler::new(seed, pixel, index as u64);
        s.kind = kind;
        s.index = index;
        s.count = count.max(1);
        s.bits = 32 - (s.count - 1).leading_zeros();
        if kind != SamplerKind::Independent {
            s.pixel_key = mix64(mix64(seed ^ 0x5bd1_e995).wrapping_add(pixel));
        }
        s
    }

    /// This sampler with the kind, count and pixel key of `proto` (a sampler of the same
    /// pixel), its own sample key kept.
    #[inline]
    fn with_pixel_of(self, proto: &Sampler) -> Sampler {
        Sampler { key: self.key, ..proto.clone() }
    }

    /// A hash of this sample's key, dimension `dim` and `salt`.
    #[inline]
    fn hash(&self, dim: u64, salt: u64) -> u64 {
        keyed(self.key, dim, salt)
    }

    /// A hash of the pixel's key (the same for all its samples), `dim` and `salt`.
    #[inline]
    fn pixel_hash(&self, dim: u64, salt: u64) -> u64 {
        keyed(self.pixel_key, dim, salt)
    }

    /// The samplers of a pixel's samples `indices` of `count`, in order, each with its index:
    /// the numbers [`Sampler::with_kind`] gives, but Sobol samplers come eight at a time with
    /// their Sobol points made together (see `sobol8`).
    pub fn pixel_samples(
        kind: SamplerKind,
        seed: u64,
        pixel: u64,
        indices: std::ops::Range<u32>,
        count: u32,
    ) -> PixelSamples {
        // The pixel's keys once (what `with_kind` makes for each sample); each sample's own.
        let proto = Sampler::with_kind(kind, seed, pixel, indices.start, count);
        PixelSamples {
            seed,
            pixel,
            start: indices.start,
            next: indices.start,
            end: indices.end,
            stream: PixelStream::new(seed, pixel),
            batch: std::array::from_fn(|_| proto.clone()),
            proto,
        }
    }

    /// Samplers for Sobol samples `first..first + n` of `count` of a pixel (`1 <= n <= 8`;
    /// the rest of the array repeats the last).
    fn sobol_batch(seed: u64, pixel: u64, first: u32, n: u32, count: u32) -> [Sampler; 8] {
        let n = n.clamp(1, 8);
        let idx: [u32; 8] = std::array::from_fn(|k| first + (k as u32).min(n - 1));
        // The pixel's keys once; each sample's own key as `new` makes it.
        let base = Sampler::with_kind(SamplerKind::Sobol, seed, pixel, first, count);
        let pixel_base = pixel_base(seed, pixel);
        let mut out =
            idx.map(|i| Sampler { key: sample_key(pixel_base, i as u64), index: i, ..base.clone() });
        let (count, bits) = (base.count, base.bits);
        let mut points = [[Vec2::ZERO; SOBOL_DRAWS as usize]; 8];
        for d in 0..SOBOL_DRAWS {
            let p = sobol8::points8(out[0].pixel_hash(d + 1, 9), idx, count, bits);
            for k in 0..8 {
                points[k][d as usize] = p[k];
            }
        }
        for (s, p) in out.iter_mut().zip(points) {
            s.points = Some(p);
        }
        out
    }

    /// The next Sobol draw's point (for the first `SOBOL_DRAWS` draws).
    #[inline]
    fn next_point(&mut self) -> Vec2 {
        self.dim += 1;
        if let Some(p) = &self.points {
            return p[(self.dim - 1) as usize];
        }
        sobol8::scalar_point(self.pixel_hash(self.dim, 9), self.index, self.count, self.bits)
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        // Integers are never stratified: the sample's own key, whatever the kind.
        self.dim += 1;
        self.hash(self.dim, 0)
    }

    /// Uniform in [0, 1).
    #[inline(always)]
    pub fn next_f32(&mut self) -> f32 {
        // Independent numbers (the path tracer's default) inline: one hash; the structured
        // kinds' larger code stays out of line.
        if self.kind == SamplerKind::Independent {
            return to_unit(self.next_u64());
        }
        self.next_f32_structured()
    }

    /// [`Sampler::next_f32`] for every kind (the structured ones reach it).
    #[inline(never)]
    fn next_f32_structured(&mut self) -> f32 {
        match self.kind {
            SamplerKind::Independent => to_unit(self.next_u64()),
            SamplerKind::Stratified => {
                self.dim += 1;
                let d = self.dim;
                let stratum = permute(self.index, self.count, self.pixel_hash(d, 1) as u32);
                // (Jitters keyed by pixel and index, not by the sample's key: the radiosity
                // shadow pass's tests pin element layouts that come from these streams.)
                let jitter = to_unit(self.pixel_hash(d, mix64(self.index as u64 + 7)));
                ((stratum as f32 + jitter) / self.count as f32).min(ONE_MINUS_EPS)
            }
            SamplerKind::Sobol => {
                if self.dim >= SOBOL_DRAWS {
                    return to_unit(self.next_u64());
                }
                self.next_point().x
            }
            SamplerKind::Halton => {
                self.dim += 1;
                let d = self.dim;
                let k = (d - 1) as usize;
                // Past the table the bases repeat; a shuffled index (padding) keeps a
                // repeated base from tying its dimension to the first one's.
                let index = if k < PRIMES.len() {
                    self.index
                } else {
                    shuffled(self.pixel_hash(d, 9), self.index, self.count, self.bits)
                };
                owen_radical_inverse(PRIMES[k % PRIMES.len()], index, self.count, self.pixel_hash(d, 2))
            }
        }
    }

    #[inline(always)]
    pub fn next_2d(&mut self) -> Vec2 {
        if self.kind == SamplerKind::Independent {
            // (Two dimensions, each its own hash: what two `next_f32` calls give.)
            let (a, b) = (self.hash(self.dim + 1, 0), self.hash(self.dim + 2, 0));
            self.dim += 2;
            return Vec2::new(to_unit(a), to_unit(b));
        }
        if self.kind == SamplerKind::Sobol && self.dim < SOBOL_DRAWS {
            return self.next_point();
        }
        self.next_2d_structured()
    }

    /// [`Sampler::next_2d`] for the structured kinds (out of line).
    #[inline(never)]
    fn next_2d_structured(&mut self) -> Vec2 {
        if self.kind == SamplerKind::Stratified {
            // A jittered grid when the count is a square; otherwise Latin-hypercube pairs.
            let side = (self.count as f32).sqrt() as u32;
            self.dim += 1;
            let d = self.dim;
            let j = Vec2::new(
                to_unit(self.pixel_hash(d, 3 + self.index as u64 * 2)),
                to_unit(self.pixel_hash(d, 4 + self.index as u64 * 2)),
            );
            if side * side == self.count {
                let cell = permute(self.index, self.count, self.pixel_hash(d, 5) as u32);
                let (cx, cy) = (cell % side, cell / side);
                return ((Vec2::new(cx as f32, cy as f32) + j) / side as f32).min(Vec2::splat(ONE_MINUS_EPS));
            }
            let sx = permute(self.index, self.count, self.pixel_hash(d, 6) as u32);
            let sy = permute(self.index, self.count, self.pixel_hash(d, 7) as u32);
            return ((Vec2::new(sx as f32, sy as f32) + j) / self.count as f32)
                .min(Vec2::splat(ONE_MINUS_EPS));
        }
        if self.kind == SamplerKind::Sobol && self.dim < SOBOL_DRAWS {
            return self.next_point();
        }
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// The samplers of a pixel's samples, in order, each with its index (what
/// [`Sampler::pixel_samples`] returns): made one at a time, but Sobol ones eight at a time
/// from the first index on.
#[derive(Clone, Debug)]
pub struct PixelSamples {
    seed: u64,
    pixel: u64,
    start: u32,
    next: u32,
    end: u32,
    stream: PixelStream,
    /// The pixel's sampler (kind, count and pixel key) that each sample's key goes into.
    proto: Sampler,
    /// Sobol samplers: the batch of eight that holds `next - 1`.
    batch: [Sampler; 8],
}

impl Iterator for PixelSamples {
    type Item = (u32, Sampler);

    #[inline]
    fn next(&mut self) -> Option<(u32, Sampler)> {
        if self.next >= self.end {
            return None;
        }
        let i = self.next;
        self.next += 1;
        if self.proto.kind != SamplerKind::Sobol {
            return Some((
                i,
                Sampler { index: i, ..self.stream.sampler(i as u64).with_pixel_of(&self.proto) },
            ));
        }
        let k = ((i - self.start) % 8) as usize;
        if k == 0 {
            let n = (self.end - i).min(8);
            self.batch = Sampler::sobol_batch(self.seed, self.pixel, i, n, self.proto.count);
        }
        Some((i, self.batch[k].clone()))
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.end.saturating_sub(self.next) as usize;
        (n, Some(n))
    }
}

impl ExactSizeIterator for PixelSamples {}

/// The independent samplers of one pixel, `Sampler::new(seed, pixel, index)` for each index,
/// with the pixel's part of their keys hashed once (two of a sampler's three hashes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelStream(u64);

impl PixelStream {
    #[inline]
    pub fn new(seed: u64, pixel: u64) -> Self {
        PixelStream(pixel_base(seed, pixel))
    }

    /// Sample `index`'s sampler.
    #[inline]
    pub fn sampler(&self, index: u64) -> Sampler {
        Sampler {
            key: sample_key(self.0, index),
            pixel_key: 0,
            dim: 0,
            kind: SamplerKind::Independent,
            index: index as u32,
            count: 1,
            bits: 0,
            points: None,
        }
    }
}

/// The hash of seed and pixel that each sample's key mixes its index into.
#[inline]
fn pixel_base(seed: u64, pixel: u64) -> u64 {
    mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(pixel))
}

#[inline]
fn sample_key(pixel_base: u64, index: u64) -> u64 {
    mix64(pixel_base.wrapping_add(index))
}

#[inline]
fn keyed(key: u64, dim: u64, salt: u64) -> u64 {
    mix64(key.wrapping_add(dim.wrapping_mul(0x9e37_79b9_7f4a_7c15)) ^ salt)
}

/// Draws of a sample that take Sobol points: the camera's and the first bounces' (each
/// bounce draws a point on a light, a light pick when there are several, and the BSDF's
/// direction; with one light, eight draws cover three and a half bounces). Later draws are
/// independent. On the Cornell box (`prism bench path --sampler sobol`), Sobol points in the
/// first 7 draws gave the error of Sobol points in all of them to 1% at 32 and 64 samples
/// (in the first 3 only: most of the gain lost), and the render ran 9-18% faster (measured
/// when each bounce drew a light pick too).
pub const SOBOL_DRAWS: u64 = 8;

/// The first dimension of the Sobol sequence (the radical inverse of `i`), Owen-scrambled by
/// `seed`, as 32 fraction bits: [`nested_uniform_scramble`] of the reversed bits, whose two
/// reversals of `i` cancel.
#[inline]
pub fn sobol_first(i: u32, seed: u32) -> u32 {
    laine_karras(i, seed).reverse_bits()
}

/// The second dimension of the Sobol sequence at index `i`, as 32 fraction bits: its
/// generator matrix is Pascal's triangle mod 2 (direction numbers v_k = v_(k-1) ^ v_(k-1) >> 1).
#[inline]
pub fn sobol_second(i: u32) -> u32 {
    sobol_second_reversed(i).reverse_bits()
}

/// [`sobol_second`] with its bits reversed (the order [`laine_karras`] scrambles in), from
/// tables of the direction numbers' xors for each 4-bit digit of the index: two lookups for
/// the first 256 samples, where a loop over the index bits took one step per bit.
#[inline]
fn sobol_second_reversed(i: u32) -> u32 {
    let t = &SOBOL_SECOND_NIBBLES;
    let mut x = t[0][(i & 15) as usize] ^ t[1][(i >> 4 & 15) as usize];
    let (mut rest, mut n) = (i >> 8, 2);
    while rest != 0 {
        x ^= t[n][(rest & 15) as usize];
        rest >>= 4;
        n += 1;
    }
    x
}

/// The direction numbers v_k of [`sobol_second`], bit-reversed.
const SOBOL_SECOND_DIRS: [u32; 32] = {
    let mut dirs = [0u32; 32];
    let mut v = 1u32 << 31;
    let mut k = 0;
    while k < 32 {
        dirs[k] = v.reverse_bits();
        v ^= v >> 1;
        k += 1;
    }
    dirs
};

/// `SOBOL_SECOND_NIBBLES[n][d]`: the xor of [`SOBOL_SECOND_DIRS`]`[4n + b]` over the set bits
/// b of digit `d`.
const SOBOL_SECOND_NIBBLES: [[u32; 16]; 8] = {
    let dirs = SOBOL_SECOND_DIRS;
    let mut t = [[0u32; 16]; 8];
    let mut n = 0;
    while n < 8 {
        let mut d = 0;
        while d < 16 {
            let mut b = 0;
            while b < 4 {
                if d >> b & 1 == 1 {
                    t[n][d] ^= dirs[4 * n + b];
                }
                b += 1;
            }
            d += 1;
        }
        n += 1;
    }
    t
};

/// An Owen scramble of the 32 fraction bits `x` (each digit flipped by a hash of the digits
/// above it): [`laine_karras`] on the reversed bits (Burley 2020).
#[inline]
pub fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// Laine and Karras's hash, in which each bit of the result depends only on the bits of
/// `v` at and below it (additions, and xors with products by even constants).
#[inline]
fn laine_karras(mut v: u32, seed: u32) -> u32 {
    v = v.wrapping_add(seed);
    for c in LAINE_KARRAS {
        v ^= v.wrapping_mul(c);
    }
    v
}

/// The even multipliers of [`laine_karras`].
const LAINE_KARRAS: [u32; 4] = [0x6c50_b47c, 0xb82f_1e52, 0xc7af_e638, 0x8d22_f6e6];

/// 32 fraction bits as a float in [0, 1) (the top 24: rounding could reach 1).
#[inline]
fn bits_to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

#[inline]
fn to_unit(x: u64) -> f32 {
    (x >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Sample `index`'s place in a pseudo-random permutation of a pixel's `count` samples
/// (`bits`: its base-2 logarithm rounded up) seeded by the draw's hash `h`: the padding of
/// the Sobol draws (as pbrt-v4's padded Sobol sampler) and of Halton's repeated bases. Not
/// an Owen scramble of the index: that moves the samples whose indices differ in their last
/// digit together in every draw, and correlates draws (products of two draws got 2-3x the variance of independent ones).
/// Kensler's [`permute`] keeps some of that in its low bits at small counts (1.7x at
/// 16 samples); a keyed Feistel network on the index bits does not, at any count. Other
/// counts than powers of two walk the cycle of the next power of two's permutation back
/// into range: fewer than two steps on average, and no correlation between draws (Kensler's
/// `permute` gave 1.2x the variance of independent draws at 12 samples). Past the count (no
/// caller does this): a hash of the index.
#[inline(always)]
fn shuffled(h: u64, index: u32, count: u32, bits: u32) -> u32 {
    if index >= count {
        return index ^ (mix64(h) as u32);
    }
    let mut i = feistel_permute(index, bits, h);
    while i >= count {
        i = feistel_permute(i, bits, h);
    }
    i
}

/// The radical inverse of `i` in base `b`, Owen-scrambled by `seed`: each digit goes through
/// a permutation of `0..b` keyed by `seed` and the digits before it (nested, so the points
/// `0..count` stay stratified in every elementary interval, where one rotation of them all
/// leaves a base larger than `count` covering one contiguous arc). The permutations are
/// random affine maps `d -> (a d + c) mod b` (`b` is prime, so any `a > 0` is a bijection):
/// in base 2 and 3 these are all the permutations there are. Past the digits that tell
/// `0..count` apart, every point's prefix is its own, so its remaining scrambled digits are
/// independent uniform ones: they are drawn at once, as one jitter.
#[inline]
pub fn owen_radical_inverse(b: u32, mut i: u32, count: u32, seed: u64) -> f32 {
    debug_assert!((2..=65536).contains(&b), "base {b}: a * digit + c must fit in 32 bits");
    let inv = 1.0 / b as f64;
    let (mut r, mut f) = (0.0f64, inv);
    let mut h = seed;
    let (mut span, end) = (1u64, count.max(i.saturating_add(1)) as u64);
    while span < end {
        let digit = i % b;
        i /= b;
        span *= b as u64;
        let a = 1 + ((h as u32 as u64 * (b as u64 - 1)) >> 32) as u32;
        let c = (((h >> 32) * b as u64) >> 32) as u32;
        r += ((digit * a + c) % b) as f64 * f;
        f *= inv;
        h = mix64(h ^ (digit as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    }
    r += (mix64(h) >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * f;
    (r as f32).min(ONE_MINUS_EPS)
}

/// A pseudo-random permutation of `0..2^m` keyed by `key`: a Feistel network on the index
/// bits, split into a high and a low part (unequal when `m` is odd, so no cycle walking),
/// each round xoring one part with a function of the other (a bijection whatever the
/// function). Up to `m = 8` (256 samples) each round's function is a random table, its
/// entries packed in a 64-bit key of its own: a shift and a mask, where a hash that
/// avalanches costs two multiplies per round. Six such rounds: with four, the low bits of
/// two draws' permutations of 32 samples still correlated (1.2x the variance of
/// independent draws, see the net test). Larger counts hash (see [`avalanche32`]), four
/// rounds.
#[inline]
pub fn feistel_permute(i: u32, m: u32, key: u64) -> u32 {
    let (a, b) = (m / 2, m - m / 2);
    let (mask_a, mask_b) = ((1u32 << a) - 1, (1u32 << b) - 1);
    let (mut l, mut r) = ((i >> b) & mask_a, i & mask_b);
    if m <= 8 {
        // A table of 2^b entries of a bits (or 2^a of b) fits in 64 bits when a, b <= 4.
        let k = round_keys(key);
        for j in 0..3 {
            l ^= (k[2 * j] >> (r * a)) as u32 & mask_a;
            r ^= (k[2 * j + 1] >> (l * b)) as u32 & mask_b;
        }
        return (l << b) | r;
    }
    let seed = key as u32 ^ (key >> 32) as u32;
    for round in 0..4 {
        if round % 2 == 0 {
            l ^= avalanche32(((r << 8) | round) ^ seed) & mask_a;
        } else {
            r ^= avalanche32(((l << 8) | round) ^ seed) & mask_b;
        }
    }
    (l << b) | r
}

/// The six round tables of [`feistel_permute`] for counts up to 256: one fold of `key`,
/// then a multiply and a fold each (no chain).
#[inline(always)]
fn round_keys(key: u64) -> [u64; 6] {
    let folded = key ^ (key >> 32);
    ROUND_KEYS.map(|m| {
        let x = folded.wrapping_mul(m);
        x ^ (x >> 32)
    })
}

/// Odd multipliers that make [`feistel_permute`]'s round keys from one folded key (each
/// round's product folded once more, so its low bits depend on all of the key's).
const ROUND_KEYS: [u64; 6] = [
    0xd6e8_feb8_6659_fd93,
    0x9e37_79b9_7f4a_7c15,
    0xbf58_476d_1ce4_e5b9,
    0x94d0_49bb_1331_11eb,
    0xff51_afd7_ed55_8ccd,
    0xc4ce_b9fe_1a85_ec53,
];

/// A 32-bit hash in which every input bit affects every output bit (two multiply-xorshift
/// rounds).
#[inline]
fn avalanche32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// A pseudo-random permutation of `0..n` (Kensler 2013, "Correlated Multi-Jittered
/// Sampling"): an invertible hash on the next power of two, cycle-walked back into range.
#[inline]
pub fn permute(i: u32, n: u32, p: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let mut i = i;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(p)) % n;
        }
    }
}

/// Shirley and Chiu's concentric map of the unit square onto the unit disc: area-preserving
/// and low distortion, so stratified squares stay stratified on the lens.
#[inline]
pub fn concentric_disc(u: Vec2) -> Vec2 {
    let o = u * 2.0 - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    // The angle is pi/4 times a ratio in [-1, 1] (or pi/2 minus that), so a short series
    // for |x| <= pi/4 replaces the library's general sin and cos (a hot path: every
    // diffuse bounce samples here).
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.y / o.x));
        Vec2::new(c, s) * o.x
    } else {
        let (s, c) = sin_cos_quarter(FRAC_PI_4 * (o.x / o.y));
        Vec2::new(s, c) * o.y
    }
}

/// `(sin x, cos x)` for `|x| <= pi/4`, by Taylor series to x^7 and x^8: the first omitted
/// terms are below 3.2e-7 and 2.5e-8 there.
#[inline]
fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0))));
    let c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0))));
    (s, c)
}

/// Uniform point in a regular polygon with `n` vertices inscribed in the unit circle, the first
/// at angle `rotation`: pick one of the n triangles fanned from the centre, then a uniform
/// point in it.
#[inline]
pub fn regular_polygon(n: u32, rotation: f32, u: Vec2) -> Vec2 {
    let n = n.max(3);
    let k = ((u.x * n as f32) as u32).min(n - 1);
    let ux = u.x * n as f32 - k as f32;
    let a0 = rotation + TAU * k as f32 / n as f32;
    let a1 = a0 + TAU / n as f32;
    let b = uniform_triangle(Vec2::new(ux, u.y));
    Vec2::from_angle(a0) * b.x + Vec2::from_angle(a1) * b.y
}

/// Barycentrics (b1, b2) of a uniform point on a triangle (b0 = 1 - b1 - b2).
#[inline]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let s = u.x.sqrt();
    Vec2::new(1.0 - s, u.y * s)
}

/// Cosine-weighted direction on the hemisphere around +z; pdf = cos(theta) / pi.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disc(u);
    Vec3A::new(d.x, d.y, (1.0 - d.length_squared()).max(0.0).sqrt())
}

/// Uniform direction on the unit sphere; pdf = 1 / (4 pi).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3A {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_sin_cos_matches_the_library() {
        for i in -1000..=1000 {
            let x = FRAC_PI_4 * i as f32 / 1000.0;
            let (s, c) = sin_cos_quarter(x);
            assert!((s - x.sin()).abs() < 4e-7 && (c - x.cos()).abs() < 2e-7, "{x}: {s} {c}");
        }
        // The disc map still lands on the circle of radius max(|o.x|, |o.y|).
        for u in [Vec2::new(0.9, 0.3), Vec2::new(0.2, 0.95), Vec2::new(0.0, 0.5), Vec2::new(1.0, 1.0)] {
            let o = u * 2.0 - Vec2::ONE;
            let d = concentric_disc(u);
            assert!((d.length() - o.x.abs().max(o.y.abs())).abs() < 1e-6, "{u}: {d}");
        }
    }

    /// `pixel_samples` gives every index of its range once, in order, with the numbers of a
    /// `with_kind` sampler for it, in every kind of draw: for every kind, at counts that are
    /// powers of two, that are not, and that are past the Sobol lanes' 256 (the scalar
    /// fallback), in full and partial batches, from offsets that are not multiples of 8.
    #[test]
    fn pixel_samples_are_single_samplers() {
        use SamplerKind::*;
        for kind in [Independent, Stratified, Sobol, Halton] {
            for count in [1u32, 12, 40, 64, 300] {
                for range in [0..count.min(80), count.min(3)..count.min(45)] {
                    let got: Vec<(u32, Sampler)> =
                        Sampler::pixel_samples(kind, 7, 1234, range.clone(), count).collect();
                    assert_eq!(
                        got.iter().map(|g| g.0).collect::<Vec<_>>(),
                        range.clone().collect::<Vec<_>>()
                    );
                    for (i, mut b) in got {
                        let mut s = Sampler::with_kind(kind, 7, 1234, i, count);
                        for d in 0..12 {
                            if d % 3 == 1 {
                                assert_eq!(
                                    b.next_f32().to_bits(),
                                    s.next_f32().to_bits(),
                                    "{kind:?} {count} {i}"
                                );
                            } else {
                                assert_eq!(b.next_2d(), s.next_2d(), "{kind:?} {count} {i} draw {d}");
                            }
                        }
                        assert_eq!(b.next_u64(), s.next_u64());
                    }
                }
            }
        }
    }

    #[test]
    fn sampler_is_deterministic_and_uniform() {
        let mut a = Sampler::new(7, 100, 3);
        let mut b = Sampler::new(7, 100, 3);
        let xs: Vec<f32> = (0..1000).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..1000).map(|_| b.next_f32()).collect();
        assert_eq!(xs, ys);
        assert_ne!(Sampler::new(7, 101, 3).next_f32(), Sampler::new(7, 100, 3).next_f32());
        // Mean and a coarse histogram of many keys' first numbers.
        let mut hist = [0u32; 10];
        let n = 100_000;
        let mut sum = 0.0f64;
        for p in 0..n {
            let x = Sampler::new(1, p, 0).next_f32();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
            hist[(x * 10.0) as usize] += 1;
        }
        assert!((sum / n as f64 - 0.5).abs() < 0.005);
        for h in hist {
            assert!((h as f64 - n as f64 / 10.0).abs() < 0.03 * n as f64 / 10.0 * 3.0);
        }
    }

    /// A pixel's Sobol samples are stratified in the last of their first [`SOBOL_DRAWS`]
    /// draws and independent after it: 64 independent numbers fall one in each of 64
    /// intervals with a probability of 1e-27, so a stratified draw past the limit fails.
    #[test]
    fn sobol_draws_past_the_first_are_independent() {
        let n = 64u32;
        let (mut sum, mut count) = (0.0f64, 0u32);
        for pixel in 0..50u64 {
            let (mut last, mut past, mut past_2d) = (vec![0u32; 64], vec![0u32; 64], vec![0u32; 64]);
            for i in 0..n {
                let mut s = Sampler::with_kind(SamplerKind::Sobol, 4, pixel, i, n);
                for _ in 1..SOBOL_DRAWS {
                    s.next_f32();
                }
                let (l, a, b) = (s.next_f32(), s.next_f32(), s.next_2d());
                for (bins, x) in [(&mut last, l), (&mut past, a), (&mut past_2d, b.x)] {
                    bins[(x * 64.0) as usize] += 1;
                }
                sum += (a + b.x + b.y) as f64;
                count += 3;
            }
            assert!(last.iter().all(|&h| h == 1), "pixel {pixel}: draw {SOBOL_DRAWS} not stratified");
            assert!(past.iter().any(|&h| h != 1) && past_2d.iter().any(|&h| h != 1), "pixel {pixel}");
        }
        assert!((sum / count as f64 - 0.5).abs() < 0.01, "mean {}", sum / count as f64);
    }

    #[test]
    fn feistel_permutations_are_bijections() {
        for m in 0..=10u32 {
            for seed in [0u64, 1, 77, 0xdead_beef, u64::MAX] {
                let n = 1u32 << m;
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let j = feistel_permute(i, m, seed) as usize;
                    assert!(!seen[j], "m {m} seed {seed}: {j} twice");
                    seen[j] = true;
                }
            }
        }
    }

    #[test]
    fn permutations_are_bijections() {
        for n in [1u32, 2, 3, 7, 16, 100, 1000] {
            for p in [0u32, 1, 12345, 0xdead_beef] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let j = permute(i, n, p) as usize;
                    assert!(!seen[j], "n {n} p {p}: {j} twice");
                    seen[j] = true;
                }
            }
        }
    }

    /// Integrating a smooth 2D function: stratified and Halton beat independent sampling at
    /// the same count, as they should.
    #[test]
    fn structured_samplers_integrate_with_less_error() {
        let f = |u: Vec2| (u.x * 3.0).sin() * (u.y * 2.0).cos() + u.x * u.y;
        // Exact integral over the unit square.
        let exact = (1.0 - 3f64.cos()) / 3.0 * (2f64.sin() / 2.0) + 0.25;
        let n = 64u32;
        let rms = |kind: SamplerKind| {
            let mut se = 0.0f64;
            for pixel in 0..400u64 {
                let mut est = 0.0f64;
                for i in 0..n {
                    let mut s = Sampler::with_kind(kind, 9, pixel, i, n);
                    let u = s.next_2d();
                    assert!(u.x >= 0.0 && u.x < 1.0 && u.y >= 0.0 && u.y < 1.0);
                    est += f(u) as f64 / n as f64;
                }
                se += (est - exact) * (est - exact);
            }
            (se / 400.0).sqrt()
        };
        let (ind, strat, halton) =
            (rms(SamplerKind::Independent), rms(SamplerKind::Stratified), rms(SamplerKind::Halton));
        let sobol = rms(SamplerKind::Sobol);
        assert!(
            strat < 0.5 * ind && halton < 0.5 * ind && sobol < 0.25 * ind,
            "independent {ind}, stratified {strat}, halton {halton}, sobol {sobol}"
        );
    }

    /// Owen-scrambled radical inverses keep the strata of the unscrambled points: at every
    /// level k, each interval of width b^-k holds floor or ceil of n / b^k of a pixel's n
    /// points (at most one once b^k > n), whatever the seed.
    #[test]
    fn owen_halton_points_stay_stratified() {
        for (b, n) in [(2u32, 16u32), (3, 27), (3, 20), (5, 16), (31, 16), (131, 64), (7, 100)] {
            for seed in 0..20u64 {
                let xs: Vec<f32> = (0..n).map(|i| owen_radical_inverse(b, i, n, mix64(seed))).collect();
                assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
                let mut width = 1u64;
                for _level in 0..4 {
                    width *= b as u64;
                    if width > 1 << 20 {
                        break;
                    }
                    let mut counts = vec![0u32; width as usize];
                    for &x in &xs {
                        counts[((x as f64 * width as f64) as usize).min(width as usize - 1)] += 1;
                    }
                    let (lo, hi) = (n as u64 / width, (n as u64).div_ceil(width));
                    assert!(
                        counts.iter().all(|&c| c as u64 >= lo && c as u64 <= hi),
                        "base {b}, {n} points, seed {seed}, {width} strata: {counts:?}"
                    );
                }
            }
        }
    }

    /// The scrambling is nested: a digit's permutation depends on the digits before it. In
    /// base 3, points that share their second digit but not their first get second digits
    /// scrambled by different permutations for some seeds (one permutation per level, as in
    /// random digit scrambling, would map them alike for every seed).
    #[test]
    fn owen_halton_permutations_depend_on_the_prefix() {
        let second = |i: u32, seed: u64| ((owen_radical_inverse(3, i, 9, seed) * 9.0) as u32) % 3;
        let nested = (0..50u64).filter(|&seed| {
            (0..3).any(|d2| {
                let first = second(3 * d2, mix64(seed));
                (1..3).any(|d1| second(d1 + 3 * d2, mix64(seed)) != first)
            })
        });
        assert!(nested.count() > 10, "the second digit's permutation ignores the first digit");
    }

    /// Halton in large bases: at 64 samples, the 9th to 16th primes (23 to 53, each smaller
    /// than the count) beat independent numbers by far, and so do the dimensions past the
    /// table, whose bases repeat; at 16 samples, the 25th to 32nd (97 to 131) do no worse
    /// than independent numbers. (The former Cranley-Patterson rotation of the unscrambled
    /// points left a base larger than the count covering one contiguous arc: 3.3x the
    /// independent error at 16 samples, and about equal to it at 64.)
    #[test]
    fn halton_large_bases_do_not_lose_to_independent() {
        let rms = |kind: SamplerKind, n: u32, dims: std::ops::Range<usize>| {
            let mut se = 0.0f64;
            for pixel in 0..400u64 {
                let mut est = 0.0f64;
                for i in 0..n {
                    let mut s = Sampler::with_kind(kind, 3, pixel, i, n);
                    let x: Vec<f32> = (0..dims.end).map(|_| s.next_f32()).collect();
                    // Smooth in each dimension, and across a dimension and its repeat.
                    let v: f64 = dims.clone().map(|d| x[d] as f64 * (1.0 + x[d % 32] as f64)).sum();
                    est += v / n as f64;
                }
                let exact = dims.clone().map(|d| if d < 32 { 0.5 + 1.0 / 3.0 } else { 0.75 }).sum::<f64>();
                se += (est - exact) * (est - exact);
            }
            (se / 400.0).sqrt()
        };
        for (n, dims, bound) in [(64, 8..16, 0.5), (64, 32..40, 0.5), (16, 24..32, 1.05)] {
            let ind = rms(SamplerKind::Independent, n, dims.clone());
            let halton = rms(SamplerKind::Halton, n, dims.clone());
            eprintln!("{n} samples, dimensions {dims:?}: independent {ind:.4}, halton {halton:.4}");
            assert!(
                halton < bound * ind,
                "{n} samples, dimensions {dims:?}: independent {ind}, halton {halton}"
            );
        }
    }

    /// The Sobol draws of a pixel's 2^m samples form a (0, m, 2)-net: every
    /// elementary interval of area 2^-m (any aspect) holds exactly one point, in every draw,
    /// whatever the scrambling; and a pixel's second draw differs from its first.
    #[test]
    fn sobol_prefixes_are_nets() {
        for m in [2u32, 4, 5, 6] {
            let n = 1u32 << m;
            for pixel in 0..20u64 {
                let points: Vec<[Vec2; 3]> = (0..n)
                    .map(|i| {
                        let mut s = Sampler::with_kind(SamplerKind::Sobol, 5, pixel, i, n);
                        [s.next_2d(), s.next_2d(), Vec2::new(s.next_f32(), 0.5)]
                    })
                    .collect();
                for draw in 0..2 {
                    for kx in 0..=m {
                        let (cx, cy) = (1u32 << kx, 1u32 << (m - kx));
                        let mut hit = vec![0u32; n as usize];
                        for p in &points {
                            let u = p[draw];
                            hit[((u.y * cy as f32) as u32 * cx + (u.x * cx as f32) as u32) as usize] += 1;
                        }
                        assert!(hit.iter().all(|&h| h == 1), "m {m} pixel {pixel} draw {draw} {cx}x{cy}");
                    }
                }
                // A 1D draw is stratified into n intervals.
                let mut hit = vec![0u32; n as usize];
                for p in &points {
                    hit[(p[2].x * n as f32) as usize] += 1;
                }
                assert!(hit.iter().all(|&h| h == 1), "m {m} pixel {pixel} 1D");
                assert_ne!(points[0][0], points[0][1]);
            }
        }
        // Draws do not correlate: the product of two draws' signs about 1/2 averages to zero
        // with about the variance of independent samples, n / (n - 1) of it for a random
        // pairing of two stratified sets (an Owen scramble of the index as the shuffle gave
        // 3.4x at 64 samples, Kensler's permutation 1.7x at 16, a four-round Feistel network
        // 1.2x at 32; six rounds give 1.03, 1.07, 1.03, 0.99 at 16, 32, 64, 256, over 3000
        // pixels, whose own noise is about 0.03). Counts that are not powers of two too
        // (12 came out 1.07, 100 1.01).
        for n in [16u32, 32, 64, 256, 512, 12, 24, 36, 100] {
            let (pixels, mut var) = (3000u64, 0.0f64);
            for pixel in 0..pixels {
                let mut est = 0.0f64;
                for i in 0..n {
                    let mut s = Sampler::with_kind(SamplerKind::Sobol, 8, pixel, i, n);
                    let (a, b) = (s.next_f32(), s.next_2d().x);
                    est += if (a < 0.5) == (b < 0.5) { 1.0 } else { -1.0 };
                }
                var += (est / n as f64).powi(2);
            }
            let ratio = var / pixels as f64 * n as f64;
            assert!(ratio < 1.15, "{n} samples: variance {ratio} x independent's");
        }
        for i in [0u32, 1, 5, 63, 12345] {
            assert_eq!(sobol_first(i, 99), nested_uniform_scramble(i.reverse_bits(), 99));
        }
        // The scramble is a bijection on the bits, and Sobol's second dimension too.
        let mut seen = std::collections::HashSet::new();
        for i in 0..4096u32 {
            assert!(seen.insert(nested_uniform_scramble(i << 20, 0xabcd_1234) >> 20));
        }
        assert_eq!((0..8).map(sobol_second).map(|x| x >> 29).collect::<Vec<_>>(), [0, 4, 6, 2, 5, 1, 3, 7]);
        // The tables give what the generator matrix gives, bit by bit of the index.
        let by_bits = |mut i: u32| {
            let (mut x, mut v) = (0u32, 1u32 << 31);
            while i != 0 {
                x ^= v & (i & 1).wrapping_neg();
                i >>= 1;
                v ^= v >> 1;
            }
            x
        };
        let mut s = Sampler::new(1, 2, 3);
        for i in (0..5000u32).chain((0..5000).map(|_| s.next_u64() as u32)).chain([u32::MAX]) {
            assert_eq!(sobol_second(i), by_bits(i), "index {i}");
        }
    }

    #[test]
    fn warps_stay_in_their_domains_and_are_uniform() {
        let mut s = Sampler::new(3, 0, 0);
        let (mut in_half, n) = (0, 20_000);
        for _ in 0..n {
            let d = concentric_disc(s.next_2d());
            assert!(d.length() <= 1.0 + 1e-6);
            if d.length_squared() < 0.5 {
                in_half += 1;
            }
            let h = cosine_hemisphere(s.next_2d());
            assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-5);
            assert!((uniform_sphere(s.next_2d()).length() - 1.0).abs() < 1e-5);
            let p = regular_polygon(6, 0.0, s.next_2d());
            // Inside the hexagon: within the apothem along every edge normal.
            for k in 0..6 {
                let mid = Vec2::from_angle(TAU * (k as f32 + 0.5) / 6.0);
                assert!(p.dot(mid) <= (TAU / 12.0).cos() + 1e-5);
            }
        }
        // Half the disc's area lies within radius sqrt(1/2).
        assert!((in_half as f64 / n as f64 - 0.5).abs() < 0.02);
    }
}
