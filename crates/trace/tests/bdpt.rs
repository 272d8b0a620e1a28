//! Bidirectional path tracing against the path tracer where both converge, strategy by
//! strategy, and at any thread count.

use glam::{Affine3A, Vec3};
use prism_core::{Filter, HdrImage, Rgb};
use prism_scene::{Light, Material, Scene, Shape};
use prism_trace::{AccelKind, Method, Renderer, RendererOptions};
use std::sync::atomic::AtomicBool;

mod common;
use common::{blocks, glass_caustic, path_opts, render};

fn bdpt_opts(spp: u32, seed: u64, max_depth: u32) -> RendererOptions {
    RendererOptions { method: Method::Bdpt, ..path_opts(spp, seed, Filter::Box, max_depth) }
}

/// The image means agree within `mean_tol` and every block of an 8 x 8 grid within
/// `block_tol` (relative, against a floor of `floor` for dark blocks). `b` is the reference.
fn assert_agree(name: &str, a: &HdrImage, b: &HdrImage, mean_tol: f32, block_tol: f32, floor: f32) {
    let (ma, mb) = (a.mean(), b.mean());
    let rel = ((ma - mb).abs() / mb.max(Rgb::splat(1e-6))).max_element();
    assert!(rel < mean_tol, "{name}: bdpt mean {ma} vs path {mb} ({:.2}% off)", rel * 100.0);
    for (i, (p, q)) in blocks(a, 8).iter().zip(&blocks(b, 8)).enumerate() {
        let rel = ((*p - *q).abs() / q.max(Rgb::splat(floor))).max_element();
        assert!(rel < block_tol, "{name}: block {i}: bdpt {p} vs path {q} ({:.2}% off)", rel * 100.0);
    }
}

fn small(mut scene: Scene, size: u32) -> Scene {
    scene.camera.width = size;
    scene.camera.height = size;
    scene
}

/// On the Cornell box the two methods converge to the same image: means within 0.5% and
/// 8 x 8 block means within 2%. Leaving out any strategy's share of a weight (or counting
/// one twice) moves the mean by several per cent.
#[test]
fn bdpt_agrees_with_the_path_tracer_on_the_cornell_box() {
    let scene = small(prism_scene::builtin::cornell(), 64);
    let b = render(&scene, &bdpt_opts(512, 1, 8));
    let p = render(&scene, &path_opts(2048, 2, Filter::Box, 8));
    assert_agree("cornell", &b, &p, 0.005, 0.02, 0.05);
}

/// Each strategy (s, t) alone, unweighted, estimates all the light of its path length
/// (pbrt-v4's test of its bdpt): the path tracer's image at depth k minus that at depth
/// k - 1. And the weighted strategies of a length sum to it.
#[test]
fn each_strategy_alone_finds_the_light_of_its_path_length() {
    let scene = small(prism_scene::builtin::cornell(), 32);
    let mut opts = bdpt_opts(256, 3, 3);
    opts.strategy_images = 3;
    let out = Renderer::new(&scene, AccelKind::Bvh).render(&opts, &AtomicBool::new(false), &|_| {});
    assert_eq!(out.strategies.len(), 2 + 3 + 4);
    let depth = |k: u32| render(&scene, &path_opts(1024, 4, Filter::Box, k)).mean();
    let by_depth = [Rgb::ZERO, depth(1), depth(2), depth(3)];
    for n in 1..=3usize {
        let want = by_depth[n] - by_depth[n - 1];
        let mut weighted = Rgb::ZERO;
        for st in out.strategies.iter().filter(|st| st.s + st.t - 1 == n) {
            let got = st.unweighted.mean();
            // Camera paths that hit the small light by chance are the noisiest.
            let tol = if st.s == 0 && n > 1 { 0.08 } else { 0.04 };
            let rel = ((got - want).abs() / want).max_element();
            assert!(rel < tol, "length {n}, s = {}, t = {}: {got} vs path {want}", st.s, st.t);
            weighted += st.weighted.mean();
        }
        let rel = ((weighted - want).abs() / want).max_element();
        assert!(rel < 0.01, "length {n}: weighted strategies sum to {weighted}, path {want}");
    }
}

#[test]
fn same_bdpt_image_with_1_and_2_threads() {
    let scene = small(prism_scene::builtin::cornell(), 32);
    let opts = bdpt_opts(4, 5, 8);
    let imgs: Vec<HdrImage> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| render(&scene, &opts))
        })
        .collect();
    assert_eq!(imgs[0], imgs[1]);
}

/// The smoke box: medium vertices inside a closed interface mesh, transmittance on every
/// connection, and a tinted glass ball.
#[test]
fn bdpt_agrees_with_the_path_tracer_in_smoke() {
    let scene = small(prism_scene::builtin::smoke(), 32);
    let b = render(&scene, &bdpt_opts(512, 1, 64));
    let p = render(&scene, &path_opts(2048, 2, Filter::Box, 64));
    // Two path-traced renders at 8192 spp differ by up to 4% in a block (the tinted ball's
    // caustic): blocks within 12%.
    assert_agree("smoke", &b, &p, 0.01, 0.12, 0.1);
}

/// Mitsuba 3's own Cornell box file.
#[test]
fn bdpt_agrees_with_the_path_tracer_on_mitsubas_cbox() {
    let Some(file) = prism_core::test_data::data_file("scenes/mitsuba3_cbox/scenes/cbox/cbox-rgb.xml") else {
        return;
    };
    let scene = small(prism_scene::mitsuba_xml::load_mitsuba_xml(&file).unwrap(), 48);
    let depth = scene.settings.max_depth.min(16);
    let b = render(&scene, &bdpt_opts(256, 1, depth));
    let p = render(&scene, &path_opts(1024, 2, Filter::Box, depth));
    assert_agree("cbox.xml", &b, &p, 0.005, 0.04, 0.05);
}

/// A scene lit by any of: an environment map (bit 0), a point (1), a spot (2) and a
/// directional light (3), over a diffuse floor, a rough conductor ball and a glossy ball.
fn lit_by(mask: u32) -> Scene {
    let mut s = common::empty(0.9, 48);
    s.settings.background = Rgb::ZERO;
    if mask & 1 != 0 {
        let sky = HdrImage::from_fn(32, 16, |x, y| {
            if (4..8).contains(&x) && (3..6).contains(&y) {
                Rgb::new(8.0, 7.0, 5.0)
            } else {
                Rgb::new(0.1, 0.15, 0.3)
            }
        });
        s.settings.environment = Some((std::sync::Arc::new(sky), 1.0));
    }
    let floor = s.add_material(Material::diffuse("floor", Rgb::new(0.6, 0.55, 0.5)));
    let metal = s.add_material(Material {
        specular: Rgb::splat(0.8),
        roughness: 0.3,
        metallic: 1.0,
        ..Material::diffuse("metal", Rgb::splat(0.8))
    });
    let glossy = s.add_material(Material {
        specular: Rgb::splat(0.3),
        shininess: 40.0,
        ..Material::diffuse("glossy", Rgb::new(0.2, 0.4, 0.7))
    });
    let quad = Shape::Polygon {
        vertices: vec![
            Vec3::new(-3.0, -1.0, -3.0),
            Vec3::new(-3.0, -1.0, 3.0),
            Vec3::new(3.0, -1.0, 3.0),
            Vec3::new(3.0, -1.0, -3.0),
        ],
        test: Default::default(),
    };
    s.add_object("floor", quad, floor, Affine3A::IDENTITY);
    s.add_object(
        "metal",
        Shape::Sphere { center: Vec3::new(-0.7, -0.3, 0.0), radius: 0.7 },
        metal,
        Affine3A::IDENTITY,
    );
    s.add_object(
        "glossy",
        Shape::Sphere { center: Vec3::new(0.9, -0.5, 0.5), radius: 0.5 },
        glossy,
        Affine3A::IDENTITY,
    );
    if mask & 2 != 0 {
        s.lights.push(Light::Point { position: Vec3::new(1.5, 1.5, 1.5), intensity: Rgb::splat(3.0) });
    }
    if mask & 4 != 0 {
        s.lights.push(Light::Spot {
            position: Vec3::new(-1.5, 2.0, 1.0),
            direction: Vec3::new(0.5, -1.0, -0.3).normalize(),
            intensity: Rgb::new(6.0, 4.0, 2.0),
            inner: 0.3,
            outer: 0.5,
        });
    }
    if mask & 8 != 0 {
        s.lights.push(Light::Directional {
            direction: Vec3::new(-0.3, -1.0, -0.4).normalize(),
            irradiance: Rgb::splat(0.8),
        });
    }
    s
}

/// Every kind of light at once, and each alone.
#[test]
fn bdpt_agrees_with_the_path_tracer_under_every_kind_of_light() {
    for mask in [1, 2, 4, 8, 15] {
        let s = lit_by(mask);
        let b = render(&s, &bdpt_opts(256, 3, 6));
        let p = render(&s, &path_opts(1024, 4, Filter::Box, 6));
        assert_agree(&format!("lights {mask:04b}"), &b, &p, 0.015, 0.06, 0.05);
    }
}

/// A caustic: a clear glass ball on the Cornell box's floor focuses the light under it and
/// reflects it onto the ceiling. Camera paths find these only by hitting the light through
/// the ball (the path tracer's blocks there were 13-17% off at 1024 spp); light paths
/// splat them. Against Mitsuba 3's path tracer at 16384 spp (`bench/mitsuba_glass_caustic.py`):
/// mean within 1%, blocks within 10% (the worst seen: 8.7%, green in the dim top-left corner).
#[test]
fn bdpt_matches_mitsuba_on_a_glass_caustic() {
    let s = glass_caustic();
    let path = prism_core::test_data::workspace_root().join("tests/peers/glass_caustic_mitsuba.exr");
    let reference = prism_core::image_io::read_image(&path).unwrap();
    let b = render(&s, &bdpt_opts(512, 1, 8));
    assert_agree("glass caustic", &b, &reference, 0.01, 0.10, 0.05);
}
