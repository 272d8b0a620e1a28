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
