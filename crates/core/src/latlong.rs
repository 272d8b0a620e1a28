//! Prism's one environment convention, shared by the path tracer's sampler and the scene
//! readers that resample other layouts into it: an equirectangular (latitude-longitude)
//! image whose row 0 is straight up (+y) and whose u = 0.5 looks down -z.

use glam::{Vec2, Vec3A};
use std::f32::consts::{PI, TAU};

/// Direction (unit) to image coordinates in [0, 1)^2: u around (0.5 = -z), v from +y down.
#[inline]
pub fn dir_to_uv(d: Vec3A) -> Vec2 {
    let u = 0.5 + d.x.atan2(-d.z) / TAU;
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    Vec2::new(u.rem_euclid(1.0), v.min(1.0 - 1e-7))
}

/// Image coordinates to the unit direction they look along (the inverse of [`dir_to_uv`]).
#[inline]
pub fn uv_to_dir(uv: Vec2) -> Vec3A {
    let phi = (uv.x - 0.5) * TAU;
    let theta = uv.y * PI;
    let s = theta.sin();
    Vec3A::new(s * phi.sin(), theta.cos(), -s * phi.cos())
}
