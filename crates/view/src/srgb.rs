//! The sRGB transfer curve quantised to 8 bits, by table: exactly `to_u8(srgb_encode(x))`
//! (what `prism render` writes to PNGs) without a `powf` per channel, which at 1280 x 720
//! was most of a frame's encoding time.

use prism_core::color::{srgb_encode, to_u8};
use std::sync::OnceLock;

/// Bins over [0, 1]: finer than the narrowest 8-bit step of the curve (1 / (255 * 12.92)
/// near black), so each bin holds at most one step.
const BINS: usize = 8192;

/// Per bin: the value at the bin's start, and the first input of the bin with the next value.
pub struct Table {
    start: Vec<u8>,
    step_at: Vec<f32>,
}

fn exact(x: f32) -> u8 {
    to_u8(srgb_encode(x))
}

impl Table {
    fn new() -> Table {
        let mut start = Vec::with_capacity(BINS);
        let mut step_at = Vec::with_capacity(BINS);
        for b in 0..BINS {
            let (lo, hi) = (b as f32 / BINS as f32, (b + 1) as f32 / BINS as f32);
            let v = exact(lo);
            start.push(v);
            if exact(hi) == v {
                step_at.push(f32::INFINITY);
                continue;
            }
            // Bisection on the exact curve down to neighbouring floats.
            let (mut a, mut c) = (lo, hi);
            while next_up(a) < c {
                let m = 0.5 * (a + c);
                if m <= a || m >= c {
                    break;
                }
                if exact(m) == v { a = m } else { c = m }
            }
            step_at.push(c);
        }
        Table { start, step_at }
    }
}

/// The next float above a positive finite `x` (`f32::next_up` is newer than our MSRV).
fn next_up(x: f32) -> f32 {
    f32::from_bits(x.to_bits() + 1)
}

pub fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    T.get_or_init(Table::new)
}

/// `to_u8(srgb_encode(x))` for a display-linear `x` (NaN and negatives give 0).
#[inline]
pub fn encode8(x: f32) -> u8 {
    table().encode8(x)
}

impl Table {
    /// [`encode8`] with the table in hand: callers encoding a frame fetch it once, not per
    /// channel.
    #[inline]
    pub fn encode8(&self, x: f32) -> u8 {
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        if x >= 1.0 {
            return 255;
        }
        let b = ((x * BINS as f32) as usize).min(BINS - 1);
        self.start[b] + u8::from(x >= self.step_at[b])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_the_exact_curve() {
        let t = table();
        // A dense sweep, both sides of every step, and what lies outside [0, 1].
        let mut xs: Vec<f32> = (0..=400_000).map(|i| i as f32 / 400_000.0).collect();
        xs.extend(
            t.step_at
                .iter()
                .filter(|x| x.is_finite())
                .flat_map(|&x| [x, f32::from_bits(x.to_bits() - 1), next_up(x)]),
        );
        xs.extend([-1.0, 2.0, f32::INFINITY, 1e-9, f32::MIN_POSITIVE]);
        for x in xs {
            assert_eq!(encode8(x), exact(x), "x = {x:e}");
        }
        assert_eq!(encode8(f32::NAN), 0);
        assert_eq!(t.step_at.iter().filter(|x| x.is_finite()).count(), 255, "one step per 8-bit value");
    }
}
