//! Volumes as an isosurface: marching cubes (`prism volume iso`'s extraction) at the page's
//! level, the mesh rasterized with a headlight. A new level (or clip box) extracts again
//! (milliseconds for small volumes, about a second for 256^3), stopping an extraction in
//! flight for an older one; a moved camera only draws again.

use crate::radiosity::raster_scene;
use glam::Vec3;
use prism_core::{Camera, HdrImage, Rgb};
use prism_raster::{RasterOptions, RasterScene, Shading};
use prism_scene::{Light, Material};
use prism_volume::iso::{IsoOptions, extract_any_until};
use prism_volume::render::PreparedVolume;
use prism_volume::transfer::TransferFunction;
use serde_json::{Value, json};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Light that is not the headlight's.
const AMBIENT: f32 = 0.15;

/// The extracted surface of one level, kept until the level changes.
pub struct IsoView {
    level: f32,
    scene: RasterScene,
    triangles: usize,
    extract_ms: f64,
}

/// The transfer function's colour at `v` (its colour points, linearly interpolated).
fn colour_at(tf: &TransferFunction, v: f32) -> Rgb {
    let c = tf.color_points();
    let Some(first) = c.first() else { return Rgb::splat(0.8) };
    if v <= first.0 {
        return Rgb::from(first.1);
    }
    for w in c.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if v <= b {
            let t = if b > a { (v - a) / (b - a) } else { 1.0 };
            return Rgb::from(ca).lerp(Rgb::from(cb), t);
        }
    }
    Rgb::from(c[c.len() - 1].1)
}

impl IsoView {
    pub fn level(&self) -> f32 {
        self.level
    }

    /// Extract the surface at `level`; raising `cancel` stops it (`Ok(None)`: see
    /// [`prism_volume::iso::extract_until`]).
    pub fn extract(
        pv: &PreparedVolume,
        level: f32,
        camera: &Camera,
        cancel: Option<&AtomicBool>,
    ) -> Result<Option<IsoView>, String> {
        let t = Instant::now();
        let surface = extract_any_until(pv.volume(), &[level], &IsoOptions::default(), cancel)
            .map_err(|e| e.to_string())?;
        let Some(surface) = surface else { return Ok(None) };
        let mut scene = raster_scene(&surface.mesh, camera, Rgb::ZERO, pv.world_bounds());
        for v in &mut scene.vertices {
            v.color = Rgb::ONE;
        }
        Ok(Some(IsoView {
            level,
            triangles: surface.stats.triangles,
            scene,
            extract_ms: t.elapsed().as_secs_f64() * 1e3,
        }))
    }

    /// One frame: the surface in the transfer function's colour at the level, lit from the eye.
    /// Raising `cancel` stops it (its image is then partial: throw it away).
    pub fn draw(
        &mut self,
        tf: &TransferFunction,
        camera: &Camera,
        cancel: Option<&AtomicBool>,
    ) -> Result<(HdrImage, Value, f64), String> {
        let t = Instant::now();
        let forward =
            Vec3::from(camera.to_world.transform_vector3a(glam::Vec3A::NEG_Z)).normalize_or(Vec3::NEG_Z);
        let s = &mut self.scene;
        s.materials = vec![Material::diffuse("iso", colour_at(tf, self.level))];
        s.lights =
            vec![Light::Directional { direction: forward, irradiance: Rgb::splat(std::f32::consts::PI) }];
        s.ambient = Rgb::splat(AMBIENT);
        let image = if self.triangles == 0 {
            HdrImage::new(camera.width as usize, camera.height as usize)
        } else {
            let o =
                RasterOptions { shading: Shading::Phong, emitters_as_lights: false, ..Default::default() };
            crate::rasterize::render(s, camera, &o, cancel)?.image
        };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let stats = json!({
            "kind": "iso",
            "level": self.level,
            "triangles": self.triangles,
            "extract_ms": self.extract_ms,
            "draw_ms": ms,
            "transfer": tf.name,
        });
        Ok((image, stats, ms))
    }
}
