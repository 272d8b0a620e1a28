//! One pass of an image-parallel render put back together on rank 0: every tile's film,
//! from whichever rank traced it, merged in tile order, then the light-tracing splats
//! summed as integers. This is exactly what the single-process render loop does, in the
//! same order, so the film is bit-for-bit the same at any rank count.

use prism_core::{Film, Filter};
use prism_trace::bdpt::splat::rgb_from_raw;
use prism_trace::tiles::TileFilm;
use prism_trace::{RayStats, RenderOutput};

/// Add splat sums `b` into `a` (wrapping, as the atomic adds of one buffer do).
pub fn add_splat_sums(a: &mut [u64], b: &[u64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x = x.wrapping_add(*y);
    }
}

/// The pass's output from its tiles (any order) and, for bidirectional methods, the summed
/// splats of `spp` samples per pixel.
pub fn assemble(
    full: (usize, usize),
    filter: Filter,
    mut tiles: Vec<TileFilm>,
    tiles_total: usize,
    splats: Option<(&[u64], u32)>,
) -> RenderOutput {
    tiles.sort_by_key(|t| t.index);
    let mut film = Film::new(full.0, full.1, filter);
    let mut stats = RayStats::default();
    for t in &tiles {
        film.merge(&t.film);
        stats += t.stats;
    }
    let tiles_done = tiles.len();
    if let Some((raw, spp)) = splats
        && tiles_done > 0
    {
        // (A whole pass: the splats need no scaling for missing tiles.)
        film.add_splats(&rgb_from_raw(raw), spp);
    }
    RenderOutput {
        film,
        stats,
        complete: tiles_done == tiles_total,
        tiles_done,
        tiles_total,
        strategies: Vec::new(),
    }
}
