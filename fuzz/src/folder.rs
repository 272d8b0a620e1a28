//! A virtual folder: one fuzz input holds several files, so that what a reader opens beside
//! its main file (an OBJ's MTL, a detached NRRD's data, a pbrt `Include`, a glTF's `.bin`)
//! is fuzzed too.
//!
//! The input is the main file, optionally followed by more files, each introduced by a line
//! `@@file NAME` at the start of a line:
//!
//! ```text
//! mtllib box.mtl          <- the main file (its name is the target's default)
//! f 1 2 3
//! @@file box.mtl          <- a second file, named box.mtl
//! newmtl red
//! ```
//!
//! If the input itself starts with `@@file NAME`, that names the main file, provided it
//! keeps one of the target's extensions (a raw volume's dimensions are in its name).
//! Names are up to three `/`-separated parts of `[A-Za-z0-9._-]`, never `.` or `..`;
//! other sections are dropped. The files are written to a fresh folder (in `/dev/shm`
//! when there is one), so the readers run exactly as `prism` runs them, through the file
//! system; the folder is removed when the [`Folder`] is dropped.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// What starts a file's section.
pub const SEP: &[u8] = b"@@file ";
/// At most this many files per input (more are dropped).
const MAX_FILES: usize = 16;

/// One section of an input: its name (if it gave one) and contents.
pub struct Section<'a> {
    pub name: Option<&'a str>,
    pub bytes: &'a [u8],
}

/// Cut `data` into sections at every `@@file ` that starts a line.
pub fn split(data: &[u8]) -> Vec<Section<'_>> {
    let mut starts: Vec<usize> = Vec::new();
    if data.starts_with(SEP) {
        starts.push(0);
    }
    let mut i = 0;
    while let Some(k) = data[i..].windows(SEP.len() + 1).position(|w| w[0] == b'\n' && &w[1..] == SEP) {
        starts.push(i + k + 1);
        i += k + 1;
    }
    let mut out = Vec::new();
    if starts.first() != Some(&0) {
        let end = starts.first().map_or(data.len(), |&s| s - 1);
        out.push(Section { name: None, bytes: &data[..end] });
    }
    for (n, &s) in starts.iter().enumerate() {
        let end = starts.get(n + 1).map_or(data.len(), |&e| e - 1);
        let body = &data[s + SEP.len()..end.max(s + SEP.len())];
        let (name, bytes) = match body.iter().position(|&b| b == b'\n') {
            Some(nl) => (&body[..nl], &body[nl + 1..]),
            None => (body, &body[body.len()..]),
        };
        out.push(Section { name: std::str::from_utf8(name).ok().map(str::trim), bytes });
    }
    out
}

/// `name` if it is a safe relative file name (see the module docs).
pub fn clean(name: &str) -> Option<&str> {
    let parts: Vec<&str> = name.split('/').collect();
    let ok = !name.is_empty()
        && name.len() <= 100
        && parts.len() <= 3
        && parts.iter().all(|p| {
            !p.is_empty()
                && *p != "."
                && *p != ".."
                && p.bytes().all(|b| b.is_ascii_alphanumeric() || b"._-".contains(&b))
        });
    ok.then_some(name)
}

/// A folder of files written from one input; removed on drop.
pub struct Folder {
    pub dir: PathBuf,
    /// The main file (inside `dir`).
    pub main: PathBuf,
}

impl Folder {
    /// Write the files of `data` into a fresh folder. The main file is called
    /// `default_main` unless the input names it with one of `exts` (lower case).
    pub fn new(data: &[u8], default_main: &str, exts: &[&str]) -> std::io::Result<Folder> {
        let dir = fresh_dir()?;
        let sections = split(data);
        let mut main_name = default_main.to_string();
        for (i, s) in sections.iter().take(MAX_FILES).enumerate() {
            let name = if i == 0 {
                match s.name.and_then(clean) {
                    Some(n) if exts.iter().any(|e| n.to_ascii_lowercase().ends_with(&format!(".{e}"))) => {
                        main_name = n.to_string();
                    }
                    _ => {}
                }
                main_name.as_str()
            } else {
                match s.name.and_then(clean) {
                    Some(n) if n != main_name => n,
                    _ => continue,
                }
            };
            let path = dir.join(name);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent)?;
            }
            // A name that is already a folder (`a` then `a/b`) is skipped.
            if !path.is_dir() {
                std::fs::write(&path, s.bytes)?;
            }
        }
        Ok(Folder { main: dir.join(&main_name), dir })
    }

    /// An empty fresh folder (for inputs that make their own files).
    pub fn empty() -> std::io::Result<Folder> {
        let dir = fresh_dir()?;
        Ok(Folder { main: dir.clone(), dir })
    }

    /// Write one more file into the folder.
    pub fn write(&self, name: &str, bytes: &[u8]) -> std::io::Result<PathBuf> {
        let path = self.dir.join(name);
        std::fs::write(&path, bytes)?;
        Ok(path)
    }
}

impl Drop for Folder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A new empty folder, unique in this process and across processes.
fn fresh_dir() -> std::io::Result<PathBuf> {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let shm = Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = base.join(format!("prism-fuzz-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// Join files into one input in the format [`split`] reads (for making seeds).
pub fn join(main: &[u8], others: &[(&str, &[u8])]) -> Vec<u8> {
    let mut out = main.to_vec();
    for (name, bytes) in others {
        out.push(b'\n');
        out.extend_from_slice(SEP);
        out.extend_from_slice(name.as_bytes());
        out.push(b'\n');
        out.extend_from_slice(bytes);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_and_join_agree() {
        let data = join(b"main\nline", &[("a.mtl", b"x\ny"), ("b/c.png", b"")]);
        let s = split(&data);
        assert_eq!(s.len(), 3);
        assert_eq!((s[0].name, s[0].bytes), (None, &b"main\nline"[..]));
        assert_eq!((s[1].name, s[1].bytes), (Some("a.mtl"), &b"x\ny"[..]));
        assert_eq!((s[2].name, s[2].bytes), (Some("b/c.png"), &b""[..]));
        let named = split(b"@@file v_2x2x2_uint8.raw\n12345678");
        assert_eq!(named.len(), 1);
        assert_eq!(named[0].name, Some("v_2x2x2_uint8.raw"));
        assert_eq!(clean("../x"), None);
        assert_eq!(clean("/abs"), None);
        assert_eq!(clean("a/b.txt"), Some("a/b.txt"));
    }
}
