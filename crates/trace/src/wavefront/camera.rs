//! Camera stage: the tile's camera samples in the render loop's order (pixels row by row,
//! each pixel's samples in turn) with the same film positions and sampler streams as
//! `render::render`, made into a wave of camera rays.

use super::batch::PathBatch;
use crate::render::{PixelSampling, RenderOptions, SampleOffsets};
use crate::stats::RayStats;
use glam::Vec2;
use prism_core::camera::RayGenerator;
use prism_core::sampling::{Sampler, SamplerKind};

/// Every camera sample of the tile `[x0, x1) x [y0, y1)` of an image `width` wide: its film
/// position and its sampler (before the camera draws its lens and time numbers).
pub fn tile_samples(
    opts: &RenderOptions,
    width: usize,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
) -> impl Iterator<Item = (Vec2, Sampler)> + '_ {
    let total = if opts.total_spp == 0 { opts.spp } else { opts.total_spp.max(opts.first_sample + opts.spp) };
    let grid = opts.sampling == PixelSampling::Grid;
    (y0..y1).flat_map(move |y| (x0..x1).map(move |x| (x, y))).flat_map(move |(x, y)| {
        let pixel = (y * width + x) as u64;
        let corner = Vec2::new(x as f32, y as f32);
        let samples = opts.first_sample..opts.first_sample + opts.spp;
        let offsets = SampleOffsets::new(total, grid, opts.seed, pixel);
        Sampler::pixel_samples(opts.sampler, opts.seed, pixel, samples, total).map(move |(s, mut sampler)| {
            // Structured samplers place the film sample themselves.
            let offset = if opts.sampler == SamplerKind::Independent || grid {
                offsets.at(s)
            } else {
                sampler.next_2d()
            };
            (corner + offset, sampler)
        })
    })
}

/// Start a wave of up to `wave` camera paths from `samples` (fewer when they run out).
#[inline(never)] // (a stage of its own in profiles)
pub fn generate(
    batch: &mut PathBatch,
    samples: &mut impl Iterator<Item = (Vec2, Sampler)>,
    rays: &RayGenerator,
    wave: usize,
    stats: &mut RayStats,
) {
    batch.clear();
    for (p, mut sampler) in samples.take(wave) {
        let ray = rays.sample(p, &mut sampler);
        stats.primary += 1;
        batch.push(ray, p, sampler);
    }
    batch.start_paths();
}
