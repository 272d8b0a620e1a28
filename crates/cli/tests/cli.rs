//! The `prism` command end to end: renders, errors, listing, info and Ctrl-C.

mod common;

use common::prism;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("cli", name)
}

fn bad_input() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

#[test]
fn renders_the_builtin_cornell_box_to_png_exr_and_pfm() {
    for ext in ["png", "exr", "pfm"] {
        let out = scratch(&format!("cornell.{ext}"));
        let _ = std::fs::remove_file(&out);
        let o = prism(&[
            "render",
            "cornell",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "24",
            "--height",
            "20",
            "--spp",
            "2",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let img = prism_core::image_io::read_image(&out).unwrap();
        assert_eq!((img.width, img.height), (24, 20));
        assert!(img.mean().x > 0.01, "{ext}: image is black");
    }
}

#[test]
fn every_bad_input_gives_one_line_and_a_nonzero_exit() {
    let mut n = 0;
    for entry in std::fs::read_dir(bad_input()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let scene_like = ["scene-", "mesh-", "pbrt-", "mitsuba-"].iter().any(|p| name.starts_with(p));
        let args: Vec<&str> = if scene_like {
            vec!["render", path.to_str().unwrap(), "-o", "/dev/null", "--quiet"]
        } else if name.starts_with("volume-") {
            vec!["volume", "info", path.to_str().unwrap()]
        } else if name.starts_with("image-") {
            vec!["info", path.to_str().unwrap()]
        } else {
            continue;
        };
        let t = Instant::now();
        let o = prism(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name} was accepted");
        assert_eq!(o.status.code(), Some(1), "{name}: exit {:?} (a panic?): {err}", o.status);
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: not one line: {err}");
        assert!(
            err.contains(&name) || err.contains(path.file_stem().unwrap().to_str().unwrap()),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(t.elapsed() < Duration::from_secs(5), "{name}: took {:?}", t.elapsed());
        n += 1;
    }
    assert!(n >= 100, "only {n} bad inputs");
}

#[test]
fn bad_options_are_refused() {
    for args in [
        vec!["render", "cornell", "--spp", "0"],
        vec!["render", "cornell", "--width", "0"],
        vec!["render", "cornell", "--tonemap", "sepia"],
        vec!["render", "no-such-scene"],
        vec!["render", "no-such-file.toml"],
        vec!["render", "cornell", "-o", "out.gif", "--width", "4", "--height", "4", "--spp", "1"],
    ] {
        let o = prism(&args);
        // (1 from Prism's own checks, 2 from the argument parser's ranges)
        assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: exit {:?}", o.status);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
    // An unknown name lists every name `render` takes, the rasterizer's worlds too.
    let err = String::from_utf8_lossy(&prism(&["render", "no-such-scene"]).stderr).into_owned();
    assert!(err.contains("built-ins: cornell") && err.contains("city, rooms, model"), "{err}");
}

/// Values that would hang, fill the memory or do nothing (options the method ignores) are
/// refused with one line (clap's
/// own parse errors exit with 2, Prism's checks with 1), and a mesh with nothing to draw is
/// an error, not a panic.
#[test]
fn absurd_values_and_empty_meshes_are_refused() {
    let empty = scratch("empty.obj");
    std::fs::write(&empty, "hello\n").unwrap();
    // A real (tiny) volume, so that the volume commands get past loading it.
    let vol = scratch("cube_4x4x4_uint8.raw");
    std::fs::write(&vol, (0..64u8).collect::<Vec<u8>>()).unwrap();
    let (e, v) = (empty.to_str().unwrap(), vol.to_str().unwrap());
    let iso = scratch("iso.svg");
    let iso = iso.to_str().unwrap();
    let hist = scratch("h.svg");
    let hist = hist.to_str().unwrap();
    for (args, says) in [
        (vec!["render", "cornell", "--threads", "100000"], "from 1 to 1024"),
        (vec!["render", "cornell", "--checkpoint", "nan"], "--checkpoint"),
        (vec!["render", "cornell", "--checkpoint", "0"], "--checkpoint"),
        (vec!["render", "cornell", "--pass-spp", "0"], "--pass-spp"),
        (vec!["render", "cornell", "--method", "raster", "--aux"], "--aux"),
        (vec!["render", "cornell", "--method", "radiosity", "--time", "2"], "--time"),
        (vec!["render", "cornell", "--camera-path", "frames"], "--camera-path"),
        (vec!["render", e, "-o", "/dev/null"], "no triangles"),
        (vec!["radiosity", e], "no triangles"),
        (vec!["radiosity", "cornell", "--patch-size", "0.0001"], "elements, more than"),
        (vec!["radiosity", "cornell", "--snapshot-every", "0"], "--snapshot-every"),
        (vec!["radiosity", "cornell", "--orbit", "3"], "--image"),
        (vec!["radiosity", "cornell", "-o", "box.stl"], "unsupported mesh extension"),
        (vec!["radiosity", "cornell", "--image", "box.gif"], "unsupported image extension"),
        // Refused before the render, not after it (this one would take minutes).
        (vec!["render", "cornell", "--spp", "100000", "-o", "out.gif"], "unsupported image extension"),
        (vec!["volume", "isolines", v, "--level", "nan", "-o", iso], "--level must be finite"),
        (vec!["volume", "histogram", v, "-o", hist], "drawn as a .png"),
    ] {
        common::assert_refused(&args, says);
    }
}

#[test]
fn scenes_and_info() {
    let o = prism(&["scenes"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for name in ["cornell", "cornell-original", "whitted", "spheres", "bunny"] {
        assert!(s.contains(name), "{s}");
    }
    let o = prism(&["info", "whitted"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("2 sphere"));
}

#[test]
fn info_reads_every_mesh_in_the_data_folder() {
    let Some(dir) = prism_core::test_data::data_file("meshes") else { return };
    let mut stack = vec![dir];
    let mut n = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let ext = p.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
            if !["obj", "ply", "gltf", "glb"].contains(&ext.as_str()) {
                continue;
            }
            let o = prism(&["info", p.to_str().unwrap()]);
            let out = String::from_utf8_lossy(&o.stdout);
            assert!(o.status.success(), "{}: {}", p.display(), String::from_utf8_lossy(&o.stderr));
            assert!(out.contains("triangles: "), "{out}");
            n += 1;
        }
    }
    assert!(n >= 10, "only {n} meshes");
}

#[test]
fn ctrl_c_keeps_the_image_so_far_and_exits_nonzero() {
    let out = scratch("interrupted.png");
    let _ = std::fs::remove_file(&out);
    let child = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args([
            "render",
            "cornell",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "512",
            "--height",
            "512",
            "--spp",
            "100000",
            "--quiet",
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let ok = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success();
    assert!(ok);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    assert!(Path::new(&out).exists(), "no partial image written");
    let img = prism_core::image_io::read_image(&out).unwrap();
    assert_eq!((img.width, img.height), (512, 512));
}

#[test]
fn a_resumed_render_equals_an_uninterrupted_one() {
    // Bidirectional path tracing too: its checkpoints keep the light splatted so far.
    for method in ["path", "bdpt"] {
        resumed_equals_uninterrupted(method);
    }
}

fn resumed_equals_uninterrupted(method: &str) {
    let base = [
        "render",
        "cornell",
        "--method",
        method,
        "--width",
        "24",
        "--height",
        "24",
        "--spp",
        "8",
        "--pass-spp",
        "2",
        "--quiet",
    ];
    let (full, part) = (scratch(&format!("full-{method}.pfm")), scratch(&format!("part-{method}.pfm")));
    let _ = std::fs::remove_file(scratch(&format!("part-{method}.pfm.ckpt")));
    let run = |extra: &[&str], out: &Path| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(&["-o", out.to_str().unwrap()]);
        a.extend_from_slice(extra);
        let o = prism(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[], &full);
    // Stop after the first pass (a tiny time budget), leaving a checkpoint, then resume.
    run(&["--time", "0.000001"], &part);
    assert!(scratch(&format!("part-{method}.pfm.ckpt")).exists());
    let first = prism_core::image_io::read_image(&part).unwrap();
    run(&["--resume"], &part);
    let (a, b) =
        (prism_core::image_io::read_image(&full).unwrap(), prism_core::image_io::read_image(&part).unwrap());
    assert_ne!(first, a, "the first pass alone differs");
    assert_eq!(a, b, "resuming gives exactly the uninterrupted image");
    // A checkpoint from another render is refused with one line.
    let o = prism(&["render", "whitted", "-o", part.to_str().unwrap(), "--resume", "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different render"));
}

#[test]
fn aux_buffers_and_samplers() {
    let out = scratch("aux.png");
    for sampler in ["independent", "stratified", "halton", "sobol"] {
        let o = prism(&[
            "render",
            "cornell",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "4",
            "--sampler",
            sampler,
            "--aux",
            "--quiet",
        ]);
        assert!(o.status.success(), "{sampler}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let depth = prism_core::image_io::read_image(&scratch("aux.depth.exr")).unwrap();
    // Above the tall box, the back wall is about 4.93 from the camera.
    assert!((depth.get(8, 5).x - 4.93).abs() < 0.1, "depth {}", depth.get(8, 5));
    let normal = prism_core::image_io::read_image(&scratch("aux.normal.exr")).unwrap();
    assert!((normal.get(8, 5).z - 1.0).abs() < 0.05, "normal {}", normal.get(8, 5));
    let albedo = prism_core::image_io::read_image(&scratch("aux.albedo.exr")).unwrap();
    assert!(albedo.get(1, 8).x > 0.4 && albedo.get(1, 8).y < 0.1, "red wall albedo {}", albedo.get(1, 8));
}

/// The scene decides the method unless `--method` does: `cornell` names the path tracer, a
/// pbrt-v4 file its `Integrator` (one warning line when Prism stands in with `path`), a file
/// without one pbrt's default path tracer; `--method` overrides all of them.
#[test]
fn the_scene_names_its_method_and_flags_override_it() {
    let out = scratch("method.png");
    let out = out.to_str().unwrap();
    let small = ["--width", "8", "--height", "8", "--spp", "1"];
    let run = |scene: &str, extra: &[&str]| {
        let mut a = vec!["render", scene, "-o", out];
        a.extend_from_slice(&small);
        a.extend_from_slice(extra);
        let o = prism(&a);
        assert!(o.status.success(), "{scene}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(run("cornell", &[]).contains("cornell: path,"), "cornell's default is path");
    assert!(run("cornell", &["--method", "whitted"]).contains("cornell: whitted,"));
    assert!(run("spheres", &[]).contains("spheres: raycast,"), "built-ins that name none ray cast");
    let dir = scratch("methods");
    std::fs::create_dir_all(&dir).unwrap();
    let body = "LookAt 0 0 -5  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\nLightSource \"point\" \"point3 from\" [0 2 -4]\nShape \"sphere\"\n";
    let write = |name: &str, head: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("{head}{body}")).unwrap();
        p.to_str().unwrap().to_string()
    };
    // bdpt and sppm are Prism's; mlt stands in as bdpt, with one warning line.
    for m in ["bdpt", "sppm"] {
        let f = write(&format!("{m}.pbrt"), &format!("Integrator \"{m}\" \"integer maxdepth\" [3]\n"));
        let err = run(&f, &[]);
        assert!(!err.contains("warning") && err.contains(&format!("{m}: {m},")), "{err}");
    }
    let mlt = write("mlt.pbrt", "Integrator \"mlt\" \"integer maxdepth\" [3]\n");
    let err = run(&mlt, &[]);
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].contains("\"mlt\"") && warnings[0].contains("bidirectional"), "{err}");
    assert!(err.contains("mlt: bdpt,"), "{err}");
    // An explicit method needs no stand-in, so no warning.
    let err = run(&mlt, &["--method", "raycast"]);
    assert!(!err.contains("warning") && err.contains("mlt: raycast,"), "{err}");
    let none = write("none.pbrt", "");
    let err = run(&none, &[]);
    assert!(!err.contains("warning") && err.contains("none: path,"), "{err}");
}

/// `--strategies DIR` writes each bidirectional strategy's images and two contact sheets;
/// other methods refuse it in one line.
#[test]
fn bdpt_writes_each_strategy_as_an_image() {
    let (out, dir) = (scratch("strategies.exr"), scratch("strategies"));
    let _ = std::fs::remove_dir_all(&dir);
    let args = ["render", "cornell", "--width", "16", "--height", "16", "--spp", "2", "--quiet", "-o"];
    let mut a = args.to_vec();
    a.extend_from_slice(&[out.to_str().unwrap(), "--method", "bdpt", "--strategies", dir.to_str().unwrap()]);
    a.extend_from_slice(&["--strategy-depth", "2"]);
    let o = prism(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "s0_t2.exr",
        "s1_t1.exr",
        "s2_t1_unweighted.exr",
        "s0_t3.exr",
        "strategies.png",
        "strategies_unweighted.png",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    assert!(!dir.join("s0_t4.exr").exists(), "paths longer than --strategy-depth have no images");
    // Length 1 is the light seen directly: its two strategies' weighted images sum to what
    // the render shows there.
    let img = |f: &str| prism_core::image_io::read_image(&dir.join(f)).unwrap();
    let lit = img("s0_t2.exr").mean() + img("s1_t1.exr").mean();
    assert!(lit.max_element() > 0.0);
    let mut a = args.to_vec();
    a.extend_from_slice(&[out.to_str().unwrap(), "--method", "path", "--strategies", dir.to_str().unwrap()]);
    let o = prism(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--strategies needs --method bdpt"), "{err}");
}

/// `sppm` renders the Cornell box, and refuses scenes with media and progressive options in
/// one line each.
#[test]
fn sppm_renders_and_refuses_what_it_cannot_do() {
    let out = scratch("sppm.exr");
    let o = prism(&[
        "render",
        "cornell",
        "--method",
        "sppm",
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        "4",
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = prism_core::image_io::read_image(&out).unwrap();
    assert!(img.mean().max_element() > 0.05, "{}", img.mean());
    for (args, want) in [
        (vec!["render", "smoke", "--method", "sppm"], "participating media"),
        (vec!["render", "cornell", "--method", "sppm", "--time", "1"], "one pass"),
        (vec!["render", "cornell", "--method", "sppm", "--radius", "0"], "--radius"),
    ] {
        let mut a = args.clone();
        a.extend_from_slice(&["--width", "8", "--height", "8", "--quiet", "-o", out.to_str().unwrap()]);
        let o = prism(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
