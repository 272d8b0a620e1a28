//! Every malformed mesh file (`mesh-*`) in `tests/bad-input/` is refused by
//! `load_mesh_file`, quickly, with one line naming it and saying what is wrong.

use prism_scene::mesh_io::load_mesh_file;
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

/// Words the message must contain, per file: what is wrong, not just that something is.
fn expected(name: &str) -> &'static [&'static str] {
    match name {
        "mesh-obj-truncated.obj" => &["line 8", "vertex 7 has 2 coordinates"],
        "mesh-obj-face-index-out-of-range.obj" => {
            &["line 14", "face vertex index 40 out of range (8 vertices)"]
        }
        "mesh-obj-nan.obj" => &["line 8", "non-finite"],
        "mesh-obj-inf.obj" => &["line 9", "non-finite"],
        "mesh-obj-missing-mtl.obj" => &["mesh-obj-missing-mtl-nowhere.mtl", "not found"],
        "mesh-obj-missing-texture.obj" => {
            &["no-such-wood.png", "mesh-obj-missing-texture.mtl line 4", "not found"]
        }
        "mesh-obj-texcoord-index-out-of-range.obj" => &["texture coordinate index 5 out of range"],
        "mesh-obj-normal-index-out-of-range.obj" => &["normal index 2 out of range (1 normals)"],
        "mesh-obj-zero-index.obj" => &["index 0"],
        "mesh-obj-bad-mtl-colour.obj" => &["mesh-obj-bad-mtl-colour.mtl", "line 3", "Kd needs 3 numbers"],
        "mesh-obj-unknown-material.obj" => &["line 12", "usemtl 'blue'"],
        "mesh-obj-missing-texture.mtl" | "mesh-obj-bad-mtl-colour.mtl" | "mesh-obj-unknown-material.mtl" => {
            &["material library"]
        }
        "mesh-ply-truncated-binary.ply" => &["truncated"],
        "mesh-ply-lying-header.ply" => &["2000000000 'vertex' elements"],
        "mesh-ply-lying-face-count.ply" => &["4000000000 'face' elements"],
        "mesh-ply-face-index-out-of-range.ply" => &["face 5 uses vertex 17, but there are only 8 vertices"],
        "mesh-ply-nan.ply" => &["vertex 6 has a non-finite coordinate"],
        "mesh-ply-garbage-token.ply" => &["line 12", "zork"],
        "mesh-ply-no-vertex-element.ply" => &["no 'vertex' element"],
        "mesh-gltf-invalid-json.gltf" => &["invalid glTF JSON"],
        "mesh-gltf-accessor-past-view.gltf" => &["accessor 0", "buffer too short"],
        "mesh-gltf-accessor-index-out-of-range.gltf" => &["indices: Index out of bounds"],
        "mesh-gltf-buffer-too-short.gltf" => &["byteLength 104", "buffer too short"],
        "mesh-gltf-missing-bin.gltf" => &["mesh-gltf-missing-bin-nowhere.bin", "not found"],
        "mesh-gltf-vertex-index-out-of-range.gltf" => &["index 9 out of range (3 vertices)"],
        "mesh-gltf-node-cycle.gltf" => &["reached twice"],
        "mesh-glb-truncated.glb" => &["truncated GLB"],
        "mesh-glb-bad-magic.glb" => &["bad magic"],
        "mesh-glb-json-chunk-too-long.glb" => &["JSON chunk"],
        "mesh-unknown-extension.stl" => &["unknown extension '.stl'"],
        other => panic!("no expectation for {other}: add one"),
    }
}

#[test]
fn every_bad_mesh_is_refused_with_a_one_line_error_naming_the_file() {
    let readme = std::fs::read_to_string(corpus().join("README.md")).unwrap_or_default();
    let mut n = 0;
    let mut names: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("mesh-"))
        .collect();
    names.sort();
    for name in names {
        let path = corpus().join(&name);
        let t = Instant::now();
        let err = match load_mesh_file(&path) {
            Ok(m) => panic!("{name} was accepted ({} triangles)", m.mesh.triangle_count()),
            Err(e) => e.to_string(),
        };
        let dt = t.elapsed();
        assert!(dt < Duration::from_millis(500), "{name} took {dt:?}");
        assert!(err.contains(&name), "{name}: message does not name the file: {err}");
        assert!(!err.contains('\n') && !err.contains('\r'), "{name}: message is not one line: {err}");
        for want in expected(&name) {
            assert!(err.contains(want), "{name}: message lacks '{want}': {err}");
        }
        assert!(readme.contains(&format!("| {name} |")), "{name} has no row in tests/bad-input/README.md");
        eprintln!("{name}: {err}");
        n += 1;
    }
    assert!(n >= 16, "only {n} mesh cases found");
}
