//! Benchmark support: run a world's camera path with given culling and collect per-frame
//! statistics, and the table `prism bench raster` prints (one row per stage alone, then
//! combinations).

use super::{Backface, CullOptions, CullStats, Culler};
use crate::error::Result;
use crate::options::RasterOptions;
use std::fmt::Write;

/// Render `frames` of the world's path (all when `None`) at `width` x `height`; one
/// [`CullStats`] per frame. PVS sets for the path's cells are built first, and one frame is
/// drawn untimed to warm up, so frame times are the steady state; each frame is drawn into
/// the last one's storage ([`Culler::recycle`]), as a realtime renderer reuses its
/// framebuffer.
pub fn run_path(
    culler: &mut Culler,
    width: u32,
    height: u32,
    options: &RasterOptions,
    cull: &CullOptions,
    frames: Option<&[usize]>,
) -> Result<Vec<CullStats>> {
    let path = culler.world().path_at(width, height);
    let all: Vec<usize> = (0..path.len()).collect();
    let frames = frames.unwrap_or(&all);
    if cull.pvs {
        culler.precompute_pvs(frames.iter().filter_map(|&f| path.get(f)));
    }
    if let Some(first) = frames.first().and_then(|&f| path.get(f)) {
        let (frame, _) = culler.render(first, options, cull)?;
        culler.recycle(frame.image);
    }
    let mut out = Vec::with_capacity(frames.len());
    for &f in frames {
        if let Some(camera) = path.get(f) {
            let (frame, stats) = culler.render(camera, options, cull)?;
            culler.recycle(frame.image);
            out.push(stats);
        }
    }
    Ok(out)
}

/// The configurations worth comparing for a world: nothing, each stage alone (those the
/// world has data for), frustum + z-pyramid, the conservative set, everything.
pub fn bench_configs(culler: &Culler) -> Vec<(String, CullOptions)> {
    let w = culler.world();
    let none = CullOptions::NONE;
    let mut v = vec![
        ("none".to_string(), none),
        ("detail=1".into(), CullOptions { detail: Some(1.0), ..none }),
        ("backface=object".into(), CullOptions { backface: Some(Backface::ObjectSpace), ..none }),
        ("backface=screen".into(), CullOptions { backface: Some(Backface::ScreenSpace), ..none }),
        ("frustum".into(), CullOptions { frustum: true, ..none }),
        ("hzb".into(), CullOptions { hzb: true, ..none }),
    ];
    if !w.cells.is_empty() {
        v.push(("pvs".into(), CullOptions { pvs: true, ..none }));
    }
    if !w.portals.is_empty() {
        v.push(("portals".into(), CullOptions { portals: true, ..none }));
    }
    v.push(("frustum,hzb".into(), CullOptions { frustum: true, hzb: true, ..none }));
    v.push(("conservative".into(), CullOptions::conservative()));
    v.push(("all".into(), CullOptions::all()));
    v
}

/// One configuration over the path: means per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    pub label: String,
    pub cull: CullOptions,
    pub frames: usize,
    pub mean_ms: f64,
    pub median_ms: f64,
    /// Time in the culling stages themselves (PVS lookup, portal walk, hierarchy tests,
    /// occluder pass and pyramid, object-space backface test).
    pub cull_ms: f64,
    /// Where the frame's time went besides: the occluder pass and z-pyramid build (part of
    /// `cull_ms`), the rasterizer's vertex transform, clipping, setup and binning, and its
    /// tiles (rasterization, shading, copying into the frame).
    pub occluder_ms: f64,
    pub setup_ms: f64,
    pub tiles_ms: f64,
    pub objects_drawn: f64,
    /// Pixel centres covered (overdraw included), and pixels shaded.
    pub fragments: f64,
    pub pixels_shaded: f64,
    /// Handed to the rasterizer, and set up by it (after clipping and screen-space culling).
    pub triangles_submitted: f64,
    pub triangles_drawn: f64,
    /// The first row's mean frame time over this one's, and its triangles over these.
    pub speedup: f64,
    pub triangle_ratio: f64,
}

/// Run each configuration over the path (or `frames` of it).
pub fn bench(
    culler: &mut Culler,
    width: u32,
    height: u32,
    options: &RasterOptions,
    configs: &[(String, CullOptions)],
    frames: Option<&[usize]>,
) -> Result<Vec<BenchRow>> {
    let mut rows: Vec<BenchRow> = Vec::new();
    for (label, cull) in configs {
        let stats = run_path(culler, width, height, options, cull, frames)?;
        let n = stats.len().max(1) as f64;
        let mean = |f: &dyn Fn(&CullStats) -> f64| stats.iter().map(f).sum::<f64>() / n;
        let mut times: Vec<f64> = stats.iter().map(|s| s.time.as_secs_f64() * 1e3).collect();
        times.sort_by(f64::total_cmp);
        let mut row = BenchRow {
            label: label.clone(),
            cull: *cull,
            frames: stats.len(),
            mean_ms: mean(&|s| s.time.as_secs_f64() * 1e3),
            median_ms: times.get(times.len() / 2).copied().unwrap_or(0.0),
            cull_ms: mean(&|s| s.stages().iter().map(|(_, st)| st.time.as_secs_f64() * 1e3).sum()),
            occluder_ms: mean(&|s| s.hzb_build_time.as_secs_f64() * 1e3),
            setup_ms: mean(&|s| (s.transform_time + s.raster.setup_time).as_secs_f64() * 1e3),
            tiles_ms: mean(&|s| s.raster.tile_time.as_secs_f64() * 1e3),
            objects_drawn: mean(&|s| s.objects_drawn as f64),
            fragments: mean(&|s| s.raster.fragments as f64),
            pixels_shaded: mean(&|s| s.raster.pixels_shaded as f64),
            triangles_submitted: mean(&|s| s.triangles_submitted as f64),
            triangles_drawn: mean(&|s| s.raster.triangles_drawn as f64),
            speedup: 1.0,
            triangle_ratio: 1.0,
        };
        if let Some(first) = rows.first() {
            row.speedup = first.mean_ms / row.mean_ms.max(1e-9);
            row.triangle_ratio = first.triangles_submitted / row.triangles_submitted.max(1.0);
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The rows as an aligned text table.
pub fn format_table(title: &str, rows: &[BenchRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{title}");
    let _ = writeln!(
        s,
        "{:<16} {:>6} {:>9} {:>9} {:>8} {:>8} {:>11} {:>11} {:>8} {:>8}",
        "culling",
        "frames",
        "mean ms",
        "median",
        "cull ms",
        "objects",
        "submitted",
        "drawn",
        "speedup",
        "tri /"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<16} {:>6} {:>9.2} {:>9.2} {:>8.3} {:>8.0} {:>11.0} {:>11.0} {:>7.2}x {:>7.1}x",
            r.label,
            r.frames,
            r.mean_ms,
            r.median_ms,
            r.cull_ms,
            r.objects_drawn,
            r.triangles_submitted,
            r.triangles_drawn,
            r.speedup,
            r.triangle_ratio
        );
    }
    s
}
