//! The render loop shared by every ray tracer: tiles in parallel, samples from a
//! counter-based RNG, tile films merged in a fixed order. The same scene, seed and settings
//! give the same image at any thread count.

use crate::stats::RayStats;
use crate::tiles::{TileFilm, TileSelection, tile_origins};
use glam::Vec2;
use prism_core::color::luminance;
use prism_core::sampling::{PixelStream, Sampler, SamplerKind};
use prism_core::{Camera, Film, Filter, Ray, Rgb};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Where in a pixel the camera samples go (supersampling, section 6 step 6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelSampling {
    /// A regular sub-pixel grid: sample k of n at the centre of cell k of a ceil(sqrt n)
    /// square grid. Deterministic; aliases on regular patterns.
    Grid,
    /// Stratified (jittered) when spp is a perfect square, else independent uniform.
    Jittered,
    /// Sample the pixel's corners; where they differ by more than `threshold` (relative
    /// luminance contrast) split it into four and repeat, up to `max_depth` levels.
    Adaptive { threshold: f32, max_depth: u32 },
}

#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples per pixel in this pass.
    pub spp: u32,
    /// Index of this pass's first sample, and the total the pixel will get over all passes
    /// (0: just `spp`): progressive passes render disjoint sample ranges of one sequence.
    pub first_sample: u32,
    pub total_spp: u32,
    /// How each sample's random numbers are spread.
    pub sampler: SamplerKind,
    pub seed: u64,
    pub filter: Filter,
    pub sampling: PixelSampling,
    /// Tile side in pixels.
    pub tile: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            spp: 16,
            first_sample: 0,
            total_spp: 0,
            sampler: SamplerKind::Independent,
            seed: 0,
            filter: Filter::default(),
            sampling: PixelSampling::Jittered,
            tile: 16,
        }
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub stats: RayStats,
    /// False when the render was cancelled: the film then holds the tiles that finished.
    pub complete: bool,
    pub tiles_done: usize,
    pub tiles_total: usize,
    /// `bdpt` with strategy images asked for: each strategy's images.
    pub strategies: Vec<crate::bdpt::strategies::StrategyImage>,
}

/// Most levels of adaptive refinement (a 9 x 9 lattice of samples per pixel).
pub const MAX_ADAPTIVE_DEPTH: u32 = 3;

/// Render with `radiance(ray, sampler, stats)` giving the light arriving along a camera ray.
///
/// `progress(tiles_done)` is called after each tile; setting `cancel` stops the render within
/// a pixel's samples, keeping the tiles that finished (those in flight are dropped).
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
    render_selected(camera, opts, None, cancel, progress, radiance)
}

/// [`render`] of the whole frame (`selection` None), or of the selection's tiles only, each
/// tile's film left in the selection (the returned film is then empty).
pub fn render_selected<F>(
    camera: &Camera,
    opts: &RenderOptions,
    selection: Option<&TileSelection>,
    cancel: &AtomicBool,
    progress: &(dyn Fn(usize) + Sync),
    radiance: F,
) -> RenderOutput
where
    F: Fn(&Ray, &mut Sampler, &mut RayStats) -> Rgb + Sync,
{
    let w = camera.width as usize;
    let rays = camera.ray_generator();
    let total = if opts.total_spp == 0 { opts.spp } else { opts.total_spp.max(opts.first_sample + opts.spp) };
    let trace = |_: &mut (),
                 (x0, y0, x1, y1): (usize, usize, usize, usize),
                 film: &mut Film,
                 stats: &mut RayStats| {
        for y in y0..y1 {
            for x in x0..x1 {
                // A tile of many samples per pixel takes long: a cancelled render drops
                // the tiles in flight (the finished ones are kept) instead of waiting.
                if cancel.load(Ordering::Relaxed) {
                    return false;
                }
                let pixel = (y * w + x) as u64;
                let corner = Vec2::new(x as f32, y as f32);
                let shoot = |p: Vec2, mut sampler: Sampler, stats: &mut RayStats| {
                    let ray = rays.sample(p, &mut sampler);
                    stats.primary += 1;
                    radiance(&ray, &mut sampler, stats)
                };
                match opts.sampling {
                    PixelSampling::Adaptive { threshold, max_depth } => {
                        let mut at = |p: Vec2, index: u64, stats: &mut RayStats| {
                            shoot(p, Sampler::new(opts.seed, pixel, index), stats)
                        };
                        adaptive_pixel(corner, threshold, max_depth, film, stats, &mut at)
                    }
                    PixelSampling::Grid | PixelSampling::Jittered => {
                        let grid = opts.sampling == PixelSampling::Grid;
                        let samples = opts.first_sample..opts.first_sample + opts.spp;
                        let offsets = SampleOffsets::new(total, grid, opts.seed, pixel);
                        for (s, mut sampler) in
                            Sampler::pixel_samples(opts.sampler, opts.seed, pixel, samples, total)
                        {
                            // Structured samplers place the film sample themselves.
                            let offset = if opts.sampler == SamplerKind::Independent || grid {
                                offsets.at(s)
                            } else {
                                sampler.next_2d()
                            };
                            let p = corner + offset;
                            let l = shoot(p, sampler, stats);
                            film.add_sample(p, l);
                        }
                    }
                }
            }
        }
        true
    };
    render_tiles(camera, opts, selection, cancel, progress, || (), trace)
}

/// The tile loop every core shares: the frame's tiles (or the selection's) in parallel, each
/// traced into its own film by `trace` (with per-thread scratch from `init`; it returns
/// false when it stopped for `cancel`), then merged in tile order, so the image does not
/// depend on threads, or left in the selection for another process to merge.
pub(crate) fn render_tiles<T, I, F>(
    camera: &Camera,
    opts: &RenderOptions,
    selection: Option<&TileSelection>,
    cancel: &AtomicBool,
    progress: &(dyn Fn(usize) + Sync),
    init: I,
    trace: F,
) -> RenderOutput
where
    I: Fn() -> T + Sync + Send,
    F: Fn(&mut T, (usize, usize, usize, usize), &mut Film, &mut RayStats) -> bool + Sync,
{
    let (w, h) = (camera.width as usize, camera.height as usize);
    let ts = opts.tile.max(1);
    let all = tile_origins(w, h, ts);
    let tiles: Vec<(usize, usize)> = match selection {
        None => all,
        Some(sel) => sel.tiles.iter().filter_map(|&i| all.get(i).copied()).collect(),
    };
    let done = AtomicUsize::new(0);
    let results: Vec<Option<(Film, RayStats)>> = tiles
        .par_iter()
        .map_init(init, |scratch, &(x0, y0)| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let (x1, y1) = ((x0 + ts).min(w), (y0 + ts).min(h));
            let mut film = Film::tile_for(x0, y0, x1, y1, (w, h), opts.filter);
            let mut stats = RayStats::default();
            if !trace(scratch, (x0, y0, x1, y1), &mut film, &mut stats) {
                return None;
            }
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(n);
            Some((film, stats))
        })
        .collect();
    let mut film = Film::new(w, h, opts.filter);
    let mut stats = RayStats::default();
    let mut tiles_done = 0;
    if let Some(sel) = selection {
        let indices = sel.tiles.iter().filter(|&&i| i < tile_origins_len(w, h, ts));
        for (&index, r) in indices.zip(results) {
            if let Some((film, s)) = r {
                stats += s;
                tiles_done += 1;
                sel.push(TileFilm { index, film, stats: s });
            }
        }
    } else {
        for (f, s) in results.iter().flatten() {
            film.merge(f);
            stats += *s;
            tiles_done += 1;
        }
    }
    RenderOutput {
        film,
        stats,
        complete: tiles_done == tiles.len(),
        tiles_done,
        tiles_total: tiles.len(),
        strategies: Vec::new(),
    }
}

/// How many tiles [`tile_origins`] gives.
fn tile_origins_len(w: usize, h: usize, ts: usize) -> usize {
    w.div_ceil(ts) * h.div_ceil(ts)
}

/// Where a pixel's samples fall inside it (sample `s` of `n`: its stratum of a grid, jittered
/// or at the centre), with what depends only on the pixel made once: the grid's side and the
/// jitter stream's key.
pub(crate) struct SampleOffsets {
    side: u32,
    n: u32,
    grid: bool,
    /// Jitter from a stream separate from the ray's own dimensions.
    jitter: PixelStream,
}

impl SampleOffsets {
    pub(crate) fn new(n: u32, grid: bool, seed: u64, pixel: u64) -> Self {
        let side = (n as f64).sqrt().ceil() as u32;
        SampleOffsets { side, n, grid, jitter: PixelStream::new(seed ^ 0x5a5a_5a5a, pixel) }
    }

    /// Position of sample `s` inside the unit pixel.
    #[inline]
    pub(crate) fn at(&self, s: u32) -> Vec2 {
        let side = self.side;
        let cell = Vec2::new((s % side) as f32, (s / side) as f32);
        if self.grid {
            return (cell + 0.5) / side as f32;
        }
        let mut j = self.jitter.sampler(s as u64);
        if side * side == self.n { (cell + j.next_2d()) / side as f32 } else { j.next_2d() }
    }
}

/// Adaptive supersampling of one pixel on a lattice of (2^d + 1)^2 points: each square is
/// split while its four corners disagree. Samples are memoised in a fixed array, so shared
/// corners are traced once and nothing is allocated.
fn adaptive_pixel(
    corner: Vec2,
    threshold: f32,
    max_depth: u32,
    film: &mut Film,
    stats: &mut RayStats,
    shoot: &mut impl FnMut(Vec2, u64, &mut RayStats) -> Rgb,
) {
    const N: usize = (1 << MAX_ADAPTIVE_DEPTH) + 1;
    let depth = max_depth.min(MAX_ADAPTIVE_DEPTH);
    let step = 1usize << (MAX_ADAPTIVE_DEPTH - depth); // lattice units per finest cell
    let mut memo = [[None::<Rgb>; N]; N];
    let mut at = |i: usize, j: usize, stats: &mut RayStats| -> Rgb {
        *memo[j][i].get_or_insert_with(|| {
            let p = corner + Vec2::new(i as f32, j as f32) / (N - 1) as f32;
            shoot(p, (j * N + i) as u64, stats)
        })
    };
    // Explicit stack of squares (i, j, size in lattice units): no recursion, no allocation.
    let mut stack = [(0usize, 0usize, 0usize); 4 * MAX_ADAPTIVE_DEPTH as usize + 4];
    let mut top = 1;
    stack[0] = (0, 0, N - 1);
    while top > 0 {
        top -= 1;
        let (i, j, size) = stack[top];
        let c =
            [at(i, j, stats), at(i + size, j, stats), at(i, j + size, stats), at(i + size, j + size, stats)];
        let lum = c.map(luminance);
        let (lo, hi) = lum.iter().fold((f32::INFINITY, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
        let contrast = (hi - lo) / (hi + lo).max(1e-6);
        if contrast > threshold && size > step {
            let half = size / 2;
            for (di, dj) in [(0, 0), (half, 0), (0, half), (half, half)] {
                stack[top] = (i + di, j + dj, half);
                top += 1;
            }
        } else {
            let mean = (c[0] + c[1] + c[2] + c[3]) * 0.25;
            let s = size as f32 / (N - 1) as f32;
            let centre = corner
                + Vec2::new(i as f32 + size as f32 * 0.5, j as f32 + size as f32 * 0.5) / (N - 1) as f32;
            film.add_weighted_sample(centre, mean, s * s);
        }
    }
}
