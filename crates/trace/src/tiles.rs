//! Which tiles of the frame a render traces, and where their films go: the whole frame
//! merged into one film (an ordinary render), or a given list of tiles whose films are
//! handed back one by one (distributed rendering, where rank 0 merges every rank's tiles
//! in tile order, so the image is bit-for-bit the single-process one).

use crate::stats::RayStats;
use prism_core::Film;
use std::sync::Mutex;

/// The top-left pixels of a `w x h` frame's tiles of side `ts`, in the fixed order that
/// films are merged in (row by row).
pub fn tile_origins(w: usize, h: usize, ts: usize) -> Vec<(usize, usize)> {
    let ts = ts.max(1);
    (0..h.div_ceil(ts)).flat_map(|ty| (0..w.div_ceil(ts)).map(move |tx| (tx * ts, ty * ts))).collect()
}

/// One tile's result: its index in [`tile_origins`] order, its film (the tile plus the
/// filter's border) and its ray counts.
pub struct TileFilm {
    pub index: usize,
    pub film: Film,
    pub stats: RayStats,
}

/// A subset of the frame's tiles to render, collecting each tile's film apart instead of
/// merging them. Bidirectional methods also leave their light-tracing splats here, as the
/// exact fixed-point sums, so sums from several selections add up to the same integers
/// whatever the split.
#[derive(Default)]
pub struct TileSelection {
    /// Tile indices to render (in [`tile_origins`] order); out-of-range ones are skipped.
    pub tiles: Vec<usize>,
    films: Mutex<Vec<TileFilm>>,
    splats: Mutex<Option<Vec<u64>>>,
}

impl TileSelection {
    pub fn new(tiles: Vec<usize>) -> Self {
        TileSelection { tiles, ..Default::default() }
    }

    pub(crate) fn push(&self, t: TileFilm) {
        self.films.lock().unwrap_or_else(|e| e.into_inner()).push(t);
    }

    pub(crate) fn set_splats(&self, raw: Vec<u64>) {
        *self.splats.lock().unwrap_or_else(|e| e.into_inner()) = Some(raw);
    }

    /// The finished tiles, sorted by index, and the splat sums (None when the method does
    /// not splat).
    pub fn take(self) -> (Vec<TileFilm>, Option<Vec<u64>>) {
        let mut films = self.films.into_inner().unwrap_or_else(|e| e.into_inner());
        films.sort_by_key(|t| t.index);
        (films, self.splats.into_inner().unwrap_or_else(|e| e.into_inner()))
    }
}
