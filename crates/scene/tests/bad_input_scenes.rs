//! Every malformed scene file in `tests/bad-input/` is refused with one line naming it.

use std::path::PathBuf;
use std::time::{Duration, Instant};

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

/// A word the message must contain, per file: what is wrong, not just that something is.
fn expected(name: &str) -> &'static str {
    match name {
        "scene-unknown-key.toml" => "widht",
        "scene-wrong-type.toml" => "line",
        "scene-nan-coordinate.toml" => "finite",
        "scene-infinite-radius.toml" => "radius",
        "scene-missing-mesh.toml" => "no-such-mesh.obj",
        "scene-unknown-material.toml" => "gold",
        "scene-zero-resolution.toml" => "resolution",
        "scene-absurd-resolution.toml" => "4000000000x4000000000",
        "scene-missing-camera.toml" => "camera",
        "scene-syntax-error.toml" => "line 5",
        "scene-missing-texture.toml" => "no-such-texture.png",
        "scene-singular-transform.toml" => "singular",
        "scene-degenerate-polygon.toml" => "polygon",
        "scene-bad-fov.toml" => "fov",
        "scene-unknown-shape.toml" => "torus",
        "scene-degenerate-light.toml" => "parallel",
        "scene-eye-equals-target.toml" => "eye",
        "scene-unknown-object-key.toml" => "mystery",
        other => panic!("no expectation for {other}: add one"),
    }
}

#[test]
fn every_bad_scene_is_refused_with_a_one_line_error_naming_the_file() {
    let mut n = 0;
    for entry in std::fs::read_dir(corpus()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with("scene-") {
            continue;
        }
        let t = Instant::now();
        let err = match prism_scene::load_scene_file(&path) {
            Ok(_) => panic!("{name} was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(t.elapsed() < Duration::from_secs(2), "{name} took {:?}", t.elapsed());
        assert!(err.contains(&name), "{name}: message does not name the file: {err}");
        assert!(!err.contains('\n'), "{name}: message is not one line: {err}");
        let want = expected(&name);
        assert!(err.contains(want), "{name}: message lacks '{want}': {err}");
        n += 1;
    }
    assert!(n >= 18, "only {n} scene cases found");
}
