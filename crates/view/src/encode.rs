//! From linear radiance to the bytes of a compressed frame: exposure and tone curve, sRGB,
//! then JPEG (small, fast, the default) or PNG (exact, for saving).
//!
//! This is on the path of every frame: the sRGB curve goes by table ([`crate::srgb`]), and
//! JPEG through the `jpeg-encoder` crate (SIMD, 4:2:0 chroma), which measured faster than
//! the `image` crate's encoder at 1280 x 720.

use crate::protocol::Format;
use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use prism_core::HdrImage;
use prism_core::tonemap::ToneSettings;
use rayon::prelude::*;

/// 8-bit sRGB, three bytes a pixel, exactly as `prism render` writes PNGs.
pub fn to_srgb8(img: &HdrImage, tone: &ToneSettings) -> Vec<u8> {
    let (scale, curve, srgb) = (tone.scale(), tone.tonemap, crate::srgb::table());
    let mut out = vec![0u8; img.pixels.len() * 3];
    // Rows in parallel: at 1280 x 720 the tone curve alone is milliseconds on one core.
    out.par_chunks_mut(3 * img.width.max(1)).zip(img.pixels.par_chunks(img.width.max(1))).for_each(
        |(row, px)| {
            // `tone.apply(c)`, with 2^exposure and the table taken once rather than per pixel.
            let f = |v: f32| srgb.encode8(curve.curve(v * scale));
            for (o, &c) in row.chunks_exact_mut(3).zip(px) {
                o.copy_from_slice(&[f(c.x), f(c.y), f(c.z)]);
            }
        },
    );
    out
}

/// The image compressed as `format` (`quality` is JPEG's, 1 to 100).
pub fn encode(img: &HdrImage, tone: &ToneSettings, format: Format, quality: u8) -> Result<Vec<u8>, String> {
    let rgb = to_srgb8(img, tone);
    let (w, h) = (img.width as u32, img.height as u32);
    let mut bytes = Vec::with_capacity(rgb.len() / 8);
    match format {
        Format::Jpeg => {
            let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
                return Err(format!("a {w}x{h} frame is too large for JPEG"));
            };
            let mut e = jpeg_encoder::Encoder::new(&mut bytes, quality.clamp(1, 100));
            e.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_2_0);
            e.encode(&rgb, w16, h16, jpeg_encoder::ColorType::Rgb)
                .map_err(|e| format!("encoding a {w}x{h} frame: {e}"))?;
        }
        Format::Png => PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive)
            .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
            .map_err(|e| format!("encoding a {w}x{h} frame: {e}"))?,
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::Rgb;

    #[test]
    fn pixels_are_what_prism_render_writes() {
        let img = HdrImage::from_fn(97, 13, |x, y| Rgb::new(x as f32 * 0.013, y as f32 * 0.07, 0.5));
        for tone in [ToneSettings::default(), ToneSettings::new(1.5, prism_core::tonemap::ToneMap::Filmic)] {
            let got = to_srgb8(&img, &tone);
            for (i, &c) in img.pixels.iter().enumerate() {
                let d = tone.apply(c);
                let want =
                    [d.x, d.y, d.z].map(|v| prism_core::color::to_u8(prism_core::color::srgb_encode(v)));
                assert_eq!(got[3 * i..3 * i + 3], want, "pixel {i}");
            }
        }
    }

    #[test]
    fn frames_decode_to_what_was_encoded() {
        let img = HdrImage::from_fn(40, 30, |x, _| if x < 20 { Rgb::splat(0.0) } else { Rgb::splat(1.0) });
        let tone = ToneSettings::default();
        let png = encode(&img, &tone, Format::Png, 90).unwrap();
        let back = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!((back.width(), back.height()), (40, 30));
        assert_eq!(back.get_pixel(5, 5).0, [0, 0, 0]);
        assert_eq!(back.get_pixel(35, 5).0, [255, 255, 255]);
        let jpeg = encode(&img, &tone, Format::Jpeg, 90).unwrap();
        assert_eq!(&jpeg[..2], &[0xff, 0xd8]);
        let back = image::load_from_memory(&jpeg).unwrap().to_rgb8();
        assert!(back.get_pixel(35, 5).0[0] > 240 && back.get_pixel(5, 5).0[0] < 15);
    }
}
