//! Heterogeneous media against Mitsuba 3: a box of smoke with two lumps of density (a
//! 20 x 16 x 12 grid), coloured albedo and forward scattering (g = 0.4) in a Cornell box,
//! written by `bench/smoke_grid.py` as a Mitsuba scene (`heterogeneous` with a `gridvolume`
//! file) and as a pbrt-v4 scene (`uniformgrid`, the densities inline). Mitsuba's volpath
//! rendered the XML (`tests/peers/smoke_grid_mitsuba.exr`, 4 x 4096 spp); Prism renders both
//! files by path tracing and BDPT and is held to that image: mean within 1.5%, 90% of the
//! 4 x 4 pixel blocks within 4%. Measured: path 0.3% and 1.7%, BDPT 0.1% and 2.2%. Broken
//! on purpose, the grid's x and z swapped gives 22% at p90, and the phase function's
//! asymmetry dropped (g = 0) 5.5%.

use prism_core::{HdrImage, Rgb};
use prism_scene::Scene;
use prism_trace::renderer::Method;
use std::path::{Path, PathBuf};

mod common;

fn peers() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers")
}

fn reference() -> HdrImage {
    prism_core::image_io::read_image(&peers().join("smoke_grid_mitsuba.exr")).unwrap()
}

/// (Worst-channel relative error of the mean, 90th percentile of the 4 x 4 pixel blocks'
/// worst-channel relative errors, with a floor of 0.02 on the reference's block).
fn errors(img: &HdrImage, reference: &HdrImage) -> (f32, f32) {
    assert_eq!((img.width, img.height), (reference.width, reference.height));
    let (m, r) = (img.mean(), reference.mean());
    let (a, b) = (common::blocks(img, 8), common::blocks(reference, 8));
    let mut rel: Vec<f32> =
        a.iter().zip(&b).map(|(a, b)| ((*a - *b).abs() / b.max(Rgb::splat(0.02))).max_element()).collect();
    rel.sort_by(f32::total_cmp);
    (((m - r).abs() / r).max_element(), rel[(rel.len() * 9).div_ceil(10) - 1])
}

fn check(format: &str, scene: &Scene) {
    let reference = reference();
    for (method, spp, mean_tol, p90_tol) in
        [(Method::Path, 512, 0.015, 0.04), (Method::Bdpt, 128, 0.015, 0.04)]
    {
        let mut opts = common::path_opts(spp, 1, scene.settings.filter, scene.settings.max_depth);
        opts.method = method;
        let img = common::render(scene, &opts);
        let (mean_err, p90) = errors(&img, &reference);
        eprintln!(
            "smoke grid ({format}), {method:?} {spp} spp: mean error {mean_err:.4}, p90 block error {p90:.4}"
        );
        assert!(mean_err < mean_tol && p90 < p90_tol, "{format} {method:?}: mean {mean_err}, p90 {p90}");
    }
}

fn sized(mut scene: Scene) -> Scene {
    scene.camera.width = 32;
    scene.camera.height = 32;
    scene
}

#[test]
fn smoke_grid_from_mitsuba_xml_matches_mitsuba() {
    let scene = sized(prism_scene::mitsuba_xml::load_mitsuba_xml(&peers().join("smoke_grid.xml")).unwrap());
    let grid = scene.media[0].density.as_ref().expect("a heterogeneous medium");
    assert_eq!(grid.dims, [20, 16, 12]);
    assert!(scene.summary().contains("media: 1 (1 density grid: 20x16x12)"), "{}", scene.summary());
    assert_eq!(scene.settings.max_depth, 8);
    check("Mitsuba XML", &scene);
}

#[test]
fn smoke_grid_from_pbrt_matches_mitsuba() {
    let scene = sized(prism_scene::pbrt::load_pbrt(&peers().join("smoke_grid.pbrt")).unwrap());
    let grid = scene.media[0].density.as_ref().expect("a uniformgrid medium");
    assert_eq!(grid.edge, prism_scene::GridEdge::Zero);
    check("pbrt", &scene);
}

/// The same medium read from both files: the densities at any point agree.
#[test]
fn both_files_place_the_grid_alike() {
    let x = sized(prism_scene::mitsuba_xml::load_mitsuba_xml(&peers().join("smoke_grid.xml")).unwrap());
    let p = sized(prism_scene::pbrt::load_pbrt(&peers().join("smoke_grid.pbrt")).unwrap());
    let (gx, gp) = (x.media[0].density.as_ref().unwrap(), p.media[0].density.as_ref().unwrap());
    assert_eq!(x.media[0].sigma_s, p.media[0].sigma_s);
    let mut peak = 0.0f32;
    for i in 0..2000u32 {
        let h = |k: u32| (i.wrapping_mul(2654435761u32.wrapping_add(k * 40503)) % 10007) as f32 / 10007.0;
        let w = glam::Vec3A::new(-0.7 + 1.4 * h(1), 0.1 + 1.4 * h(2), -0.7 + 1.4 * h(3));
        let (a, b) = (gx.at(w), gp.at(w));
        assert!((a - b).abs() < 1e-4, "at {w}: {a} vs {b}");
        peak = peak.max(a);
    }
    assert!(peak > 0.5, "the samples reached the lumps ({peak})");
}
