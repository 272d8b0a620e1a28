//! The wavefront core of `--method path` against the scalar core it must equal: the same
//! estimator (the same draws and arithmetic per path), the same image at any thread count,
//! Mitsuba 3's Cornell box, and a fallback to the scalar core for scenes it does not trace.

use prism_core::{Filter, HdrImage, Rgb};
use prism_scene::Scene;
use prism_trace::{AccelKind, Renderer, RendererOptions};
use std::sync::atomic::AtomicBool;

mod common;
use common::{blocks, glass_caustic, path_opts, relmse, render};

fn wavefront(opts: RendererOptions) -> RendererOptions {
    RendererOptions { wavefront: true, ..opts }
}

fn small(mut scene: Scene, size: u32) -> Scene {
    scene.camera.width = size;
    scene.camera.height = size;
    scene
}

/// Means within 0.5% and 8 x 8 block means within 3% (the bar for the two cores).
fn assert_close(name: &str, a: &HdrImage, b: &HdrImage) {
    let (ma, mb) = (a.mean(), b.mean());
    let rel = ((ma - mb) / mb.max(Rgb::splat(1e-6))).abs().max_element();
    assert!(rel < 0.005, "{name}: mean {ma} against the scalar core's {mb}");
    for (k, (p, q)) in blocks(a, 8).iter().zip(blocks(b, 8)).enumerate() {
        let d = ((*p - q).abs() / (q.max(Rgb::splat(1e-3)))).max_element();
        assert!(d < 0.03, "{name}: block {k} {p} against {q}");
    }
}

/// On the Cornell box (every wall Lambertian: the SIMD kernel) each path draws the scalar
/// tracer's numbers and does its arithmetic in the same order, so the image is the scalar
/// core's to the bit.
#[test]
fn cornell_box_equals_the_scalar_core() {
    let scene = small(prism_scene::builtin::cornell(), 64);
    let opts = path_opts(8, 3, Filter::default(), 8);
    let scalar = render(&scene, &opts);
    let wave = render(&scene, &wavefront(opts));
    assert_close("cornell", &wave, &scalar);
    assert_eq!(wave, scalar);
}

/// Glass (delta lobes, refraction) and diffuse walls: a wave shades its Lambertian vertices
/// in SIMD lanes and its glass ones a lane at a time, paths mixing both.
#[test]
fn glass_and_diffuse_mixed_in_one_wave_equal_the_scalar_core() {
    let scene = glass_caustic();
    let opts = path_opts(64, 2, Filter::Box, 8);
    let scalar = render(&scene, &opts);
    let wave = render(&scene, &wavefront(opts));
    assert_close("glass caustic", &wave, &scalar);
    assert!(relmse(&wave, &scalar) < 1e-6, "relMSE {}", relmse(&wave, &scalar));
}

/// Glossy (diffuse plus Phong: two lobes, a lobe number drawn) and textured walls: the
/// scalar lanes' light sampling, MIS and BSDF sampling, next to the SIMD kernel's walls.
#[test]
fn glossy_and_textured_walls_equal_the_scalar_core() {
    let mut scene = small(prism_scene::builtin::cornell(), 48);
    let tex = scene.textures.len() as u32;
    scene.textures.push(prism_scene::Texture::Checker { a: Rgb::splat(0.2), b: Rgb::splat(0.7), scale: 4.0 });
    scene.materials[1].diffuse.texture = Some(tex);
    scene.materials[2].specular = Rgb::splat(0.4);
    scene.materials[2].shininess = 40.0;
    let opts = path_opts(32, 4, Filter::Box, 8);
    let scalar = render(&scene, &opts);
    let wave = render(&scene, &wavefront(opts));
    assert_close("glossy and textured", &wave, &scalar);
    assert!(relmse(&wave, &scalar) < 1e-6, "relMSE {}", relmse(&wave, &scalar));
}

/// Every built-in scene that needs no data files (point, spot and directional lights, glass,
/// mirrors, textures, depth of field, motion blur): the wavefront core where it supports the
/// scene, the scalar one where it falls back (and then says why).
#[test]
fn every_built_in_scene_equals_the_scalar_core() {
    for name in ["cornell", "whitted", "spheres", "dof", "soft-shadows", "fog", "smoke", "motion-blur"] {
        let scene = small(prism_scene::builtin::builtin(name).unwrap(), 48);
        let opts = path_opts(16, 1, Filter::default(), 6);
        let renderer = Renderer::new(&scene, AccelKind::Bvh);
        let why = renderer.wavefront_fallback(&opts.render);
        eprintln!("{name}: {}", why.map_or("wavefront".to_string(), |w| format!("scalar ({w})")));
        let run = |o: &RendererOptions| renderer.render(o, &AtomicBool::new(false), &|_| {}).film.resolve();
        let scalar = run(&opts);
        let wave = run(&wavefront(opts));
        assert_close(name, &wave, &scalar);
        // The same draws per path: only sums in another order differ.
        let e = relmse(&wave, &scalar);
        assert!(e < 1e-6, "{name}: relMSE {e} against the scalar core");
    }
}

/// An environment map (a sky, brighter toward +y) around the Cornell box with its light on:
/// environment and area light samples split half and half, rays and feelers leaving
/// through the open front weighted by MIS against them, and a glossy wall.
#[test]
fn environment_map_equals_the_scalar_core() {
    let mut scene = small(prism_scene::builtin::cornell(), 48);
    let sky = HdrImage::from_fn(32, 16, |_, y| Rgb::new(0.4, 0.6, 1.0) * (2.0 - y as f32 / 8.0));
    scene.settings.environment = Some((std::sync::Arc::new(sky), 1.5));
    scene.materials[2].specular = Rgb::splat(0.3);
    scene.materials[2].shininess = 20.0;
    let opts = path_opts(16, 6, Filter::Box, 6);
    let renderer = Renderer::new(&scene, AccelKind::Bvh);
    assert_eq!(renderer.wavefront_fallback(&opts.render), None);
    let scalar = render(&scene, &opts);
    let wave = render(&scene, &wavefront(opts));
    assert_close("environment", &wave, &scalar);
    assert!(relmse(&wave, &scalar) < 1e-6, "relMSE {}", relmse(&wave, &scalar));
}

/// The white furnace on the wavefront core: a ball that loses no energy (Lambertian of
/// albedo 1, a mirror, glass) in a uniform white background is invisible, and under an
/// environment map of the same radiance too (its light samples MIS-weighted against the
/// BSDF's), a closed form independent of the scalar core.
#[test]
fn white_furnace_on_the_wavefront_core() {
    use glam::{Affine3A, Vec3};
    use prism_scene::{Material, Shape};
    let white = |m: Material| Material { diffuse: prism_scene::ColorSource::constant(Rgb::ZERO), ..m };
    let cases = [
        ("diffuse", Material::diffuse("d", Rgb::ONE)),
        ("mirror", white(Material { mirror: Rgb::ONE, ..Default::default() })),
        ("glass", white(Material { transparency: 1.0, ior: 1.5, ..Default::default() })),
    ];
    for (name, m) in cases {
        for env in [false, true] {
            let mut s = common::empty(0.5, 12);
            let id = s.add_material(m.clone());
            s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, id, Affine3A::IDENTITY);
            if env {
                let sky = HdrImage::from_fn(16, 8, |_, _| Rgb::splat(0.5));
                s.settings.environment = Some((std::sync::Arc::new(sky), 2.0));
                s.settings.background = Rgb::ZERO;
            }
            let img = render(&s, &wavefront(path_opts(256, 2, Filter::Box, 200)));
            let mean = img.mean();
            assert!((mean - Rgb::ONE).abs().max_element() < 0.01, "{name} (env {env}): mean {mean}");
        }
    }
}

/// Scenes with media or adaptive sampling fall back, by name.
#[test]
fn unsupported_scenes_fall_back_with_the_reason() {
    let reason = |scene: &Scene, opts: &RendererOptions| {
        Renderer::new(scene, AccelKind::Bvh).wavefront_fallback(&opts.render)
    };
    let opts = path_opts(1, 1, Filter::Box, 4);
    assert_eq!(reason(&prism_scene::builtin::cornell(), &opts), None);
    assert_eq!(reason(&prism_scene::builtin::smoke(), &opts), Some("participating media"));
    assert_eq!(reason(&prism_scene::builtin::fog(), &opts), Some("participating media"));
    let mut adaptive = opts.clone();
    adaptive.render.sampling = prism_trace::PixelSampling::Adaptive { threshold: 0.1, max_depth: 2 };
    assert_eq!(reason(&prism_scene::builtin::cornell(), &adaptive), Some("adaptive pixel sampling"));
}

#[test]
fn same_wavefront_image_with_1_2_and_4_threads() {
    let scene = small(prism_scene::builtin::cornell(), 40);
    let opts = wavefront(path_opts(4, 5, Filter::default(), 8));
    let imgs: Vec<HdrImage> = [1, 2, 4]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| render(&scene, &opts))
        })
        .collect();
    assert_eq!(imgs[0], imgs[1]);
    assert_eq!(imgs[0], imgs[2]);
}

/// Against `../shared/peers/refs/cornell_mitsuba_4096spp.exr` with `path.rs`'s bound: the
/// relMSE of Mitsuba's own 16-spp render plus 30%, and the mean within 1%.
#[test]
fn wavefront_cornell_matches_mitsuba_3() {
    let path =
        prism_core::test_data::workspace_root().join("../shared/peers/refs/cornell_mitsuba_4096spp.exr");
    if !path.exists() {
        eprintln!("skipped: {} is missing", path.display());
        return;
    }
    let reference = prism_core::image_io::read_image(&path).unwrap();
    let scene = prism_scene::builtin::cornell();
    let img = render(&scene, &wavefront(path_opts(16, 1, Filter::default(), 8)));
    let e = relmse(&img, &reference);
    eprintln!("relMSE against Mitsuba at 16 spp: {e:.5}");
    assert!(e < 0.0053 * 1.3, "relMSE {e}");
    let (m, r) = (img.mean(), reference.mean());
    assert!(((m - r) / r).abs().max_element() < 0.01, "mean {m} vs Mitsuba {r}");
}
