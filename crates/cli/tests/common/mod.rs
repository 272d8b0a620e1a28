//! What the CLI tests share: running the binary and scratch files under `target/`.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `prism` with `args` and waits for it.
pub fn prism(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prism")).args(args).output().expect("run prism")
}

/// Runs `prism args` and checks that it is refused as the bar asks: exit 1 (Prism's own
/// checks) or 2 (the argument parser's ranges), never a panic (101); one line that says
/// `says`; within 10 s.
#[allow(dead_code)] // (not every test binary that shares this module refuses input)
pub fn assert_refused(args: &[&str], says: &str) {
    let t = std::time::Instant::now();
    let o = prism(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: exit {:?} (a panic?): {err}", o.status);
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.contains(says), "{args:?}: {err} does not say {says}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(t.elapsed() < std::time::Duration::from_secs(10), "{args:?}: took {:?}", t.elapsed());
}

/// `target/test-scratch/SUB/NAME` (the folder made).
#[allow(dead_code)] // (not every test binary that shares this module writes files)
pub fn scratch_in(sub: &str, name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch").join(sub);
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}
