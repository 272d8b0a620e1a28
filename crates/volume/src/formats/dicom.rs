//! DICOM CT (or MR) series: a folder of slices, or multi-frame objects.
//!
//! Plain single-frame slices are parsed by a small reader of our own as explicit- or
//! implicit-VR little endian (transfer syntaxes 1.2.840.10008.1.2 and 1.2.840.10008.1.2.1;
//! files without the `DICM` preamble are tried as implicit VR). Everything else that the
//! file meta names (compressed, deflated and big-endian syntaxes) and multi-frame objects
//! go through dicom-rs ([`dicom_codec`](super::dicom_codec), which lists the syntaxes it
//! decodes); what neither reads is refused with a clear error. The own reader reads: Rows, Columns, SamplesPerPixel (must be 1), NumberOfFrames (must be 1),
//! BitsAllocated (8 or 16), BitsStored, PixelRepresentation, RescaleSlope/Intercept,
//! PixelSpacing, ImagePositionPatient, ImageOrientationPatient, SliceThickness,
//! InstanceNumber, SeriesInstanceUID, SeriesDescription and PixelData. Sequences are skipped.
//!
//! A folder holding several series needs one chosen by its SeriesInstanceUID
//! ([`read_dicom_series_of`]); [`list_dicom_series`] tells what a folder holds.
//!
//! Slices are sorted by their position along the slice normal (the z of Image Position for
//! axial slices), must be evenly spaced and of one series, and are rescaled to Hounsfield
//! units (`stored * slope + intercept`): an `i16` volume when slope and intercept are whole
//! numbers and every value fits, else `f32`. x runs along a row (columns), y down the rows,
//! z along the slices; spacing is (column spacing, row spacing, slice step), origin the
//! first slice's Image Position, direction (row direction, column direction, normal).

use std::fs;
use std::path::{Path, PathBuf};

use glam::{DVec3, Mat3, Vec3};

use crate::data::{self, clip};
use crate::error::{At, DicomError};
use crate::volume::{AnyVolume, Volume};

const UNDEFINED: u32 = 0xFFFF_FFFF;
/// Slices bigger than this are refused before being read (1 GiB).
pub(crate) const MAX_SLICE_FILE: u64 = 1 << 30;

const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";

/// One parsed slice: its header fields and its stored pixel bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct DicomSlice {
    pub path: PathBuf,
    pub transfer_syntax: String,
    /// The frame (from 1) of a multi-frame object; `None` for a single-frame file.
    pub frame: Option<usize>,
    pub rows: usize,
    pub columns: usize,
    pub bits_allocated: u16,
    pub bits_stored: u16,
    /// PixelRepresentation 1.
    pub signed: bool,
    pub slope: f64,
    pub intercept: f64,
    /// PixelSpacing: (between rows, between columns).
    pub pixel_spacing: Option<[f64; 2]>,
    pub position: Option<[f64; 3]>,
    /// ImageOrientationPatient: row direction, then column direction.
    pub orientation: Option<[f64; 6]>,
    pub slice_thickness: Option<f64>,
    pub instance_number: Option<i64>,
    pub series_uid: Option<String>,
    pub series_description: Option<String>,
    /// The stored pixel bytes (little endian), `rows * columns * bits_allocated / 8`.
    pub pixels: Vec<u8>,
}

impl DicomSlice {
    /// The file, and the frame of a multi-frame object, for messages.
    pub fn label(&self) -> String {
        match self.frame {
            Some(f) => format!("{} frame {f}", self.path.display()),
            None => self.path.display().to_string(),
        }
    }

    /// Stored value of pixel `i` as an integer (masked to BitsStored, sign-extended when
    /// signed).
    pub fn stored(&self, i: usize) -> i32 {
        let bs = self.bits_stored as u32;
        if self.bits_allocated == 8 {
            let raw = self.pixels[i] as u32;
            decode(raw, bs.min(8), self.signed)
        } else {
            let raw = u16::from_le_bytes([self.pixels[2 * i], self.pixels[2 * i + 1]]) as u32;
            decode(raw, bs.min(16), self.signed)
        }
    }

    /// Smallest and largest stored value.
    fn stored_range(&self) -> (i32, i32) {
        (0..self.rows * self.columns)
            .map(|i| self.stored(i))
            .fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
    }
}

fn decode(raw: u32, bits: u32, signed: bool) -> i32 {
    let mask = if bits >= 32 { u32::MAX } else { (1u32 << bits) - 1 };
    let v = raw & mask;
    if signed && bits > 0 && v & (1 << (bits - 1)) != 0 { (v | !mask) as i32 } else { v as i32 }
}

/// A transfer syntax for messages: its name and UID.
pub(crate) fn describe(uid: &str) -> String {
    let plain = match uid {
        IMPLICIT_LE => Some("implicit VR little endian"),
        EXPLICIT_LE => Some("explicit VR little endian"),
        _ => None,
    };
    match plain.or_else(|| super::dicom_codec::decoded_name(uid)).or_else(|| describe_syntax(uid)) {
        Some(name) => format!("{name} ({uid})"),
        None => format!("transfer syntax {uid}"),
    }
}

fn describe_syntax(uid: &str) -> Option<&'static str> {
    Some(match uid {
        "1.2.840.10008.1.2.2" => "explicit VR big endian (retired)",
        "1.2.840.10008.1.2.1.99" => "deflated explicit VR little endian",
        "1.2.840.10008.1.2.4.50" => "JPEG baseline",
        "1.2.840.10008.1.2.4.51" => "JPEG extended",
        "1.2.840.10008.1.2.4.57" | "1.2.840.10008.1.2.4.70" => "JPEG lossless",
        "1.2.840.10008.1.2.4.80" | "1.2.840.10008.1.2.4.81" => "JPEG-LS",
        "1.2.840.10008.1.2.4.90" | "1.2.840.10008.1.2.4.91" => "JPEG 2000",
        "1.2.840.10008.1.2.4.92" | "1.2.840.10008.1.2.4.93" => "JPEG 2000 multi-component",
        "1.2.840.10008.1.2.4.201" | "1.2.840.10008.1.2.4.202" | "1.2.840.10008.1.2.4.203" => "HTJ2K",
        "1.2.840.10008.1.2.5" => "RLE lossless",
        _ if uid.starts_with("1.2.840.10008.1.2.4.") => "compressed (JPEG family or video)",
        _ => return None,
    })
}

struct Parser<'a> {
    b: &'a [u8],
    pos: usize,
    path: &'a Path,
}

struct Element {
    tag: (u16, u16),
    vr: [u8; 2],
    len: u32,
}

impl<'a> Parser<'a> {
    fn err(&self, message: String) -> DicomError {
        DicomError::invalid(self.path, message)
    }

    fn u16_at(&self, p: usize) -> u16 {
        u16::from_le_bytes([self.b[p], self.b[p + 1]])
    }

    fn u32_at(&self, p: usize) -> u32 {
        u32::from_le_bytes([self.b[p], self.b[p + 1], self.b[p + 2], self.b[p + 3]])
    }

    fn need(&self, n: usize, what: &str) -> Result<(), DicomError> {
        if self.pos + n > self.b.len() {
            return Err(self.err(format!(
                "truncated: {what} at byte {} runs past the end of the file ({} bytes)",
                self.pos,
                self.b.len()
            )));
        }
        Ok(())
    }

    fn peek_tag(&self) -> Option<(u16, u16)> {
        (self.pos + 4 <= self.b.len()).then(|| (self.u16_at(self.pos), self.u16_at(self.pos + 2)))
    }

    /// Reads an element header; leaves `pos` at its value.
    fn element(&mut self, explicit: bool) -> Result<Element, DicomError> {
        let at = self.pos;
        self.need(8, "an element header")?;
        let tag = (self.u16_at(at), self.u16_at(at + 2));
        let (vr, len) = if explicit && tag.0 != 0xFFFE {
            let vr = [self.b[at + 4], self.b[at + 5]];
            if !vr.iter().all(|c| c.is_ascii_uppercase()) {
                return Err(self.err(format!(
                    "element ({:04X},{:04X}) at byte {at} has no valid VR (explicit VR expected)",
                    tag.0, tag.1
                )));
            }
            if matches!(
                &vr,
                b"OB"
                    | b"OD"
                    | b"OF"
                    | b"OL"
                    | b"OV"
                    | b"OW"
                    | b"SQ"
                    | b"SV"
                    | b"UC"
                    | b"UN"
                    | b"UR"
                    | b"UT"
                    | b"UV"
            ) {
                self.need(12, "an element header")?;
                self.pos = at + 12;
                (vr, self.u32_at(at + 8))
            } else {
                self.pos = at + 8;
                (vr, self.u16_at(at + 6) as u32)
            }
        } else {
            self.pos = at + 8;
            (*b"??", self.u32_at(at + 4))
        };
        if len != UNDEFINED && self.pos + len as usize > self.b.len() {
            return Err(self.err(format!(
                "truncated: element ({:04X},{:04X}) at byte {at} claims {len} bytes but only {} remain",
                tag.0,
                tag.1,
                self.b.len() - self.pos
            )));
        }
        Ok(Element { tag, vr, len })
    }

    fn value(&mut self, e: &Element) -> &'a [u8] {
        let v = &self.b[self.pos..self.pos + e.len as usize];
        self.pos += e.len as usize;
        v
    }

    /// Skips a sequence of undefined length (its items until the sequence delimiter).
    fn skip_sequence(&mut self, explicit: bool, depth: usize) -> Result<(), DicomError> {
        if depth > 32 {
            return Err(self.err("sequences nested more than 32 deep".into()));
        }
        loop {
            self.need(8, "a sequence item")?;
            let tag = (self.u16_at(self.pos), self.u16_at(self.pos + 2));
            let len = self.u32_at(self.pos + 4);
            self.pos += 8;
            match tag {
                (0xFFFE, 0xE0DD) => return Ok(()),
                (0xFFFE, 0xE000) if len == UNDEFINED => self.skip_item(explicit, depth)?,
                (0xFFFE, 0xE000) => {
                    self.need(len as usize, "a sequence item")?;
                    self.pos += len as usize;
                }
                _ => {
                    return Err(self.err(format!(
                        "malformed sequence: ({:04X},{:04X}) at byte {} where an item was expected",
                        tag.0,
                        tag.1,
                        self.pos - 8
                    )));
                }
            }
        }
    }

    /// Skips the elements of an item of undefined length, up to its delimiter.
    fn skip_item(&mut self, explicit: bool, depth: usize) -> Result<(), DicomError> {
        loop {
            if self.peek_tag() == Some((0xFFFE, 0xE00D)) {
                self.need(8, "an item delimiter")?;
                self.pos += 8;
                return Ok(());
            }
            let e = self.element(explicit)?;
            self.skip_value(&e, explicit, depth)?;
        }
    }

    fn skip_value(&mut self, e: &Element, explicit: bool, depth: usize) -> Result<(), DicomError> {
        if e.len == UNDEFINED {
            // SQ (or UN holding implicit-VR items).
            let inner = explicit && &e.vr != b"UN";
            self.skip_sequence(inner, depth + 1)
        } else {
            self.pos += e.len as usize;
            Ok(())
        }
    }
}

fn text(v: &[u8]) -> String {
    String::from_utf8_lossy(v).trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_owned()
}

fn decimals(path: &Path, tag: &str, v: &[u8], n: usize) -> Result<Vec<f64>, DicomError> {
    let t = text(v);
    let vals: Option<Vec<f64>> = t.split('\\').map(|s| s.trim().parse().ok()).collect();
    vals.filter(|v| v.len() >= n && v.iter().all(|x: &f64| x.is_finite()))
        .map(|mut v| {
            v.truncate(n);
            v
        })
        .ok_or_else(|| DicomError::invalid(path, format!("{tag} '{}' is not {n} numbers", clip(&t))))
}

fn us(path: &Path, tag: &str, v: &[u8]) -> Result<u16, DicomError> {
    if v.len() < 2 {
        return Err(DicomError::invalid(path, format!("{tag} has {} bytes, not 2", v.len())));
    }
    Ok(u16::from_le_bytes([v[0], v[1]]))
}

/// True when the first bytes look like a DICOM file (preamble and `DICM`, or a first
/// element of group 0002 or 0008).
pub fn looks_like_dicom(prefix: &[u8]) -> bool {
    if prefix.len() >= 132 && &prefix[128..132] == b"DICM" {
        return true;
    }
    prefix.len() >= 8 && matches!(u16::from_le_bytes([prefix[0], prefix[1]]), 0x0002 | 0x0008)
}

/// What the own parser makes of a file.
enum Parsed {
    Slice(Box<DicomSlice>),
    /// A file for dicom-rs: its transfer syntax (multi-frame, or not plain little endian).
    Other(String),
}

/// Parses one single-frame slice file (any transfer syntax that is read); a multi-frame
/// object is refused here (see [`read_dicom_frames`]).
pub fn read_dicom_slice(path: &Path) -> Result<DicomSlice, DicomError> {
    let mut frames = read_dicom_frames(path)?;
    if frames.len() != 1 {
        return Err(DicomError::unsupported(
            path,
            format!("{} frames where one slice was asked for (read it as a volume)", frames.len()),
        ));
    }
    Ok(frames.remove(0))
}

/// Reads every frame of a DICOM file as a slice: one for a single-frame file.
pub fn read_dicom_frames(path: &Path) -> Result<Vec<DicomSlice>, DicomError> {
    match parse_own(path)? {
        Parsed::Slice(s) => Ok(vec![*s]),
        Parsed::Other(ts) => super::dicom_codec::read_frames(path, &ts),
    }
}

/// The own parser: plain little-endian single-frame slices.
fn parse_own(path: &Path) -> Result<Parsed, DicomError> {
    let len = fs::metadata(path).map_err(|e| DicomError::io(path, e))?.len();
    if len > MAX_SLICE_FILE {
        return Err(DicomError::invalid(path, format!("{len} bytes is too big for one slice")));
    }
    let b = fs::read(path).map_err(|e| DicomError::io(path, e))?;
    let mut p = Parser { b: &b, pos: 0, path };
    let mut ts = None;
    if b.len() >= 132 && &b[128..132] == b"DICM" {
        p.pos = 132;
    } else if !looks_like_dicom(&b) {
        return Err(DicomError::not_format(
            path,
            "no DICM magic at byte 128 and no DICOM element at the start",
        ));
    }
    // File meta information (group 0002) is always explicit VR little endian.
    while p.peek_tag().is_some_and(|t| t.0 == 0x0002) {
        let e = p.element(true)?;
        if e.len == UNDEFINED {
            return Err(p.err("file meta element of undefined length".into()));
        }
        let v = p.value(&e);
        if e.tag == (0x0002, 0x0010) {
            ts = Some(text(v));
        }
    }
    let ts = match ts {
        Some(t) => t,
        // No meta header: an old-style file; see whether it carries VRs.
        None => {
            let explicit =
                p.pos + 6 <= b.len() && b[p.pos + 4..p.pos + 6].iter().all(|c| c.is_ascii_uppercase());
            if explicit { EXPLICIT_LE.to_owned() } else { IMPLICIT_LE.to_owned() }
        }
    };
    let explicit = match ts.as_str() {
        IMPLICIT_LE => false,
        EXPLICIT_LE => true,
        other if super::dicom_codec::decoded_name(other).is_some() => {
            return Ok(Parsed::Other(other.to_owned()));
        }
        other => {
            return Err(match (super::dicom_codec::refusal(other), describe_syntax(other)) {
                (Some(why), _) => DicomError::unsupported(path, format!("transfer syntax {other}: {why}")),
                (None, Some(what)) => DicomError::unsupported(
                    path,
                    format!("transfer syntax {other} ({what}) cannot be decoded"),
                ),
                (None, None) => {
                    DicomError::unsupported(path, format!("unknown transfer syntax '{}'", clip(other)))
                }
            });
        }
    };

    let mut s = DicomSlice {
        path: path.to_path_buf(),
        transfer_syntax: ts,
        frame: None,
        rows: 0,
        columns: 0,
        bits_allocated: 0,
        bits_stored: 0,
        signed: false,
        slope: 1.0,
        intercept: 0.0,
        pixel_spacing: None,
        position: None,
        orientation: None,
        slice_thickness: None,
        instance_number: None,
        series_uid: None,
        series_description: None,
        pixels: Vec::new(),
    };
    let (mut rows, mut cols, mut samples, mut frames) = (None, None, 1u16, 1i64);
    let mut pixel_data = None;
    while p.pos < b.len() {
        let e = p.element(explicit)?;
        if e.tag == (0x7FE0, 0x0010) {
            if e.len == UNDEFINED {
                return Err(DicomError::unsupported(path, "encapsulated (compressed) pixel data"));
            }
            pixel_data = Some(p.value(&e));
            break;
        }
        if e.len == UNDEFINED {
            p.skip_value(&e, explicit, 0)?;
            continue;
        }
        let v = p.value(&e);
        match e.tag {
            (0x0028, 0x0010) => rows = Some(us(path, "Rows", v)?),
            (0x0028, 0x0011) => cols = Some(us(path, "Columns", v)?),
            (0x0028, 0x0002) => samples = us(path, "SamplesPerPixel", v)?,
            (0x0028, 0x0008) => {
                frames = text(v)
                    .parse()
                    .map_err(|_| DicomError::invalid(path, "NumberOfFrames is not a number"))?
            }
            (0x0028, 0x0100) => s.bits_allocated = us(path, "BitsAllocated", v)?,
            (0x0028, 0x0101) => s.bits_stored = us(path, "BitsStored", v)?,
            (0x0028, 0x0103) => s.signed = us(path, "PixelRepresentation", v)? == 1,
            (0x0028, 0x1053) => s.slope = decimals(path, "RescaleSlope", v, 1)?[0],
            (0x0028, 0x1052) => s.intercept = decimals(path, "RescaleIntercept", v, 1)?[0],
            (0x0028, 0x0030) => {
                let d = decimals(path, "PixelSpacing", v, 2)?;
                s.pixel_spacing = Some([d[0], d[1]]);
            }
            (0x0020, 0x0032) => {
                let d = decimals(path, "ImagePositionPatient", v, 3)?;
                s.position = Some([d[0], d[1], d[2]]);
            }
            (0x0020, 0x0037) => {
                let d = decimals(path, "ImageOrientationPatient", v, 6)?;
                s.orientation = Some([d[0], d[1], d[2], d[3], d[4], d[5]]);
            }
            (0x0018, 0x0050) => s.slice_thickness = decimals(path, "SliceThickness", v, 1).ok().map(|d| d[0]),
            (0x0020, 0x0013) => s.instance_number = text(v).parse().ok(),
            (0x0020, 0x000E) => s.series_uid = Some(text(v)),
            (0x0008, 0x103E) => s.series_description = Some(text(v)).filter(|t| !t.is_empty()),
            _ => {}
        }
    }
    let Some(pixels) = pixel_data else {
        return Err(DicomError::missing(path, "PixelData (7FE0,0010)"));
    };
    s.rows = rows.ok_or_else(|| DicomError::missing(path, "Rows (0028,0010)"))? as usize;
    s.columns = cols.ok_or_else(|| DicomError::missing(path, "Columns (0028,0011)"))? as usize;
    if s.rows == 0 || s.columns == 0 {
        return Err(DicomError::invalid(path, format!("image of {} rows and {} columns", s.rows, s.columns)));
    }
    if samples != 1 {
        return Err(DicomError::unsupported(path, format!("SamplesPerPixel {samples} (only grey images)")));
    }
    if frames != 1 {
        if frames < 1 {
            return Err(DicomError::invalid(path, format!("NumberOfFrames {frames}")));
        }
        return Ok(Parsed::Other(s.transfer_syntax));
    }
    if !matches!(s.bits_allocated, 8 | 16) {
        return Err(DicomError::unsupported(
            path,
            format!("BitsAllocated {} (only 8 and 16)", s.bits_allocated),
        ));
    }
    if s.bits_stored == 0 || s.bits_stored > s.bits_allocated {
        s.bits_stored = s.bits_allocated;
    }
    if !s.slope.is_finite() || s.slope == 0.0 {
        return Err(DicomError::invalid(path, format!("RescaleSlope {}", s.slope)));
    }
    let need = s.rows * s.columns * (s.bits_allocated as usize / 8);
    if pixels.len() < need {
        return Err(DicomError::invalid(
            path,
            format!(
                "truncated: PixelData has {} bytes but {}x{} pixels of {} bits need {need}",
                pixels.len(),
                s.columns,
                s.rows,
                s.bits_allocated
            ),
        ));
    }
    s.pixels = pixels[..need].to_vec();
    Ok(Parsed::Slice(Box::new(s)))
}

/// The DICOM files of a folder (files that are not DICOM are skipped), sorted by name.
fn dicom_files(dir: &Path) -> Result<Vec<PathBuf>, DicomError> {
    let entries = fs::read_dir(dir).map_err(|e| DicomError::io(dir, e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| DicomError::io(dir, e))?;
        let path = entry.path();
        let hidden = entry.file_name().to_string_lossy().starts_with('.');
        if hidden || !path.is_file() {
            continue;
        }
        let prefix = crate::formats::read_prefix(&path, 132).map_err(|e| DicomError::io(&path, e))?;
        let dcm_ext = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("dcm"));
        if dcm_ext || looks_like_dicom(&prefix) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Every frame of every DICOM file in `dir` (DICOM files without pixel data, such as a
/// DICOMDIR, are skipped).
fn read_folder(dir: &Path) -> Result<Vec<DicomSlice>, DicomError> {
    let mut slices = Vec::new();
    for f in &dicom_files(dir)? {
        match read_dicom_frames(f) {
            Ok(s) => slices.extend(s),
            Err(DicomError::MissingField { field, .. }) if field.starts_with("PixelData") => {}
            Err(e) => return Err(e),
        }
    }
    if slices.is_empty() {
        return Err(DicomError::invalid(dir, "the folder holds no DICOM slices with pixel data"));
    }
    Ok(slices)
}

/// One series of a folder, as [`list_dicom_series`] tells it.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesSummary {
    /// SeriesInstanceUID (`None` for slices without one).
    pub uid: Option<String>,
    pub description: Option<String>,
    /// Slices (frames) in the series.
    pub slices: usize,
    pub rows: usize,
    pub columns: usize,
    /// The transfer syntaxes of its files, each once.
    pub transfer_syntaxes: Vec<String>,
}

impl SeriesSummary {
    /// One line: UID, slice count, size, description and syntaxes.
    pub fn line(&self) -> String {
        let syntaxes: Vec<String> = self.transfer_syntaxes.iter().map(|t| describe(t)).collect();
        let mut s = format!(
            "{} ({} slices of {}x{}",
            self.uid.as_deref().unwrap_or("(no SeriesInstanceUID)"),
            self.slices,
            self.columns,
            self.rows
        );
        if let Some(d) = &self.description {
            s += &format!(", '{}'", clip(d));
        }
        s + &format!(", {})", syntaxes.join(", "))
    }
}

/// Groups slices by series, in order of first appearance.
fn by_series(slices: Vec<DicomSlice>) -> Vec<Vec<DicomSlice>> {
    let mut groups: Vec<Vec<DicomSlice>> = Vec::new();
    for s in slices {
        match groups.iter_mut().find(|g| g[0].series_uid == s.series_uid) {
            Some(g) => g.push(s),
            None => groups.push(vec![s]),
        }
    }
    groups
}

fn summary(g: &[DicomSlice]) -> SeriesSummary {
    let mut transfer_syntaxes: Vec<String> = Vec::new();
    for s in g {
        if !transfer_syntaxes.contains(&s.transfer_syntax) {
            transfer_syntaxes.push(s.transfer_syntax.clone());
        }
    }
    SeriesSummary {
        uid: g[0].series_uid.clone(),
        description: g.iter().find_map(|s| s.series_description.clone()),
        slices: g.len(),
        rows: g[0].rows,
        columns: g[0].columns,
        transfer_syntaxes,
    }
}

/// The series that the DICOM files of `dir` (or one file) hold.
pub fn list_dicom_series(path: &Path) -> Result<Vec<SeriesSummary>, DicomError> {
    let slices = if path.is_dir() { read_folder(path)? } else { read_dicom_frames(path)? };
    Ok(by_series(slices).iter().map(|g| summary(g)).collect())
}

/// Reads the one series in `dir` as one volume; a folder of several series is refused,
/// listing them (see [`read_dicom_series_of`]).
pub fn read_dicom_series(dir: &Path) -> Result<AnyVolume, DicomError> {
    read_dicom_series_of(dir, None)
}

/// Picks the series whose SeriesInstanceUID is `series` (or the only one) from `slices`.
fn choose(
    label: &Path,
    slices: Vec<DicomSlice>,
    series: Option<&str>,
) -> Result<Vec<DicomSlice>, DicomError> {
    let mut groups = by_series(slices);
    match series {
        Some(uid) => match groups.iter().position(|g| g[0].series_uid.as_deref() == Some(uid)) {
            Some(i) => Ok(groups.swap_remove(i)),
            None => {
                let have: Vec<String> = groups.iter().map(|g| summary(g).line()).collect();
                Err(DicomError::invalid(
                    label,
                    format!("no series {} here; found {}", clip(uid), have.join("; ")),
                ))
            }
        },
        None if groups.len() == 1 => Ok(groups.remove(0)),
        None => {
            let have: Vec<String> = groups.iter().map(|g| summary(g).line()).collect();
            Err(DicomError::invalid(
                label,
                format!("{} series here, choose one with --series UID: {}", groups.len(), have.join("; ")),
            ))
        }
    }
}

/// Reads one series of `dir` (every frame of every DICOM file whose SeriesInstanceUID is
/// `series`; with `None`, the folder must hold one series) as one volume.
pub fn read_dicom_series_of(dir: &Path, series: Option<&str>) -> Result<AnyVolume, DicomError> {
    let slices = choose(dir, read_folder(dir)?, series)?;
    assemble(dir, slices)
}

/// Reads a DICOM file as a volume: one sample deep for a slice, a frame per z for a
/// multi-frame object. With `series`, the file must belong to it.
pub fn read_dicom_file_of(path: &Path, series: Option<&str>) -> Result<AnyVolume, DicomError> {
    let slices = choose(path, read_dicom_frames(path)?, series)?;
    assemble(path, slices)
}

/// Reads a single DICOM file (a slice, or every frame of a multi-frame object) as a volume.
pub fn read_dicom_file(path: &Path) -> Result<AnyVolume, DicomError> {
    read_dicom_file_of(path, None)
}

/// Sorts, checks and stacks slices into a Hounsfield-unit volume.
pub fn assemble(label: &Path, mut slices: Vec<DicomSlice>) -> Result<AnyVolume, DicomError> {
    let first = &slices[0];
    for s in &slices[1..] {
        let same = s.rows == first.rows
            && s.columns == first.columns
            && s.bits_allocated == first.bits_allocated
            && s.bits_stored == first.bits_stored
            && s.signed == first.signed;
        if !same {
            return Err(DicomError::invalid(
                &s.path,
                format!(
                    "slice is {}x{} of {} bits, but {} is {}x{} of {} bits",
                    s.columns,
                    s.rows,
                    s.bits_allocated,
                    first.label(),
                    first.columns,
                    first.rows,
                    first.bits_allocated
                ),
            ));
        }
        if s.series_uid != first.series_uid {
            return Err(DicomError::invalid(
                label,
                format!("{} and {} belong to different series", first.label(), s.label()),
            ));
        }
    }
    let (row_dir, col_dir) = match first.orientation {
        Some(o) => (DVec3::new(o[0], o[1], o[2]), DVec3::new(o[3], o[4], o[5])),
        None => (DVec3::X, DVec3::Y),
    };
    let normal = row_dir.cross(col_dir).try_normalize().unwrap_or(DVec3::Z);
    let mut step = first.slice_thickness.filter(|t| *t > 0.0).unwrap_or(1.0);
    let n = slices.len();
    if n > 1 {
        let all_placed = slices.iter().all(|s| s.position.is_some());
        if all_placed {
            let key = |s: &DicomSlice| DVec3::from(s.position.expect("checked")).dot(normal);
            slices.sort_by(|a, b| key(a).total_cmp(&key(b)));
            let keys: Vec<f64> = slices.iter().map(key).collect();
            let total = keys[n - 1] - keys[0];
            step = total / (n - 1) as f64;
            for i in 1..n {
                let d = keys[i] - keys[i - 1];
                if d.abs() < 1e-4 {
                    return Err(DicomError::invalid(
                        label,
                        format!(
                            "{} and {} are at the same position ({:.3})",
                            slices[i - 1].label(),
                            slices[i].label(),
                            keys[i]
                        ),
                    ));
                }
                if (d - step).abs() > 0.01 * step.abs() + 1e-3 {
                    return Err(DicomError::invalid(
                        label,
                        format!(
                            "slices are not evenly spaced: {:.4} between {} and {}, {:.4} on average",
                            d,
                            slices[i - 1].label(),
                            slices[i].label(),
                            step
                        ),
                    ));
                }
            }
        } else if slices.iter().all(|s| s.instance_number.is_some()) {
            slices.sort_by_key(|s| s.instance_number);
        } else {
            return Err(DicomError::invalid(
                label,
                "some slices have neither an ImagePositionPatient nor an InstanceNumber to order them by",
            ));
        }
    }

    let first = &slices[0];
    let dims = data::check_dims(&At::file(label), [first.columns as u64, first.rows as u64, n as u64])?;
    let per = first.rows * first.columns;
    let integral = |x: f64| (x - x.round()).abs() < 1e-6;
    let mut fits_i16 = slices.iter().all(|s| integral(s.slope) && integral(s.intercept));
    if fits_i16 {
        for s in &slices {
            let (lo, hi) = s.stored_range();
            let a = lo as f64 * s.slope.round() + s.intercept.round();
            let b = hi as f64 * s.slope.round() + s.intercept.round();
            if a.min(b) < i16::MIN as f64 || a.max(b) > i16::MAX as f64 {
                fits_i16 = false;
                break;
            }
        }
    }
    let at = At::file(label);
    let mut vol: AnyVolume = if fits_i16 {
        let mut v = data::alloc_samples::<i16>(&at, per * n)?;
        for (s, dst) in slices.iter().zip(v.chunks_mut(per)) {
            let (m, c) = (s.slope.round() as i32, s.intercept.round() as i32);
            for (i, d) in dst.iter_mut().enumerate() {
                *d = (s.stored(i) * m + c) as i16;
            }
        }
        Volume::new(dims, v).expect("sample count checked").into_any()
    } else {
        let mut v = data::alloc_samples::<f32>(&at, per * n)?;
        for (s, dst) in slices.iter().zip(v.chunks_mut(per)) {
            for (i, d) in dst.iter_mut().enumerate() {
                *d = (s.stored(i) as f64 * s.slope + s.intercept) as f32;
            }
        }
        Volume::new(dims, v).expect("sample count checked").into_any()
    };
    let ps = first.pixel_spacing.unwrap_or([1.0, 1.0]);
    let spacing = Vec3::new(ps[1].abs() as f32, ps[0].abs() as f32, step.abs() as f32);
    let spacing = Vec3::select(spacing.cmpgt(Vec3::ZERO), spacing, Vec3::ONE);
    let origin = first.position.map(|p| DVec3::from(p).as_vec3()).unwrap_or(Vec3::ZERO);
    let direction = Mat3::from_cols(
        row_dir.try_normalize().unwrap_or(DVec3::X).as_vec3(),
        col_dir.try_normalize().unwrap_or(DVec3::Y).as_vec3(),
        normal.as_vec3(),
    );
    vol.set_geometry(spacing, origin, direction);
    Ok(vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_values_are_masked_and_sign_extended() {
        assert_eq!(decode(0x0FFF, 12, true), -1);
        assert_eq!(decode(0x07FF, 12, true), 2047);
        assert_eq!(decode(0xF123, 12, false), 0x123);
        assert_eq!(decode(0xFFFF, 16, true), -1);
        assert_eq!(decode(0xFFFF, 16, false), 65535);
        assert_eq!(decode(0x80, 8, true), -128);
    }

    #[test]
    fn syntaxes() {
        assert!(describe_syntax("1.2.840.10008.1.2.4.70").unwrap().contains("JPEG"));
        assert!(describe_syntax(EXPLICIT_LE).is_none());
    }
}
