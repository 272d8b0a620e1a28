//! What the fuzzer found in the scene crate (issue 26), each as a small test; the inputs
//! it found are also replayed from `fuzz/crashes-fixed/` by `crates/cli/tests/fuzz_corpus.rs`.

use prism_core::Mesh;
use prism_scene::{Imported, mesh_io::load_mesh_file};

/// A fresh scratch folder for one test (tests run in parallel, and making a scratch folder
/// empties it).
fn folder(test: &str) -> std::path::PathBuf {
    prism_core::test_data::scratch_dir(&format!("fuzz-regressions/{test}"))
}

fn write(dir: &std::path::Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A mesh whose extent overflows f32 (or sits so far out that eye and target round to the
/// same point) used to panic in `scene_from_mesh` ("built-in cameras are valid").
#[test]
fn scene_from_mesh_frames_coordinates_too_large_for_f32() {
    for (a, b) in [(-3e38f32, 3e38f32), (1e30, 1e30 + 1.0)] {
        let mesh = Mesh {
            positions: vec![glam::Vec3::splat(a), glam::Vec3::new(b, a, a), glam::Vec3::new(a, b, a)],
            indices: vec![[0, 1, 2]],
            ..Default::default()
        };
        let imported = Imported { mesh, ..Default::default() };
        let scene = prism_scene::builtin::scene_from_mesh("huge", imported);
        assert!(scene.camera.width > 0);
    }
}

/// A line break quoted from the file (an OBJ `usemtl` name ending in CR) made a two-line error.
#[test]
fn errors_quoting_line_breaks_stay_one_line() {
    let dir = folder("line-breaks");
    write(&dir, "cr.mtl", b"newmtl a\nKd 1 0 0\n");
    let obj = write(&dir, "cr.obj", b"mtllib cr.mtl\nusemtl b\r\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let e = load_mesh_file(&obj).unwrap_err().to_string();
    assert!(!e.contains('\n') && !e.contains('\r'), "{e:?}");
    assert!(e.contains("cr.obj"), "{e}");
}

/// The gltf crate's validation indexed a POSITION accessor that does not exist (a panic).
#[test]
fn gltf_position_accessor_out_of_range_is_refused() {
    let gltf = br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":5}}]}],"accessors":[]}"#;
    let p = write(&folder("gltf-accessor"), "bad-position.gltf", gltf);
    let e = load_mesh_file(&p).unwrap_err().to_string();
    assert!(e.contains("attribute accessor 5 out of range (0 accessors)"), "{e}");
}
