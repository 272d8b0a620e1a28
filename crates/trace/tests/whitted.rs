//! The Whitted ray tracer against analytic optics, and the effects it promises.

use glam::{Affine3A, Vec3, Vec3A};
use prism_core::ray::offset_origin;
use prism_core::{Camera, CameraKind, Filter, HdrImage, Ray, Rgb};
use prism_scene::{Material, Scene, Shape};
use prism_trace::local::LightSampling;
use prism_trace::optics::refract;
use prism_trace::{
    AccelKind, Method, PixelSampling, RenderOptions, RenderOutput, Renderer, RendererOptions, World,
};
use std::sync::atomic::AtomicBool;

fn run(scene: &Scene, opts: &RendererOptions) -> RenderOutput {
    let out = Renderer::new(scene, AccelKind::Bvh).render(opts, &AtomicBool::new(false), &|_| {});
    assert!(out.complete);
    out
}

fn whitted_opts(spp: u32, seed: u64) -> RendererOptions {
    RendererOptions {
        method: Method::Whitted,
        render: RenderOptions {
            spp,
            seed,
            filter: Filter::default(),
            sampling: PixelSampling::Jittered,
            tile: 8,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn empty_scene(camera: Camera) -> Scene {
    Scene::new("test", camera)
}

#[test]
fn a_ray_through_a_glass_slab_leaves_parallel_and_displaced_by_the_analytic_amount() {
    let cam = Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::Z, Vec3::ZERO, Vec3::Y, 4, 4).unwrap();
    let mut s = empty_scene(cam);
    let ior = 1.5f32;
    let glass = s.add_material(Material { transparency: 1.0, ior, ..Material::diffuse("glass", Rgb::ZERO) });
    let thickness = 1.0f32;
    s.add_object(
        "slab",
        Shape::Box { min: Vec3::new(-50.0, 0.0, -50.0), max: Vec3::new(50.0, thickness, 50.0) },
        glass,
        Affine3A::IDENTITY,
    );
    let world = World::new(&s);
    for deg in [0.0f32, 10.0, 30.0, 45.0, 60.0, 75.0] {
        let theta = deg.to_radians();
        let d = Vec3A::new(theta.sin(), -theta.cos(), 0.0);
        let ray = Ray::new(Vec3A::new(0.0, 3.0, 0.0), d);
        let h1 = world.intersect(&ray).unwrap();
        let n1 = if h1.ng.dot(d) < 0.0 { h1.ng } else { -h1.ng };
        let inside = refract(d, n1, 1.0 / ior).unwrap();
        let h2 = world.intersect(&Ray::new(offset_origin(h1.point, -n1), inside)).unwrap();
        let n2 = if h2.ng.dot(inside) < 0.0 { h2.ng } else { -h2.ng };
        let out = refract(inside, n2, ior).unwrap();
        assert!((out - d).length() < 1e-5, "{deg} deg: leaves along {out:?}, entered along {d:?}");
        // Perpendicular offset between the entering and leaving lines.
        let theta_t = (theta.sin() / ior).asin();
        let want = thickness * (theta - theta_t).sin() / theta_t.cos();
        let offset = (h2.point - ray.origin) - d * (h2.point - ray.origin).dot(d);
        assert!((offset.length() - want).abs() < 1e-4, "{deg} deg: displaced {} not {want}", offset.length());
    }
}

fn golden_dir() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden")
}

/// Small renders of every built-in effect scene, compared with stored images. Set
/// PRISM_UPDATE_GOLDEN=1 to rewrite them after a deliberate change (and look at them).
#[test]
fn golden_images_of_the_builtin_scenes() {
    let update = std::env::var_os("PRISM_UPDATE_GOLDEN").is_some();
    for name in ["cornell", "whitted", "dof", "soft-shadows", "fog", "motion-blur"] {
        let mut scene = prism_scene::builtin::builtin(name).unwrap();
        scene.camera.width = 64;
        scene.camera.height = 48;
        let mut opts = whitted_opts(4, 1);
        opts.lights = LightSampling { samples: 4, adaptive: false };
        opts.media_steps = 8;
        let img = run(&scene, &opts).film.resolve();
        let path = golden_dir().join(format!("{name}.pfm"));
        if update {
            std::fs::create_dir_all(golden_dir()).unwrap();
            prism_core::image_io::write_image(&path, &img, &Default::default()).unwrap();
            continue;
        }
        let want = prism_core::image_io::read_image(&path)
            .unwrap_or_else(|e| panic!("{e} (PRISM_UPDATE_GOLDEN=1 makes it)"));
        let (mean_err, max_err) = diff(&img, &want);
        let scale = prism_core::color::luminance(want.mean()).max(1e-3);
        assert!(mean_err < 0.01 * scale, "{name}: mean error {mean_err} (image mean {scale})");
        assert!(max_err < 0.25_f32.max(0.1 * scale), "{name}: max error {max_err}");
    }
}

fn diff(a: &HdrImage, b: &HdrImage) -> (f32, f32) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut sum = 0.0f64;
    let mut max = 0.0f32;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let d = (*p - *q).abs().max_element();
        sum += d as f64;
        max = max.max(d);
    }
    ((sum / a.pixels.len() as f64) as f32, max)
}

#[test]
fn same_image_with_1_2_and_4_threads() {
    for name in ["whitted", "fog", "soft-shadows"] {
        let mut scene = prism_scene::builtin::builtin(name).unwrap();
        scene.camera.width = 40;
        scene.camera.height = 30;
        let mut opts = whitted_opts(2, 9);
        opts.lights = LightSampling { samples: 8, adaptive: true };
        opts.media_steps = 4;
        let images: Vec<HdrImage> = [1, 2, 4]
            .iter()
            .map(|&n| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
                pool.install(|| run(&scene, &opts).film.resolve())
            })
            .collect();
        assert_eq!(images[0], images[1], "{name}");
        assert_eq!(images[0], images[2], "{name}");
    }
}

#[test]
fn reflections_and_refractions_are_traced_and_depth_limits_them() {
    let mut scene = prism_scene::builtin::whitted();
    scene.camera.width = 32;
    scene.camera.height = 24;
    let mut opts = whitted_opts(1, 0);
    let deep = run(&scene, &opts).stats;
    assert!(deep.reflection > 0 && deep.refraction > 0);
    assert!(deep.max_depth > 2);
    opts.whitted.max_depth = 1;
    let flat = run(&scene, &opts).stats;
    assert_eq!((flat.reflection, flat.refraction, flat.max_depth), (0, 0, 1));
    // A high energy threshold prunes secondary rays.
    opts.whitted.max_depth = 8;
    opts.whitted.min_weight = 0.5;
    let pruned = run(&scene, &opts).stats;
    assert!(pruned.reflection + pruned.refraction < deep.reflection + deep.refraction);
}

/// Adaptive shadow sampling reaches the quality of uniform sampling with fewer feelers.
#[test]
fn adaptive_shadows_save_feelers_at_equal_quality() {
    let mut scene = prism_scene::builtin::soft_shadows();
    scene.camera.width = 64;
    scene.camera.height = 48;
    let render = |samples: u32, adaptive: bool, seed: u64| {
        let mut o = whitted_opts(1, seed);
        o.render.sampling = PixelSampling::Grid;
        o.lights = LightSampling { samples, adaptive };
        run(&scene, &o)
    };
    let reference = render(1024, false, 100).film.resolve();
    let rmse = |img: &HdrImage| (diff_sq(img, &reference)).sqrt();
    let uniform16 = render(16, false, 1);
    let uniform36 = render(36, false, 1);
    let adaptive36 = render(36, true, 1);
    let e = |o: &RenderOutput| rmse(&o.film.resolve());
    let (e16, e36, ea) = (e(&uniform16), e(&uniform36), e(&adaptive36));
    let (s16, s36, sa) = (uniform16.stats.shadow, uniform36.stats.shadow, adaptive36.stats.shadow);
    eprintln!(
        "uniform 16: {s16} feelers, rmse {e16:.5}; uniform 36: {s36}, {e36:.5}; adaptive 36: {sa}, {ea:.5}"
    );
    // Better than uniform sampling with 16 feelers per point, for far fewer feelers.
    assert!(ea < e16, "adaptive error {ea} vs uniform-16 {e16}");
    assert!((sa as f64) < 0.6 * s16 as f64, "adaptive used {sa} feelers, uniform-16 {s16}");
    // And not far from uniform with the same 36 (1.20-1.45x its error over seeds 1-6).
    assert!(ea < 1.6 * e36, "adaptive error {ea} vs uniform-36 {e36}");
}

fn diff_sq(a: &HdrImage, b: &HdrImage) -> f32 {
    let s: f64 = a.pixels.iter().zip(&b.pixels).map(|(p, q)| (*p - *q).length_squared() as f64).sum();
    (s / a.pixels.len() as f64) as f32
}

#[test]
fn adaptive_supersampling_refines_only_where_the_image_changes() {
    let mut scene = prism_scene::builtin::whitted();
    scene.camera.width = 48;
    scene.camera.height = 36;
    let mut o = whitted_opts(1, 0);
    o.render.sampling = PixelSampling::Adaptive { threshold: 0.05, max_depth: 3 };
    let out = run(&scene, &o);
    let pixels = 48 * 36;
    // Every pixel gets at least its 4 corners; refinement happens but not everywhere.
    assert!(out.stats.primary > 4 * pixels as u64);
    assert!(out.stats.primary < 30 * pixels as u64, "{} primary rays", out.stats.primary);
    // And the result approximates a dense grid render.
    o.render.sampling = PixelSampling::Grid;
    o.render.spp = 64;
    let dense = run(&scene, &o).film.resolve();
    let (mean, _) = diff(&out.film.resolve(), &dense);
    assert!(mean < 0.02, "mean difference {mean}");
}

#[test]
fn motion_blur_spreads_a_moving_sphere_over_its_path() {
    let mut cam = Camera::look_at(
        CameraKind::Orthographic { size: 8.0 },
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        64,
        64,
    )
    .unwrap();
    cam.shutter = (0.0, 1.0);
    let mut s = empty_scene(cam);
    let white = s.add_material(Material { emission: Rgb::ONE, ..Material::diffuse("white", Rgb::ZERO) });
    s.add_object(
        "ball",
        Shape::Sphere { center: Vec3::new(-1.0, 0.0, 0.0), radius: 0.5 },
        white,
        Affine3A::IDENTITY,
    );
    let opts = RendererOptions {
        render: RenderOptions {
            spp: 400,
            seed: 3,
            filter: Filter::Box,
            sampling: PixelSampling::Jittered,
            tile: 8,
            ..Default::default()
        },
        ..Default::default()
    };
    let still = run(&s, &opts).film.resolve();
    s.objects[0].motion = Vec3::new(2.0, 0.0, 0.0);
    let moving = run(&s, &opts).film.resolve();
    // The covered area (the mean) is the same; the blurred image extends to x = +1.5.
    let (ms, mm) = (still.mean().x, moving.mean().x);
    assert!((ms - mm).abs() < 0.03 * ms, "still {ms}, moving {mm}");
    let px = |x: f32| ((x + 4.0) / 8.0 * 64.0) as usize;
    assert_eq!(still.get(px(1.2), 32).x, 0.0);
    assert!(moving.get(px(1.2), 32).x > 0.05);
    // The centre line at x = 0 is covered while the sphere's centre is within 0.5 of it: for
    // 1 of the 2 units it travels, half the shutter time.
    let mid = moving.get(px(0.0), 32).x;
    assert!((mid - 0.5).abs() < 0.1, "mid-path coverage {mid}");
}
