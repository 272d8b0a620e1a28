//! Helpers shared by the path tracer's integration tests.

use glam::Vec3;
use prism_core::{Camera, CameraKind, Filter, HdrImage, Rgb};
use prism_scene::{RenderSettings, Scene};
use prism_trace::path::PathOptions;
use prism_trace::{AccelKind, Method, PixelSampling, RenderOptions, Renderer, RendererOptions};
use std::sync::atomic::AtomicBool;

/// Path tracing at `spp` samples per pixel, jittered, 16-pixel tiles.
pub fn path_opts(spp: u32, seed: u64, filter: Filter, max_depth: u32) -> RendererOptions {
    RendererOptions {
        method: Method::Path,
        render: RenderOptions {
            spp,
            seed,
            filter,
            sampling: PixelSampling::Jittered,
            tile: 16,
            ..Default::default()
        },
        path: PathOptions { max_depth, ..Default::default() },
        ..Default::default()
    }
}

/// Render to completion and resolve the film.
pub fn render(scene: &Scene, opts: &RendererOptions) -> HdrImage {
    let out = Renderer::new(scene, AccelKind::Bvh).render(opts, &AtomicBool::new(false), &|_| {});
    assert!(out.complete);
    out.film.resolve()
}

/// A scene seen from +z with a white background, `fov` radians wide.
#[allow(dead_code)] // (not every test binary that shares this module builds scenes by hand)
pub fn empty(fov: f32, size: usize) -> Scene {
    let cam = Camera::look_at(
        CameraKind::Pinhole { fov },
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::ZERO,
        Vec3::Y,
        size as u32,
        size as u32,
    )
    .unwrap();
    Scene {
        settings: RenderSettings { background: Rgb::ONE, ..Default::default() },
        ..Scene::new("white-sky", cam)
    }
}

/// Block means of an image, `n` x `n` blocks.
#[allow(dead_code)]
pub fn blocks(img: &HdrImage, n: usize) -> Vec<Rgb> {
    let (bw, bh) = (img.width / n, img.height / n);
    let mut out = vec![Rgb::ZERO; n * n];
    for y in 0..bh * n {
        for x in 0..bw * n {
            out[(y / bh) * n + x / bw] += img.get(x, y) / (bw * bh) as f32;
        }
    }
    out
}

/// relMSE as `../shared/peers/image_diff.py` computes it.
#[allow(dead_code)]
pub fn relmse(a: &HdrImage, b: &HdrImage) -> f64 {
    let mut s = 0.0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            s += (x - y) * (x - y) / (y * y + 1e-2);
        }
    }
    s / (3 * a.pixels.len()) as f64
}

/// The Cornell box without its boxes and a clear glass ball (index 1.5) on the floor, at
/// 32 x 32: the scene of `tests/peers/glass_caustic_mitsuba.exr`
/// (`bench/mitsuba_glass_caustic.py`).
#[allow(dead_code)]
pub fn glass_caustic() -> Scene {
    use glam::Affine3A;
    use prism_scene::{Material, Shape};
    let mut s = prism_scene::builtin::cornell();
    s.objects.retain(|o| !o.name.ends_with("-box"));
    let glass = s.add_material(Material {
        diffuse: prism_scene::ColorSource::constant(Rgb::ZERO),
        transparency: 1.0,
        ior: 1.5,
        ..Material::diffuse("glass", Rgb::ZERO)
    });
    let ball = Shape::Sphere { center: Vec3::new(0.2, -0.6, 0.2), radius: 0.4 };
    s.add_object("ball", ball, glass, Affine3A::IDENTITY);
    s.camera.width = 32;
    s.camera.height = 32;
    s
}

/// (Worst-channel relative error of the mean, 90th percentile of the 8 x 8 blocks'
/// worst-channel relative errors with a floor of 0.02 on the reference) of a 32 x 32 render
/// of the gas box (`tests/peers/gas_box.xml`, volumetric-caustic without its ball) against
/// `reference`, leaving out the light's own pixels (a 3 x 3 window at row 3, column 16) and
/// the blocks that hold them: bidirectional paths see the light, path tracers almost never
/// do.
#[allow(dead_code)]
pub fn gas_box_errors(img: &HdrImage, reference: &HdrImage) -> (f32, f32) {
    let n = 32;
    assert_eq!((img.width, img.height, reference.width, reference.height), (n, n, n, n));
    let outside_light = |x: usize, y: usize| !((2..=4).contains(&y) && (15..=17).contains(&x));
    let masked_mean = |im: &HdrImage| {
        let (mut s, mut k) = (Rgb::ZERO, 0);
        for y in 0..n {
            for x in 0..n {
                if outside_light(x, y) {
                    s += im.get(x, y);
                    k += 1;
                }
            }
        }
        s / k as f32
    };
    let (m, r) = (masked_mean(img), masked_mean(reference));
    let (a, b) = (blocks(img, 8), blocks(reference, 8));
    let mut rel: Vec<f32> = (0..64)
        .filter(|&i| (0..4).all(|j| (0..4).all(|k| outside_light((i % 8) * 4 + k, (i / 8) * 4 + j))))
        .map(|i| ((a[i] - b[i]).abs() / b[i].max(Rgb::splat(0.02))).max_element())
        .collect();
    rel.sort_by(f32::total_cmp);
    (((m - r).abs() / r).max_element(), rel[(rel.len() * 9).div_ceil(10) - 1])
}

/// Render the gas box `scene` (32 x 32, its own filter and depth) by path tracing at 1024 spp
/// and BDPT at 256 spp, and hold each to `reference` as [`gas_box_errors`] measures: the
/// mean within 3% and 2%, 90% of blocks within 15% and 8%.
#[allow(dead_code)]
pub fn check_gas_box(format: &str, scene: &Scene, reference: &HdrImage) {
    for (method, spp, mean_tol, p90_tol) in
        [(Method::Path, 1024, 0.03, 0.15), (Method::Bdpt, 256, 0.02, 0.08)]
    {
        let mut opts = path_opts(spp, 1, scene.settings.filter, scene.settings.max_depth);
        opts.method = method;
        let img = render(scene, &opts);
        let (mean_err, p90) = gas_box_errors(&img, reference);
        eprintln!(
            "gas box ({format}), {method:?} {spp} spp: mean error {mean_err:.4}, p90 block error {p90:.4}"
        );
        assert!(mean_err < mean_tol && p90 < p90_tol, "{format} {method:?}: mean {mean_err}, p90 {p90}");
    }
}
