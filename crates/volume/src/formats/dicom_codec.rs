//! DICOM objects that Prism's own slice parser leaves alone, read through dicom-rs
//! (`dicom-object` to parse, `dicom-pixeldata` to decode): compressed transfer syntaxes,
//! deflated and big-endian files, and multi-frame objects (classic, or enhanced CT/MR whose
//! geometry and rescale sit in functional groups).
//!
//! Why two readers: the own parser is small and fast, and its checks and messages for plain
//! files are Prism's behaviour; dicom-rs brings the codecs. Only its pure-Rust ones are
//! built in (JPEG through `jpeg-decoder`, JPEG 2000 through the `openjp2` port, RLE,
//! deflate), so nothing here needs a C library; JPEG-LS, whose only decoder in dicom-rs is
//! the CharLS C++ library, is refused by name. Every frame becomes one [`DicomSlice`], so
//! sorting, spacing checks and rescaling to Hounsfield units stay in
//! [`assemble`](super::dicom::assemble) for both readers.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Once;

use dicom_core::Tag;
use dicom_dictionary_std::tags;
use dicom_object::{InMemDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;

use super::dicom::DicomSlice;
use crate::error::DicomError;

/// The transfer syntaxes decoded here, each with a test file under `tests/dicom/`.
pub const DECODED_SYNTAXES: &[(&str, &str)] = &[
    ("1.2.840.10008.1.2.1.99", "deflated explicit VR little endian"),
    ("1.2.840.10008.1.2.2", "explicit VR big endian (retired)"),
    ("1.2.840.10008.1.2.4.50", "JPEG baseline (8 bits, lossy)"),
    ("1.2.840.10008.1.2.4.57", "JPEG lossless"),
    ("1.2.840.10008.1.2.4.70", "JPEG lossless, first-order prediction"),
    ("1.2.840.10008.1.2.4.90", "JPEG 2000 lossless"),
    ("1.2.840.10008.1.2.4.91", "JPEG 2000"),
    ("1.2.840.10008.1.2.5", "RLE lossless"),
];

/// The name of a transfer syntax decoded here.
pub fn decoded_name(uid: &str) -> Option<&'static str> {
    DECODED_SYNTAXES.iter().find(|(u, _)| *u == uid).map(|(_, n)| *n)
}

/// Why a known but refused transfer syntax is refused.
pub(crate) fn refusal(uid: &str) -> Option<&'static str> {
    Some(match uid {
        "1.2.840.10008.1.2.4.80" | "1.2.840.10008.1.2.4.81" => {
            "JPEG-LS: dicom-rs decodes it only through CharLS, a C++ library Prism does not link"
        }
        "1.2.840.10008.1.2.4.51" => "JPEG extended (12-bit lossy): no test file, so not enabled",
        "1.2.840.10008.1.2.4.92" | "1.2.840.10008.1.2.4.93" => "JPEG 2000 multi-component (colour)",
        "1.2.840.10008.1.2.4.201" | "1.2.840.10008.1.2.4.202" | "1.2.840.10008.1.2.4.203" => {
            "HTJ2K: no encoder at hand for a test file, so not enabled"
        }
        "1.2.840.10008.1.2.4.110" | "1.2.840.10008.1.2.4.111" | "1.2.840.10008.1.2.4.112" => "JPEG XL",
        _ if uid.starts_with("1.2.840.10008.1.2.4.1") => "video (MPEG or HEVC)",
        _ => return None,
    })
}

/// One line from an error and its sources (dicom-rs errors nest their causes).
fn one_line(e: &dyn std::error::Error) -> String {
    let mut parts = vec![e.to_string()];
    let mut src = e.source();
    while let Some(s) = src {
        let t = s.to_string();
        if !parts.iter().any(|p| p.contains(&t)) {
            parts.push(t);
        }
        src = s.source();
    }
    let line = parts.join(": ").replace(['\n', '\r'], " ");
    match line.char_indices().nth(200) {
        Some((i, _)) => format!("{}...", &line[..i]),
        None => line,
    }
}

/// The first item of sequence `seq` in `obj`.
fn first_item(obj: &InMemDicomObject, seq: Tag) -> Option<&InMemDicomObject> {
    obj.element_opt(seq).ok().flatten()?.items()?.first()
}

/// Where a frame's attributes are looked up, nearest first: its per-frame functional group,
/// the shared group, then the top level of the object.
struct Lookup<'a> {
    per_frame: Option<&'a InMemDicomObject>,
    shared: Option<&'a InMemDicomObject>,
    top: &'a InMemDicomObject,
}

impl Lookup<'_> {
    /// Numbers of `tag`, found inside functional-group macro `group` or at the top level.
    fn floats(&self, group: Tag, tag: Tag) -> Option<Vec<f64>> {
        let from = |o: &InMemDicomObject| o.element_opt(tag).ok().flatten()?.to_multi_float64().ok();
        [self.per_frame, self.shared]
            .into_iter()
            .flatten()
            .find_map(|g| first_item(g, group).and_then(from))
            .or_else(|| from(self.top))
            .filter(|v| v.iter().all(|x| x.is_finite()))
    }
}

fn uint(obj: &InMemDicomObject, tag: Tag) -> Option<u32> {
    obj.element_opt(tag).ok().flatten()?.to_int::<u32>().ok()
}

fn string(obj: &InMemDicomObject, tag: Tag) -> Option<String> {
    let s = obj.element_opt(tag).ok().flatten()?.to_str().ok()?;
    let s = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
    (!s.is_empty()).then(|| s.to_owned())
}

thread_local! {
    /// Set while third-party code runs under [`quietly`]: its panics are refusals.
    static QUIET: Cell<bool> = const { Cell::new(false) };
}
static HOOK: Once = Once::new();

/// Run `f`, catching a panic without the panic hook's report on stderr (a refused file
/// gets one line, not a backtrace). Other threads' panics still report as before.
fn quietly<R>(f: impl FnOnce() -> R) -> std::thread::Result<R> {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info)
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let r = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    r
}

/// Reads every frame of `path` (transfer syntax `ts`) as slices.
pub(crate) fn read_frames(path: &Path, ts: &str) -> Result<Vec<DicomSlice>, DicomError> {
    let what = super::dicom::describe(ts);
    // Parsing and decoding are third-party code fed untrusted bytes: a panic there is a
    // refusal, not a crash.
    let obj = quietly(|| OpenFileOptions::new().open_file(path))
        .map_err(|_| DicomError::invalid(path, format!("cannot parse the {what} file (the parser failed)")))?
        .map_err(|e| DicomError::invalid(path, format!("cannot parse the {what} file: {}", one_line(&e))))?;
    let need = |tag: Tag, name: &'static str| uint(&obj, tag).ok_or_else(|| DicomError::missing(path, name));
    let rows = need(tags::ROWS, "Rows (0028,0010)")? as usize;
    let columns = need(tags::COLUMNS, "Columns (0028,0011)")? as usize;
    let bits_allocated = need(tags::BITS_ALLOCATED, "BitsAllocated (0028,0100)")? as u16;
    let samples = uint(&obj, tags::SAMPLES_PER_PIXEL).unwrap_or(1);
    let frames = uint(&obj, tags::NUMBER_OF_FRAMES).unwrap_or(1).max(1) as usize;
    if obj.element_opt(tags::PIXEL_DATA).ok().flatten().is_none() {
        return Err(DicomError::missing(path, "PixelData (7FE0,0010)"));
    }
    if rows == 0 || columns == 0 {
        return Err(DicomError::invalid(path, format!("image of {rows} rows and {columns} columns")));
    }
    if samples != 1 {
        return Err(DicomError::unsupported(path, format!("SamplesPerPixel {samples} (only grey images)")));
    }
    if !matches!(bits_allocated, 8 | 16) {
        return Err(DicomError::unsupported(path, format!("BitsAllocated {bits_allocated} (only 8 and 16)")));
    }
    let mut bits_stored = uint(&obj, tags::BITS_STORED).unwrap_or(bits_allocated as u32) as u16;
    if bits_stored == 0 || bits_stored > bits_allocated {
        bits_stored = bits_allocated;
    }
    let signed = uint(&obj, tags::PIXEL_REPRESENTATION) == Some(1);
    let bytes = bits_allocated as usize / 8;
    let frame_bytes = rows * columns * bytes;
    if frame_bytes.checked_mul(frames).is_none_or(|n| n > super::dicom::MAX_SLICE_FILE as usize * 4) {
        return Err(DicomError::invalid(path, format!("{frames} frames of {columns}x{rows} are too many")));
    }

    let decoded = quietly(|| obj.decode_pixel_data().map(|p| p.into_data()))
        .map_err(|_| DicomError::invalid(path, format!("{what} pixel data is corrupt (the decoder failed)")))?
        .map_err(|e| {
            DicomError::invalid(path, format!("cannot decode {what} pixel data: {}", one_line(&e)))
        })?;
    if decoded.len() < frame_bytes * frames {
        return Err(DicomError::invalid(
            path,
            format!(
                "truncated: {what} pixel data decodes to {} bytes but {frames} frame(s) of {columns}x{rows} pixels of {bits_allocated} bits need {}",
                decoded.len(),
                frame_bytes * frames
            ),
        ));
    }

    let per_frame: Vec<&InMemDicomObject> = obj
        .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items())
        .map(|items| items.iter().collect())
        .unwrap_or_default();
    let shared = first_item(&obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE);
    let series_uid = string(&obj, tags::SERIES_INSTANCE_UID);
    let series_description = string(&obj, tags::SERIES_DESCRIPTION);
    let instance = obj.element_opt(tags::INSTANCE_NUMBER).ok().flatten().and_then(|e| e.to_int::<i64>().ok());
    let between = Lookup { per_frame: None, shared, top: &obj }
        .floats(tags::PIXEL_MEASURES_SEQUENCE, tags::SPACING_BETWEEN_SLICES)
        .map(|v| v[0]);

    let mut out = Vec::with_capacity(frames);
    for k in 0..frames {
        let at = Lookup { per_frame: per_frame.get(k).copied(), shared, top: &obj };
        let orientation = at
            .floats(tags::PLANE_ORIENTATION_SEQUENCE, tags::IMAGE_ORIENTATION_PATIENT)
            .filter(|v| v.len() >= 6)
            .map(|v| [v[0], v[1], v[2], v[3], v[4], v[5]]);
        let pixel_spacing = at
            .floats(tags::PIXEL_MEASURES_SEQUENCE, tags::PIXEL_SPACING)
            .filter(|v| v.len() >= 2)
            .map(|v| [v[0], v[1]]);
        let slice_thickness = at.floats(tags::PIXEL_MEASURES_SEQUENCE, tags::SLICE_THICKNESS).map(|v| v[0]);
        let frame_position =
            per_frame.get(k).and_then(|g| first_item(g, tags::PLANE_POSITION_SEQUENCE)).and_then(|p| {
                p.element_opt(tags::IMAGE_POSITION_PATIENT).ok().flatten()?.to_multi_float64().ok()
            });
        // A classic multi-frame object gives one position: the frames follow along the normal.
        let position = match frame_position {
            Some(p) => Some(p),
            None => at.floats(tags::PLANE_POSITION_SEQUENCE, tags::IMAGE_POSITION_PATIENT).map(|p| {
                let o = orientation.unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
                let n = [o[1] * o[5] - o[2] * o[4], o[2] * o[3] - o[0] * o[5], o[0] * o[4] - o[1] * o[3]];
                let d = between.or(slice_thickness).unwrap_or(1.0) * k as f64;
                vec![p[0] + n[0] * d, p[1] + n[1] * d, p[2] + n[2] * d]
            }),
        }
        .filter(|p| p.len() >= 3 && p.iter().all(|x| x.is_finite()))
        .map(|p| [p[0], p[1], p[2]]);
        let slope =
            at.floats(tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE, tags::RESCALE_SLOPE).map_or(1.0, |v| v[0]);
        let intercept = at
            .floats(tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE, tags::RESCALE_INTERCEPT)
            .map_or(0.0, |v| v[0]);
        if slope == 0.0 {
            return Err(DicomError::invalid(path, format!("RescaleSlope {slope} (frame {})", k + 1)));
        }
        let raw = &decoded[k * frame_bytes..][..frame_bytes];
        // dicom-pixeldata gives native-endian samples; slices hold little-endian bytes.
        let pixels = if bytes == 2 && cfg!(target_endian = "big") {
            raw.chunks_exact(2).flat_map(|c| u16::from_ne_bytes([c[0], c[1]]).to_le_bytes()).collect()
        } else {
            raw.to_vec()
        };
        out.push(DicomSlice {
            path: path.to_path_buf(),
            transfer_syntax: ts.to_owned(),
            frame: (frames > 1).then_some(k + 1),
            rows,
            columns,
            bits_allocated,
            bits_stored,
            signed,
            slope,
            intercept,
            pixel_spacing,
            position,
            orientation,
            slice_thickness,
            instance_number: if frames > 1 { Some(k as i64 + 1) } else { instance },
            series_uid: series_uid.clone(),
            series_description: series_description.clone(),
            pixels,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syntaxes_are_decoded_or_refused_by_name() {
        assert_eq!(decoded_name("1.2.840.10008.1.2.5"), Some("RLE lossless"));
        assert!(refusal("1.2.840.10008.1.2.4.80").unwrap().contains("CharLS"));
        assert!(DECODED_SYNTAXES.iter().all(|(u, _)| refusal(u).is_none()));
    }
}
