//! The god camera: a second camera, above and behind the main one, that shows the whole
//! world with every object the main camera's culling removed coloured by the stage that
//! removed it, and the main camera's frustum drawn in.
//!
//! Which stage removed an object is found with the culler itself: the stages run in a fixed
//! order (PVS, portals, frustum, detail, z-pyramid, backface), so the main frame is drawn
//! once per prefix of the enabled stages, and an object drawn with the stages before `k`
//! but not with those up to `k` was culled by stage `k`. The last prefix is the main frame
//! itself, whose statistics are reported. (Object-space backface culling removes triangles,
//! not objects, so it has no colour here. With mirrors, an object counts as drawn when any
//! view of the frame drew it, while the statistics sum the views.) This costs a frame per enabled stage: it is a
//! view for understanding, not for speed.
//!
//! The god view draws the world without culling from its own camera, with its backfaces
//! removed (so the outside walls of a room do not hide what is in it), grey where the main
//! camera drew an object and in the stage's colour where it did not.

use crate::lines::draw_lines;
use crate::protocol::CameraPose;
use crate::rasterize::{Drawn, cull_json};
use crate::settings::Settings;
use glam::{Vec3, Vec3A};
use prism_core::{Aabb, Camera, Rgb};
use prism_raster::cull::{CullOptions, Culler};
use prism_raster::{RasterCamera, RasterOptions, RasterScene, Triangle};
use prism_scene::Material;
use serde_json::json;
use std::time::Instant;

/// The object-level stages in the order they run, with the colour of what each removed.
pub const STAGES: [(&str, Rgb); 5] = [
    ("pvs", Rgb::new(0.8, 0.2, 0.85)),
    ("portals", Rgb::new(0.2, 0.35, 1.0)),
    ("frustum", Rgb::new(1.0, 0.12, 0.08)),
    ("detail", Rgb::new(1.0, 0.85, 0.1)),
    ("hzb", Rgb::new(0.12, 0.85, 0.2)),
];
/// Objects the main camera drew.
const DRAWN: Rgb = Rgb::new(0.7, 0.7, 0.7);
/// The main camera's frustum lines.
const FRUSTUM_LINE: Rgb = Rgb::new(0.2, 1.0, 1.0);
/// Unlit sides still show.
const AMBIENT: f32 = 0.35;

/// `cull` with only its first `k` object-level stages (in [`STAGES`] order) kept.
fn prefix(cull: &CullOptions, k: usize) -> CullOptions {
    let mut o = CullOptions::NONE;
    let on = [cull.pvs, cull.portals, cull.frustum, cull.detail.is_some(), cull.hzb];
    for (i, &enabled) in on.iter().enumerate().take(k) {
        if enabled {
            match i {
                0 => o.pvs = true,
                1 => o.portals = true,
                2 => o.frustum = true,
                3 => o.detail = cull.detail,
                _ => o.hzb = true,
            }
        }
    }
    o
}

/// The world as the god camera draws it, kept between frames.
pub struct GodView {
    /// The culler's scene, every material white (colours come from the vertices).
    scene: RasterScene,
    /// Every triangle, front-facing or not, and each object's range of them (the scene's
    /// lists are the god camera's front faces).
    all: Vec<Triangle>,
    ranges: Vec<std::ops::Range<u32>>,
    /// Of everything but infinite planes: where the god camera looks from.
    bounds: Aabb,
}

impl GodView {
    pub fn new(culler: &Culler) -> GodView {
        let mut scene = culler.scene().clone();
        let n = scene.materials.len();
        scene.materials = vec![Material::diffuse("god", Rgb::ONE); n];
        scene.textures.clear();
        scene.ambient = Rgb::splat(AMBIENT);
        scene.environment = None;
        let bounds =
            scene.objects.iter().filter(|o| o.kind != "plane").fold(Aabb::EMPTY, |b, o| b.union(o.bounds));
        let bounds = if bounds.is_empty() { scene.bounds } else { bounds };
        let all = std::mem::take(&mut scene.triangles);
        let ranges = scene.objects.iter().map(|o| o.triangles.clone()).collect();
        GodView { scene, all, ranges, bounds }
    }

    /// Where the god camera stands for the main camera at `p`: behind it and above,
    /// looking at a point ahead of it (as far as the world's centre lies along the view,
    /// and at least a seventh of the world's size).
    pub fn pose(&self, p: &CameraPose) -> CameraPose {
        let size = self.bounds.extent().length().max(1e-3);
        let eye = Vec3::from(p.eye);
        let up = Vec3::from(p.up).normalize_or(Vec3::Y);
        let f = (Vec3::from(p.target) - eye).normalize_or(Vec3::NEG_Z);
        let level = (f - up * f.dot(up)).normalize_or(f);
        let ahead = (Vec3::from(self.bounds.center()) - eye).dot(level).max(0.15 * size);
        let target = eye + level * ahead;
        let god = eye - level * (0.35 * size) + up * (0.45 * size);
        CameraPose { eye: god.to_array(), target: target.to_array(), up: up.to_array() }
    }

    /// The main frame's culling by stage, then the god camera's picture of it.
    pub fn draw(
        &mut self,
        culler: &mut Culler,
        main: &Camera,
        god: &Camera,
        s: &Settings,
    ) -> Result<Drawn, String> {
        let t = Instant::now();
        let options = RasterOptions { shading: s.raster_shading(), ..Default::default() };
        let cull = s.cull_options();
        let n = culler.scene().objects.len();
        // 255: drawn by the main camera; else the index into STAGES that culled it.
        let mut culled_by = vec![u8::MAX; n];
        let mut before = vec![true; n];
        let on = [cull.pvs, cull.portals, cull.frustum, cull.detail.is_some(), cull.hzb];
        for k in (0..STAGES.len()).filter(|&k| on[k]) {
            let (out, _) = culler.render(main, &options, &prefix(&cull, k + 1)).map_err(|e| e.to_string())?;
            culler.recycle(out.image);
            for (o, (&now, was)) in culler.drawn().iter().zip(before.iter_mut()).enumerate() {
                if *was && !now {
                    culled_by[o] = k as u8;
                }
                *was = now;
            }
        }
        // The main frame itself, every stage on, for its statistics.
        let (out, cs) = culler.render(main, &options, &cull).map_err(|e| e.to_string())?;
        culler.recycle(out.image);
        let mut counts = [0u64; STAGES.len()];
        for &k in culled_by.iter().filter(|&&k| k != u8::MAX) {
            counts[k as usize] += 1;
        }

        // Colour the objects, keep the god camera's front faces, draw.
        let sc = &mut self.scene;
        for (o, obj) in sc.objects.iter().enumerate() {
            let c = STAGES.get(culled_by[o] as usize).map_or(DRAWN, |s| s.1);
            for v in &mut sc.vertices[obj.vertices.start as usize..obj.vertices.end as usize] {
                v.color = c;
            }
        }
        let eye = god.position();
        sc.triangles.clear();
        for (obj, r) in sc.objects.iter_mut().zip(&self.ranges) {
            let first = sc.triangles.len() as u32;
            sc.triangles.extend(self.all[r.start as usize..r.end as usize].iter().filter(|t| {
                let [a, b, c] = t.v.map(|v| Vec3A::from(sc.vertices[v as usize].position));
                (b - a).cross(c - a).dot(eye - a) > 0.0
            }));
            obj.triangles = first..sc.triangles.len() as u32;
        }
        let gopts =
            RasterOptions { shading: prism_raster::Shading::Flat, emitters_as_lights: false, ..options };
        let mut image = prism_raster::render(sc, god, &gopts).map_err(|e| e.to_string())?.image;
        let lines = frustum_lines(culler, main, &self.bounds)?;
        let rc = RasterCamera::fitted(god, &self.bounds, None, None).map_err(|e| e.to_string())?;
        let near = 1e-4 * self.bounds.extent().length().max(1e-3);
        draw_lines(&mut image, None, &rc, near, &lines, &|_| FRUSTUM_LINE);

        let mut stats = cull_json(&cs, culler.scene().triangle_count());
        stats["god"] = json!({
            "objects": n,
            "drawn": culled_by.iter().filter(|&&k| k == u8::MAX).count(),
            "culled_by": STAGES.iter().zip(counts).map(|((name, _), c)| (name.to_string(), json!(c))).collect::<serde_json::Map<_, _>>(),
            "colours": STAGES.iter().map(|(name, c)| (name.to_string(), json!(c.to_array()))).collect::<serde_json::Map<_, _>>(),
            "drawn_colour": DRAWN.to_array(),
        });
        Ok(Drawn { image, stats, time_ms: t.elapsed().as_secs_f64() * 1e3 })
    }
}

/// The main camera's view volume out to a third of the world's size, as 8 segments.
fn frustum_lines(culler: &Culler, main: &Camera, bounds: &Aabb) -> Result<Vec<[Vec3; 2]>, String> {
    let rc = culler.raster_camera(main, &RasterOptions::default()).map_err(|e| e.to_string())?;
    let inv = rc.view_projection().inverse();
    let reach = 0.3 * bounds.extent().length().max(1e-3);
    let unproject = |x: f32, y: f32, z: f32| {
        let p = inv * glam::Vec4::new(x, y, z, 1.0);
        Vec3A::from(p.truncate() / p.w)
    };
    // Each corner ray through two depths, then out to the reach (along the view axis).
    let corner = |x: f32, y: f32, depth: f32| {
        let (p, q) = (unproject(x, y, 0.9), unproject(x, y, 0.1));
        let (dp, dq) = (rc.depth(p), rc.depth(q));
        Vec3::from(p + (q - p) * ((depth - dp) / (dq - dp)))
    };
    let near = rc.depth(unproject(0.0, 0.0, 0.99)).max(0.0);
    let xy = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let far: Vec<Vec3> = xy.iter().map(|&(x, y)| corner(x, y, reach)).collect();
    let close: Vec<Vec3> = xy.iter().map(|&(x, y)| corner(x, y, near.max(1e-6))).collect();
    let mut out = Vec::new();
    for i in 0..4 {
        out.push([close[i], far[i]]);
        out.push([far[i], far[(i + 1) % 4]]);
    }
    if out.iter().flatten().any(|p| !p.is_finite()) {
        return Err("the main camera's frustum is degenerate".into());
    }
    Ok(out)
}
