//! Point, spot and directional lights: radiosity's patches cannot see them, so their direct
//! light is computed first, by a shadow ray from each element, and its reflection treated as
//! emission (`E' = E + rho H`), which every solver then spreads like any other light.

use glam::Vec3;
use prism_core::Rgb;
use prism_scene::Light;
use rayon::prelude::*;

use crate::formfactor::raycast::Visibility;
use crate::hierarchy::Discrete;

/// The direct irradiance of `lights` on every element (at its centre, one shadow ray each).
/// `far` is a distance beyond the scene, where directional light comes from.
pub fn direct_irradiance(d: &Discrete, lights: &[Light], vis: &Visibility, far: f32) -> Vec<Rgb> {
    if lights.is_empty() {
        return vec![Rgb::ZERO; d.len()];
    }
    (0..d.len()).into_par_iter().map(|e| irradiance_at(d.centre[e], d.normal[e], lights, vis, far)).collect()
}

/// The direct irradiance of `lights` at the point `p` with normal `n`.
pub fn irradiance_at(p: Vec3, n: Vec3, lights: &[Light], vis: &Visibility, far: f32) -> Rgb {
    let mut h = Rgb::ZERO;
    for light in lights {
        let (dir, dist, irr) = light.incident(p.into());
        let dir = Vec3::from(dir);
        let cos = n.dot(dir);
        if cos <= 0.0 || irr.max_element() <= 0.0 {
            continue;
        }
        let to = if dist.is_finite() { p + dir * dist } else { p + dir * far };
        if vis.visible(p, to) {
            h += irr * cos;
        }
    }
    h
}

/// The sources of the equation: emission plus the reflected direct light of `direct`.
pub fn sources(d: &Discrete, direct: &[Rgb]) -> Vec<Rgb> {
    (0..d.len()).map(|e| d.emission[e] + d.rho[e] * direct[e]).collect()
}
