//! Round trips through every image format `prism_core::image_io` reads and writes.

use std::path::PathBuf;

use prism_core::color::{srgb_decode, srgb_encode};
use prism_core::image_io::{
    ExrPrecision, WriteOptions, read_image, read_image_raw, write_image, write_png_rgba8,
};
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_core::{HdrImage, Rgb};

/// A fresh path under `target/test-scratch/` (each test uses its own names).
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch/image_files");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

/// Colours in [0, 1], different in every pixel and channel, and not symmetric, so that
/// flips and channel swaps show.
fn ldr_image(w: usize, h: usize) -> HdrImage {
    HdrImage::from_fn(w, h, |x, y| {
        Rgb::new(x as f32 / (w - 1) as f32, y as f32 / (h - 1) as f32, ((x * 7 + y * 3) % 11) as f32 / 10.0)
    })
}

/// Linear HDR values spanning many magnitudes, negative values included.
fn hdr_image(w: usize, h: usize) -> HdrImage {
    HdrImage::from_fn(w, h, |x, y| {
        let t = (x + y * w) as f32;
        Rgb::new(0.001 * t * t, (t * 0.37).sin() * 3.0, 1000.0 / (1.0 + t) + x as f32 * 1e-3)
    })
}

fn same_bits(a: &HdrImage, b: &HdrImage) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.pixels.iter().zip(&b.pixels).all(|(p, q)| {
            p.to_array()
                .iter()
                .zip(q.to_array())
                .all(|(u, v)| u.to_bits() == v.to_bits() || (u.is_nan() && v.is_nan()))
        })
}

fn max_abs_diff(a: &HdrImage, b: &HdrImage, f: impl Fn(f32) -> f32) -> f32 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    a.pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| p.to_array().into_iter().zip(q.to_array()))
        .map(|(u, v)| (f(u) - f(v)).abs())
        .fold(0.0, f32::max)
}

#[test]
fn png_round_trip_within_8_bit_quantisation() {
    let img = ldr_image(17, 9);
    let p = scratch("ldr.png");
    write_image(&p, &img, &WriteOptions::default()).unwrap();
    let back = read_image(&p).unwrap();
    assert_eq!((back.width, back.height), (17, 9));
    // Half a code value in the encoded domain, plus rounding slack.
    let err = max_abs_diff(&img, &back, srgb_encode);
    assert!(err <= 0.5 / 255.0 + 1e-5, "max encoded error {err}");
    // Orientation: (0, 0) is black-ish top-left, (16, 0) red, (0, 8) green.
    assert!(back.get(16, 0).x > 0.99 && back.get(16, 0).y < 0.01);
    assert!(back.get(0, 8).y > 0.99 && back.get(0, 8).x < 0.01);

    // The raw reader returns the stored code values.
    let raw = read_image_raw(&p).unwrap();
    for (r, s) in raw.pixels.iter().zip(&img.pixels) {
        for (u, v) in r.to_array().into_iter().zip(s.to_array()) {
            assert_eq!(u, prism_core::color::to_u8(srgb_encode(v)) as f32 / 255.0);
        }
    }
}

#[test]
fn png_write_applies_exposure_and_tone_curve() {
    let img = HdrImage::from_fn(4, 1, |x, _| Rgb::splat([0.25, 0.5, 1.0, 100.0][x]));
    let p = scratch("tone.png");
    let tone = ToneSettings { exposure: 1.0, tonemap: ToneMap::Reinhard };
    write_image(&p, &img, &WriteOptions { tone, ..Default::default() }).unwrap();
    let back = read_image(&p).unwrap();
    for x in 0..4 {
        let want = tone.apply(img.get(x, 0));
        let got = back.get(x, 0);
        assert!(
            (srgb_encode(want.x) - srgb_encode(got.x)).abs() <= 0.5 / 255.0 + 1e-5,
            "{x}: {want} vs {got}"
        );
    }
    // Reinhard(2 * 0.5) = 0.5.
    assert!((back.get(1, 0).x - 0.5).abs() < 0.01);
    // Clamp (the default) clips.
    let p2 = scratch("clamp.png");
    write_image(&p2, &img, &WriteOptions::default()).unwrap();
    assert_eq!(read_image(&p2).unwrap().get(3, 0), Rgb::ONE);
}

#[test]
fn png_grey_alpha_and_16_bit_inputs() {
    let (w, h) = (5u32, 3u32);
    // 8-bit grey: replicated and sRGB-decoded.
    let p = scratch("grey8.png");
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([(x * 50 + y) as u8])).save(&p).unwrap();
    let g = read_image(&p).unwrap();
    assert_eq!((g.width, g.height), (5, 3));
    let v = g.get(2, 1);
    assert_eq!(v.x, v.y);
    assert_eq!(v.y, v.z);
    assert!((v.x - srgb_decode(101.0 / 255.0)).abs() < 1e-6);

    // Grey + alpha: alpha dropped, not premultiplied.
    let p = scratch("greyalpha8.png");
    image::GrayAlphaImage::from_fn(w, h, |x, _| image::LumaA([200, (x * 60) as u8])).save(&p).unwrap();
    let ga = read_image_raw(&p).unwrap();
    assert!(ga.pixels.iter().all(|c| *c == Rgb::splat(200.0 / 255.0)));

    // RGBA 8-bit: alpha dropped.
    let p = scratch("rgba8.png");
    image::RgbaImage::from_fn(w, h, |x, y| image::Rgba([x as u8 * 10, y as u8 * 20, 30, 0]))
        .save(&p)
        .unwrap();
    let rgba = read_image_raw(&p).unwrap();
    assert_eq!(rgba.get(4, 2), Rgb::new(40.0, 40.0, 30.0) / 255.0);

    // 16-bit RGB: full precision, sRGB-decoded by read_image, raw by read_image_raw.
    let p = scratch("rgb16.png");
    let buf = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Rgb([x as u16 * 1000 + 7, y as u16 * 30000, 65535])
    });
    image::DynamicImage::ImageRgb16(buf).save(&p).unwrap();
    let raw = read_image_raw(&p).unwrap();
    assert_eq!(raw.get(3, 2), Rgb::new(3007.0 / 65535.0, 60000.0 / 65535.0, 1.0));
    let lin = read_image(&p).unwrap();
    assert!((lin.get(3, 2).x - srgb_decode(3007.0 / 65535.0)).abs() < 1e-6);
    assert!((lin.get(3, 2).z - 1.0).abs() < 1e-6);

    // 16-bit grey + alpha.
    let p = scratch("greyalpha16.png");
    let buf =
        image::ImageBuffer::<image::LumaA<u16>, Vec<u16>>::from_fn(w, h, |_, _| image::LumaA([65535, 0]));
    image::DynamicImage::ImageLumaA16(buf).save(&p).unwrap();
    assert!(read_image(&p).unwrap().pixels.iter().all(|c| (*c - Rgb::ONE).abs().max_element() < 1e-6));
}

#[test]
fn exr_float_round_trip_is_exact() {
    let mut img = hdr_image(13, 7);
    img.set(1, 1, Rgb::new(f32::NAN, f32::INFINITY, -0.0));
    img.set(0, 0, Rgb::new(1e-30, -5e6, 3.0e38));
    let p = scratch("float.exr");
    write_image(&p, &img, &WriteOptions { exr_precision: ExrPrecision::Float, ..Default::default() })
        .unwrap();
    let back = read_image(&p).unwrap();
    assert!(same_bits(&img, &back));
    // The default precision is Float.
    assert_eq!(WriteOptions::default().exr_precision, ExrPrecision::Float);
    let p2 = scratch("default.exr");
    write_image(&p2, &img, &WriteOptions::default()).unwrap();
    assert!(same_bits(&img, &read_image(&p2).unwrap()));
}

#[test]
fn exr_half_round_trip_within_half_precision() {
    let img = hdr_image(11, 6);
    let p = scratch("half.exr");
    write_image(&p, &img, &WriteOptions { exr_precision: ExrPrecision::Half, ..Default::default() }).unwrap();
    let back = read_image(&p).unwrap();
    assert_eq!((back.width, back.height), (11, 6));
    for (a, b) in img.pixels.iter().zip(&back.pixels) {
        for (u, v) in a.to_array().into_iter().zip(b.to_array()) {
            // Half has an 11-bit significand; below 2^-14 it is subnormal (absolute error).
            let tol = u.abs() * (1.0 / 2048.0) + 6.0e-8;
            assert!((u - v).abs() <= tol, "{u} read back as {v}");
        }
    }
    // Half is really half: a value that needs more than 11 bits is rounded.
    assert_ne!(back.get(3, 2), img.get(3, 2));
}

#[test]
fn exr_write_applies_exposure_but_no_tone_curve() {
    let img = hdr_image(4, 4);
    let p = scratch("exposed.exr");
    let tone = ToneSettings { exposure: 2.0, tonemap: ToneMap::Filmic };
    write_image(&p, &img, &WriteOptions { tone, exr_precision: ExrPrecision::Float }).unwrap();
    let back = read_image(&p).unwrap();
    for (a, b) in img.pixels.iter().zip(&back.pixels) {
        assert_eq!(*a * 4.0, *b);
    }
}

#[test]
fn exr_luminance_only_is_replicated() {
    use exr::prelude::*;
    let p = scratch("luma.exr");
    let channels = SpecificChannels::build()
        .with_channel("Y")
        .with_pixel_fn(|pos: Vec2<usize>| (f16::from_f32(pos.x() as f32 + 10.0 * pos.y() as f32),));
    Image::from_channels((3, 2), channels).write().to_file(&p).unwrap();
    let img = read_image(&p).unwrap();
    assert_eq!((img.width, img.height), (3, 2));
    assert_eq!(img.get(2, 1), Rgb::splat(12.0));
    assert_eq!(img.get(1, 0), Rgb::splat(1.0));
}

#[test]
fn exr_without_colour_channels_is_an_error_naming_them() {
    use exr::prelude::*;
    let p = scratch("depth.exr");
    let channels = SpecificChannels::build().with_channel("Z").with_pixel_fn(|_: Vec2<usize>| (1.0f32,));
    Image::from_channels((2, 2), channels).write().to_file(&p).unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(e.contains("depth.exr") && e.contains('Z'), "{e}");
}

#[test]
fn pfm_round_trip_is_exact_and_keeps_orientation() {
    let mut img = hdr_image(6, 4);
    img.set(0, 0, Rgb::new(123.0, 456.0, 789.0));
    img.set(5, 3, Rgb::new(f32::NAN, f32::NEG_INFINITY, -1.5));
    let p = scratch("round.pfm");
    write_image(&p, &img, &WriteOptions::default()).unwrap();
    let back = read_image(&p).unwrap();
    assert!(same_bits(&img, &back));
    assert_eq!(back.get(0, 0), Rgb::new(123.0, 456.0, 789.0));

    // On disk: little-endian, negative scale, and the first row stored is the bottom one.
    let bytes = std::fs::read(&p).unwrap();
    let header = b"PF\n6 4\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    assert_eq!(bytes.len(), header.len() + 6 * 4 * 12);
    let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
    assert_eq!(first, img.get(0, 3).x);
    let top_left_offset = header.len() + 3 * 6 * 12;
    let tl = f32::from_le_bytes(bytes[top_left_offset..top_left_offset + 4].try_into().unwrap());
    assert_eq!(tl, 123.0);
}

#[test]
fn pfm_big_endian_grey_with_scale() {
    // 2x2 grey, big-endian (positive scale), scale 2: samples are multiplied by it.
    let mut bytes = b"Pf\n2 2\n2.0\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, 4.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let p = scratch("grey_be.pfm");
    std::fs::write(&p, &bytes).unwrap();
    let img = read_image(&p).unwrap();
    // Bottom row first: (0,1)=1, (1,1)=2, (0,0)=3, (1,0)=4, times 2.
    assert_eq!(img.get(0, 1), Rgb::splat(2.0));
    assert_eq!(img.get(1, 1), Rgb::splat(4.0));
    assert_eq!(img.get(0, 0), Rgb::splat(6.0));
    assert_eq!(img.get(1, 0), Rgb::splat(8.0));
    // Upper-case extension works too, and the raw reader reads float formats the same.
    let p2 = scratch("GREY_BE.PFM");
    std::fs::write(&p2, &bytes).unwrap();
    assert_eq!(read_image_raw(&p2).unwrap(), img);
}

#[test]
fn pfm_write_applies_exposure() {
    let img = hdr_image(3, 3);
    let p = scratch("exposed.pfm");
    let tone = ToneSettings { exposure: -1.0, tonemap: ToneMap::Reinhard };
    write_image(&p, &img, &WriteOptions { tone, ..Default::default() }).unwrap();
    let back = read_image(&p).unwrap();
    for (a, b) in img.pixels.iter().zip(&back.pixels) {
        assert_eq!(*a * 0.5, *b);
    }
}

#[test]
fn radiance_hdr_written_by_the_image_crate_reads_back() {
    let (w, h) = (40usize, 5usize); // wide enough for the encoder's run-length scan lines
    let img = HdrImage::from_fn(w, h, |x, y| {
        Rgb::new(0.01 + x as f32 * 0.5, 100.0 / (1.0 + y as f32), if (x + y) % 2 == 0 { 0.25 } else { 4.0 })
    });
    let data: Vec<image::Rgb<f32>> = img.pixels.iter().map(|c| image::Rgb(c.to_array())).collect();
    let p = scratch("encoder.hdr");
    let f = std::fs::File::create(&p).unwrap();
    image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(f)).encode(&data, w, h).unwrap();
    let back = read_image(&p).unwrap();
    assert_eq!((back.width, back.height), (w, h));
    for (a, b) in img.pixels.iter().zip(&back.pixels) {
        // RGBE: 8-bit mantissas under the largest channel's exponent.
        let tol = a.max_element() / 128.0;
        assert!((*a - *b).abs().max_element() <= tol, "{a} vs {b}");
    }
    assert!(back.get(0, 0).y > back.get(0, 4).y, "rows flipped");

    // And through write_image, with exposure, negative and NaN values made safe.
    let mut img2 = img.clone();
    img2.set(1, 1, Rgb::new(-1.0, f32::NAN, 1.0));
    let p2 = scratch("write.hdr");
    let tone = ToneSettings { exposure: 1.0, tonemap: ToneMap::Clamp };
    write_image(&p2, &img2, &WriteOptions { tone, ..Default::default() }).unwrap();
    let back2 = read_image(&p2).unwrap();
    assert_eq!(back2.get(1, 1), Rgb::new(0.0, 0.0, 2.0));
    let (a, b) = (img2.get(5, 3) * 2.0, back2.get(5, 3));
    assert!((a - b).abs().max_element() <= a.max_element() / 128.0);
}

#[test]
fn jpeg_reads_back_close_to_what_was_encoded() {
    use image::ImageEncoder;
    let (w, h) = (32u32, 16u32);
    let rgb = image::RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 8) as u8, (y * 16) as u8, 128]));
    let p = scratch("smooth.jpg");
    let f = std::fs::File::create(&p).unwrap();
    image::codecs::jpeg::JpegEncoder::new_with_quality(std::io::BufWriter::new(f), 100)
        .write_image(rgb.as_raw(), w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    let raw = read_image_raw(&p).unwrap();
    let lin = read_image(&p).unwrap();
    assert_eq!((raw.width, raw.height), (32, 16));
    for y in 0..h {
        for x in 0..w {
            let want = Rgb::from_array(rgb.get_pixel(x, y).0.map(|v| v as f32 / 255.0));
            let got = raw.get(x as usize, y as usize);
            assert!((want - got).abs().max_element() < 0.05, "({x},{y}): {want} vs {got}");
            let l = lin.get(x as usize, y as usize);
            assert!((l.y - srgb_decode(got.y)).abs() < 1e-6);
        }
    }
    // Grey JPEG: replicated.
    let p = scratch("grey.JPEG");
    let grey = image::GrayImage::from_fn(w, h, |x, _| image::Luma([(x * 8) as u8]));
    let f = std::fs::File::create(&p).unwrap();
    image::codecs::jpeg::JpegEncoder::new_with_quality(std::io::BufWriter::new(f), 95)
        .write_image(grey.as_raw(), w, h, image::ExtendedColorType::L8)
        .unwrap();
    let g = read_image_raw(&p).unwrap();
    assert!(g.pixels.iter().all(|c| c.x == c.y && c.y == c.z));
}

#[test]
fn png_rgba8_helper_writes_what_it_is_given() {
    let (w, h) = (3u32, 2u32);
    let data: Vec<u8> = (0..w * h * 4).map(|i| (i * 10) as u8).collect();
    let p = scratch("helper.png");
    write_png_rgba8(&p, w, h, &data).unwrap();
    let back = read_image_raw(&p).unwrap();
    let px = back.get(2, 1); // index 5 -> bytes 20..24
    assert_eq!(px, Rgb::new(200.0, 210.0, 220.0) / 255.0);
    let e = write_png_rgba8(&scratch("short.png"), w, h, &data[1..]).unwrap_err().to_string();
    assert!(e.contains("short.png"), "{e}");
    assert!(write_png_rgba8(&scratch("empty.png"), 0, 2, &[]).is_err());
}

#[test]
fn writing_empty_inconsistent_or_unknown_images_fails_with_the_file_name() {
    let opts = WriteOptions::default();
    for ext in ["png", "exr", "pfm", "hdr"] {
        let p = scratch(&format!("empty.{ext}"));
        let e = write_image(&p, &HdrImage::new(0, 4), &opts).unwrap_err().to_string();
        assert!(e.contains(&format!("empty.{ext}")) && e.contains("empty"), "{e}");
        assert!(!p.exists(), "{ext}: nothing should be created");
        let bad = HdrImage { width: 2, height: 2, pixels: vec![Rgb::ZERO; 3] };
        let e = write_image(&scratch(&format!("bad.{ext}")), &bad, &opts).unwrap_err().to_string();
        assert!(e.contains(&format!("bad.{ext}")), "{e}");
    }
    let e = write_image(&scratch("x.tga"), &ldr_image(2, 2), &opts).unwrap_err().to_string();
    assert!(e.contains("x.tga") && e.contains(".png") && e.contains(".pfm"), "{e}");
    let e = write_image(&scratch("x.jpg"), &ldr_image(2, 2), &opts).unwrap_err().to_string();
    assert!(e.contains("x.jpg"), "{e}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    for ext in ["png", "jpg", "hdr", "exr", "pfm"] {
        let p = scratch(&format!("does-not-exist.{ext}"));
        let e = read_image(&p).unwrap_err();
        assert!(matches!(e, prism_core::CoreError::Io { .. }), "{ext}: {e:?}");
        assert!(e.to_string().contains("does-not-exist"), "{e}");
    }
}
