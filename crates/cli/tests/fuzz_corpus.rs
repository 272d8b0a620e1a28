//! The fuzzing corpus on stable Rust: every file of `fuzz/corpus/<target>/` and
//! `fuzz/crashes-fixed/<target>/` goes through the same entry points as the fuzz target
//! (the harness `fuzz/src/lib.rs`, compiled here by path), and each must be accepted or
//! refused with one line naming the file, never a panic, and quickly. So CI keeps every
//! case the fuzzer found without nightly or libFuzzer.

#[allow(dead_code)]
#[path = "../../../fuzz/src/lib.rs"]
mod prism_fuzz;

use prism_fuzz::{Target, check};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

/// The files of `dir` (none when it does not exist), sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Replay every file of `sub/<target>/`; returns how many ran, and the failures.
fn replay(sub: &str) -> (usize, Vec<String>) {
    let mut failures = Vec::new();
    let mut n = 0;
    for t in Target::ALL {
        for f in files(&fuzz_dir().join(sub).join(t.name())) {
            let data = std::fs::read(&f).expect("corpus file");
            let start = Instant::now();
            let r = std::panic::catch_unwind(|| check(t, &data));
            let dt = start.elapsed();
            let name = format!("{sub}/{}/{}", t.name(), f.file_name().unwrap_or_default().to_string_lossy());
            if r.is_err() {
                failures.push(format!("{name}: panicked (see the message above)"));
            } else if dt > Duration::from_secs(10) {
                failures.push(format!("{name}: took {dt:?}"));
            }
            n += 1;
        }
    }
    (n, failures)
}

#[test]
fn every_corpus_file_is_read_or_refused_in_one_line() {
    for t in Target::ALL {
        let dir = fuzz_dir().join("corpus").join(t.name());
        assert!(!files(&dir).is_empty(), "target {} has no corpus in {}", t.name(), dir.display());
    }
    let (n, failures) = replay("corpus");
    assert!(failures.is_empty(), "{} of {n} corpus files failed:\n{}", failures.len(), failures.join("\n"));
    eprintln!("{n} corpus files replayed");
}

#[test]
fn every_fixed_crash_is_read_or_refused_in_one_line() {
    let (n, failures) = replay("crashes-fixed");
    assert!(failures.is_empty(), "{} of {n} fixed crashes failed:\n{}", failures.len(), failures.join("\n"));
    eprintln!("{n} fixed crashes replayed");
}

/// Every target directory under `fuzz/corpus` and `fuzz/crashes-fixed` is a known target
/// (a misspelt folder would never be replayed).
#[test]
fn corpus_folders_are_targets() {
    for sub in ["corpus", "crashes-fixed"] {
        let Ok(rd) = std::fs::read_dir(fuzz_dir().join(sub)) else { continue };
        for e in rd.filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().into_owned();
            assert!(Target::from_name(&name).is_some(), "{sub}/{name} is not a fuzz target");
        }
    }
}
