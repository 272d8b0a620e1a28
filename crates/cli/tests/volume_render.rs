//! `prism volume render` and `prism bench volume` end to end, on a small analytic volume the
//! tests write themselves: every method draws the same blob, turntables write their frames,
//! bad options give one line and exit 1, and the bench prints its rows as JSON.

mod common;

use common::prism;
use prism_core::HdrImage;
use prism_core::image_io::read_image;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const N: usize = 32;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("volume-render", name)
}

/// A 32^3 u8 volume: a soft ball (density falling linearly from 255 at the centre to 0 at
/// radius 12) and, off-centre, a small dense cube, so that turntable frames differ. Written
/// once per test run, with the dimensions in the name for the raw reader.
fn volume() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let mut data = Vec::with_capacity(N * N * N);
        for z in 0..N {
            for y in 0..N {
                for x in 0..N {
                    let p = [x, y, z].map(|i| i as f32 - 15.5);
                    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    let ball = 255.0 * (1.0 - r / 12.0).clamp(0.0, 1.0);
                    let cube = if (24..28).contains(&x) && (4..8).contains(&y) && (12..20).contains(&z) {
                        220.0
                    } else {
                        0.0
                    };
                    data.push(ball.max(cube).round() as u8);
                }
            }
        }
        let path = scratch(&format!("blob_{N}x{N}x{N}_uint8.raw"));
        std::fs::write(&path, data).unwrap();
        path
    })
}

/// A transfer function file: transparent at 0, white with opacity 0.2 per voxel at 255.
fn tf_file() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let path = scratch("white.toml");
        std::fs::write(
            &path,
            "[[points]]\nvalue = 0.0\ncolor = [1.0, 0.9, 0.8]\nopacity = 0.0\n\n\
             [[points]]\nvalue = 255.0\ncolor = [1.0, 1.0, 1.0]\nopacity = 0.2\n",
        )
        .unwrap();
        path
    })
}

fn render(out: &Path, extra: &[&str]) -> HdrImage {
    let _ = std::fs::remove_file(out);
    let mut args =
        vec!["volume", "render", volume().to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    let o = prism(&args);
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    read_image(out).unwrap()
}

/// The share of pixels brighter than the (black) background.
fn covered(img: &HdrImage) -> f64 {
    img.pixels.iter().filter(|p| p.max_element() > 1e-3).count() as f64 / img.pixels.len() as f64
}

fn mean(img: &HdrImage) -> f64 {
    img.pixels.iter().map(|p| p.element_sum() as f64 / 3.0).sum::<f64>() / img.pixels.len() as f64
}

fn mean_abs_diff(a: &HdrImage, b: &HdrImage) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let s: f64 =
        a.pixels.iter().zip(&b.pixels).map(|(p, q)| (*p - *q).abs().element_sum() as f64 / 3.0).sum();
    s / a.pixels.len() as f64
}

#[test]
fn every_method_draws_the_blob_and_they_agree() {
    let tf = tf_file().to_str().unwrap();
    let base = ["--size", "64x48", "--tf", tf];
    // Linear PFM output so the images compare before any tone curve.
    let reference = render(&scratch("raycast.pfm"), &[&base[..], &["--no-shade"]].concat());
    assert_eq!((reference.width, reference.height), (64, 48));
    let (cover, level) = (covered(&reference), mean(&reference));
    assert!(cover > 0.1 && cover < 0.9, "raycast covers {cover}");
    assert!(level > 0.02, "raycast mean {level}");
    for method in ["shear-warp", "splat", "slices-axis", "slices-view"] {
        let img = render(&scratch(&format!("{method}.pfm")), &[&base[..], &["--method", method]].concat());
        assert_eq!((img.width, img.height), (64, 48), "{method}");
        assert!(covered(&img) > 0.1, "{method}: covers only {}", covered(&img));
        // The methods sample and reconstruct differently: shear-warp resamples the sheared
        // slices bilinearly and warps once more, splatting blurs with a Gaussian of 0.65
        // voxels, slices interpolate on their own planes. On this blob they differ from the
        // ray caster by 0.1 % (slices) to 1.6 % (splat) of its mean brightness, mostly at the
        // soft rim. 5 % leaves room for that on any platform, while a view turned by 90
        // degrees (checked below) differs by about 17 %: a wrong orientation, scale or
        // compositing order would not pass.
        let d = mean_abs_diff(&reference, &img);
        assert!(d < 0.05 * level, "{method}: mean abs diff {d} vs raycast mean {level}");
    }
    // The tolerance tells views apart: the same render turned by 90 degrees is outside it.
    let turned = render(&scratch("turned.pfm"), &[&base[..], &["--no-shade", "--azimuth", "90"]].concat());
    let d = mean_abs_diff(&reference, &turned);
    assert!(d > 0.05 * level, "a turned view differs by only {d}");
}

#[test]
fn modes_presets_and_formats() {
    for (name, extra) in [
        ("auto.png", vec![]),
        ("mip.exr", vec!["--mode", "mip"]),
        ("average.hdr", vec!["--mode", "average", "--tf", "grey"]),
        ("iso.png", vec!["--iso-level", "100"]),
        ("iso-mid.png", vec!["--mode", "iso", "--no-shade"]),
        ("ramp.png", vec!["--tf", "ramp", "--step", "0.25", "--background", "0.1,0.2,0.3"]),
        ("near.png", vec!["--azimuth", "-30", "--elevation", "60", "--distance", "80", "--threads", "1"]),
    ] {
        let mut args = vec!["--size", "40x30"];
        args.extend(extra);
        let img = render(&scratch(name), &args);
        assert_eq!((img.width, img.height), (40, 30), "{name}");
        assert!(mean(&img) > 0.01, "{name}: empty image");
    }
}

#[test]
fn a_turntable_writes_every_frame() {
    let out = scratch("turn.png");
    for i in 0..4 {
        let _ = std::fs::remove_file(scratch(&format!("turn_{i:03}.png")));
    }
    let o = prism(&[
        "volume",
        "render",
        volume().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--size",
        "32x32",
        "--turntable",
        "3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Not quiet: one summary line naming the first and last frame.
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("3 frames") && err.contains("turn_002.png") && err.contains("Msamples/s"), "{err}");
    let frames: Vec<HdrImage> =
        (0..3).map(|i| read_image(&scratch(&format!("turn_{i:03}.png"))).unwrap()).collect();
    assert!(!scratch("turn_003.png").exists());
    for f in &frames {
        assert_eq!((f.width, f.height), (32, 32));
        assert!(covered(f) > 0.05);
    }
    // The cube stands off the axis: each turn of 120 degrees shows it elsewhere.
    assert!(mean_abs_diff(&frames[0], &frames[1]) > 1e-3);
    assert!(mean_abs_diff(&frames[1], &frames[2]) > 1e-3);
}

#[test]
fn bad_options_give_one_line_and_exit_1() {
    let vol = volume().to_str().unwrap();
    let out = scratch("bad.png");
    let out = out.to_str().unwrap();
    let missing = scratch("no-such-volume.nrrd");
    let missing = missing.to_str().unwrap();
    let tf_missing = scratch("no-such-tf.toml");
    for (args, says) in [
        (vec!["volume", "render", vol, "-o", out, "--tf", "sepia"], "sepia"),
        (vec!["volume", "render", vol, "-o", out, "--tf", tf_missing.to_str().unwrap()], "no-such-tf.toml"),
        (vec!["volume", "render", vol, "-o", out, "--size", "0x5"], "0x5"),
        (vec!["volume", "render", vol, "-o", out, "--size", "64"], "--size"),
        (vec!["volume", "render", missing, "-o", out], "no-such-volume.nrrd"),
        (vec!["volume", "render", vol, "-o", out, "--azimuth", "NaN"], "--azimuth"),
        (vec!["volume", "render", vol, "-o", out, "--step", "0"], "--step"),
        (vec!["volume", "render", vol, "-o", out, "--iso-level", "nan"], "--iso-level"),
        (vec!["volume", "render", vol, "-o", out, "--distance", "-1"], "--distance"),
        (vec!["volume", "render", vol, "-o", out, "--background", "1,2"], "--background"),
        (vec!["volume", "render", vol, "-o", out, "--turntable", "0"], "--turntable"),
        (vec!["volume", "render", vol, "-o", out, "--threads", "0"], "--threads"),
        (vec!["volume", "render", vol, "-o", out, "--method", "splat", "--mode", "mip"], "--mode"),
        (vec!["volume", "render", vol, "-o", out, "--mode", "mip", "--shade"], "--shade"),
        (vec!["volume", "render", vol, "-o", out, "--method", "shear-warp", "--step", "1"], "--step"),
        (vec!["volume", "render", vol, "-o", "out.gif"], "out.gif"),
        (vec!["bench", "volume", missing, "--frames", "1"], "no-such-volume.nrrd"),
        (vec!["bench", "volume", vol, "--frames", "0"], "--frames"),
        (vec!["bench", "volume", vol, "--frames", "1", "--simd", "sse9"], "--simd"),
        (vec!["volume", "render", vol, "-o", out, "--preintegrate", "--mode", "mip"], "--preintegrate"),
        (vec!["volume", "render", vol, "-o", out, "--preintegrate", "--method", "splat"], "--preintegrate"),
        (vec!["volume", "render", vol, "-o", out, "--series", "1.2;rm"], "--series"),
    ] {
        common::assert_refused(&args, says);
    }
    assert!(!Path::new(out).exists(), "an image was written for bad options");
}

#[test]
fn bench_volume_prints_its_rows_as_json() {
    let o =
        prism(&["bench", "volume", volume().to_str().unwrap(), "--frames", "1", "--size", "64", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["bench"], "volume");
    assert_eq!(v["dims"], serde_json::json!([N, N, N]));
    assert_eq!(v["size"], serde_json::json!([64, 64]));
    let rows = v["methods"].as_array().expect("methods");
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    for want in [
        "raycast composite",
        "raycast mip",
        "raycast iso",
        "shear-warp",
        "splat",
        "slices axis",
        "slices view",
    ] {
        assert!(names.contains(&want), "no {want} row in {names:?}");
    }
    for r in rows {
        let num = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{}: {k} is not a number", r["name"]));
        assert!(num("ms_per_frame_median") > 0.0, "{r}");
        assert!(num("samples_per_s") > 0.0, "{r}");
        for share in ["early_termination_share", "empty_space_share"] {
            assert!((0.0..=1.0).contains(&num(share)), "{r}");
        }
    }
    // The ball is mostly empty space around it: the composite rows skip some of it.
    let composite = rows.iter().find(|r| r["name"] == "raycast composite").unwrap();
    assert!(composite["empty_space_share"].as_f64().unwrap() > 0.0, "{composite}");
}

#[test]
fn pre_integration_and_the_scalar_reference_draw_the_same_blob() {
    let plain = render(&scratch("plain.png"), &["--step", "1", "--no-shade"]);
    let pre = render(&scratch("pre.png"), &["--step", "1", "--no-shade", "--preintegrate"]);
    assert!(covered(&pre) > 0.05, "nothing drawn");
    let d = mean_abs_diff(&plain, &pre);
    assert!(d < 0.02, "pre-integrated differs by {d}");
    // The bench's scalar reference and SIMD packets agree on samples per frame to a few %.
    let rows = |simd: &str| {
        let o = prism(&[
            "bench",
            "volume",
            volume().to_str().unwrap(),
            "--frames",
            "1",
            "--size",
            "48",
            "--json",
            "--only",
            "vtk-ramp",
            "--simd",
            simd,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        assert_eq!(v["simd"], simd);
        v["methods"][0]["rays_per_frame"].as_f64().unwrap()
    };
    assert_eq!(rows("off"), rows("auto"));
}

#[test]
fn dicom_info_lists_the_series_of_a_folder() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../volume/tests/dicom/two_series");
    let dir = dir.to_str().unwrap();
    let o = prism(&["volume", "info", dir]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("2 series") && text.contains(".24.7") && text.contains(".24.8"), "{text}");
    let o = prism(&["volume", "info", dir, "--series", "1.2.826.0.1.3680043.8.498.24.8"]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("64 x 64 x 2"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    common::assert_refused(&["volume", "render", dir, "-o", "x.png"], "--series");
}
