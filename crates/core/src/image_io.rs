//! Reading and writing image files: PNG, JPEG, TGA, Radiance HDR, OpenEXR and PFM.
//!
//! The format is chosen by the file extension, ignoring ASCII case:
//!
//! | extension | read | write |
//! | --- | --- | --- |
//! | `.png` | 8- or 16-bit grey/RGB, with or without alpha (alpha dropped) | 8-bit RGB, tone mapped and sRGB-encoded |
//! | `.jpg`, `.jpeg` | 8-bit grey/RGB | no |
//! | `.tga` | Truevision TGA, 8-bit grey/RGB(A), RLE or not | no |
//! | `.hdr` | Radiance RGBE (linear) | Radiance RGBE (linear, exposure applied) |
//! | `.exr` | first layer: R, G, B, or Y alone (f16, f32 or u32 samples) | RGB, half or float, exposure applied, ZIP compression |
//! | `.pfm` | `PF` colour or `Pf` grey, either endianness | `PF` colour, little-endian |
//!
//! Every [`HdrImage`] is linear RGB with row 0 at the top. Integer samples of PNG, JPEG and
//! TGA files (8- *and* 16-bit) are taken to be sRGB-encoded and are decoded to linear by
//! [`read_image`]; [`read_image_raw`] instead returns them as stored, scaled to [0, 1], for
//! masks and data textures. Float formats (HDR, EXR, PFM) are linear and read the same
//! way by both.
//!
//! Errors are one line, naming the file and what is wrong. Headers are checked before
//! anything is allocated for the pixels: an image wider or taller than
//! [`MAX_IMAGE_DIMENSION`], with more than [`MAX_IMAGE_PIXELS`] pixels, or whose header
//! promises more data than the file can hold, is rejected; so is an image with zero width
//! or height, on reading and on writing. NaN and infinite samples in float files are data
//! and are returned as they are.
//!
//! Details of the readers:
//! * EXR: the first layer's data window becomes the image (the display window and the
//!   data window's offset are ignored); R, G and B are used when all three exist, else a
//!   lone Y is replicated; luminance/chroma (Y, RY, BY), deep and subsampled images are
//!   rejected. Only the largest resolution level of a mip-mapped file is read.
//! * PFM: rows are stored bottom to top; a negative scale means little-endian; a scale
//!   magnitude other than 1 multiplies every sample (as pbrt does); the file must end
//!   exactly where the pixels do.
//! * JPEG: a file with no end-of-image marker after its last scan is rejected as
//!   truncated (the decoder would otherwise fill the missing part in silently).

use std::fmt::Display;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use crate::color::{Rgb, srgb_decode, srgb_encode, to_u8};
use crate::error::{CoreError, Result};
use crate::hdr_image::HdrImage;
use crate::tonemap::ToneSettings;

/// The largest width or height accepted when reading.
pub const MAX_IMAGE_DIMENSION: usize = 32_768;
/// The largest pixel count accepted when reading (16384 x 16384; 3 GiB as an [`HdrImage`]).
pub const MAX_IMAGE_PIXELS: usize = 1 << 28;
/// The most the image crate's decoders may allocate for one image.
const MAX_DECODER_ALLOC: u64 = 2 << 30;
/// The most bytes a PFM header may take (magic, width, height and scale).
const PFM_MAX_HEADER: usize = 256;

/// File extensions [`read_image`] understands (lower case, without the dot).
pub const READ_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "tga", "hdr", "exr", "pfm"];
/// File extensions [`write_image`] understands (lower case, without the dot).
pub const WRITE_EXTENSIONS: &[&str] = &["png", "exr", "pfm", "hdr"];

/// Sample type of the colour channels of a written EXR file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ExrPrecision {
    /// 16-bit half floats: half the size, about 3 significant digits, values above 65504
    /// become infinite.
    Half,
    /// 32-bit floats: the image exactly as rendered. The default, because a renderer's EXR
    /// output is usually the reference that other images are compared against.
    #[default]
    Float,
}

/// How [`write_image`] writes a file.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WriteOptions {
    /// Exposure and tone curve. PNG files get both; the linear formats (EXR, PFM, HDR) get
    /// the exposure only, so they stay scene-linear. The default changes nothing.
    pub tone: ToneSettings,
    /// Sample type of EXR files; [`ExrPrecision::Float`] by default.
    pub exr_precision: ExrPrecision,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Png,
    Jpeg,
    Tga,
    Hdr,
    Exr,
    Pfm,
}

fn kind_of(path: &Path, writing: bool) -> Result<Kind> {
    let supported = if writing { WRITE_EXTENSIONS } else { READ_EXTENSIONS };
    let list = supported.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ");
    let verb = if writing { "writing" } else { "reading" };
    let Some(ext) = path.extension().and_then(|e| e.to_str()) else {
        return Err(CoreError::format(
            path,
            format!("no file extension to tell the image format (supported for {verb}: {list})"),
        ));
    };
    let kind = match ext.to_ascii_lowercase().as_str() {
        "png" => Some(Kind::Png),
        "jpg" | "jpeg" if !writing => Some(Kind::Jpeg),
        "tga" if !writing => Some(Kind::Tga),
        "hdr" => Some(Kind::Hdr),
        "exr" => Some(Kind::Exr),
        "pfm" => Some(Kind::Pfm),
        _ => None,
    };
    kind.ok_or_else(|| {
        CoreError::format(
            path,
            format!("unsupported image extension \".{ext}\" for {verb} (supported: {list})"),
        )
    })
}

/// Reads an image file as linear RGB; 8- and 16-bit PNG and JPEG samples are sRGB-decoded.
///
/// Grey images are replicated to RGB and alpha is dropped. See the [module docs](self) for
/// the formats and limits.
pub fn read_image(path: &Path) -> Result<HdrImage> {
    read_image_with(path, true)
}

/// Like [`read_image`], but PNG and JPEG samples are returned as stored (divided by 255 or
/// 65535), without sRGB decoding: for masks, normal maps and other data. Float formats
/// are read exactly as by [`read_image`].
pub fn read_image_raw(path: &Path) -> Result<HdrImage> {
    read_image_with(path, false)
}

fn read_image_with(path: &Path, decode_srgb: bool) -> Result<HdrImage> {
    let img = match kind_of(path, false)? {
        Kind::Png => read_with_image_crate(path, image::ImageFormat::Png, "PNG", decode_srgb),
        Kind::Jpeg => read_with_image_crate(path, image::ImageFormat::Jpeg, "JPEG", decode_srgb),
        Kind::Tga => read_with_image_crate(path, image::ImageFormat::Tga, "TGA", decode_srgb),
        Kind::Hdr => read_with_image_crate(path, image::ImageFormat::Hdr, "Radiance HDR", decode_srgb),
        Kind::Exr => read_exr(path),
        Kind::Pfm => read_pfm(path),
    }?;
    debug_assert_eq!(img.pixels.len(), img.width * img.height);
    Ok(img)
}

/// Writes `img` to `path` in the format of its extension (see the [module docs](self)).
///
/// * `.png`: exposure and tone curve from `opts.tone`, then sRGB encoding, 8-bit RGB.
/// * `.exr`: linear RGB times `2^exposure`, no tone curve, half or float per
///   `opts.exr_precision`, ZIP-compressed scan lines.
/// * `.pfm`: linear RGB times `2^exposure`, 32-bit little-endian floats, rows bottom to top.
/// * `.hdr`: linear RGB times `2^exposure` as Radiance RGBE; RGBE cannot hold negative or
///   NaN values (written as 0) nor values above about 1e38 (clamped).
///
/// The file is written in place; callers wanting atomic replacement write to a temporary
/// name and rename.
pub fn write_image(path: &Path, img: &HdrImage, opts: &WriteOptions) -> Result<()> {
    let kind = kind_of(path, true)?;
    check_writable(path, img)?;
    match kind {
        Kind::Png => write_png(path, img, &opts.tone),
        Kind::Exr => write_exr(path, img, opts.tone.scale(), opts.exr_precision),
        Kind::Pfm => write_pfm(path, img, opts.tone.scale()),
        Kind::Hdr => write_hdr(path, img, opts.tone.scale()),
        Kind::Jpeg | Kind::Tga => unreachable!("kind_of rejects JPEG and TGA for writing"),
    }
}

/// Writes 8-bit RGBA pixels (row-major, row 0 at the top, already display-encoded) as a PNG:
/// for pictures of histograms, masks and other diagnostics.
pub fn write_png_rgba8(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(CoreError::format(path, format!("cannot write an empty image ({width}x{height})")));
    }
    let expected = width as u64 * height as u64 * 4;
    if rgba.len() as u64 != expected {
        return Err(CoreError::format(
            path,
            format!("{width}x{height} RGBA needs {expected} bytes but {} were given", rgba.len()),
        ));
    }
    encode_png(path, width, height, rgba, image::ExtendedColorType::Rgba8)
}

// ---------------------------------------------------------------------------------------
// Shared checks and error conversion.

/// Replaces line breaks so that every error stays on one line.
fn one_line(msg: impl Display) -> String {
    let s = msg.to_string();
    let s = s.trim();
    s.replace("\r\n", "; ").replace(['\n', '\r'], "; ")
}

fn check_dimensions(path: &Path, what: &str, width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(CoreError::format(path, format!("{what} image is empty ({width}x{height})")));
    }
    if width > MAX_IMAGE_DIMENSION || height > MAX_IMAGE_DIMENSION {
        return Err(CoreError::format(
            path,
            format!(
                "{what} image is {width}x{height}, larger than the limit of {MAX_IMAGE_DIMENSION} on a side"
            ),
        ));
    }
    if width * height > MAX_IMAGE_PIXELS {
        return Err(CoreError::format(
            path,
            format!(
                "{what} image is {width}x{height} = {} pixels, more than the limit of {MAX_IMAGE_PIXELS}",
                width * height
            ),
        ));
    }
    Ok(())
}

fn check_writable(path: &Path, img: &HdrImage) -> Result<()> {
    let (w, h) = (img.width, img.height);
    if w == 0 || h == 0 {
        return Err(CoreError::format(path, format!("cannot write an empty image ({w}x{h})")));
    }
    if w.checked_mul(h) != Some(img.pixels.len()) {
        return Err(CoreError::format(
            path,
            format!("cannot write a {w}x{h} image that holds {} pixels", img.pixels.len()),
        ));
    }
    Ok(())
}

/// Runs a decoder, turning a panic inside a dependency (a bug it has on malformed input)
/// into an error naming the file, so one bad file cannot take a whole render down.
fn guard_panics<T>(path: &Path, what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".to_string());
            Err(CoreError::format(
                path,
                format!("malformed {what} file (the decoder panicked: {})", one_line(msg)),
            ))
        }
    }
}

fn image_error(path: &Path, what: &str, e: image::ImageError) -> CoreError {
    use image::ImageError as E;
    match e {
        E::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            CoreError::format(path, format!("{what} file is truncated ({})", one_line(io)))
        }
        E::IoError(io) => CoreError::io(path, io),
        E::Limits(l) => CoreError::format(
            path,
            format!(
                "{what} image is too large to decode ({}; limits: {MAX_IMAGE_DIMENSION} on a side, {} MiB)",
                one_line(l),
                MAX_DECODER_ALLOC >> 20
            ),
        ),
        other => CoreError::format(path, format!("invalid {what} file: {}", one_line(other))),
    }
}

fn exr_error(path: &Path, e: exr::error::Error) -> CoreError {
    match e {
        exr::error::Error::Io(io) => CoreError::io(path, io),
        // The exr crate reports every unexpected end of file this way.
        exr::error::Error::Invalid(m) if m.contains("missing bytes") => {
            CoreError::format(path, format!("EXR file is truncated or damaged ({})", one_line(m)))
        }
        other => CoreError::format(path, format!("invalid EXR file: {}", one_line(other))),
    }
}

// ---------------------------------------------------------------------------------------
// PNG, JPEG and Radiance HDR through the image crate.

fn read_with_image_crate(
    path: &Path,
    format: image::ImageFormat,
    what: &str,
    decode_srgb: bool,
) -> Result<HdrImage> {
    if format == image::ImageFormat::Jpeg {
        // The JPEG decoder fills in a missing end of scan data instead of failing, which
        // would turn a truncated texture into a silently grey one: check first.
        let bytes = std::fs::read(path).map_err(|e| CoreError::io(path, e))?;
        if !jpeg_scan_is_complete(&bytes) {
            return Err(CoreError::format(
                path,
                "JPEG file is truncated (no end-of-image marker after the last scan)",
            ));
        }
        decode_with_image_crate(path, std::io::Cursor::new(bytes), format, what, decode_srgb)
    } else {
        let file = File::open(path).map_err(|e| CoreError::io(path, e))?;
        decode_with_image_crate(path, BufReader::new(file), format, what, decode_srgb)
    }
}

/// Whether an end-of-image marker (FF D9) follows the last start-of-scan marker (FF DA).
///
/// Entropy-coded data never contains FF followed by anything but 00 or a restart marker,
/// so after the last scan header the first FF D9 is the end of the image; a file cut short
/// has none. A file without any scan is left for the decoder to reject.
fn jpeg_scan_is_complete(bytes: &[u8]) -> bool {
    match bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]) {
        None => true,
        Some(sos) => bytes[sos + 2..].windows(2).any(|w| w == [0xFF, 0xD9]),
    }
}

fn decode_with_image_crate<R: std::io::BufRead + Seek>(
    path: &Path,
    input: R,
    format: image::ImageFormat,
    what: &str,
    decode_srgb: bool,
) -> Result<HdrImage> {
    let mut reader = image::ImageReader::with_format(input, format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_DIMENSION as u32);
    limits.max_image_height = Some(MAX_IMAGE_DIMENSION as u32);
    limits.max_alloc = Some(MAX_DECODER_ALLOC);
    reader.limits(limits);
    let decoded = guard_panics(path, what, || {
        use image::ImageDecoder;
        let decoder = reader.into_decoder().map_err(|e| image_error(path, what, e))?;
        // The header alone tells the size: refuse before the pixel buffer is allocated.
        let (w, h) = decoder.dimensions();
        check_dimensions(path, what, w as usize, h as usize)?;
        if decoder.total_bytes() > MAX_DECODER_ALLOC {
            return Err(CoreError::format(
                path,
                format!(
                    "{what} image {w}x{h} needs {} MiB to decode, more than the limit of {} MiB",
                    decoder.total_bytes() >> 20,
                    MAX_DECODER_ALLOC >> 20
                ),
            ));
        }
        image::DynamicImage::from_decoder(decoder).map_err(|e| image_error(path, what, e))
    })?;
    let (width, height) = (decoded.width() as usize, decoded.height() as usize);
    check_dimensions(path, what, width, height)?;

    use image::DynamicImage as D;
    let pixels: Vec<Rgb> = match decoded {
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
            let lut: Vec<f32> = (0..=255u8)
                .map(|v| {
                    let x = v as f32 / 255.0;
                    if decode_srgb { srgb_decode(x) } else { x }
                })
                .collect();
            let buf = decoded.into_rgb8();
            buf.pixels()
                .map(|p| Rgb::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
                .collect()
        }
        D::ImageLuma16(_) | D::ImageLumaA16(_) | D::ImageRgb16(_) | D::ImageRgba16(_) => {
            let f = |v: u16| {
                let x = v as f32 / 65535.0;
                if decode_srgb { srgb_decode(x) } else { x }
            };
            let buf = decoded.into_rgb16();
            buf.pixels().map(|p| Rgb::new(f(p[0]), f(p[1]), f(p[2]))).collect()
        }
        // Float images (Radiance HDR) are linear already.
        other => other.into_rgb32f().pixels().map(|p| Rgb::from_array(p.0)).collect(),
    };
    Ok(HdrImage { width, height, pixels })
}

fn encode_png(
    path: &Path,
    width: u32,
    height: u32,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<()> {
    use image::ImageEncoder;
    let file = File::create(path).map_err(|e| CoreError::io(path, e))?;
    let mut out = BufWriter::new(file);
    image::codecs::png::PngEncoder::new(&mut out).write_image(data, width, height, color).map_err(
        |e| match e {
            image::ImageError::IoError(io) => CoreError::io(path, io),
            other => CoreError::format(path, format!("cannot encode PNG: {}", one_line(other))),
        },
    )?;
    out.flush().map_err(|e| CoreError::io(path, e))
}

fn png_size(path: &Path, img: &HdrImage) -> Result<(u32, u32)> {
    match (u32::try_from(img.width), u32::try_from(img.height)) {
        (Ok(w), Ok(h)) => Ok((w, h)),
        _ => {
            Err(CoreError::format(path, format!("{}x{} is too large for this format", img.width, img.height)))
        }
    }
}

fn write_png(path: &Path, img: &HdrImage, tone: &ToneSettings) -> Result<()> {
    let (w, h) = png_size(path, img)?;
    let mut bytes = Vec::with_capacity(img.pixels.len() * 3);
    for &c in &img.pixels {
        let d = tone.apply(c);
        bytes.extend_from_slice(&[to_u8(srgb_encode(d.x)), to_u8(srgb_encode(d.y)), to_u8(srgb_encode(d.z))]);
    }
    encode_png(path, w, h, &bytes, image::ExtendedColorType::Rgb8)
}

fn write_hdr(path: &Path, img: &HdrImage, scale: f32) -> Result<()> {
    // RGBE stores a shared exponent in 8 bits (2^-128 .. 2^127): keep values inside it.
    let rgbe_safe = |v: f32| {
        let v = v * scale;
        if v.is_nan() || v <= 1e-37 { 0.0 } else { v.min(1e38) }
    };
    let data: Vec<image::Rgb<f32>> =
        img.pixels.iter().map(|c| image::Rgb([rgbe_safe(c.x), rgbe_safe(c.y), rgbe_safe(c.z)])).collect();
    let file = File::create(path).map_err(|e| CoreError::io(path, e))?;
    let mut out = BufWriter::new(file);
    image::codecs::hdr::HdrEncoder::new(&mut out).encode(&data, img.width, img.height).map_err(
        |e| match e {
            image::ImageError::IoError(io) => CoreError::io(path, io),
            other => CoreError::format(path, format!("cannot encode Radiance HDR: {}", one_line(other))),
        },
    )?;
    out.flush().map_err(|e| CoreError::io(path, e))
}

// ---------------------------------------------------------------------------------------
// OpenEXR through the exr crate.

fn read_exr(path: &Path) -> Result<HdrImage> {
    let file_len = std::fs::metadata(path).map_err(|e| CoreError::io(path, e))?.len();
    // Headers first, so that a lying header is caught before pixel memory is allocated.
    let meta = guard_panics(path, "EXR", || {
        exr::meta::MetaData::read_from_file(path, false).map_err(|e| exr_error(path, e))
    })?;
    let Some(header) = meta.headers.first() else {
        return Err(CoreError::format(path, "EXR file has no layers"));
    };
    if header.deep {
        return Err(CoreError::format(path, "deep EXR images are not supported"));
    }
    let (width, height) = (header.layer_size.width(), header.layer_size.height());
    check_dimensions(path, "EXR", width, height)?;
    // Every chunk has an 8-byte entry in the offset table and at least an 8-byte chunk
    // header, so a file smaller than that cannot hold what its headers describe.
    let chunks: u64 = meta.headers.iter().map(|h| h.chunk_count as u64).sum();
    let min_len = chunks.saturating_mul(16);
    if file_len < min_len {
        return Err(CoreError::format(
            path,
            format!(
                "EXR file is truncated: its header describes {width}x{height} pixels in {chunks} chunks, \
                 which need at least {min_len} bytes, but the file has {file_len}"
            ),
        ));
    }

    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    let find = |n: &str| header.channels.list.iter().find(|c| c.name.eq(n));
    let rgb = [find("R"), find("G"), find("B")];
    let use_rgb = rgb.iter().all(Option::is_some);
    let used: Vec<_> = if use_rgb {
        rgb.iter().flatten().copied().collect()
    } else if let Some(y) = find("Y") {
        if find("RY").is_some() || find("BY").is_some() {
            return Err(CoreError::format(path, "luminance/chroma (Y, RY, BY) EXR images are not supported"));
        }
        vec![y]
    } else {
        return Err(CoreError::format(
            path,
            format!(
                "EXR first layer has no R, G, B or Y channels (it has: {})",
                if names.is_empty() { "none".to_string() } else { names.join(", ") }
            ),
        ));
    };
    if let Some(c) = used.iter().find(|c| c.sampling != exr::math::Vec2(1, 1)) {
        return Err(CoreError::format(
            path,
            format!("EXR channel {} is subsampled, which is not supported", c.name),
        ));
    }

    use exr::prelude::{ReadChannels, ReadLayers, ReadSpecificChannel, read};
    fn create(size: exr::math::Vec2<usize>) -> HdrImage {
        HdrImage::new(size.width(), size.height())
    }
    let img = guard_panics(path, "EXR", || {
        let r = read().no_deep_data().largest_resolution_level();
        let img = if use_rgb {
            r.specific_channels()
                .required("R")
                .required("G")
                .required("B")
                .collect_pixels(
                    |size, _| create(size),
                    |img: &mut HdrImage, p, (r, g, b): (f32, f32, f32)| {
                        img.set(p.x(), p.y(), Rgb::new(r, g, b))
                    },
                )
                .first_valid_layer()
                .all_attributes()
                .from_file(path)
                .map(|i| i.layer_data.channel_data.pixels)
        } else {
            r.specific_channels()
                .required("Y")
                .collect_pixels(
                    |size, _| create(size),
                    |img: &mut HdrImage, p, (y,): (f32,)| img.set(p.x(), p.y(), Rgb::splat(y)),
                )
                .first_valid_layer()
                .all_attributes()
                .from_file(path)
                .map(|i| i.layer_data.channel_data.pixels)
        };
        img.map_err(|e| exr_error(path, e))
    })?;
    if img.width != width || img.height != height {
        return Err(CoreError::format(
            path,
            format!("EXR decoded to {}x{} but its header says {width}x{height}", img.width, img.height),
        ));
    }
    Ok(img)
}

fn write_exr(path: &Path, img: &HdrImage, scale: f32, precision: ExrPrecision) -> Result<()> {
    use exr::prelude::{Encoding, Image, SpecificChannels, WritableImage, f16};
    let size = (img.width, img.height);
    let px = |p: exr::math::Vec2<usize>| {
        let c = img.get(p.x(), p.y());
        if scale == 1.0 { c } else { c * scale }
    };
    let result = match precision {
        ExrPrecision::Float => {
            let channels = SpecificChannels::rgb(|p| {
                let c = px(p);
                (c.x, c.y, c.z)
            });
            Image::from_encoded_channels(size, Encoding::SMALL_LOSSLESS, channels).write().to_file(path)
        }
        ExrPrecision::Half => {
            let channels = SpecificChannels::rgb(|p| {
                let c = px(p);
                (f16::from_f32(c.x), f16::from_f32(c.y), f16::from_f32(c.z))
            });
            Image::from_encoded_channels(size, Encoding::SMALL_LOSSLESS, channels).write().to_file(path)
        }
    };
    result.map_err(|e| match e {
        exr::error::Error::Io(io) => CoreError::io(path, io),
        other => CoreError::format(path, format!("cannot write EXR: {}", one_line(other))),
    })
}

// ---------------------------------------------------------------------------------------
// PFM (portable float map), by hand.

#[derive(Clone, Copy, Debug, PartialEq)]
struct PfmHeader {
    /// 3 for "PF", 1 for "Pf".
    channels: usize,
    width: usize,
    height: usize,
    /// Negative: little-endian. Its magnitude scales the samples.
    scale: f32,
    /// Bytes up to and including the single whitespace after the scale.
    len: usize,
}

fn is_pfm_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r')
}

/// Parses the header at the start of `bytes` (which may hold more than the header).
fn parse_pfm_header(bytes: &[u8]) -> std::result::Result<PfmHeader, String> {
    let channels = match bytes.get(..2) {
        Some(b"PF") => 3,
        Some(b"Pf") => 1,
        _ => return Err("not a PFM file: it must start with \"PF\" (colour) or \"Pf\" (grey)".into()),
    };
    let truncated = || "PFM header is truncated (or longer than 256 bytes)".to_string();
    let labels = ["width", "height", "scale"];
    let mut tokens = [""; 3];
    let mut pos = 2;
    for (i, label) in labels.iter().enumerate() {
        let ws_start = pos;
        while pos < bytes.len() && is_pfm_space(bytes[pos]) {
            pos += 1;
        }
        if pos >= bytes.len() {
            return Err(truncated());
        }
        if pos == ws_start {
            let after = if i == 0 { "the \"PF\"/\"Pf\" magic" } else { labels[i - 1] };
            return Err(format!("bad PFM header: expected whitespace after {after}"));
        }
        let start = pos;
        while pos < bytes.len() && !is_pfm_space(bytes[pos]) {
            pos += 1;
        }
        if pos >= bytes.len() {
            return Err(truncated());
        }
        tokens[i] = std::str::from_utf8(&bytes[start..pos])
            .map_err(|_| format!("bad PFM header: the {label} is not text"))?;
    }
    let dim = |label: &str, t: &str| {
        if !t.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!("bad PFM {label} {t:?} (expected a non-negative integer)"));
        }
        t.parse::<usize>().map_err(|_| format!("PFM {label} {t:?} is out of range"))
    };
    let width = dim("width", tokens[0])?;
    let height = dim("height", tokens[1])?;
    let scale: f32 =
        tokens[2].parse().map_err(|_| format!("bad PFM scale {:?} (expected a number)", tokens[2]))?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(format!("bad PFM scale {:?} (must be finite and non-zero)", tokens[2]));
    }
    Ok(PfmHeader { channels, width, height, scale, len: pos + 1 })
}

fn read_pfm(path: &Path) -> Result<HdrImage> {
    let mut file = File::open(path).map_err(|e| CoreError::io(path, e))?;
    let file_len = file.metadata().map_err(|e| CoreError::io(path, e))?.len();
    let mut head = Vec::with_capacity(PFM_MAX_HEADER);
    (&mut file).take(PFM_MAX_HEADER as u64).read_to_end(&mut head).map_err(|e| CoreError::io(path, e))?;
    let h = parse_pfm_header(&head).map_err(|m| CoreError::format(path, m))?;
    let (w, ht) = (h.width, h.height);
    if w == 0 || ht == 0 {
        return Err(CoreError::format(path, format!("PFM image is empty ({w}x{ht})")));
    }
    // Compare with the file length before allocating anything for the pixels.
    let kind = if h.channels == 3 { "colour" } else { "grey" };
    let available = file_len.saturating_sub(h.len as u64);
    let needed = (w as u64).checked_mul(ht as u64).and_then(|n| n.checked_mul(h.channels as u64 * 4));
    match needed {
        Some(n) if n == available => {}
        Some(n) if n > available => {
            return Err(CoreError::format(
                path,
                format!(
                    "PFM file is truncated: its header says {w}x{ht} {kind} ({n} bytes of pixels) \
                     but only {available} bytes follow the header"
                ),
            ));
        }
        Some(n) => {
            return Err(CoreError::format(
                path,
                format!("PFM file has {} unexpected bytes after the {w}x{ht} {kind} pixels", available - n),
            ));
        }
        None => {
            return Err(CoreError::format(path, format!("PFM header claims an impossible size {w}x{ht}")));
        }
    }
    check_dimensions(path, "PFM", w, ht)?;

    file.seek(SeekFrom::Start(h.len as u64)).map_err(|e| CoreError::io(path, e))?;
    let mut input = BufReader::new(file);

    let little = h.scale < 0.0;
    let factor = h.scale.abs();
    let sample = |b: &[u8]| {
        let b = [b[0], b[1], b[2], b[3]];
        let v = if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
        if factor == 1.0 { v } else { v * factor }
    };
    let mut img = HdrImage::new(w, ht);
    // One row at a time, so the file is never held in memory beside the image.
    let mut row = vec![0u8; w * h.channels * 4];
    for r in 0..ht {
        input.read_exact(&mut row).map_err(|e| CoreError::io(path, e))?;
        // Rows are stored bottom to top.
        let y = ht - 1 - r;
        for (x, px) in row.chunks_exact(h.channels * 4).enumerate() {
            let c = if h.channels == 3 {
                Rgb::new(sample(&px[0..4]), sample(&px[4..8]), sample(&px[8..12]))
            } else {
                Rgb::splat(sample(px))
            };
            img.set(x, y, c);
        }
    }
    Ok(img)
}

fn write_pfm(path: &Path, img: &HdrImage, scale: f32) -> Result<()> {
    let file = File::create(path).map_err(|e| CoreError::io(path, e))?;
    let mut out = BufWriter::new(file);
    let io = |e| CoreError::io(path, e);
    write!(out, "PF\n{} {}\n-1.0\n", img.width, img.height).map_err(io)?;
    let mut row = Vec::with_capacity(img.width * 12);
    for y in (0..img.height).rev() {
        row.clear();
        for &c in &img.pixels[y * img.width..(y + 1) * img.width] {
            let c = if scale == 1.0 { c } else { c * scale };
            for v in c.to_array() {
                row.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.write_all(&row).map_err(io)?;
    }
    out.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_header_parses_both_kinds_and_endiannesses() {
        let h = parse_pfm_header(b"PF\n3 2\n-1.0\nDATA").unwrap();
        assert_eq!(h, PfmHeader { channels: 3, width: 3, height: 2, scale: -1.0, len: 12 });
        let h = parse_pfm_header(b"Pf 10\t20 2.5 x").unwrap();
        assert_eq!(h, PfmHeader { channels: 1, width: 10, height: 20, scale: 2.5, len: 13 });
    }

    #[test]
    fn pfm_header_rejects_bad_tokens() {
        let cases: &[(&[u8], &str)] = &[
            (b"P6\n1 1\n255\n", "must start"),
            (b"PF", "truncated"),
            (b"PF\n1 1\n-1.0", "truncated"),
            (b"PFX 1 1 -1\n", "whitespace after"),
            (b"PF\nabc 1\n-1\n", "width"),
            (b"PF\n1 -1\n-1\n", "height"),
            (b"PF\n1 1\nfoo\n", "scale"),
            (b"PF\n1 1\n0\n", "non-zero"),
            (b"PF\n1 1\nNaN\n", "finite"),
            (b"PF\n1 99999999999999999999999\n-1\n", "out of range"),
        ];
        for (bytes, needle) in cases {
            let e = parse_pfm_header(bytes).unwrap_err();
            assert!(e.contains(needle), "{:?}: {e}", String::from_utf8_lossy(bytes));
        }
    }

    #[test]
    fn extensions_are_case_insensitive_and_unknown_ones_are_listed() {
        assert_eq!(kind_of(Path::new("a/b.PNG"), false).unwrap(), Kind::Png);
        assert_eq!(kind_of(Path::new("b.JpEg"), false).unwrap(), Kind::Jpeg);
        assert_eq!(kind_of(Path::new("b.Exr"), true).unwrap(), Kind::Exr);
        let e = kind_of(Path::new("x.tiff"), false).unwrap_err().to_string();
        assert!(e.contains("x.tiff") && e.contains(".pfm") && e.contains(".exr"), "{e}");
        let e = kind_of(Path::new("x.jpg"), true).unwrap_err().to_string();
        assert!(e.contains("writing") && !e.contains(".jpg,"), "{e}");
        assert!(kind_of(Path::new("noext"), false).unwrap_err().to_string().contains("noext"));
    }

    #[test]
    fn jpeg_completeness_needs_an_end_marker_after_the_last_scan() {
        assert!(jpeg_scan_is_complete(b"\xff\xd8 \xff\xda scan \xff\xd9"));
        assert!(jpeg_scan_is_complete(b"\xff\xd8 \xff\xda scan \xff\xd9 trailing data"));
        // An end marker before the last scan (say, of an embedded thumbnail) does not count.
        assert!(!jpeg_scan_is_complete(b"\xff\xd8 \xff\xd9 \xff\xda scan cut"));
        assert!(!jpeg_scan_is_complete(b"\xff\xd8 \xff\xda scan \xff"));
        // No scan at all: left to the decoder.
        assert!(jpeg_scan_is_complete(b"\xff\xd8"));
    }

    /// TGA textures (most of Bitterli's pbrt-v4 scenes use them) read like PNG: sRGB-decoded,
    /// row 0 at the top, alpha dropped; a truncated file is a one-line error naming it.
    #[test]
    fn tga_reads_like_png_and_truncation_is_an_error() {
        let dir = std::env::temp_dir().join(format!("prism-tga-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.tga");
        let mut img = image::RgbaImage::new(3, 2);
        img.put_pixel(0, 0, image::Rgba([255, 0, 0, 255]));
        img.put_pixel(2, 1, image::Rgba([0, 188, 255, 40]));
        img.save_with_format(&p, image::ImageFormat::Tga).unwrap();
        let got = read_image(&p).unwrap();
        assert_eq!((got.width, got.height), (3, 2));
        assert_eq!(got.get(0, 0), crate::Rgb::new(1.0, 0.0, 0.0));
        let c = got.get(2, 1);
        assert!((c.y - crate::color::srgb_decode(188.0 / 255.0)).abs() < 1e-6 && c.z == 1.0, "{c}");
        assert_eq!(read_image_raw(&p).unwrap().get(2, 1).y, 188.0 / 255.0);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 7]).unwrap();
        let e = read_image(&p).unwrap_err().to_string();
        assert!(e.contains("t.tga") && !e.contains('\n'), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_are_one_line() {
        assert_eq!(one_line("a\nb\r\nc\n"), "a; b; c");
    }
}
