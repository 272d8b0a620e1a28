//! The raycast renderer against analytic answers, and its determinism.

use glam::{Affine3A, Vec3};
use prism_core::{Camera, CameraKind, Filter, Rgb};
use prism_scene::{Light, Material, Scene, Shape};
use prism_trace::{AccelKind, PixelSampling, RenderOptions, Renderer, RendererOptions};
use std::f32::consts::PI;
use std::sync::atomic::AtomicBool;

fn render_scene(scene: &Scene, spp: u32, seed: u64) -> prism_core::HdrImage {
    render_with(scene, spp, seed, AccelKind::Bvh)
}

fn render_with(scene: &Scene, spp: u32, seed: u64, accel: AccelKind) -> prism_core::HdrImage {
    let r = Renderer::new(scene, accel);
    let render = RenderOptions {
        spp,
        seed,
        filter: Filter::Box,
        sampling: PixelSampling::Jittered,
        tile: 8,
        ..Default::default()
    };
    let opts = RendererOptions { render, ..Default::default() };
    let out = r.render(&opts, &AtomicBool::new(false), &|_| {});
    assert!(out.complete);
    out.film.resolve()
}

#[test]
fn every_acceleration_structure_renders_the_brute_force_image() {
    for mut scene in
        [prism_scene::builtin::cornell(), prism_scene::builtin::whitted(), prism_scene::builtin::spheres(300)]
    {
        scene.camera.width = 48;
        scene.camera.height = 36;
        let reference = render_with(&scene, 2, 3, AccelKind::BruteForce);
        for accel in AccelKind::ALL {
            assert_eq!(render_with(&scene, 2, 3, accel), reference, "{} with {accel:?}", scene.name);
        }
    }
}

/// A Lambertian floor under a point light, seen straight down by an orthographic camera.
fn lit_floor(light: Light, albedo: f32) -> Scene {
    let cam = Camera::look_at(
        CameraKind::Orthographic { size: 2.0 },
        Vec3::new(0.0, 5.0, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        16,
        16,
    )
    .unwrap();
    let mut s = Scene { lights: vec![light], ..Scene::new("floor", cam) };
    let m = s.add_material(Material::diffuse("grey", Rgb::splat(albedo)));
    s.add_object("floor", Shape::Plane { normal: Vec3::Y, d: 0.0 }, m, Affine3A::IDENTITY);
    s
}

#[test]
fn lambertian_plane_under_a_point_light_matches_the_formula() {
    // L = (rho / pi) * I * cos(theta) / r^2 at every floor point.
    let (h, intensity, rho) = (2.0f32, 10.0f32, 0.5f32);
    let s =
        lit_floor(Light::Point { position: Vec3::new(0.0, h, 0.0), intensity: Rgb::splat(intensity) }, rho);
    let img = render_scene(&s, 64, 0);
    for y in [0usize, 5, 8, 15] {
        for x in [0usize, 7, 12] {
            // Pixel centre in world space: the camera looks down -y with +z up in the image.
            let wx = -((x as f32 + 0.5) / 16.0 * 2.0 - 1.0);
            let wz = 1.0 - (y as f32 + 0.5) / 16.0 * 2.0;
            let r2 = wx * wx + wz * wz + h * h;
            let want = rho / PI * intensity * (h / r2.sqrt()) / r2;
            let got = img.get(x, y).x;
            // 64 samples spread over the pixel: the average is the centre value to second order.
            assert!((got - want).abs() < 4e-3 * want, "pixel {x},{y}: {got} vs {want}");
        }
    }
}

#[test]
fn an_occluder_casts_a_hard_shadow() {
    let mut s =
        lit_floor(Light::Point { position: Vec3::new(0.0, 2.0, 0.0), intensity: Rgb::splat(10.0) }, 0.5);
    let m = s.add_material(Material::diffuse("blocker", Rgb::ZERO));
    s.add_object(
        "blocker",
        Shape::Disc { center: Vec3::new(0.0, 1.0, 0.0), normal: Vec3::Y, radius: 0.25 },
        m,
        Affine3A::IDENTITY,
    );
    // Seen from above, the blocker covers the centre; look at points beside it whose shadow
    // ray passes through it: the shadow has radius 0.5 on the floor.
    s.camera = Camera::look_at(
        CameraKind::Orthographic { size: 2.0 },
        Vec3::new(0.0, 0.5, 0.0),
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::Z,
        16,
        16,
    )
    .unwrap();
    let img = render_scene(&s, 1, 0);
    // Pixel (5, 8) is at about x = 0.31: inside the shadow (r < 0.5) but outside the disc.
    assert_eq!(img.get(5, 8), Rgb::ZERO);
    // Pixel (1, 8) is at about x = 0.81: lit.
    assert!(img.get(1, 8).x > 0.1);
}

#[test]
fn a_quad_area_light_gives_the_analytic_irradiance() {
    // A small square emitter of radiance Le facing down at height h, area A << h^2: the floor
    // directly below gets E ~= Le * A / h^2, so L = rho / pi * E.
    let mut s = lit_floor(Light::Point { position: Vec3::ZERO, intensity: Rgb::ZERO }, 1.0);
    let le = 50.0;
    let e = s.add_material(Material {
        emission: Rgb::splat(le),
        two_sided: false,
        ..Material::diffuse("light", Rgb::ZERO)
    });
    let (a, h) = (0.05f32, 3.0f32);
    // Wound so the normal (right-hand rule) points down, toward the floor.
    let verts = vec![Vec3::new(-a, h, -a), Vec3::new(a, h, -a), Vec3::new(a, h, a), Vec3::new(-a, h, a)];
    s.add_object(
        "light",
        Shape::Polygon { vertices: verts, test: prism_core::shape::InsideTest::EdgeSide },
        e,
        Affine3A::IDENTITY,
    );
    // Camera below the light so it does not block the view of the floor.
    s.camera = Camera::look_at(
        CameraKind::Orthographic { size: 0.2 },
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        4,
        4,
    )
    .unwrap();
    let img = render_scene(&s, 64, 1);
    let want = 1.0 / PI * le * (2.0 * a) * (2.0 * a) / (h * h);
    let got = img.mean().x;
    assert!((got - want).abs() < 0.02 * want, "{got} vs {want}");
}

#[test]
fn same_image_at_any_thread_count() {
    let scene = prism_scene::builtin::cornell();
    let mut scene = scene;
    scene.camera.width = 40;
    scene.camera.height = 40;
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render_scene(&scene, 4, 7));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| render_scene(&scene, 4, 7));
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| render_scene(&scene, 4, 7));
    assert_eq!(one, two);
    assert_eq!(one, three);
    assert_ne!(one, render_scene(&scene, 4, 8), "the seed must matter");
}

#[test]
fn cornell_raycast_looks_like_a_cornell_box() {
    let mut scene = prism_scene::builtin::cornell();
    scene.camera.width = 64;
    scene.camera.height = 64;
    let img = render_scene(&scene, 4, 0);
    let avg = |x0: usize, x1: usize, y0: usize, y1: usize| {
        let mut s = Rgb::ZERO;
        for y in y0..y1 {
            for x in x0..x1 {
                s += img.get(x, y);
            }
        }
        s / ((x1 - x0) * (y1 - y0)) as f32
    };
    let left = avg(2, 6, 24, 40); // red wall
    let right = avg(58, 62, 24, 40); // green wall
    assert!(left.x > 2.0 * left.y && left.x > 2.0 * left.z, "left wall not red: {left}");
    assert!(right.y > 1.5 * right.x && right.y > 1.5 * right.z, "right wall not green: {right}");
    // The light, seen directly, shows its emitted radiance.
    let light = img.get(32, 9);
    assert!((light.x - 18.387).abs() < 0.5, "light pixel {light}");
    // Direct lighting only: darker than Mitsuba's full solution (mean 0.2401, 0.1411, 0.0600)
    // but the same order of magnitude.
    let m = img.mean();
    assert!(m.x > 0.08 && m.x < 0.2401, "mean {m}");
}
