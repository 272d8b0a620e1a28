//! Mitsuba 3's `projector` emitter: a picture thrown through a pinhole along the emitter's
//! +z, `fov` degrees across the picture's width, its texels irradiance on the plane at unit
//! distance ([`crate::light_profile::Convention::Mitsuba`]). The picture is a nested
//! `<texture type="bitmap" name="irradiance">`, read as Mitsuba reads bitmaps (8-bit files
//! sRGB-decoded unless `raw`), with its default bilinear filter and `repeat` wrap.
//!
//! Mitsuba's intensity is pi times the texel over cos^3 (measured through its Python API:
//! `sample_direction` from points around a `projector` of a white picture gives
//! pi / cos^3 / r^2 at every `fov` and aspect tried), so the light's scale carries the pi.

use super::{Doc, Loader, Plugin};
use crate::Light;
use crate::error::Result;
use crate::light_profile::{Convention, LightProfile};
use glam::{Affine3A, Mat3, Vec3};
use prism_core::Rgb;
use std::sync::Arc;

impl Loader {
    pub(super) fn projector(&mut self, d: &Doc, p: &Plugin, xf: Affine3A) -> Result<()> {
        let n = p.node;
        let scale = p.float(d, "scale", 1.0)?;
        let fov = p.float(d, "fov", 90.0)?;
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(d.err(n, "scale must be >= 0 (and finite)"));
        }
        self.check_unused(d, p)?;
        let mut picture = None;
        for &c in &p.children {
            match (c.tag_name().name(), c.attribute("name")) {
                ("texture", Some("irradiance")) if picture.is_none() => picture = Some(c),
                _ => return Err(d.err(c, format!("not supported inside {}", d.describe(n)))),
            }
        }
        let c = picture
            .ok_or_else(|| d.err(n, "a projector needs <texture type=\"bitmap\" name=\"irradiance\">"))?;
        let t = self.plugin(d, c)?;
        self.no_children(d, &t)?;
        if t.ty != "bitmap" {
            return Err(d.err(c, format!("projector: texture \"{}\" is not supported (bitmap)", t.ty)));
        }
        let f = t.filename(d)?;
        let raw = t.bool(d, "raw", false)?;
        t.only(d, "filter_type", "bilinear")?;
        t.only(d, "wrap_mode", "repeat")?;
        self.check_unused(d, &t)?;
        let path = self.find(&f);
        let img = if raw {
            prism_core::image_io::read_image_raw(&path)
        } else {
            prism_core::image_io::read_image(&path)
        }
        .map_err(|e| d.err(c, e))?;
        let profile = LightProfile::projection(&img, fov as f32, Mat3::from(xf.matrix3), Convention::Mitsuba)
            .map_err(|e| d.err(n, format!("projector \"{f}\": {e}")))?;
        self.scene.lights.push(Light::Profiled {
            position: xf.transform_point3(Vec3::ZERO),
            intensity: Rgb::splat(std::f32::consts::PI * scale as f32),
            profile: Arc::new(profile),
        });
        Ok(())
    }
}
