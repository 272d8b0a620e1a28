//! The wavefront core of `--method path` (`RendererOptions::wavefront`): the path tracer's
//! estimator with paths in batches instead of one at a time, in the design of pbrt-v4's
//! `wavefront/` integrator and Mitsuba 3's vectorised variants, on the CPU.
//!
//! Each tile's camera samples run in waves of up to [`WAVE`] paths whose state lives in
//! structure-of-arrays form ([`batch::PathBatch`]). A bounce is a sequence of stages, each a
//! loop over the live paths: [`intersect`] (closest hits), [`emitted`] (misses, emitters
//! met, the depth limit; then the paths are regrouped by material), the shading kernels
//! ([`shade`]: eight Lambertian vertices per instruction; [`shade_scalar`]: any other BSDF,
//! one lane at a time; both take light points from [`lights`]), and [`shadow`] (the
//! bounce's feelers as one any-hit stream). The
//! paths that go on form the next bounce's live list (compaction by index). A finished wave
//! goes into the tile's film ([`accumulate`]) in the order the samples were made.
//!
//! Every lane uses its own sampler, drawn in the scalar tracer's order, and the arithmetic
//! of `path::PathTracer` in the same order, so the two cores give the same image (to
//! rounding where a compiler orders a sum differently); tiles merge in a fixed order, so the
//! image is the same at any thread count.
//!
//! Scenes with what this core does not trace (participating media and their interfaces)
//! and adaptive pixel sampling fall back to the scalar core: [`Wavefront::unsupported`]
//! names the reason.

pub mod accumulate;
pub mod batch;
pub mod camera;
pub mod emitted;
pub mod intersect;
pub mod lanes;
pub mod lights;
pub mod shade;
pub mod shade_scalar;
pub mod shadow;

use crate::bsdf::Lobe;
use crate::emitters::Emitters;
use crate::envmap::EnvMap;
use crate::material_bsdf::bsdf_for;
use crate::media::Media;
use crate::path::PathOptions;
use crate::render::{PixelSampling, RenderOptions, RenderOutput, render_tiles};
use crate::stats::RayStats;
use crate::tiles::TileSelection;
use crate::world::World;
use batch::PathBatch;
use prism_core::{Camera, Film, Rgb};
use prism_scene::Light;
use std::sync::atomic::{AtomicBool, Ordering};

/// Most paths in flight per worker: enough that every stage loops over thousands of paths,
/// few enough that a wave's state (about 350 bytes a path) stays in the core's L2 cache.
/// (Chosen so, not tuned by measurement.)
pub const WAVE: usize = 2048;

/// The scene as the wavefront core sees it.
pub struct Wavefront<'a> {
    pub world: &'a World,
    pub emitters: &'a Emitters,
    /// Point, spot and directional lights (a feeler to each at every non-delta vertex).
    pub lights: &'a [Light],
    /// Radiance of rays that leave the scene, unless `env` is set.
    pub background: Rgb,
    pub env: Option<&'a EnvMap>,
    pub footprint: (f32, f32),
    pub opts: PathOptions,
    /// Per material, its albedo when its BSDF is one constant Lambertian lobe (the SIMD
    /// kernel's materials), else `None`.
    lambertian: Vec<Option<Rgb>>,
    /// Whether the CPU has AVX2 (the SIMD kernel's instructions, chosen at run time).
    avx2: bool,
}

impl<'a> Wavefront<'a> {
    pub fn new(
        world: &'a World,
        emitters: &'a Emitters,
        lights: &'a [Light],
        background: Rgb,
        env: Option<&'a EnvMap>,
        footprint: (f32, f32),
        opts: PathOptions,
    ) -> Self {
        let lambertian = world
            .materials
            .iter()
            .map(|m| {
                let textured = m.diffuse.texture.and_then(|t| world.textures.get(t as usize)).is_some();
                if textured || m.transparency > 0.0 {
                    return None;
                }
                match bsdf_for(m, m.diffuse.value, opts.blinn).lobes() {
                    [Lobe::Diffuse { albedo }] => Some(*albedo),
                    _ => None,
                }
            })
            .collect();
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        Wavefront { world, emitters, lights, background, env, footprint, opts, lambertian, avx2 }
    }

    /// Why this core cannot render the scene with these settings (the scalar core then
    /// does), or `None` when it can.
    pub fn unsupported(media: &Media, render: &RenderOptions) -> Option<&'static str> {
        if !media.is_vacuum() || media.has_interfaces() {
            Some("participating media")
        } else if matches!(render.sampling, PixelSampling::Adaptive { .. }) {
            Some("adaptive pixel sampling")
        } else {
            None
        }
    }

    /// Render `camera`'s image (or `selection`'s tiles): the tiles of `render::render`,
    /// through its tile loop, each in waves.
    pub fn render(
        &self,
        camera: &Camera,
        opts: &RenderOptions,
        selection: Option<&TileSelection>,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> RenderOutput {
        let w = camera.width as usize;
        let rays = camera.ray_generator();
        let trace = |batch: &mut PathBatch, tile, film: &mut Film, stats: &mut RayStats| {
            let mut samples = camera::tile_samples(opts, w, tile);
            loop {
                // A cancelled render drops the tiles in flight, as the scalar loop does.
                if cancel.load(Ordering::Relaxed) {
                    return false;
                }
                camera::generate(batch, &mut samples, &rays, WAVE, stats);
                if batch.is_empty() {
                    return true;
                }
                self.trace_wave(batch, stats);
                accumulate::accumulate(batch, film);
            }
        };
        render_tiles(camera, opts, selection, cancel, progress, PathBatch::default, trace)
    }

    /// Run a wave's paths to the end: one pass of the stages per bounce.
    fn trace_wave(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        while !batch.live.is_empty() {
            self.intersect(batch, stats);
            self.emitted(batch);
            batch.next.clear();
            self.shade_lambertian(batch, stats);
            self.shade_general(batch, stats);
            self.trace_shadows(batch, stats);
            // The survivors in slot order (the two kernels filled `next` queue by queue).
            batch.next.sort_unstable();
            std::mem::swap(&mut batch.live, &mut batch.next);
        }
    }
}
