//! Reading the sample data of a volume, shared by every format: raw bytes (memory-mapped
//! when large), gzip and zlib streams, and whitespace-separated text, from one file or
//! spread over several. Every size is checked against what the files can hold *before*
//! anything is allocated, so a lying header fails quickly.

use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use flate2::read::{MultiGzDecoder, ZlibDecoder};
use memmap2::Mmap;

use crate::error::{At, DataError};
use crate::sample::{Endian, Sample, ScalarType, with_sample_type};
use crate::volume::{AnyVolume, Volume};

/// The most voxels a volume may have (4 Gi: 4 GiB of `u8`, 16 GiB of `f32`).
pub const MAX_VOXELS: u64 = 1 << 32;
/// Raw data of at least this many bytes is memory-mapped instead of read, when its byte
/// order is native and its offset in the file is aligned for the sample type.
pub const MMAP_THRESHOLD: u64 = 1 << 20;
/// Deflate cannot expand data by more than about 1032:1; a header promising more than this
/// from its compressed bytes is lying.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Checks dimensions read from a header: every size at least 1, at most [`MAX_VOXELS`] in
/// all.
pub(crate) fn check_dims(at: &At, dims: [u64; 3]) -> Result<[usize; 3], DataError> {
    if dims.contains(&0) {
        return Err(DataError::ZeroSize { at: at.clone(), dims });
    }
    let count = dims.iter().fold(1u128, |acc, &d| acc.saturating_mul(d as u128));
    if count > MAX_VOXELS as u128 {
        return Err(DataError::TooLarge { at: at.clone(), dims, count });
    }
    Ok(dims.map(|d| d as usize))
}

/// Dimensions, sample type and byte order of a volume's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    pub dims: [usize; 3],
    pub scalar: ScalarType,
    pub endian: Endian,
}

impl Layout {
    pub fn count(&self) -> usize {
        self.dims.iter().product()
    }
    pub fn bytes(&self) -> u64 {
        self.count() as u64 * self.scalar.size() as u64
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}x{} {}", self.dims[0], self.dims[1], self.dims[2], self.scalar)
    }
}

/// How the samples are encoded in their files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Encoding {
    Raw,
    Gzip,
    Zlib,
    Ascii,
}

impl Encoding {
    fn codec(self) -> &'static str {
        match self {
            Encoding::Gzip => "gzip",
            Encoding::Zlib => "zlib",
            Encoding::Raw => "raw",
            Encoding::Ascii => "text",
        }
    }
}

/// Bytes to skip before the samples of a piece.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Skip {
    Bytes(u64),
    /// The samples end where the file does (NRRD `byte skip: -1`, MetaImage `HeaderSize = -1`;
    /// raw encoding only).
    FromEnd,
}

/// One file holding an equal share of the samples (in order).
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    pub path: PathBuf,
    /// Where in the file to start: the length of an attached header, else 0.
    pub offset: u64,
    /// Lines to skip (in the file as stored) after `offset`.
    pub line_skip: usize,
    /// Bytes to skip after that: in the file for raw and text data, in the decompressed
    /// stream for compressed data.
    pub byte_skip: Skip,
    /// Raw data must end exactly where the file does.
    pub exact_end: bool,
}

impl Piece {
    /// The whole of `path` from `offset`, ending exactly at the end of the file.
    pub fn whole(path: &Path, offset: u64) -> Piece {
        Piece { path: path.to_path_buf(), offset, line_skip: 0, byte_skip: Skip::Bytes(0), exact_end: true }
    }
}

/// Everything needed to read a volume's samples.
#[derive(Clone, Debug)]
pub(crate) struct DataSpec {
    pub layout: Layout,
    pub encoding: Encoding,
    pub pieces: Vec<Piece>,
    /// The header that describes the data (for error messages).
    pub header: PathBuf,
}

/// Reads the samples described by `spec` (geometry left at the defaults).
pub(crate) fn load(spec: &DataSpec) -> Result<AnyVolume, DataError> {
    with_sample_type!(spec.layout.scalar, T => load_typed::<T>(spec).map(Volume::into_any))
}

/// Where the samples of a located piece start, and how many bytes there are from there.
struct Located {
    start: u64,
    available: u64,
}

fn load_typed<T: Sample>(spec: &DataSpec) -> Result<Volume<T>, DataError> {
    let layout = spec.layout;
    let n = layout.count();
    let k = spec.pieces.len();
    let header_at = At::file(&spec.header);
    if k == 0 || n % k != 0 {
        return Err(DataError::Invalid {
            at: header_at,
            message: format!("{n} samples cannot be split evenly over {k} data files"),
        });
    }
    let per = n / k;
    let piece_bytes = per as u64 * T::TYPE.size() as u64;
    let what = if k == 1 { layout.to_string() } else { format!("1/{k} of {layout}") };

    // Check every piece before allocating anything.
    let mut located = Vec::with_capacity(k);
    for piece in &spec.pieces {
        let at = At::data(&spec.header, &piece.path);
        located.push(locate(&at, piece, spec.encoding, per, piece_bytes, &what)?);
    }

    if k == 1 && spec.encoding == Encoding::Raw && layout.endian.is_native() && piece_bytes >= MMAP_THRESHOLD
    {
        let at = At::data(&spec.header, &spec.pieces[0].path);
        if let Some(v) = try_map::<T>(&at, &spec.pieces[0].path, located[0].start, layout.dims)? {
            return Ok(v);
        }
    }

    let mut samples = alloc_samples::<T>(&header_at, n)?;
    for ((piece, loc), dst) in spec.pieces.iter().zip(&located).zip(samples.chunks_mut(per)) {
        let at = At::data(&spec.header, &piece.path);
        fill_piece(&at, piece, loc, spec.encoding, layout.endian, dst, &what)?;
    }
    Ok(Volume::new(layout.dims, samples).expect("sample count checked"))
}

/// Opens a piece, skips its lines and bytes, and checks that the data can be there.
fn locate(
    at: &At,
    piece: &Piece,
    encoding: Encoding,
    count: usize,
    bytes: u64,
    what: &str,
) -> Result<Located, DataError> {
    let mut file = File::open(&piece.path).map_err(|e| DataError::io(at, e))?;
    let len = file.metadata().map_err(|e| DataError::io(at, e))?.len();
    if piece.offset > len {
        return Err(DataError::Truncated { at: at.clone(), what: what.into(), needed: bytes, available: 0 });
    }
    let mut pos = piece.offset;
    if piece.line_skip > 0 {
        file.seek(SeekFrom::Start(pos)).map_err(|e| DataError::io(at, e))?;
        pos += skip_lines(at, &mut file, piece.line_skip)?;
    }
    let truncated =
        |available| DataError::Truncated { at: at.clone(), what: what.into(), needed: bytes, available };
    match encoding {
        Encoding::Raw | Encoding::Ascii => {
            match piece.byte_skip {
                Skip::Bytes(b) => {
                    pos = pos.checked_add(b).filter(|&p| p <= len).ok_or_else(|| truncated(0))?
                }
                Skip::FromEnd => {
                    if encoding == Encoding::Ascii || len - pos < bytes {
                        return Err(truncated(len - pos));
                    }
                    pos = len - bytes;
                }
            }
            let available = len - pos;
            if encoding == Encoding::Ascii {
                // Every value but the last takes at least two characters.
                if (count as u64).saturating_mul(2) > available + 1 {
                    return Err(DataError::Truncated {
                        at: at.clone(),
                        what: format!("{what} as text"),
                        needed: (count as u64) * 2 - 1,
                        available,
                    });
                }
            } else if available < bytes {
                return Err(truncated(available));
            } else if piece.exact_end && available > bytes {
                return Err(DataError::TooLong {
                    at: at.clone(),
                    what: what.into(),
                    needed: bytes,
                    available,
                });
            }
            Ok(Located { start: pos, available })
        }
        Encoding::Gzip | Encoding::Zlib => {
            let skip = match piece.byte_skip {
                Skip::Bytes(b) => b,
                Skip::FromEnd => {
                    return Err(DataError::Invalid {
                        at: at.clone(),
                        message: "a byte skip of -1 is only possible with raw data".into(),
                    });
                }
            };
            let compressed = len - pos;
            check_plausible(at, encoding.codec(), what, compressed, bytes.saturating_add(skip))?;
            Ok(Located { start: pos, available: compressed })
        }
    }
}

/// Fails when `compressed` bytes of deflate data cannot hold `needed` bytes.
pub(crate) fn check_plausible(
    at: &At,
    codec: &'static str,
    what: &str,
    compressed: u64,
    needed: u64,
) -> Result<(), DataError> {
    if needed > compressed.saturating_mul(DEFLATE_MAX_RATIO).saturating_add(1024) {
        return Err(DataError::Implausible { at: at.clone(), codec, what: what.into(), compressed, needed });
    }
    Ok(())
}

/// Skips `n` lines of `r`, returning the bytes skipped.
fn skip_lines(at: &At, r: &mut File, n: usize) -> Result<u64, DataError> {
    let mut br = BufReader::new(r);
    let mut skipped = 0u64;
    let mut buf = Vec::new();
    for i in 0..n {
        buf.clear();
        let got = br.by_ref().take(1 << 20).read_until(b'\n', &mut buf).map_err(|e| DataError::io(at, e))?;
        if got == 0 || buf.last() != Some(&b'\n') {
            return Err(DataError::Invalid {
                at: at.clone(),
                message: format!("line skip {n}: the file has only {i} complete lines"),
            });
        }
        skipped += got as u64;
    }
    Ok(skipped)
}

/// Maps `path` and borrows the samples from byte `start`, if that is aligned for `T`.
fn try_map<T: Sample>(
    at: &At,
    path: &Path,
    start: u64,
    dims: [usize; 3],
) -> Result<Option<Volume<T>>, DataError> {
    let file = File::open(path).map_err(|e| DataError::io(at, e))?;
    if start % align_of::<T>() as u64 != 0 {
        return Ok(None);
    }
    // SAFETY: the map is read-only and private to this process. Like every reader of
    // memory-mapped files we rely on the file not being truncated or rewritten while the
    // volume is alive (the loaders' inputs are data files, not files being written).
    let map = match unsafe { Mmap::map(&file) } {
        Ok(m) => m,
        Err(_) => return Ok(None), // not mappable (a pipe, say): read it instead
    };
    Ok(Volume::from_map(dims, Arc::new(map), start as usize))
}

/// A vector of `n` zeroed samples, or an error when the memory cannot be had.
pub(crate) fn alloc_samples<T: Sample>(at: &At, n: usize) -> Result<Vec<T>, DataError> {
    let mut v: Vec<T> = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| DataError::Alloc { at: at.clone(), bytes: n as u64 * size_of::<T>() as u64 })?;
    v.resize(n, T::zeroed());
    Ok(v)
}

/// Swaps every sample when `endian` is not this machine's.
pub(crate) fn fix_endian<T: Sample>(dst: &mut [T], endian: Endian) {
    if !endian.is_native() && size_of::<T>() > 1 {
        for v in dst {
            *v = v.swap_bytes();
        }
    }
}

/// Reads until `buf` is full or the reader ends; returns the bytes read.
pub(crate) fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn fill_piece<T: Sample>(
    at: &At,
    piece: &Piece,
    loc: &Located,
    encoding: Encoding,
    endian: Endian,
    dst: &mut [T],
    what: &str,
) -> Result<(), DataError> {
    let mut file = File::open(&piece.path).map_err(|e| DataError::io(at, e))?;
    file.seek(SeekFrom::Start(loc.start)).map_err(|e| DataError::io(at, e))?;
    match encoding {
        Encoding::Raw => {
            let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
            let needed = bytes.len() as u64;
            let got = read_full(&mut file, bytes).map_err(|e| DataError::io(at, e))?;
            if (got as u64) < needed {
                return Err(DataError::Truncated {
                    at: at.clone(),
                    what: what.into(),
                    needed,
                    available: got as u64,
                });
            }
            fix_endian(dst, endian);
            Ok(())
        }
        Encoding::Gzip | Encoding::Zlib => {
            let skip = match piece.byte_skip {
                Skip::Bytes(b) => b,
                Skip::FromEnd => 0,
            };
            let limited = BufReader::new(file.take(loc.available));
            if encoding == Encoding::Gzip {
                fill_decompressed(at, "gzip", &mut MultiGzDecoder::new(limited), skip, dst, endian, what)
            } else {
                fill_decompressed(at, "zlib", &mut ZlibDecoder::new(limited), skip, dst, endian, what)
            }
        }
        Encoding::Ascii => {
            let mut text = String::new();
            file.take(loc.available).read_to_string(&mut text).map_err(|e| DataError::io(at, e))?;
            fill_text(at, &text, dst)
        }
    }
}

/// Reads `dst` from a decompressing reader after skipping `skip` decompressed bytes, then
/// checks that the stream ends there (which also makes gzip verify its checksum).
pub(crate) fn fill_decompressed<T: Sample>(
    at: &At,
    codec: &'static str,
    r: &mut impl Read,
    skip: u64,
    dst: &mut [T],
    endian: Endian,
    what: &str,
) -> Result<(), DataError> {
    let corrupt = |e: io::Error| DataError::Compressed { at: at.clone(), codec, message: e.to_string() };
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
    let needed = bytes.len() as u64 + skip;
    let skipped = io::copy(&mut r.by_ref().take(skip), &mut io::sink()).map_err(corrupt)?;
    if skipped < skip {
        return Err(DataError::Truncated {
            at: at.clone(),
            what: format!("{what} ({codec}, decompressed)"),
            needed,
            available: skipped,
        });
    }
    let got = read_full(r, bytes).map_err(corrupt)?;
    if got < bytes.len() {
        return Err(DataError::Truncated {
            at: at.clone(),
            what: format!("{what} ({codec}, decompressed)"),
            needed,
            available: skip + got as u64,
        });
    }
    let mut one = [0u8; 1];
    match r.read(&mut one) {
        Ok(0) => {}
        Ok(_) => {
            return Err(DataError::CompressedTooLong { at: at.clone(), codec, what: what.into(), needed });
        }
        Err(e) => return Err(corrupt(e)),
    }
    fix_endian(dst, endian);
    Ok(())
}

/// Parses whitespace-separated samples into `dst`; anything after them is ignored.
pub(crate) fn fill_text<T: Sample>(at: &At, text: &str, dst: &mut [T]) -> Result<(), DataError> {
    let n = dst.len();
    let mut tokens = text.split_ascii_whitespace();
    for (i, d) in dst.iter_mut().enumerate() {
        let Some(tok) = tokens.next() else {
            return Err(DataError::Text {
                at: at.clone(),
                message: format!("only {i} of {n} values are there"),
            });
        };
        *d = T::parse_text(tok).ok_or_else(|| DataError::Text {
            at: at.clone(),
            message: format!("value {} of {n}, '{}', is not a valid {}", i + 1, clip(tok), T::TYPE),
        })?;
    }
    Ok(())
}

/// At most 40 characters of `s`, for messages.
pub(crate) fn clip(s: &str) -> String {
    let mut out: String = s.chars().take(40).filter(|c| !c.is_control()).collect();
    if s.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

/// Loads a whole volume from one piece (the common case).
pub(crate) fn load_single(
    header: &Path,
    layout: Layout,
    encoding: Encoding,
    piece: Piece,
) -> Result<AnyVolume, DataError> {
    load(&DataSpec { layout, encoding, pieces: vec![piece], header: header.to_path_buf() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dims_are_checked_without_overflow() {
        let at = At::file(Path::new("x.raw"));
        assert!(
            check_dims(&at, [1_000_000, 1_000_000, 1_000_000]).unwrap_err().to_string().contains("limit")
        );
        assert!(check_dims(&at, [u64::MAX, u64::MAX, u64::MAX]).is_err());
        assert!(check_dims(&at, [4, 0, 4]).unwrap_err().to_string().contains("at least 1"));
        assert_eq!(check_dims(&at, [2, 3, 4]).unwrap(), [2, 3, 4]);
    }

    #[test]
    fn plausibility_of_compression() {
        let at = At::file(Path::new("x.gz"));
        assert!(check_plausible(&at, "gzip", "w", 1000, 1_000_000).is_ok());
        assert!(check_plausible(&at, "gzip", "w", 1000, 2_000_000).is_err());
    }

    #[test]
    fn text_values() {
        let at = At::file(Path::new("x.txt"));
        let mut d = [0i16; 3];
        fill_text(&at, " 1\n-2  3 4", &mut d).unwrap();
        assert_eq!(d, [1, -2, 3]);
        let e = fill_text(&at, "1 zork 3", &mut d).unwrap_err().to_string();
        assert!(e.contains("value 2 of 3, 'zork'"), "{e}");
        let e = fill_text(&at, "1", &mut d).unwrap_err().to_string();
        assert!(e.contains("only 1 of 3"), "{e}");
    }
}
