//! Transfer functions: the file format on disk, presets, opacity correction and
//! pre-integrated tables.

use std::path::PathBuf;

use prism_volume::Classification;
use prism_volume::transfer::{ControlPoint, LUT_SIZE, PreIntegrated, TransferFunction, correct_opacity};

fn scratch(name: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("volume-transfer/{name}"))
}

/// The example of the module documentation.
const DOC_EXAMPLE: &str = r#"
name = "blue-white-red ramp"
reference_step = 1.0

[[points]]
value = 0.0
color = [0.23, 0.30, 0.75]
opacity = 0.0

[[points]]
value = 127.5
color = [0.87, 0.87, 0.87]

[[points]]
value = 255.0
color = [0.71, 0.02, 0.15]
opacity = 0.05
"#;

#[test]
fn the_documented_example_is_the_vtk_ramp() {
    let tf = TransferFunction::from_toml_str(DOC_EXAMPLE).unwrap();
    let ramp = TransferFunction::ramp(0.0, 255.0, 0.05);
    assert_eq!(tf.name, "blue-white-red ramp");
    for v in [-5.0, 0.0, 31.0, 127.5, 200.0, 255.0, 300.0] {
        assert_eq!(tf.eval(v), ramp.eval(v), "at {v}");
    }
    assert!((tf.opacity(127.5) - 0.025).abs() < 1e-7);
}

#[test]
fn files_on_disk_round_trip_and_errors_name_the_file() {
    let dir = scratch("transfer_files");
    let tf = TransferFunction::from_points(&[
        ControlPoint::new(-100.0, [0.0, 0.0, 0.0], 0.0),
        ControlPoint::new(0.0, [0.9, 0.5, 0.4], 0.2),
        ControlPoint::new(0.0, [1.0, 1.0, 1.0], 0.6),
        ControlPoint::new(500.0, [1.0, 1.0, 0.9], 0.9),
    ])
    .unwrap()
    .named("jump")
    .with_reference_step(0.5);
    for ext in ["toml", "json"] {
        let p = dir.join(format!("tf.{ext}"));
        tf.save(&p).unwrap();
        let back = TransferFunction::load(&p).unwrap();
        assert_eq!(back, tf, "{ext}");
        // A jump at 0: the later point wins at the value itself.
        assert_eq!(back.opacity(0.0), 0.6);
        assert!((back.opacity(-1e-3) - 0.2).abs() < 1e-4);
    }
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"points": [{"value": 0, "color": [1, 2]}]}"#).unwrap();
    let e = TransferFunction::load(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.json") && !e.contains('\n'), "{e}");
    let neg = dir.join("neg.toml");
    std::fs::write(&neg, "[[points]]\nvalue = 0\ncolor = [1, 1, 1]\nopacity = -0.5\n").unwrap();
    let e = TransferFunction::load(&neg).unwrap_err().to_string();
    assert!(e.contains("neg.toml") && e.contains("opacity -0.5"), "{e}");
    let e = TransferFunction::load(&dir.join("missing.toml")).unwrap_err().to_string();
    assert!(e.contains("missing.toml"), "{e}");
    let e = tf.save(&dir.join("tf.xml")).unwrap_err().to_string();
    assert!(e.contains("unknown transfer function extension '.xml'"), "{e}");
    let e = TransferFunction::from_toml_str(
        "reference_step = 0\n[[points]]\nvalue = 0\nopacity = 1\ncolor = [1,1,1]\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("reference_step"), "{e}");
}

#[test]
fn presets_classify_hounsfield_units() {
    let bone = TransferFunction::ct_bone();
    assert_eq!(bone.opacity(-1000.0), 0.0);
    assert_eq!(bone.opacity(40.0), 0.0, "soft tissue is invisible in the bone preset");
    assert!(bone.opacity(700.0) > 0.7);
    let skin = TransferFunction::ct_skin();
    assert_eq!(skin.opacity(-1000.0), 0.0, "air");
    assert!(skin.opacity(-350.0) >= 0.4, "the air-skin boundary");
    assert!(skin.opacity(40.0) < 0.1, "soft tissue is faint");
    assert!(skin.opacity(1000.0) > 0.6, "bone");
    let grey = TransferFunction::grey_ramp(10.0, 20.0, 0.3);
    assert_eq!(grey.color(12.5), [0.25; 3]);
    assert!((grey.opacity(15.0) - 0.15).abs() < 1e-6);
    assert!(TransferFunction::preset("ct-bone", 0.0, 1.0).is_some());
    assert!(TransferFunction::preset("nope", 0.0, 1.0).is_none());
    // From the CT classification of the histogram module: flat per material.
    let c = Classification::ct_hounsfield();
    let tf = TransferFunction::from_classification(&c, 20.0).unwrap();
    assert_eq!(tf.opacity(-1000.0), 0.0);
    assert!((tf.opacity(100.0) - 0.3).abs() < 1e-6, "soft tissue");
    assert!((tf.opacity(1000.0) - 0.9).abs() < 1e-6, "bone");
    assert_eq!(tf.color(1000.0), [1.0, 1.0, 0.95]);
    // Halfway through the transition between soft tissue and bone.
    assert!((tf.opacity(200.0) - 0.6).abs() < 1e-6);
}

#[test]
fn opacity_correction_follows_the_step() {
    let tf = TransferFunction::grey_ramp(0.0, 1.0, 0.4);
    assert_eq!(tf.lut(1.0).len(), LUT_SIZE);
    for step in [0.25f32, 0.5, 1.0, 2.0] {
        let lut = tf.lut(step);
        let a = lut.premultiplied(1.0).w;
        assert!((a - (1.0 - 0.6f32.powf(step))).abs() < 1e-6, "step {step}: {a}");
        // n steps of 1/n hide as much as one step of 1.
        let n = (1.0 / step).round() as i32;
        if step < 1.0 {
            assert!((1.0 - (1.0 - a).powi(n) - 0.4).abs() < 1e-5);
        }
        // Colours are premultiplied (at the nearest of the 4096 entries).
        let e = lut.premultiplied(0.5);
        assert!((e.x - 0.5 * e.w).abs() < 1e-3 * e.w, "{e}");
    }
    // A reference step of 2 voxels: the same opacity per 2 voxels.
    let tf2 = TransferFunction::grey_ramp(0.0, 1.0, 0.4).with_reference_step(2.0);
    assert!((tf2.lut(2.0).premultiplied(1.0).w - 0.4).abs() < 1e-6);
    assert!((tf2.lut(1.0).premultiplied(1.0).w - correct_opacity(0.4, 0.5)).abs() < 1e-6);
}

#[test]
fn pre_integration_matches_brute_force() {
    let tf = TransferFunction::from_tables(
        vec![(0.0, [0.1, 0.2, 0.9]), (0.5, [1.0, 1.0, 1.0]), (1.0, [0.9, 0.1, 0.1])],
        vec![(0.0, 0.0), (0.4, 0.0), (0.5, 0.8), (0.6, 0.0), (1.0, 0.3)],
    )
    .unwrap();
    let step = 1.5f32;
    let pi = PreIntegrated::new(&tf, 256, step);
    for (f, b) in [(0.1f32, 0.9f32), (0.9, 0.1), (0.45, 0.55), (0.3, 0.3), (0.0, 1.0)] {
        // Front to back through the segment in 20000 pieces.
        let m = 20000;
        let (mut c, mut a) = ([0.0f64; 3], 0.0f64);
        for i in 0..m {
            let v = f + (b - f) * (i as f32 + 0.5) / m as f32;
            let e = tf.eval(v);
            let ai = correct_opacity(e[3], step / m as f32) as f64;
            let w = (1.0 - a) * ai;
            for k in 0..3 {
                c[k] += w * e[k] as f64;
            }
            a += w;
        }
        let got = pi.lookup(f, b);
        let err = (got.w as f64 - a).abs().max((got.x as f64 - c[0]).abs()).max((got.z as f64 - c[2]).abs());
        assert!(err < 5e-3, "segment {f} -> {b}: {got:?} vs {c:?}, {a}");
    }
    // The order matters: seen from the blue end the segment looks bluer.
    assert!(pi.lookup(0.0, 1.0).z > pi.lookup(1.0, 0.0).z);
}
