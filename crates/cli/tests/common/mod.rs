//! What the CLI tests share: running the binary and scratch files under `target/`.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `prism` with `args` and waits for it.
pub fn prism(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prism")).args(args).output().expect("run prism")
}

/// `target/test-scratch/SUB/NAME` (the folder made).
pub fn scratch_in(sub: &str, name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch").join(sub);
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}
