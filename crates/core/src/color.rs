//! Linear RGB colour and the sRGB transfer curve.
//!
//! Radiance is carried as linear RGB in a [`glam::Vec3`]: the arithmetic a renderer needs
//! (sums, products, scaling) is exactly vector arithmetic, and it stays SIMD-friendly.

/// Linear RGB radiance, reflectance or weight.
pub type Rgb = glam::Vec3;

/// Rec. 709 luminance of a linear RGB colour.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The sRGB opto-electronic transfer function (linear -> encoded), for one channel in [0, 1].
#[inline]
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// Inverse of [`srgb_encode`].
#[inline]
pub fn srgb_decode(x: f32) -> f32 {
    if x <= 0.040_45 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) }
}

/// Quantise an encoded value in [0, 1] to 8 bits.
#[inline]
pub fn to_u8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_and_hits_known_points() {
        for i in 0..=100 {
            let x = i as f32 / 100.0;
            assert!((srgb_decode(srgb_encode(x)) - x).abs() < 1e-5);
        }
        assert!((srgb_encode(0.5) - 0.735_357).abs() < 1e-4);
        assert_eq!(to_u8(srgb_encode(1.0)), 255);
        assert_eq!(to_u8(0.0), 0);
        assert!((luminance(Rgb::ONE) - 1.0).abs() < 1e-6);
    }
}
