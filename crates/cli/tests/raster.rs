//! `prism render --method raster|bsp` and `prism bench raster` end to end.

mod common;

use common::{prism, scratch_in};
use prism_core::image_io::read_image;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    scratch_in("raster", name)
}

fn ok(args: &[&str]) -> String {
    let out = prism(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "prism {args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned() + &err
}

fn pixels(path: &Path) -> Vec<prism_core::Rgb> {
    read_image(path).unwrap().pixels
}

#[test]
fn culling_changes_nothing_in_the_image_but_the_work() {
    let (none, all) = (scratch("rooms_none.pfm"), scratch("rooms_all.pfm"));
    let size = ["--width", "160", "--height", "90", "-q"];
    let mut a = vec!["render", "rooms", "--method", "raster", "--cull", "none", "-o", none.to_str().unwrap()];
    a.extend(size);
    ok(&a);
    let mut b = vec![
        "render",
        "rooms",
        "--method",
        "raster",
        "--cull",
        "conservative",
        "-o",
        all.to_str().unwrap(),
        "--stats",
    ];
    b.extend(size);
    let report = ok(&b);
    assert!(report.contains("triangles submitted"), "per-stage statistics: {report}");
    assert_eq!(pixels(&none), pixels(&all), "conservative culling is invisible");
}

#[test]
fn bsp_painter_draws_what_the_z_buffer_draws() {
    let (z, bsp) = (scratch("cornell_z.pfm"), scratch("cornell_bsp.pfm"));
    ok(&["render", "cornell", "--method", "raster", "--cull", "none", "-o", z.to_str().unwrap(), "-q"]);
    ok(&["render", "cornell", "--method", "bsp", "-o", bsp.to_str().unwrap(), "-q"]);
    let (a, b) = (pixels(&z), pixels(&bsp));
    let differ = a.iter().zip(&b).filter(|(p, q)| (**p - **q).abs().max_element() > 1e-4).count();
    assert!(differ * 1000 < a.len(), "{differ} of {} pixels differ", a.len());
}

#[test]
fn a_camera_path_writes_frames_and_a_csv() {
    let dir = scratch("path");
    let _ = std::fs::remove_dir_all(&dir);
    let out = scratch("frame.png");
    ok(&[
        "render",
        "rooms",
        "--method",
        "raster",
        "--camera-path",
        dir.to_str().unwrap(),
        "--frame-step",
        "20",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "36",
        "-q",
    ]);
    let frames: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).collect();
    let pngs = frames.iter().filter(|e| e.path().extension().is_some_and(|x| x == "png")).count();
    assert_eq!(pngs, 3, "frames 0, 20 and 40 of 60");
    let csv = std::fs::read_to_string(dir.join("stats.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "header and three frames");
    assert!(lines[0].starts_with("frame,"));
    let fields = lines[0].split(',').count();
    assert!(lines[1..].iter().all(|l| l.split(',').count() == fields));
}

#[test]
fn bench_raster_json_and_bad_options() {
    let out = prism(&[
        "bench", "raster", "--worlds", "rooms", "--step", "30", "--width", "64", "--height", "36", "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["worlds"][0]["rows"].as_array().unwrap();
    assert_eq!(rows[0]["culling"], "none");
    assert!(rows.iter().any(|r| r["culling"] == "portals"));
    let none = rows[0]["triangles_submitted"].as_f64().unwrap();
    let portals =
        rows.iter().find(|r| r["culling"] == "portals").unwrap()["triangles_submitted"].as_f64().unwrap();
    assert!(portals < none, "portal culling submits fewer triangles: {portals} vs {none}");
    for args in [
        vec!["render", "cornell", "--method", "raster", "--cull", "sideways", "-o", "x.png"],
        vec!["render", "cornell", "--method", "bsp", "--camera-path", "dir", "-o", "x.png"],
        vec!["bench", "raster", "--worlds", "moon"],
    ] {
        let o = prism(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && !err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}
