//! What each culling stage did in a frame, for the notes' questions about what each saves.

use crate::stats::RasterStats;
use std::fmt;
use std::time::Duration;

/// One stage: what reached it, what it removed, and its time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageStats {
    pub objects_in: u64,
    pub objects_culled: u64,
    pub triangles_in: u64,
    pub triangles_culled: u64,
    pub time: Duration,
}

impl StageStats {
    fn add(&mut self, o: &StageStats) {
        self.objects_in += o.objects_in;
        self.objects_culled += o.objects_culled;
        self.triangles_in += o.triangles_in;
        self.triangles_culled += o.triangles_culled;
        self.time += o.time;
    }

    /// Set what came in from what the previous stage let through.
    pub(crate) fn after(&mut self, prev: &StageStats) {
        self.objects_in = prev.objects_in - prev.objects_culled;
        self.triangles_in = prev.triangles_in - prev.triangles_culled;
    }
}

/// A frame's culling, summed over its views (the camera's, and one per mirror seen).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CullStats {
    /// Views drawn: 1 + mirrors seen.
    pub views: u32,
    /// In the order they run. Backface culling counts triangles only.
    pub pvs: StageStats,
    pub portals: StageStats,
    pub frustum: StageStats,
    pub detail: StageStats,
    pub hzb: StageStats,
    pub backface: StageStats,
    /// Hierarchy nodes the frustum, detail and z-pyramid tests visited.
    pub nodes_visited: u64,
    /// Rooms reached by the portal walk (a room reached twice counts twice) and portals
    /// tested on the way.
    pub cells_visited: u64,
    pub portals_tested: u64,
    /// Objects in the occluder pass, the triangles it drew (boxes count 12), and the part
    /// of the z-pyramid stage's time that was the pass and the pyramid build.
    pub occluders: u64,
    pub occluder_triangles: u64,
    pub hzb_build_time: Duration,
    pub hzb_texels_read: u64,
    /// What was handed to the rasterizer.
    pub objects_drawn: u64,
    pub triangles_submitted: u64,
    /// Transforming the submitted triangles' vertices.
    pub transform_time: Duration,
    /// The rasterizer's own counts and times, over all views (`triangles_drawn` there is
    /// after clipping and setup).
    pub raster: RasterStats,
    /// The whole frame.
    pub time: Duration,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

impl CullStats {
    pub(crate) fn add_view(&mut self, v: &CullStats) {
        self.views += v.views;
        for (a, b) in [
            (&mut self.pvs, &v.pvs),
            (&mut self.portals, &v.portals),
            (&mut self.frustum, &v.frustum),
            (&mut self.detail, &v.detail),
            (&mut self.hzb, &v.hzb),
            (&mut self.backface, &v.backface),
        ] {
            a.add(b);
        }
        self.nodes_visited += v.nodes_visited;
        self.cells_visited += v.cells_visited;
        self.portals_tested += v.portals_tested;
        self.occluders += v.occluders;
        self.occluder_triangles += v.occluder_triangles;
        self.hzb_build_time += v.hzb_build_time;
        self.hzb_texels_read += v.hzb_texels_read;
        self.objects_drawn += v.objects_drawn;
        self.triangles_submitted += v.triangles_submitted;
        self.transform_time += v.transform_time;
        self.raster += v.raster;
    }

    /// The stages by name, in order.
    pub fn stages(&self) -> [(&'static str, &StageStats); 6] {
        [
            ("pvs", &self.pvs),
            ("portals", &self.portals),
            ("frustum", &self.frustum),
            ("detail", &self.detail),
            ("hzb", &self.hzb),
            ("backface", &self.backface),
        ]
    }

    /// The counts only (times zeroed): equal for equal work.
    pub fn counts(&self) -> CullStats {
        let mut c = *self;
        for s in [&mut c.pvs, &mut c.portals, &mut c.frustum, &mut c.detail, &mut c.hzb, &mut c.backface] {
            s.time = Duration::ZERO;
        }
        c.hzb_build_time = Duration::ZERO;
        c.transform_time = Duration::ZERO;
        c.raster = c.raster.counts();
        c.time = Duration::ZERO;
        c
    }

    /// The CSV header matching [`CullStats::csv_row`].
    pub fn csv_header() -> String {
        let mut h = vec!["frame_ms".to_string(), "views".into()];
        for (name, _) in CullStats::default().stages() {
            for f in ["objects_in", "objects_culled", "triangles_in", "triangles_culled", "ms"] {
                h.push(format!("{name}_{f}"));
            }
        }
        h.extend(
            [
                "nodes_visited",
                "cells_visited",
                "portals_tested",
                "occluders",
                "occluder_triangles",
                "hzb_build_ms",
                "objects_drawn",
                "triangles_submitted",
                "triangles_hidden",
                "triangles_drawn",
                "transform_ms",
                "setup_ms",
                "tiles_ms",
                "raster_ms",
            ]
            .map(String::from),
        );
        h.join(",")
    }

    /// One CSV row (per-frame statistics).
    pub fn csv_row(&self) -> String {
        let mut r = vec![format!("{:.3}", ms(self.time)), self.views.to_string()];
        for (_, s) in self.stages() {
            r.extend([
                s.objects_in.to_string(),
                s.objects_culled.to_string(),
                s.triangles_in.to_string(),
                s.triangles_culled.to_string(),
                format!("{:.3}", ms(s.time)),
            ]);
        }
        r.extend([
            self.nodes_visited.to_string(),
            self.cells_visited.to_string(),
            self.portals_tested.to_string(),
            self.occluders.to_string(),
            self.occluder_triangles.to_string(),
            format!("{:.3}", ms(self.hzb_build_time)),
            self.objects_drawn.to_string(),
            self.triangles_submitted.to_string(),
            self.raster.triangles_hidden.to_string(),
            self.raster.triangles_drawn.to_string(),
            format!("{:.3}", ms(self.transform_time)),
            format!("{:.3}", ms(self.raster.setup_time)),
            format!("{:.3}", ms(self.raster.tile_time)),
            format!("{:.3}", ms(self.raster.time)),
        ]);
        r.join(",")
    }
}

impl fmt::Display for CullStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "frame {:.2} ms, {} view(s)", ms(self.time), self.views)?;
        for (name, s) in self.stages() {
            if s.objects_in == 0 && s.triangles_in == 0 && s.time.is_zero() {
                continue;
            }
            writeln!(
                f,
                "  {name:<9} {:>7} objects in, {:>7} culled; {:>9} triangles in, {:>9} culled; {:.3} ms",
                s.objects_in,
                s.objects_culled,
                s.triangles_in,
                s.triangles_culled,
                ms(s.time)
            )?;
        }
        writeln!(
            f,
            "  hierarchy: {} nodes; portals: {} rooms, {} portals tested; z-pyramid: {} occluders ({} triangles), built in {:.3} ms, {} texels read",
            self.nodes_visited,
            self.cells_visited,
            self.portals_tested,
            self.occluders,
            self.occluder_triangles,
            ms(self.hzb_build_time),
            self.hzb_texels_read
        )?;
        writeln!(
            f,
            "  drawn: {} objects, {} triangles submitted (transform {:.3} ms)",
            self.objects_drawn,
            self.triangles_submitted,
            ms(self.transform_time)
        )?;
        write!(f, "  raster: {}", self.raster)
    }
}
