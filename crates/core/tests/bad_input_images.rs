//! Every `tests/bad-input/image-*` file must be rejected by `read_image` (and by
//! `read_image_raw`) quickly, with a one-line message that names the file.
//!
//! What each file gets wrong is listed in `tests/bad-input/README.md`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use prism_core::image_io::{read_image, read_image_raw};

fn bad_input_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

#[test]
fn every_bad_image_is_rejected_with_a_one_line_message_naming_it() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(bad_input_dir())
        .expect("tests/bad-input exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("image-")))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "expected at least 8 image-* files, found {}", files.len());

    let start = Instant::now();
    for path in &files {
        let name = path.file_name().unwrap().to_str().unwrap();
        for (reader, label) in [(read_image as fn(_) -> _, "read_image"), (read_image_raw, "read_image_raw")]
        {
            let t = Instant::now();
            let result = reader(path);
            let elapsed = t.elapsed();
            let err = match result {
                Ok(img) => panic!("{label}({name}) succeeded with a {}x{} image", img.width, img.height),
                Err(e) => e.to_string(),
            };
            println!("{name}: {err}");
            assert!(err.contains(name), "{label}({name}): message does not name the file: {err}");
            assert!(!err.contains('\n') && !err.contains('\r'), "{label}({name}): not one line: {err:?}");
            assert!(err.len() < 400, "{label}({name}): message too long: {err}");
            assert!(elapsed < Duration::from_secs(2), "{label}({name}) took {elapsed:?}");
        }
    }
    assert!(start.elapsed() < Duration::from_secs(10), "took {:?}", start.elapsed());
}

#[test]
fn every_bad_image_is_described_in_the_readme() {
    let readme =
        std::fs::read_to_string(bad_input_dir().join("README.md")).expect("tests/bad-input/README.md");
    for entry in std::fs::read_dir(bad_input_dir()).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.starts_with("image-") {
            assert!(
                readme.contains(&format!("| {name} |")),
                "{name} has no row in tests/bad-input/README.md"
            );
        }
    }
}
