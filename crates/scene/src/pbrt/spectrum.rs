//! Spectra reduced to linear sRGB, for the pbrt-v4 and Mitsuba 3 readers (Prism renders RGB).
//!
//! **Method.** A spectrum `S(λ)` (λ in nm) is integrated against the CIE 1931 2° colour matching
//! functions from 360 to 830 nm in 1 nm steps, normalised by the integral of `ȳ`:
//!
//! `X = ∫ S x̄ dλ / ∫ ȳ dλ` (and Y, Z alike), then `rgb = M · XYZ` with the linear sRGB matrix
//! (IEC 61966-2-1, D65 white).
//!
//! That is an equal-energy (illuminant E) projection: a flat spectrum of 1 becomes about
//! (1.20, 0.95, 0.91), not white. It is what Mitsuba 3's RGB variants do with
//! `wavelength:value` lists, and it reproduces the RGB values of Mitsuba's Cornell box
//! (`cbox-rgb.xml`) from the spectra of `cbox.xml` to within 1%. [`reflectance_to_rgb`] adds a
//! white balance (a flat spectrum of 1 becomes (1, 1, 1)), which is the right reduction for a
//! surface lit by RGB lights (pbrt-v4 turns RGB lights into D65-shaped spectra).
//!
//! The matching functions are not tabulated: they are the multi-lobe piecewise-Gaussian fit of
//! Wyman, Sloan and Shirley, "Simple Analytic Approximations to the CIE XYZ Color Matching
//! Functions" (JCGT 2(2), 2013), which stays within 0.025 of the tabulated functions (peaks
//! near 1 to 1.8). Integrated quantities land within about 1% of the tabulated result.

use prism_core::Rgb;

/// Lowest and highest wavelengths integrated, in nm.
pub const LAMBDA_MIN: f64 = 360.0;
pub const LAMBDA_MAX: f64 = 830.0;

/// A Gaussian lobe with different widths below and above its mean.
fn lobe(x: f64, mu: f64, s_lo: f64, s_hi: f64) -> f64 {
    let s = if x < mu { s_lo } else { s_hi };
    let t = (x - mu) / s;
    (-0.5 * t * t).exp()
}

/// The CIE 1931 2° colour matching functions x̄, ȳ, z̄ at `lambda` nm (the fit of Wyman et al.).
pub fn cie_xyz(lambda: f64) -> [f64; 3] {
    let l = lambda;
    let x = 1.056 * lobe(l, 599.8, 37.9, 31.0) + 0.362 * lobe(l, 442.0, 16.0, 26.7)
        - 0.065 * lobe(l, 501.1, 20.4, 26.2);
    let y = 0.821 * lobe(l, 568.8, 46.9, 40.5) + 0.286 * lobe(l, 530.9, 16.3, 31.1);
    let z = 1.217 * lobe(l, 437.0, 11.8, 36.0) + 0.681 * lobe(l, 459.0, 26.0, 13.8);
    [x, y, z]
}

/// CIE XYZ to linear sRGB (D65).
pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> Rgb {
    let [x, y, z] = xyz;
    Rgb::new(
        (3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z) as f32,
        (-0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z) as f32,
        (0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z) as f32,
    )
}

/// `∫ S(λ) (x̄, ȳ, z̄) dλ / ∫ ȳ dλ` over [`LAMBDA_MIN`, `LAMBDA_MAX`] in 1 nm steps.
pub fn spectrum_to_xyz(s: impl Fn(f64) -> f64) -> [f64; 3] {
    let (mut acc, mut y_norm) = ([0.0f64; 3], 0.0f64);
    let n = (LAMBDA_MAX - LAMBDA_MIN) as usize;
    for i in 0..=n {
        let l = LAMBDA_MIN + i as f64;
        let c = cie_xyz(l);
        let v = s(l);
        for k in 0..3 {
            acc[k] += c[k] * v;
        }
        y_norm += c[1];
    }
    acc.map(|a| a / y_norm)
}

/// The equal-energy projection of a spectrum to linear sRGB (see the module notes). A flat
/// spectrum of 1 gives about (1.20, 0.95, 0.91).
pub fn spectrum_to_rgb(s: impl Fn(f64) -> f64) -> Rgb {
    xyz_to_linear_srgb(spectrum_to_xyz(s))
}

/// A reflectance spectrum as linear sRGB with white balance: the equal-energy projection
/// divided, channel by channel, by that of a flat spectrum of 1, so a flat spectrum of value v
/// becomes exactly (v, v, v).
pub fn reflectance_to_rgb(s: impl Fn(f64) -> f64) -> Rgb {
    spectrum_to_rgb(s) / spectrum_to_rgb(|_| 1.0)
}

/// Linear sRGB luminance (the Y row of the sRGB to XYZ matrix).
pub fn luminance(c: Rgb) -> f32 {
    0.212_672_9 * c.x + 0.715_152_2 * c.y + 0.072_175 * c.z
}

/// The colour of a spectrum with its luminance scaled to 1 (pbrt-v4 normalises light spectra
/// that way). `None` for a spectrum without luminance.
pub fn spectrum_to_rgb_unit_luminance(s: impl Fn(f64) -> f64) -> Option<Rgb> {
    let xyz = spectrum_to_xyz(s);
    (xyz[1] > 0.0 && xyz[1].is_finite()).then(|| xyz_to_linear_srgb(xyz.map(|c| c / xyz[1])))
}

/// Planck's law: spectral radiance of a black body at `kelvin` for `lambda` nm (any unit: only
/// ratios are used here).
pub fn planck(lambda: f64, kelvin: f64) -> f64 {
    const C: f64 = 299_792_458.0;
    const H: f64 = 6.626_070_15e-34;
    const KB: f64 = 1.380_649e-23;
    let l = lambda * 1e-9;
    (2.0 * H * C * C) / (l.powi(5) * ((H * C / (l * KB * kelvin)).exp() - 1.0))
}

/// The colour of a black body at `kelvin`, with luminance 1 (as pbrt-v4's `blackbody`
/// values of lights, which are normalised to one nit before `scale`). `None` for a
/// temperature that is not positive and finite.
pub fn blackbody_rgb(kelvin: f64) -> Option<Rgb> {
    if !(kelvin > 0.0 && kelvin.is_finite()) {
        return None;
    }
    // Normalise by the peak first so the integral stays in range at any temperature.
    let peak = planck((2.897_771_955e6 / kelvin).clamp(LAMBDA_MIN, LAMBDA_MAX), kelvin);
    spectrum_to_rgb_unit_luminance(|l| planck(l, kelvin) / peak)
}

/// A piecewise-linear spectrum through `(wavelength, value)` points (sorted by wavelength).
/// Outside the points it is 0 (`hold: false`, as pbrt-v4 and Mitsuba 3 treat such lists) or the
/// nearest end value (`hold: true`, for indices of refraction).
#[derive(Clone, Debug, PartialEq)]
pub struct Piecewise {
    pub points: Vec<(f64, f64)>,
    pub hold: bool,
}

impl Piecewise {
    /// `None` unless there is at least one point and the wavelengths strictly increase.
    pub fn new(points: Vec<(f64, f64)>, hold: bool) -> Option<Self> {
        let ok = !points.is_empty()
            && points.iter().all(|(l, v)| l.is_finite() && v.is_finite())
            && points.windows(2).all(|w| w[0].0 < w[1].0);
        ok.then_some(Piecewise { points, hold })
    }

    pub fn eval(&self, lambda: f64) -> f64 {
        let p = &self.points;
        let (first, last) = (p[0], p[p.len() - 1]);
        if lambda < first.0 {
            return if self.hold { first.1 } else { 0.0 };
        }
        if lambda > last.0 {
            return if self.hold { last.1 } else { 0.0 };
        }
        let i = p.partition_point(|&(l, _)| l <= lambda);
        if i == 0 || i >= p.len() {
            return if i == 0 { first.1 } else { last.1 };
        }
        let (a, b) = (p[i - 1], p[i]);
        let t = (lambda - a.0) / (b.0 - a.0);
        a.1 + (b.1 - a.1) * t
    }
}

/// Reflectance at normal incidence of a conductor with complex index of refraction
/// `eta + i k` (in a medium of index 1).
pub fn conductor_f0(eta: f64, k: f64) -> f64 {
    ((eta - 1.0).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k)
}

/// [`conductor_f0`] per channel.
pub fn conductor_f0_rgb(eta: Rgb, k: Rgb) -> Rgb {
    let f = |e: f32, k: f32| conductor_f0(e as f64, k as f64) as f32;
    Rgb::new(f(eta.x, k.x), f(eta.y, k.y), f(eta.z, k.z))
}

/// Approximate linear sRGB reflectance at normal incidence of common metals, by chemical
/// symbol (as in pbrt-v4's `metal-Au-eta` and Mitsuba's `material` presets). These are the
/// usual published F0 values of the real-time rendering literature, not integrals of the
/// measured spectra: close, but not exact.
pub fn metal_f0(symbol: &str) -> Option<Rgb> {
    let c = match symbol {
        "Ag" => [0.972, 0.960, 0.915],
        "Al" => [0.913, 0.922, 0.924],
        "Au" => [1.000, 0.782, 0.344],
        "Cu" => [0.955, 0.638, 0.538],
        "CuZn" => [0.910, 0.778, 0.423],
        "Cr" => [0.549, 0.556, 0.554],
        "Fe" => [0.562, 0.565, 0.578],
        "Ni" => [0.660, 0.609, 0.526],
        "Pt" => [0.673, 0.637, 0.585],
        "Ti" => [0.542, 0.497, 0.449],
        "Zn" => [0.664, 0.824, 0.850],
        "Hg" => [0.781, 0.780, 0.778],
        "Pd" => [0.733, 0.697, 0.652],
        _ => return None,
    };
    Some(Rgb::from(c))
}

/// A metal's complex index of refraction (eta, k) at red, green and blue, by chemical symbol
/// (pbrt-v4's `metal-<X>-eta` / `-k`, Mitsuba 3's conductor `material` names). The values are
/// the measured spectra projected to RGB, as tabulated in Tungsten's `ComplexIorData` (the
/// renderer of Bitterli's reference images). A metal missing there but in [`metal_f0`]
/// (brass, `CuZn`) gets pbrt's reflectance form: eta 1 and k = 2 sqrt(F0) / sqrt(1 - F0).
pub fn metal_eta_k(symbol: &str) -> Option<(Rgb, Rgb)> {
    #[rustfmt::skip]
    const TABLE: [(&str, [f32; 3], [f32; 3]); 16] = [
        ("Ag", [0.155_264_65, 0.116_723_3, 0.138_380_7], [4.828_343_3, 3.122_246, 2.146_950_4]),
        ("Al", [1.657_46, 0.880_369, 0.521_228_7], [9.223_869, 6.269_523, 4.837_001]),
        ("Au", [0.143_118_96, 0.374_957, 1.442_478_6], [3.983_160_5, 2.385_720_7, 1.603_215_3]),
        ("Be", [4.185_059, 3.185_060_4, 2.784_091_2], [3.835_44, 3.010_126, 2.869_009]),
        ("Cr", [4.369_683, 2.916_702_5, 1.654_700_5], [5.206_434, 4.231_364_5, 3.754_946_7]),
        ("Cu", [0.200_437_7, 0.924_033_4, 1.102_212], [3.912_948_6, 2.452_847_7, 2.142_188]),
        ("Hg", [2.398_931_5, 1.440_025_5, 0.909_551_2], [6.327_627, 4.371_941_4, 3.421_79]),
        ("Ir", [3.086_41, 2.082_193_8, 1.617_886_7], [5.592_151, 4.067_176, 3.267_261]),
        ("MgO", [2.089_588_6, 1.650_722_4, 1.594_876], [0.0, 0.0, 0.0]),
        ("Mo", [4.483_701, 3.525_457_8, 2.776_077], [4.111_131, 3.420_871_7, 3.150_603]),
        ("Ni", [2.367_275_2, 1.663_358_4, 1.467_055_4], [4.498_833, 3.050_164_4, 2.345_427_5]),
        ("Rh", [2.585_795_4, 1.860_186_6, 1.554_428], [6.782_293, 4.702_950_3, 3.976_089_2]),
        ("TiO2", [3.456_620_3, 2.801_707_7, 2.905_148_5], [0.000_102_67, 0.0, 0.000_635_69]),
        ("V", [4.277_512_6, 3.513_153_8, 2.761_125_8], [3.491_184_4, 2.889_358, 3.111_696_5]),
        ("W", [4.370_703, 3.300_297_2, 2.998_266_6], [3.500_678, 2.604_865_3, 2.273_193]),
        ("Na", [0.060_266_53, 0.056_141_24, 0.061_990_95], [3.179_290_8, 2.112_48, 1.579_094]),
    ];
    if let Some((_, eta, k)) = TABLE.iter().find(|m| m.0 == symbol) {
        return Some((Rgb::from(*eta), Rgb::from(*k)));
    }
    let r = metal_f0(symbol)?.min(Rgb::splat(0.9999));
    let k = |x: f32| 2.0 * x.sqrt() / (1.0 - x).sqrt();
    Some((Rgb::ONE, Rgb::new(k(r.x), k(r.y), k(r.z))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_spectra() {
        let w = spectrum_to_rgb(|_| 1.0);
        assert!((w - Rgb::new(1.2003, 0.9497, 0.9083)).abs().max_element() < 2e-3, "{w}");
        let g = reflectance_to_rgb(|_| 0.5);
        assert!((g - Rgb::splat(0.5)).abs().max_element() < 1e-6, "{g}");
        // Equal-energy white has luminance 1 after normalisation.
        assert!((luminance(w) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn blackbody_is_warm_at_low_temperature_and_has_unit_luminance() {
        let warm = blackbody_rgb(2700.0).unwrap();
        let cool = blackbody_rgb(10000.0).unwrap();
        assert!(warm.x > warm.y && warm.y > warm.z, "{warm}");
        assert!(cool.z > cool.x, "{cool}");
        for c in [warm, cool, blackbody_rgb(6504.0).unwrap()] {
            assert!((luminance(c) - 1.0).abs() < 1e-3, "{c}");
        }
        // Near D65 at 6500 K: roughly white.
        let d = blackbody_rgb(6504.0).unwrap();
        assert!((d - Rgb::ONE).abs().max_element() < 0.15, "{d}");
        assert!(blackbody_rgb(0.0).is_none() && blackbody_rgb(f64::NAN).is_none());
    }

    #[test]
    fn piecewise_interpolates() {
        let p = Piecewise::new(vec![(400.0, 0.0), (500.0, 8.0), (600.0, 15.6)], false).unwrap();
        assert_eq!(p.eval(450.0), 4.0);
        assert_eq!(p.eval(500.0), 8.0);
        assert_eq!(p.eval(399.0), 0.0);
        assert_eq!(p.eval(601.0), 0.0);
        let h = Piecewise { hold: true, ..p };
        assert_eq!(h.eval(300.0), 0.0);
        assert_eq!(h.eval(700.0), 15.6);
        assert!(Piecewise::new(vec![(500.0, 1.0), (400.0, 2.0)], false).is_none());
        assert!(Piecewise::new(vec![], false).is_none());
    }

    #[test]
    fn fresnel_f0() {
        assert!((conductor_f0(1.5, 0.0) - 0.04).abs() < 1e-12);
        assert!(conductor_f0(0.2, 3.0) > 0.9);
    }
}
