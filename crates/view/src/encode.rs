//! From linear radiance to the bytes of a compressed frame: exposure and tone curve, sRGB,
//! then JPEG (small, fast, the default) or PNG (exact, for saving).

use crate::protocol::Format;
use image::ImageEncoder;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use prism_core::HdrImage;
use prism_core::color::{srgb_encode, to_u8};
use prism_core::tonemap::ToneSettings;
use rayon::prelude::*;

/// 8-bit sRGB, three bytes a pixel, as `prism render` writes PNGs.
pub fn to_srgb8(img: &HdrImage, tone: &ToneSettings) -> Vec<u8> {
    let mut out = vec![0u8; img.pixels.len() * 3];
    // Rows in parallel: at 1280 x 720 the tone curve alone is milliseconds on one core.
    out.par_chunks_mut(3 * img.width.max(1)).zip(img.pixels.par_chunks(img.width.max(1))).for_each(
        |(row, px)| {
            for (o, &c) in row.chunks_exact_mut(3).zip(px) {
                let d = tone.apply(c);
                o.copy_from_slice(&[
                    to_u8(srgb_encode(d.x)),
                    to_u8(srgb_encode(d.y)),
                    to_u8(srgb_encode(d.z)),
                ]);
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
    let result = match format {
        Format::Jpeg => JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100)).write_image(
            &rgb,
            w,
            h,
            image::ExtendedColorType::Rgb8,
        ),
        Format::Png => PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive)
            .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8),
    };
    result.map_err(|e| format!("encoding a {w}x{h} frame: {e}"))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::Rgb;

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
