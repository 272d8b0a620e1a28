//! Helpers shared by the path tracer's integration tests.

use prism_core::{Filter, HdrImage};
use prism_scene::Scene;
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
