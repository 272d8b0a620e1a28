//! `prism radiosity`, `prism render --method radiosity` and `prism bench radiosity` end to end.

mod common;

use common::{prism, scratch_in};
use prism_core::image_io::read_image;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    scratch_in("radiosity", name)
}

fn ok(args: &[&str]) -> String {
    let out = prism(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "prism {args:?} failed: {err}");
    err
}

/// Coarse settings: the CLI is what is tested here, the solvers have their own tests.
const COARSE: [&str; 4] = ["--patch-size", "0.5", "--element-size", "0.25"];

#[test]
fn radiosity_writes_mesh_image_lightmap_and_snapshots() {
    let (ply, glb, png, lm) =
        (scratch("box.ply"), scratch("box.glb"), scratch("box.png"), scratch("box_lm.obj"));
    let snaps = scratch("snaps");
    let _ = std::fs::remove_dir_all(&snaps);
    let mut args =
        vec!["radiosity", "cornell", "-o", ply.to_str().unwrap(), "--image", png.to_str().unwrap()];
    args.extend(COARSE);
    args.extend([
        "--lightmap",
        lm.to_str().unwrap(),
        "--snapshots",
        snaps.to_str().unwrap(),
        "--snapshot-every",
        "20",
    ]);
    args.extend(["--width", "64", "--height", "64", "--display-spp", "1"]);
    let err = ok(&args);
    assert!(err.contains("energy: emitted"), "energy bookkeeping printed: {err}");
    // The mesh reloads with a colour per vertex, not all equal (the walls differ).
    let m = prism_scene::mesh_io::load_mesh_file(&ply).unwrap();
    let mesh = &m.mesh;
    assert!(!mesh.colors.is_empty() && mesh.colors.len() == mesh.positions.len());
    assert!(mesh.colors.iter().any(|c| c.x > c.y * 2.0), "the red wall is red");
    assert!(mesh.colors.iter().any(|c| c.y > c.x * 1.5), "the green wall is green");
    let img = read_image(&png).unwrap();
    assert_eq!((img.width, img.height), (64, 64));
    assert!(lm.exists() && scratch("box_lm_lightmap.png").exists());
    let shots: Vec<_> = std::fs::read_dir(&snaps).unwrap().collect();
    assert!(shots.len() >= 2, "snapshots every 20 shots: {}", shots.len());
    // glTF output of a matrix solution.
    let mut args =
        vec!["radiosity", "cornell", "-o", glb.to_str().unwrap(), "--radiosity-method", "matrix-gs", "-q"];
    args.extend(COARSE);
    ok(&args);
    let g = prism_scene::mesh_io::load_mesh_file(&glb).unwrap();
    assert!(!g.mesh.colors.is_empty());
}

/// Snapshots come from the hierarchy the solver is working on, whatever the method: with
/// hierarchical radiosity (which grows its hierarchy as it goes) the last snapshot is the
/// final image, and an adaptive round's shots get their own files.
#[test]
fn snapshots_follow_a_growing_hierarchy() {
    let (png, snaps) = (scratch("hier.png"), scratch("hier_snaps"));
    let _ = std::fs::remove_dir_all(&snaps);
    let mut args = vec![
        "radiosity",
        "cornell",
        "--radiosity-method",
        "hierarchical",
        "--image",
        png.to_str().unwrap(),
        "--snapshots",
        snaps.to_str().unwrap(),
        "-q",
    ];
    args.extend(COARSE);
    args.extend(["--width", "48", "--height", "48", "--display-spp", "1"]);
    ok(&args);
    let mut names: Vec<String> = std::fs::read_dir(&snaps)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort_by_key(|n| (n.len(), n.clone()));
    assert!(names.len() >= 2, "hierarchical snapshots: {names:?}");
    let last = read_image(&snaps.join(names.last().unwrap())).unwrap();
    let fin = read_image(&png).unwrap();
    assert_eq!(last.pixels, fin.pixels, "the last snapshot ({}) is the final image", names.last().unwrap());
    // An adaptive round solves a finer hierarchy again, from shot 1.
    let _ = std::fs::remove_dir_all(&snaps);
    let mut args = vec!["radiosity", "cornell", "--refine", "1", "--snapshots", snaps.to_str().unwrap()];
    args.extend(["--snapshot-every", "20", "--width", "32", "--height", "32", "--display-spp", "1", "-q"]);
    args.extend(COARSE);
    ok(&args);
    let names: Vec<String> = std::fs::read_dir(&snaps)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().any(|n| n.starts_with("snapshot_round2_")), "the round's own snapshots: {names:?}");
    assert!(names.iter().any(|n| !n.contains("round")), "the first solve's: {names:?}");
}

#[test]
fn render_method_radiosity_matches_prism_radiosity_image() {
    let (a, b) = (scratch("render.pfm"), scratch("direct.pfm"));
    let mut args = vec![
        "render",
        "cornell",
        "--method",
        "radiosity",
        "-o",
        a.to_str().unwrap(),
        "--width",
        "48",
        "--height",
        "48",
    ];
    args.extend(["--spp", "1", "-q"]);
    args.extend(COARSE);
    ok(&args);
    let mut args =
        vec!["radiosity", "cornell", "--image", b.to_str().unwrap(), "--width", "48", "--height", "48"];
    args.extend(["--display-spp", "1", "-q"]);
    args.extend(COARSE);
    ok(&args);
    let (ia, ib) = (read_image(&a).unwrap(), read_image(&b).unwrap());
    assert_eq!(ia.pixels, ib.pixels, "same solution, same camera, same image");
    let mean: f32 = ia.pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / ia.pixels.len() as f32;
    assert!(mean > 0.05, "the box is lit: {mean}");
}

#[test]
fn one_solution_seen_from_an_orbit_of_cameras() {
    let img = scratch("orbit.png");
    let mut args = vec!["radiosity", "cornell", "--image", img.to_str().unwrap(), "--orbit", "8", "-q"];
    args.extend([
        "--eye",
        "0,0,2.5",
        "--target",
        "0,0,0",
        "--width",
        "32",
        "--height",
        "32",
        "--display-spp",
        "1",
    ]);
    args.extend(COARSE);
    ok(&args);
    let _ = std::fs::remove_file(scratch("orbit_008.png"));
    let frames: Vec<_> =
        (0..8).map(|i| read_image(&scratch(&format!("orbit_{i:03}.png"))).unwrap()).collect();
    assert!(!scratch("orbit_008.png").exists());
    // Seen from the open front the box is lit; 45 degrees on, the view differs (the walls are
    // one-sided, so from behind them the box is black).
    let mean = |i: usize| {
        frames[i].pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / frames[i].pixels.len() as f32
    };
    assert!(mean(0) > 0.05, "front view lit: {}", mean(0));
    assert!(frames[0].pixels != frames[1].pixels, "the camera turned");
}

#[test]
fn bad_radiosity_options_are_one_line_errors() {
    let cases: &[&[&str]] = &[
        &["radiosity", "no-such-scene"],
        &["radiosity", "cornell", "--radiosity-method", "magic"],
        &["radiosity", "cornell", "--form-factor", "guess"],
        &["radiosity", "cornell", "--patch-size", "0"],
        &["radiosity", "cornell", "--element-size", "NaN"],
        &["radiosity", "cornell", "--fraction", "1.5"],
        &["radiosity", "cornell", "--hemicube-res", "0", "--form-factor", "hemicube"],
        &["radiosity", "cornell", "--ff-samples", "0"],
        &["radiosity", "cornell", "-o", "/no/such/folder/x.ply"],
        &["radiosity", "cornell", "--display-spp", "0", "--image", "x.png"],
        &["bench", "radiosity", "--elements", "0"],
        &["radiosity", "cornell", "--eye", "1,2", "--image", "x.png"],
        &["radiosity", "cornell", "--eye", "0,1,0", "--target", "0,2,0", "--image", "x.png"],
        &["radiosity", "cornell", "--orbit", "0", "--image", "x.png"],
    ];
    for args in cases {
        let out = prism(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line, got {err}");
    }
}

#[test]
fn bench_radiosity_json_has_rows_and_the_aliasing_table() {
    let out = prism(&[
        "bench",
        "radiosity",
        "--elements",
        "150",
        "--json",
        "--methods",
        "matrix-gs,progressive,hierarchical",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for r in rows {
        assert!(r["elements"].as_u64().unwrap() > 50);
        assert!(r["total_ms"].as_f64().unwrap() > 0.0);
        let lost = r["lost"].as_f64().unwrap();
        assert!((0.2..0.45).contains(&lost), "the open front of the box loses about a third: {lost}");
    }
    assert_eq!(v["aliasing"].as_array().unwrap().len(), 24);
}

/// `--max-shots` stops a progressive solve early, says so, and keeps the image; a solve
/// that reaches `--fraction` first says nothing of it.
#[test]
fn max_shots_stops_early_and_says_so() {
    let png = scratch("capped.png");
    let mut args = vec!["radiosity", "cornell", "--image", png.to_str().unwrap(), "--max-shots", "5"];
    args.extend(COARSE);
    args.extend(["--width", "32", "--height", "32", "--display-spp", "1"]);
    let err = ok(&args);
    assert!(err.contains("5 shots") && err.contains("stopped at --max-shots 5 with"), "{err}");
    assert_eq!(read_image(&png).unwrap().width, 32);
    args[5] = "100000";
    let err = ok(&args);
    assert!(!err.contains("stopped at --max-shots"), "{err}");
    // `render --method radiosity` takes the option too, and says so as well.
    let pfm = scratch("capped.pfm");
    let mut args = vec!["render", "cornell", "--method", "radiosity", "-o", pfm.to_str().unwrap()];
    args.extend(["--max-shots", "5", "--width", "32", "--height", "32"]);
    args.extend(COARSE);
    let err = ok(&args);
    assert!(err.contains("stopped at --max-shots 5 with"), "{err}");
}
