//! The render loop shared by every ray tracer: tiles in parallel, samples from a
//! counter-based RNG, tile films merged in a fixed order. The same scene, seed and settings
//! give the same image at any thread count.

use crate::stats::RayStats;
use glam::Vec2;
use prism_core::sampling::Sampler;
use prism_core::{Camera, Film, Filter, Ray, Rgb};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub spp: u32,
    pub seed: u64,
    pub filter: Filter,
    /// Tile side in pixels.
    pub tile: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { spp: 16, seed: 0, filter: Filter::default(), tile: 16 }
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub stats: RayStats,
    /// False when the render was cancelled: the film then holds the tiles that finished.
    pub complete: bool,
    pub tiles_done: usize,
    pub tiles_total: usize,
}

/// Render with `radiance(ray, sampler, stats)` giving the light arriving along a camera ray.
///
/// `progress(tiles_done)` is called after each tile; setting `cancel` stops handing out tiles
/// (tiles in flight finish, so what was rendered is kept).
pub fn render<F>(
    camera: &Camera,
    opts: &RenderOptions,
    cancel: &AtomicBool,
    progress: &(dyn Fn(usize) + Sync),
    radiance: F,
) -> RenderOutput
where
    F: Fn(&Ray, &mut Sampler, &mut RayStats) -> Rgb + Sync,
{
    let (w, h) = (camera.width as usize, camera.height as usize);
    let ts = opts.tile.max(1);
    let tiles: Vec<(usize, usize)> =
        (0..h.div_ceil(ts)).flat_map(|ty| (0..w.div_ceil(ts)).map(move |tx| (tx * ts, ty * ts))).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Stratify when spp is a perfect square; else independent samples.
    let side = (opts.spp as f64).sqrt() as u32;
    let strata = if side * side == opts.spp { side } else { 0 };
    let results: Vec<Option<(Film, RayStats)>> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let (x1, y1) = ((x0 + ts).min(w), (y0 + ts).min(h));
            let mut film = Film::tile_for(x0, y0, x1, y1, (w, h), opts.filter);
            let mut stats = RayStats::default();
            for y in y0..y1 {
                for x in x0..x1 {
                    let pixel = (y * w + x) as u64;
                    for s in 0..opts.spp {
                        let mut sampler = Sampler::new(opts.seed, pixel, s as u64);
                        let mut jitter = sampler.next_2d();
                        if strata > 0 {
                            let (sx, sy) = (s % strata, s / strata);
                            jitter = (Vec2::new(sx as f32, sy as f32) + jitter) / strata as f32;
                        }
                        let p = Vec2::new(x as f32, y as f32) + jitter;
                        let (u_lens, u_time) = (sampler.next_2d(), sampler.next_f32());
                        let ray = camera.generate_ray(p, u_lens, u_time);
                        stats.primary += 1;
                        let l = radiance(&ray, &mut sampler, &mut stats);
                        film.add_sample(p, l);
                    }
                }
            }
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(n);
            Some((film, stats))
        })
        .collect();
    let mut film = Film::new(w, h, opts.filter);
    let mut stats = RayStats::default();
    let mut tiles_done = 0;
    for (f, s) in results.iter().flatten() {
        film.merge(f);
        stats += *s;
        tiles_done += 1;
    }
    RenderOutput { film, stats, complete: tiles_done == tiles.len(), tiles_done, tiles_total: tiles.len() }
}
