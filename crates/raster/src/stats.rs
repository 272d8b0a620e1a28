//! What a frame did, stage by stage (the notes ask how much each culling and clipping step
//! saves, so every renderer counts).

use std::fmt;
use std::ops::AddAssign;
use std::time::Duration;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Triangles submitted (for the painter: the pieces of the BSP tree, as triangles).
    pub triangles_in: u64,
    /// Dropped whole: outside one plane of the view volume, or clipped to nothing.
    pub triangles_culled: u64,
    /// Cut by the near or far plane or the guard band.
    pub triangles_clipped: u64,
    /// Dropped before setup as hidden behind the z-pyramid's occluders (Greene's test of
    /// each polygon, after the hierarchy's; only with the `hzb` stage).
    pub triangles_hidden: u64,
    /// Screen triangles set up and binned (after clipping; zero-area ones and those between
    /// pixel centres are not counted).
    pub triangles_drawn: u64,
    /// Triangle-tile pairs the binning produced.
    pub bin_references: u64,
    /// Pixel centres covered, before the depth test (overdraw included).
    pub fragments: u64,
    /// Pixels that ran the shading model (each visible pixel once).
    pub pixels_shaded: u64,
    /// Vertex transform, clipping, setup and binning.
    pub setup_time: Duration,
    /// Rasterization and shading of the tiles.
    pub tile_time: Duration,
    /// The whole frame.
    pub time: Duration,
}

impl AddAssign for RasterStats {
    fn add_assign(&mut self, o: RasterStats) {
        self.triangles_in += o.triangles_in;
        self.triangles_culled += o.triangles_culled;
        self.triangles_clipped += o.triangles_clipped;
        self.triangles_hidden += o.triangles_hidden;
        self.triangles_drawn += o.triangles_drawn;
        self.bin_references += o.bin_references;
        self.fragments += o.fragments;
        self.pixels_shaded += o.pixels_shaded;
        self.setup_time += o.setup_time;
        self.tile_time += o.tile_time;
        self.time += o.time;
    }
}

impl RasterStats {
    /// The counts only (times zeroed): equal for equal work, whatever the machine.
    pub fn counts(&self) -> RasterStats {
        RasterStats { setup_time: Duration::ZERO, tile_time: Duration::ZERO, time: Duration::ZERO, ..*self }
    }
}

impl fmt::Display for RasterStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "triangles: {} in, {} culled, {} clipped, {} hidden, {} drawn; {} fragments, {} pixels shaded; {:.2} ms (setup {:.2}, tiles {:.2})",
            self.triangles_in,
            self.triangles_culled,
            self.triangles_clipped,
            self.triangles_hidden,
            self.triangles_drawn,
            self.fragments,
            self.pixels_shaded,
            self.time.as_secs_f64() * 1e3,
            self.setup_time.as_secs_f64() * 1e3,
            self.tile_time.as_secs_f64() * 1e3,
        )
    }
}
