//! The four direct volume rendering methods agree on the same volume, transfer function and
//! view, within stated tolerances (shear-warp and splatting are approximations).

mod render_common;

use prism_volume::render::{
    OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, ShearWarpSettings, SliceOrientation,
    SliceSettings, SplatSettings, raycast, shear_warp, slices, splat,
};
use prism_volume::transfer::TransferFunction;
use render_common::{blobs, dump, mean_rgb, mean_rgb_diff};

struct Case {
    name: &'static str,
    out: RenderOutput,
}

fn all_methods(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    cam: &prism_core::Camera,
) -> (RenderOutput, Vec<Case>) {
    let reference = raycast::render(pv, tf, cam, &RayCastSettings::default().with_step(0.25));
    let cases = vec![
        Case {
            name: "raycast step 1",
            out: raycast::render(pv, tf, cam, &RayCastSettings::default().with_step(1.0)),
        },
        Case { name: "shear-warp", out: shear_warp::render(pv, tf, cam, &ShearWarpSettings::default()) },
        Case { name: "splat", out: splat::render(pv, tf, cam, &SplatSettings::default()) },
        Case {
            name: "slices axis",
            out: slices::render(
                pv,
                tf,
                cam,
                &SliceSettings::default().with_orientation(SliceOrientation::Axis),
            ),
        },
        Case {
            name: "slices view",
            out: slices::render(
                pv,
                tf,
                cam,
                &SliceSettings::default().with_orientation(SliceOrientation::View),
            ),
        },
    ];
    (reference, cases)
}

/// Mean absolute difference of the composited RGB over the pixels the reference covers
/// (opacity above 0.01), and that mean relative to the reference's mean there.
fn covered_diff(out: &RenderOutput, reference: &RenderOutput) -> (f32, f32) {
    let (mut d, mut m, mut n) = (0.0f64, 0.0f64, 0usize);
    for (i, p) in reference.rgba.iter().enumerate() {
        if p.w > 0.01 {
            d += (out.image.pixels[i] - reference.image.pixels[i]).abs().element_sum() as f64 / 3.0;
            m += reference.image.pixels[i].element_sum() as f64 / 3.0;
            n += 1;
        }
    }
    ((d / n as f64) as f32, (d / m) as f32)
}

fn check(label: &str, reference: &RenderOutput, cases: &[Case], limits: &[(&str, f32)]) {
    let m = mean_rgb(reference);
    let covered = reference.rgba.iter().filter(|p| p.w > 0.01).count();
    eprintln!("{label}: reference mean {m:.4}, {covered} covered pixels");
    dump(&format!("{label}_reference"), reference);
    assert!(covered > reference.rgba.len() / 10, "the reference covers only {covered} pixels");
    for c in cases {
        dump(&format!("{label}_{}", c.name.replace(' ', "_")), &c.out);
        let (d, rel) = covered_diff(&c.out, reference);
        let whole = mean_rgb_diff(&c.out, reference);
        eprintln!(
            "{label}: {:<14} mean |diff| over covered pixels {d:.5} ({:.2}% of their mean); whole image {whole:.5}",
            c.name,
            100.0 * rel
        );
        let limit = limits.iter().find(|l| l.0 == c.name).map(|l| l.1).unwrap();
        assert!(
            rel <= limit,
            "{label}: {} differs by {:.2}% of the mean, over {:.1}%",
            c.name,
            100.0 * rel,
            100.0 * limit
        );
    }
}

#[test]
fn four_methods_agree_orthographic() {
    let pv = PreparedVolume::new(blobs(40));
    let tf = TransferFunction::ramp(0.0, 1.0, 0.4);
    let cam = OrbitCamera::new(30.0, 20.0).orthographic().camera(&pv, 128, 128);
    let (reference, cases) = all_methods(&pv, &tf, &cam);
    check(
        "ortho",
        &reference,
        &cases,
        &[
            ("raycast step 1", 0.02),
            ("shear-warp", 0.05),
            ("splat", 0.10),
            ("slices axis", 0.03),
            ("slices view", 0.03),
        ],
    );
}

#[test]
fn four_methods_agree_perspective() {
    let pv = PreparedVolume::new(blobs(40));
    let tf = TransferFunction::ramp(0.0, 1.0, 0.4);
    let cam = OrbitCamera::new(-50.0, 35.0).camera(&pv, 128, 128);
    let (reference, cases) = all_methods(&pv, &tf, &cam);
    check(
        "persp",
        &reference,
        &cases,
        &[
            ("raycast step 1", 0.02),
            ("shear-warp", 0.05),
            ("splat", 0.10),
            ("slices axis", 0.03),
            ("slices view", 0.03),
        ],
    );
}

#[test]
fn four_methods_agree_on_marschner_lobb() {
    // Sharper: the Marschner-Lobb signal at 41^3 has features about 3 voxels across.
    let pv = PreparedVolume::new(render_common::marschner_lobb(41));
    let tf = TransferFunction::ramp(0.0, 1.0, 0.25);
    let cam = OrbitCamera::new(15.0, 20.0).camera(&pv, 128, 128);
    let (reference, cases) = all_methods(&pv, &tf, &cam);
    check(
        "ml41",
        &reference,
        &cases,
        &[
            ("raycast step 1", 0.01),
            ("shear-warp", 0.08),
            ("splat", 0.15),
            ("slices axis", 0.03),
            ("slices view", 0.03),
        ],
    );
}

#[test]
fn four_methods_agree_on_the_engine() {
    let Some(path) = prism_core::test_data::data_file("volumes/engine_256x256x128_uint8.raw") else {
        return;
    };
    let vol = prism_volume::load_volume(&path, &prism_volume::RawHint::default()).unwrap();
    let pv = PreparedVolume::new(vol);
    let tf = TransferFunction::from_tables(
        vec![
            (0.0, [0.3, 0.35, 0.6]),
            (80.0, [0.55, 0.6, 0.8]),
            (160.0, [0.9, 0.9, 0.85]),
            (255.0, [0.9, 0.3, 0.15]),
        ],
        vec![(0.0, 0.0), (60.0, 0.0), (100.0, 0.05), (160.0, 0.3), (255.0, 0.8)],
    )
    .unwrap();
    let cam = OrbitCamera::vtk().camera(&pv, 128, 128);
    let (reference, cases) = all_methods(&pv, &tf, &cam);
    check(
        "engine",
        &reference,
        &cases,
        &[
            ("raycast step 1", 0.02),
            ("shear-warp", 0.15),
            ("splat", 0.25),
            ("slices axis", 0.05),
            ("slices view", 0.05),
        ],
    );
}
