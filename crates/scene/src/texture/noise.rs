//! Deterministic 2D gradient noise (Perlin-style) and its fractal sum (fBm).
//!
//! The lattice gradients come from an integer hash of the cell corner (no tables, no state), so
//! the noise is the same on every run and platform. Each corner gets one of eight unit gradients
//! (the axes and the diagonals), blended with the quintic fade 6t^5 - 15t^4 + 10t^3.

use glam::Vec2;
use std::f32::consts::FRAC_1_SQRT_2;

/// Octaves beyond this add less than f32 precision and are ignored.
pub const MAX_OCTAVES: u32 = 24;

/// The largest |value| of one octave with unit gradients (reached at a cell centre when all four
/// gradients point at it): sqrt(2) / 2. Dividing by it maps the noise to [-1, 1].
const BOUND: f32 = FRAC_1_SQRT_2;

const GRADIENTS: [Vec2; 8] = [
    Vec2::new(1.0, 0.0),
    Vec2::new(-1.0, 0.0),
    Vec2::new(0.0, 1.0),
    Vec2::new(0.0, -1.0),
    Vec2::new(FRAC_1_SQRT_2, FRAC_1_SQRT_2),
    Vec2::new(-FRAC_1_SQRT_2, FRAC_1_SQRT_2),
    Vec2::new(FRAC_1_SQRT_2, -FRAC_1_SQRT_2),
    Vec2::new(-FRAC_1_SQRT_2, -FRAC_1_SQRT_2),
];

/// Shift between successive octaves, so that their lattices do not line up (otherwise every
/// octave would be zero at the integer points and the sum would show the grid).
const OCTAVE_SHIFT: Vec2 = Vec2::new(0.5437, 0.2791);

/// Mix a lattice point and a seed into 32 well-scrambled bits (multiply / xor-shift rounds).
fn hash(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x9E37_79B1)
        ^ (y as u32).wrapping_mul(0x85EB_CA77).rotate_left(13)
        ^ seed.wrapping_mul(0xC2B2_AE3D).rotate_left(7);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^= h >> 16;
    h
}

fn gradient(x: i32, y: i32, seed: u32) -> Vec2 {
    GRADIENTS[(hash(x, y, seed) >> 29) as usize]
}

fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Noise inside one cell, unnormalised: `g` are the gradients at corners (0,0), (1,0), (0,1),
/// (1,1) and `f` the position in the cell, in [0, 1]^2.
fn cell(g: [Vec2; 4], f: Vec2) -> f32 {
    let n00 = g[0].dot(f);
    let n10 = g[1].dot(f - Vec2::X);
    let n01 = g[2].dot(f - Vec2::Y);
    let n11 = g[3].dot(f - Vec2::ONE);
    let (u, v) = (fade(f.x), fade(f.y));
    let bottom = n00 + (n10 - n00) * u;
    let top = n01 + (n11 - n01) * u;
    bottom + (top - bottom) * v
}

fn perlin_seeded(p: Vec2, seed: u32) -> f32 {
    let i = p.floor();
    let f = p - i;
    let (x, y) = (i.x as i32, i.y as i32);
    let (x1, y1) = (x.wrapping_add(1), y.wrapping_add(1));
    let g = [gradient(x, y, seed), gradient(x1, y, seed), gradient(x, y1, seed), gradient(x1, y1, seed)];
    (cell(g, f) / BOUND).clamp(-1.0, 1.0)
}

/// Gradient noise at `p` (one lattice cell per unit), in [-1, 1]; zero at integer points.
pub fn perlin(p: Vec2) -> f32 {
    perlin_seeded(p, 0)
}

/// Fractal Brownian motion: the sum of `octaves` octaves of [`perlin`] (clamped to
/// 1..=[`MAX_OCTAVES`]), octave k at frequency 2^k with amplitude 2^-k, normalised by the sum of
/// the amplitudes and mapped to [0, 1] (0.5 on average).
///
/// `footprint` is the width of the lookup in units of `p`: an octave whose cells are no more than
/// twice the footprint fades out linearly (full weight while footprint * 2^k <= 1/2, none from
/// footprint * 2^k >= 1), as it would average away, so with a footprint of a whole base cell or
/// more the result is 0.5. Zero, negative or NaN footprint: no filtering.
pub fn fbm(p: Vec2, octaves: u32, footprint: f32) -> f32 {
    let footprint = if footprint > 0.0 { footprint } else { 0.0 };
    let (mut sum, mut total, mut amplitude, mut frequency) = (0.0f32, 0.0f32, 1.0f32, 1.0f32);
    for k in 0..octaves.clamp(1, MAX_OCTAVES) {
        let keep = (2.0 - 2.0 * footprint * frequency).clamp(0.0, 1.0);
        if keep > 0.0 {
            let q = p * frequency + OCTAVE_SHIFT * k as f32;
            sum += amplitude * keep * perlin_seeded(q, k);
        }
        total += amplitude;
        amplitude *= 0.5;
        frequency *= 2.0;
    }
    (0.5 + 0.5 * sum / total).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic scatter of points over [0, extent)^2 (a 2D Halton-like sequence).
    fn points(n: usize, extent: f32) -> impl Iterator<Item = Vec2> {
        let radical = |mut i: usize, b: usize| {
            let (mut r, mut f) = (0.0f64, 1.0f64 / b as f64);
            while i > 0 {
                r += f * (i % b) as f64;
                i /= b;
                f /= b as f64;
            }
            r as f32
        };
        (1..=n).map(move |i| Vec2::new(radical(i, 2), radical(i, 3)) * extent)
    }

    fn mean_and_sd(v: &[f32]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / n;
        let var = v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    #[test]
    fn one_cell_never_exceeds_the_bound() {
        // Every combination of corner gradients, on a grid over the cell: the normalisation
        // (hence the final clamp) never cuts anything off, and the bound is reached.
        let mut max = 0.0f32;
        for combo in 0..8usize.pow(4) {
            let g = [0, 1, 2, 3].map(|c| GRADIENTS[(combo >> (3 * c)) & 7]);
            for i in 0..=16 {
                for j in 0..=16 {
                    let v = cell(g, Vec2::new(i as f32, j as f32) / 16.0);
                    max = max.max(v.abs());
                }
            }
        }
        assert!(max <= BOUND * (1.0 + 1e-6), "max {max} > {BOUND}");
        assert!(max >= BOUND * (1.0 - 1e-6), "max {max}: the bound is not tight");
    }

    #[test]
    fn deterministic_and_zero_on_the_lattice() {
        for p in points(200, 50.0) {
            assert_eq!(perlin(p).to_bits(), perlin(p).to_bits());
            assert_eq!(fbm(p, 5, 0.0).to_bits(), fbm(p, 5, 0.0).to_bits());
        }
        for (x, y) in [(0, 0), (3, -2), (-7, 11)] {
            assert_eq!(perlin(Vec2::new(x as f32, y as f32)), 0.0);
        }
        // ...but the octaves of fBm are shifted against each other, so it is not 0.5 there.
        let off_mid = (0..20).filter(|&x| fbm(Vec2::new(x as f32, 3.0), 4, 0.0) != 0.5).count();
        assert_eq!(off_mid, 20);
    }

    #[test]
    fn ranges_mean_and_variation() {
        let raw: Vec<f32> = points(20_000, 100.0).map(perlin).collect();
        assert!(raw.iter().all(|v| (-1.0..=1.0).contains(v)));
        let (m, sd) = mean_and_sd(&raw);
        assert!(m.abs() < 0.02, "perlin mean {m}");
        assert!(sd > 0.15, "perlin sd {sd}");
        let (lo, hi) = raw.iter().fold((1f32, -1f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        assert!(lo < -0.6 && hi > 0.6, "perlin range [{lo}, {hi}]");

        for octaves in [1, 4, 8] {
            let f: Vec<f32> = points(20_000, 100.0).map(|p| fbm(p, octaves, 0.0)).collect();
            assert!(f.iter().all(|v| (0.0..=1.0).contains(v)));
            let (m, sd) = mean_and_sd(&f);
            assert!((m - 0.5).abs() < 0.01, "{octaves} octaves: mean {m}");
            assert!(sd > 0.05, "{octaves} octaves: sd {sd}");
        }
    }

    #[test]
    fn octaves_add_detail() {
        // Between two nearby points, more octaves mean more difference on average.
        let diff = |octaves| {
            let d = Vec2::new(0.01, 0.0);
            points(2000, 50.0).map(|p| (fbm(p, octaves, 0.0) - fbm(p + d, octaves, 0.0)).abs()).sum::<f32>()
        };
        assert!(diff(1) < diff(6));
        // Octave counts past the cap change nothing; zero is taken as one.
        let p = Vec2::new(12.34, 5.67);
        assert_eq!(fbm(p, MAX_OCTAVES, 0.0), fbm(p, u32::MAX, 0.0));
        assert_eq!(fbm(p, 0, 0.0), fbm(p, 1, 0.0));
    }

    #[test]
    fn footprint_drops_fine_octaves() {
        for p in points(500, 30.0) {
            // No footprint (or a tiny one) changes nothing.
            for fp in [0.0, -1.0, f32::NAN, 1e-9] {
                assert_eq!(fbm(p, 6, fp), fbm(p, 6, 0.0));
            }
            // Footprint 1/2: octave 0 whole, octave 1 (cells of 1/2) and finer gone, keeping the
            // normalisation of all six octaves.
            let total = 2.0 - 2f32.powi(-5);
            let expect = (fbm(p, 1, 0.0) - 0.5) / total;
            assert!((fbm(p, 6, 0.5) - 0.5 - expect).abs() < 1e-5);
            // A footprint of a cell or more averages everything away.
            assert_eq!(fbm(p, 6, 1.0), 0.5);
            assert_eq!(fbm(p, 6, f32::INFINITY), 0.5);
        }
        // The spread shrinks as the footprint grows.
        let sd = |fp| mean_and_sd(&points(5000, 50.0).map(|p| fbm(p, 8, fp)).collect::<Vec<_>>()).1;
        let s: Vec<f64> = [0.0, 0.02, 0.1, 0.3, 0.7].map(sd).to_vec();
        assert!(s.windows(2).all(|w| w[1] < w[0]), "{s:?}");
    }
}
