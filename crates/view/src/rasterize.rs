//! The rasterizers: the z-buffer with the culling pipeline (each stage switchable, counted
//! per frame) and the BSP painter, built on first use and kept.

use crate::settings::Settings;
use prism_core::{Camera, HdrImage};
use prism_raster::cull::{CullStats, Culler};
use prism_raster::worlds::World;
use prism_raster::{BspPainter, RasterOptions, RasterScene};
use serde_json::{Value, json};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// A frame from a rasterizer and its statistics as the header's `stats` object.
pub struct Drawn {
    pub image: HdrImage,
    pub stats: Value,
    pub time_ms: f64,
}

/// The z-buffer over a whole scene, stopped by `cancel` when given (see
/// [`prism_raster::render_cancellable`]).
pub fn render(
    scene: &RasterScene,
    camera: &Camera,
    o: &RasterOptions,
    cancel: Option<&AtomicBool>,
) -> Result<prism_raster::RasterOutput, String> {
    match cancel {
        Some(c) => prism_raster::render_cancellable(scene, camera, o, c),
        None => prism_raster::render(scene, camera, o),
    }
    .map_err(|e| e.to_string())
}

fn options(s: &Settings) -> RasterOptions {
    RasterOptions { shading: s.raster_shading(), ..Default::default() }
}

/// Draw with culling; the statistics name every stage, in the order they run. Raising
/// `cancel` stops the frame (its image is then partial: throw it away).
pub fn draw_culled(
    culler: &mut Culler,
    camera: &Camera,
    s: &Settings,
    cancel: Option<&AtomicBool>,
) -> Result<Drawn, String> {
    let (out, cs) = culler
        .render_cancellable(camera, &options(s), &s.cull_options(), cancel)
        .map_err(|e| e.to_string())?;
    Ok(Drawn {
        stats: cull_json(&cs, culler.scene().triangle_count()),
        time_ms: ms(cs.time),
        image: out.image,
    })
}

/// The culling statistics as the page shows them.
pub fn cull_json(cs: &CullStats, world_triangles: usize) -> Value {
    let stages: Vec<Value> = cs
        .stages()
        .iter()
        .map(|(name, st)| {
            json!({
                "name": name,
                "objects_in": st.objects_in, "objects_culled": st.objects_culled,
                "triangles_in": st.triangles_in, "triangles_culled": st.triangles_culled,
                "ms": ms(st.time),
            })
        })
        .collect();
    json!({
        "kind": "raster",
        "world_triangles": world_triangles,
        "views": cs.views,
        "stages": stages,
        "nodes_visited": cs.nodes_visited,
        "objects_drawn": cs.objects_drawn,
        "triangles_submitted": cs.triangles_submitted,
        "triangles_drawn": cs.raster.triangles_drawn,
        "fragments": cs.raster.fragments,
        "occluders": cs.occluders,
    })
}

/// The painter's algorithm over a polygon-aligned BSP tree.
pub struct Painter {
    scene: RasterScene,
    bsp: BspPainter,
}

impl Painter {
    pub fn new(world: &World) -> Painter {
        let scene = RasterScene::new(&world.scene);
        let bsp = BspPainter::new(&scene, prism_accel::BspConfig::default());
        Painter { scene, bsp }
    }

    /// One frame; raising `cancel` stops it (its image is then partial: throw it away).
    pub fn draw(&self, camera: &Camera, s: &Settings, cancel: Option<&AtomicBool>) -> Result<Drawn, String> {
        let t = Instant::now();
        let out = match cancel {
            Some(c) => self.bsp.render_cancellable(&self.scene, camera, &options(s), c),
            None => self.bsp.render(&self.scene, camera, &options(s)),
        }
        .map_err(|e| e.to_string())?;
        let r = &out.stats;
        Ok(Drawn {
            image: out.image,
            stats: json!({
                "kind": "bsp",
                "world_triangles": self.scene.triangle_count(),
                "pieces": self.bsp.tree().pieces().len(),
                "triangles_drawn": r.triangles_drawn,
                "fragments": r.fragments,
            }),
            time_ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
