//! `prism volume iso` and `prism volume isolines` end to end: a torus volume written by the
//! test becomes the same closed genus-1 mesh in PLY, OBJ and glTF, which `prism render` then
//! draws; isolines come out as SVG polylines and as a PNG over the slice.

mod common;

use common::prism;
use prism_core::image_io::read_image;
use std::path::PathBuf;
use std::sync::OnceLock;

const N: usize = 40;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("volume-iso", name)
}

/// A torus (major radius 10, minor 4 voxels) as a distance field in f32, centred. Written
/// once per run: the tests run in parallel, and rewriting the file under a reader truncates it.
fn torus() -> PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(write_torus).clone()
}

fn write_torus() -> PathBuf {
    let mut bytes = Vec::with_capacity(N * N * N * 4);
    for z in 0..N {
        for y in 0..N {
            for x in 0..N {
                let p = [x, y, z].map(|i| i as f32 - (N as f32 - 1.0) / 2.0);
                let q = ((p[0] * p[0] + p[1] * p[1]).sqrt() - 10.0, p[2]);
                let d = (q.0 * q.0 + q.1 * q.1).sqrt() - 4.0;
                bytes.extend(d.to_le_bytes());
            }
        }
    }
    let path = scratch(&format!("torus_{N}x{N}x{N}_float32.raw"));
    std::fs::write(&path, bytes).unwrap();
    path
}

fn run_ok(args: &[&str]) -> String {
    let out = prism(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "prism {args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned() + &err
}

#[test]
fn iso_writes_the_same_closed_torus_in_every_format_and_it_renders() {
    let vol = torus();
    let v = vol.to_str().unwrap();
    let mut counts = Vec::new();
    for ext in ["ply", "obj", "glb", "gltf"] {
        let out = scratch(&format!("torus.{ext}"));
        let report = run_ok(&["volume", "iso", v, "--level", "0", "-o", out.to_str().unwrap(), "--stats"]);
        assert!(report.contains("genus 1"), "{ext}: {report}");
        let m = prism_scene::mesh_io::load_mesh_file(&out).unwrap().mesh;
        let t = m.topology();
        assert!(t.watertight(), "{ext}: closed after the round trip");
        assert_eq!(t.euler, 0, "{ext}: a torus");
        assert_eq!(m.normals.len(), m.positions.len(), "{ext}: gradient normals kept");
        counts.push((m.triangle_count(), m.vertex_count()));
    }
    assert!(counts.windows(2).all(|w| w[0] == w[1]), "same mesh in every format: {counts:?}");
    // The surface renderers take the mesh (shown on a floor under a light).
    let png = scratch("torus.png");
    let ply = scratch("torus.ply");
    run_ok(&[
        "render",
        ply.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
        "--spp",
        "1",
        "-q",
    ]);
    let img = read_image(&png).unwrap();
    assert_eq!((img.width, img.height), (64, 48));
    let lit = img.pixels.iter().filter(|p| p.max_element() > 0.05).count();
    assert!(lit > 64 * 48 / 10, "the torus and its floor are drawn: {lit} lit pixels");
}

#[test]
fn isolines_write_svg_polylines_and_a_png() {
    let vol = torus();
    let v = vol.to_str().unwrap();
    let svg = scratch("slice.svg");
    run_ok(&["volume", "isolines", v, "--level", "0", "--level", "2", "-o", svg.to_str().unwrap()]);
    let text = std::fs::read_to_string(&svg).unwrap();
    // The middle slice of the torus cuts it in two rings per level: closed polylines.
    let lines =
        text.matches("<polyline").count() + text.matches("<polygon").count() + text.matches("<path").count();
    assert!(lines >= 4, "two rings at each of two levels: {lines} in {svg:?}");
    let png = scratch("slice.png");
    run_ok(&["volume", "isolines", v, "--level", "0", "-o", png.to_str().unwrap()]);
    let img = read_image(&png).unwrap();
    assert!(img.width >= N && img.height >= N);
}
