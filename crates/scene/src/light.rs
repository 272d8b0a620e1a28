//! Light sources. Area lights are emissive objects (see `Scene::objects`); the lights here
//! are the ones without geometry, plus the list of area emitters a renderer samples.

use glam::Vec3;
use prism_core::Rgb;

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Radiant intensity `intensity` (W/sr per channel) from a point.
    Point { position: Vec3, intensity: Rgb },
    /// Irradiance `irradiance` (W/m^2 per channel) arriving along `direction` (unit, the way
    /// the light travels).
    Directional { direction: Vec3, irradiance: Rgb },
    /// A point light restricted to a cone: full intensity inside `inner` (radians from the
    /// axis), falling smoothly to zero at `outer`.
    Spot { position: Vec3, direction: Vec3, intensity: Rgb, inner: f32, outer: f32 },
}

impl Light {
    /// Intensity scale of a spot light in direction `w` (unit, from the light outward).
    pub fn spot_falloff(direction: Vec3, inner: f32, outer: f32, w: Vec3) -> f32 {
        let cos = direction.dot(w);
        let (ci, co) = (inner.cos(), outer.cos());
        if cos >= ci {
            1.0
        } else if cos <= co {
            0.0
        } else {
            let t = (cos - co) / (ci - co);
            t * t * (3.0 - 2.0 * t)
        }
    }
}
