//! One module per file format, each with its own reader and error type.

pub mod dicom;
pub mod dicom_codec;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;
pub mod raw;
pub mod vtk;

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The longest header line accepted (a file list line, a `space directions` line...).
const MAX_LINE: u64 = 64 * 1024;
/// The most header bytes read before giving up (a detached header listing many files).
const MAX_HEADER: u64 = 64 << 20;

/// Why a header line could not be read.
pub(crate) enum LineError {
    Io(io::Error),
    TooLong,
    HeaderTooLong,
    NotText,
}

impl LineError {
    pub fn describe(&self) -> String {
        match self {
            LineError::Io(e) => e.to_string(),
            LineError::TooLong => format!("line longer than {MAX_LINE} bytes (binary data or not a header?)"),
            LineError::HeaderTooLong => format!("header longer than {MAX_HEADER} bytes"),
            LineError::NotText => "line is not UTF-8 text".into(),
        }
    }
}

/// Reads a text header line by line, counting lines and bytes, with limits on both.
pub(crate) struct HeaderLines {
    reader: BufReader<File>,
    /// Number of the last line returned (1-based).
    pub line: usize,
    /// Bytes consumed so far (the start of the data in attached headers).
    pub consumed: u64,
    buf: Vec<u8>,
}

impl HeaderLines {
    pub fn open(path: &Path) -> io::Result<HeaderLines> {
        Ok(HeaderLines { reader: BufReader::new(File::open(path)?), line: 0, consumed: 0, buf: Vec::new() })
    }

    /// The next line without its line ending, or `None` at the end of the file.
    pub fn next_line(&mut self) -> Result<Option<String>, LineError> {
        if self.consumed >= MAX_HEADER {
            return Err(LineError::HeaderTooLong);
        }
        self.buf.clear();
        let got = self
            .reader
            .by_ref()
            .take(MAX_LINE + 1)
            .read_until(b'\n', &mut self.buf)
            .map_err(LineError::Io)?;
        if got == 0 {
            return Ok(None);
        }
        if got as u64 > MAX_LINE && self.buf.last() != Some(&b'\n') {
            return Err(LineError::TooLong);
        }
        self.line += 1;
        self.consumed += got as u64;
        let mut s = &self.buf[..];
        if s.last() == Some(&b'\n') {
            s = &s[..s.len() - 1];
        }
        if s.last() == Some(&b'\r') {
            s = &s[..s.len() - 1];
        }
        std::str::from_utf8(s).map(|s| Some(s.to_owned())).map_err(|_| LineError::NotText)
    }

    /// Reads the next `n` bytes (for a fixed-size binary header part).
    pub fn read_bytes(&mut self, n: usize) -> io::Result<Vec<u8>> {
        let mut v = vec![0u8; n];
        let got = crate::data::read_full(&mut self.reader, &mut v)?;
        v.truncate(got);
        self.consumed += got as u64;
        Ok(v)
    }
}

/// Parses every whitespace-separated token of `s` as a `T`.
pub(crate) fn numbers<T: FromStr>(s: &str) -> Option<Vec<T>> {
    s.split_ascii_whitespace().map(|t| t.parse().ok()).collect()
}

/// Parses exactly `n` whitespace-separated tokens of `s` as `T`s.
pub(crate) fn n_numbers<T: FromStr>(s: &str, n: usize) -> Option<Vec<T>> {
    numbers(s).filter(|v: &Vec<T>| v.len() == n)
}

/// File names from a printf-style pattern (`slice.%03d`) for `min, min + step, ... max`
/// (`step` may be negative). At most `limit` names; more is an error, found before any
/// name is made.
pub(crate) fn expand_pattern(
    pattern: &str,
    min: i64,
    max: i64,
    step: i64,
    limit: usize,
) -> Result<Vec<String>, String> {
    if step == 0 {
        return Err("file name pattern step is 0".into());
    }
    let span = max as i128 - min as i128;
    if span.signum() * (step as i128).signum() < 0 {
        return Err(format!("file name pattern range {min}..{max} cannot be walked with step {step}"));
    }
    let count = (span / step as i128 + 1) as u128;
    if count > limit as u128 {
        return Err(format!(
            "file name pattern '{pattern}' {min} {max} {step} makes {count} file names, more than the {limit} that the sizes allow"
        ));
    }
    let (prefix, width, zero, suffix) = split_pattern(pattern)?;
    Ok((0..count as i64)
        .map(|i| {
            let v = min + i * step;
            let num = if zero { format!("{v:0width$}") } else { format!("{v:width$}") };
            format!("{prefix}{num}{suffix}")
        })
        .collect())
}

/// Splits `pre%0Ndpost` into its parts; `%%` is a literal percent sign.
fn split_pattern(pattern: &str) -> Result<(String, usize, bool, String), String> {
    let bad = || format!("file name pattern '{pattern}' needs exactly one %d (or %0Nd)");
    let mut prefix = String::new();
    let mut chars = pattern.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '%' {
            prefix.push(c);
            continue;
        }
        if chars.peek() == Some(&'%') {
            chars.next();
            prefix.push('%');
            continue;
        }
        let zero = chars.peek() == Some(&'0');
        let mut digits = String::new();
        while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit()) {
            digits.push(d);
            chars.next();
        }
        if !matches!(chars.next(), Some('d' | 'i' | 'u')) {
            return Err(bad());
        }
        let width: usize = if digits.is_empty() { 0 } else { digits.parse().map_err(|_| bad())? };
        if width > 32 {
            return Err(bad());
        }
        let rest: String = chars.collect();
        if rest.replace("%%", "").contains('%') {
            return Err(bad());
        }
        return Ok((prefix, width, zero, rest.replace("%%", "%")));
    }
    Err(bad())
}

/// `name` relative to the folder of `header` (absolute names are kept).
pub(crate) fn beside(header: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() { p.to_path_buf() } else { header.parent().unwrap_or(Path::new("")).join(p) }
}

/// Reads the first `n` bytes of a file (fewer if it is shorter).
pub(crate) fn read_prefix(path: &Path, n: usize) -> io::Result<Vec<u8>> {
    let mut f = File::open(path)?;
    let mut v = vec![0u8; n];
    let got = crate::data::read_full(&mut f, &mut v)?;
    v.truncate(got);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_expand() {
        assert_eq!(
            expand_pattern("quarter.%d", 1, 3, 1, 10).unwrap(),
            ["quarter.1", "quarter.2", "quarter.3"]
        );
        assert_eq!(expand_pattern("s%03d.raw", 10, 6, -2, 10).unwrap(), ["s010.raw", "s008.raw", "s006.raw"]);
        assert_eq!(expand_pattern("a%%b%2d", 5, 5, 1, 10).unwrap(), ["a%b 5"]);
        assert!(expand_pattern("x.%d", 1, 1_000_000_000_000, 1, 100).unwrap_err().contains("1000000000000"));
        assert!(expand_pattern("x.raw", 1, 2, 1, 10).is_err());
        assert!(expand_pattern("x.%d.%d", 1, 2, 1, 10).is_err());
        assert!(expand_pattern("x.%d", 1, 3, 0, 10).is_err());
        assert!(expand_pattern("x.%d", 3, 1, 1, 10).is_err());
    }

    #[test]
    fn numbers_parse() {
        assert_eq!(numbers::<u64>("1 2  3"), Some(vec![1, 2, 3]));
        assert_eq!(n_numbers::<f64>("1 2", 3), None);
        assert_eq!(numbers::<u64>("1 x"), None);
    }
}
