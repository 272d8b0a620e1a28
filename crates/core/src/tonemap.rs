//! Exposure and tone curves: from scene-linear radiance to display-linear values in [0, 1].
//!
//! The output is still *linear*: the sRGB transfer curve is applied by the PNG writer
//! ([`crate::image_io`]), not here, so these curves can also feed other encoders.
//!
//! Every curve is applied **per channel** to `max(0, 2^exposure * c)`. Per-channel curves
//! keep every output in [0, 1] without a final clip and desaturate very bright colours
//! towards white, which is the usual look of film. Non-finite input never leaks out:
//! NaN maps to 0, +inf to 1 and -inf (like any negative value) to 0.

use std::fmt;
use std::str::FromStr;

use crate::color::Rgb;

/// The tone curve applied after exposure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ToneMap {
    /// Clip to [0, 1]: values above 1 are lost, everything below is unchanged.
    #[default]
    Clamp,
    /// Reinhard's `x / (1 + x)`, per channel: 1 maps to 0.5, and the curve approaches 1
    /// only as `x` goes to infinity, so no highlight ever clips completely.
    Reinhard,
    /// Krzysztof Narkowicz's 2015 fit of the ACES filmic curve (RRT + sRGB ODT),
    /// `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, per channel, clipped to [0, 1]
    /// (it reaches 1 at about x = 7.24). Narkowicz fitted it to ACES with the input
    /// pre-scaled by 0.6; we do not pre-scale, so for that exact match use an exposure of
    /// log2(0.6) ≈ -0.74 stops.
    Filmic,
}

impl ToneMap {
    /// Every tone map, in the order of [`ToneMap::NAMES`].
    pub const ALL: [ToneMap; 3] = [ToneMap::Clamp, ToneMap::Reinhard, ToneMap::Filmic];
    /// The names accepted by [`FromStr`] and printed by [`fmt::Display`].
    pub const NAMES: [&'static str; 3] = ["clamp", "reinhard", "filmic"];

    /// The lower-case name of this tone map ("clamp", "reinhard" or "filmic").
    pub fn name(self) -> &'static str {
        match self {
            ToneMap::Clamp => "clamp",
            ToneMap::Reinhard => "reinhard",
            ToneMap::Filmic => "filmic",
        }
    }

    /// The curve alone, for one channel value already scaled by the exposure.
    ///
    /// Returns a value in [0, 1] for every input: NaN, negative values and -inf give 0,
    /// +inf gives 1. The curve is non-decreasing.
    #[inline]
    pub fn curve(self, x: f32) -> f32 {
        if x.is_nan() || x <= 0.0 {
            return 0.0;
        }
        if x == f32::INFINITY {
            return 1.0;
        }
        // The curves are evaluated in f64: their exact values differ between neighbouring
        // f32 inputs by far more than f64 rounding error, so the results rounded to f32
        // are monotonic too (evaluated in f32 they are not, by an ulp here and there).
        let x = x as f64;
        let y = match self {
            ToneMap::Clamp => x,
            // For x >= 1, 1 - 1/(1 + x) is monotonic by construction and cannot overflow;
            // below 1 the direct form keeps full relative precision.
            ToneMap::Reinhard => {
                if x < 1.0 {
                    x / (1.0 + x)
                } else {
                    1.0 - 1.0 / (1.0 + x)
                }
            }
            // The fit reaches 1 at x ≈ 7.24 and is clipped there.
            ToneMap::Filmic => {
                if x >= 8.0 {
                    1.0
                } else {
                    (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)
                }
            }
        };
        (y as f32).clamp(0.0, 1.0)
    }
}

impl fmt::Display for ToneMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error of parsing a [`ToneMap`] name: names what was given and lists the valid names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseToneMapError {
    /// The text that was not a tone map name.
    pub given: String,
}

impl fmt::Display for ParseToneMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown tone map {:?}: expected one of {}", self.given, ToneMap::NAMES.join(", "))
    }
}

impl std::error::Error for ParseToneMapError {}

impl FromStr for ToneMap {
    type Err = ParseToneMapError;

    /// Parses "clamp", "reinhard" or "filmic" (ASCII case ignored, surrounding spaces trimmed).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        ToneMap::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(t))
            .ok_or_else(|| ParseToneMapError { given: s.to_string() })
    }
}

/// Exposure and tone curve: everything between a linear HDR pixel and a display pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneSettings {
    /// Exposure in stops: radiance is multiplied by `2^exposure` before the curve.
    pub exposure: f32,
    pub tonemap: ToneMap,
}

impl Default for ToneSettings {
    /// Exposure 0 (no scaling) and [`ToneMap::Clamp`].
    fn default() -> Self {
        ToneSettings { exposure: 0.0, tonemap: ToneMap::Clamp }
    }
}

impl ToneSettings {
    pub fn new(exposure: f32, tonemap: ToneMap) -> Self {
        ToneSettings { exposure, tonemap }
    }

    /// The linear factor `2^exposure`.
    #[inline]
    pub fn scale(&self) -> f32 {
        self.exposure.exp2()
    }

    /// Display-linear colour in [0, 1]^3 (not yet sRGB-encoded) for a linear HDR colour.
    ///
    /// Each channel is scaled by `2^exposure` and then passed through the tone curve.
    /// Always finite: NaN -> 0, +inf -> 1, negative -> 0.
    #[inline]
    pub fn apply(&self, c: Rgb) -> Rgb {
        let s = self.scale();
        let m = self.tonemap;
        Rgb::new(m.curve(c.x * s), m.curve(c.y * s), m.curve(c.z * s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(exposure: f32, tonemap: ToneMap) -> ToneSettings {
        ToneSettings { exposure, tonemap }
    }

    #[test]
    fn names_round_trip_and_unknown_names_list_the_valid_ones() {
        for m in ToneMap::ALL {
            assert_eq!(m.to_string().parse::<ToneMap>(), Ok(m));
        }
        assert_eq!("Filmic".parse::<ToneMap>(), Ok(ToneMap::Filmic));
        assert_eq!(" reinhard ".parse::<ToneMap>(), Ok(ToneMap::Reinhard));
        let e = "aces".parse::<ToneMap>().unwrap_err().to_string();
        assert!(e.contains("aces"), "{e}");
        for n in ToneMap::NAMES {
            assert!(e.contains(n), "{e}");
        }
        assert!("".parse::<ToneMap>().is_err());
    }

    #[test]
    fn default_is_clamp_at_zero_exposure() {
        let d = ToneSettings::default();
        assert_eq!(d.exposure, 0.0);
        assert_eq!(d.tonemap, ToneMap::Clamp);
        assert_eq!(d.apply(Rgb::new(0.25, 0.5, 2.0)), Rgb::new(0.25, 0.5, 1.0));
    }

    #[test]
    fn curves_are_monotonic_and_bounded() {
        for m in ToneMap::ALL {
            let mut prev = m.curve(0.0);
            assert_eq!(prev, 0.0, "{m}");
            let mut x = 1e-6f32;
            while x < 1e30 {
                let y = m.curve(x);
                assert!((0.0..=1.0).contains(&y), "{m}({x}) = {y}");
                assert!(y >= prev, "{m} not monotonic at {x}: {y} < {prev}");
                prev = y;
                x *= 1.01;
            }
            // Also on a fine linear grid across the interesting range.
            let mut prev = 0.0;
            for i in 0..=20_000 {
                let y = m.curve(i as f32 * 0.001);
                assert!(y >= prev, "{m} not monotonic at {}", i as f32 * 0.001);
                prev = y;
            }
            assert_eq!(m.curve(f32::MAX), 1.0, "{m}");
            // Runs of consecutive f32 values, where evaluating in f32 used to go down by an
            // ulp now and then. (All non-negative f32 values were checked once offline.)
            for start in [1.0e-7f32, 1.788e-7, 0.3, 0.999, 1.0, 7.0, 7.2, 1.0e7, 1.689e7] {
                let mut bits = start.to_bits();
                let mut prev = m.curve(start);
                for _ in 0..20_000 {
                    bits += 1;
                    let x = f32::from_bits(bits);
                    let y = m.curve(x);
                    assert!(y >= prev, "{m} not monotonic at {x}: {y} < {prev}");
                    prev = y;
                }
            }
        }
    }

    #[test]
    fn known_points() {
        assert_eq!(ToneMap::Clamp.curve(0.3), 0.3);
        assert_eq!(ToneMap::Clamp.curve(1.0), 1.0);
        assert_eq!(ToneMap::Clamp.curve(5.0), 1.0);
        assert_eq!(ToneMap::Reinhard.curve(1.0), 0.5);
        assert!((ToneMap::Reinhard.curve(3.0) - 0.75).abs() < 1e-7);
        let f1 = ToneMap::Filmic.curve(1.0);
        assert!((f1 - 2.54 / 3.16).abs() < 1e-6, "{f1}");
        assert_eq!(ToneMap::Filmic.curve(7.3), 1.0);
        assert!(ToneMap::Filmic.curve(7.0) < 1.0);
        // Reinhard is per channel: each channel independently.
        let r = settings(0.0, ToneMap::Reinhard).apply(Rgb::new(1.0, 3.0, 0.0));
        assert!((r - Rgb::new(0.5, 0.75, 0.0)).abs().max_element() < 1e-7);
    }

    #[test]
    fn exposure_plus_one_doubles_before_the_curve() {
        for m in ToneMap::ALL {
            for &v in &[0.01f32, 0.1, 0.3, 0.45, 1.0, 2.5] {
                let a = settings(1.0, m).apply(Rgb::splat(v));
                let b = settings(0.0, m).apply(Rgb::splat(2.0 * v));
                assert_eq!(a, b, "{m} at {v}");
                let c = settings(-2.0, m).apply(Rgb::splat(v));
                let d = settings(0.0, m).apply(Rgb::splat(v / 4.0));
                assert_eq!(c, d, "{m} at {v}");
            }
        }
        assert_eq!(settings(1.0, ToneMap::Clamp).apply(Rgb::splat(0.25)), Rgb::splat(0.5));
        assert_eq!(settings(1.0, ToneMap::Reinhard).apply(Rgb::splat(0.5)), Rgb::splat(0.5));
    }

    #[test]
    fn non_finite_and_negative_input_is_safe() {
        for m in ToneMap::ALL {
            for exposure in [-3.0f32, 0.0, 4.0] {
                let s = settings(exposure, m);
                let out = s.apply(Rgb::new(f32::NAN, f32::INFINITY, f32::NEG_INFINITY));
                assert_eq!(out, Rgb::new(0.0, 1.0, 0.0), "{m} exposure {exposure}");
                let out = s.apply(Rgb::new(-1.0, f32::MAX, f32::MIN_POSITIVE));
                assert!(out.is_finite());
                assert_eq!(out.x, 0.0);
                assert_eq!(out.y, 1.0);
                assert!((0.0..=1.0).contains(&out.z));
            }
            // A NaN exposure must not leak NaN either.
            assert!(settings(f32::NAN, m).apply(Rgb::ONE).is_finite());
        }
    }
}
