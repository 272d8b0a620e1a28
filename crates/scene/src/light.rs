//! Light sources. Area lights are emissive objects (see `Scene::objects`); the lights here
//! are the ones without geometry, plus the list of area emitters a renderer samples.

use crate::light_profile::LightProfile;
use glam::Vec3;
use prism_core::Rgb;
use std::sync::Arc;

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
    /// A point light whose intensity depends on direction by a picture (pbrt-v4's
    /// goniometric and projection lights, Mitsuba's projector): `intensity` times the
    /// profile's value toward the direction.
    Profiled { position: Vec3, intensity: Rgb, profile: Arc<LightProfile> },
}

impl Light {
    /// Light arriving at `p` from this light: the unit direction toward it, the distance
    /// (infinite for directional lights) and the irradiance on a surface facing it.
    #[inline]
    pub fn incident(&self, p: glam::Vec3A) -> (glam::Vec3A, f32, Rgb) {
        use glam::Vec3A;
        match *self {
            Light::Point { position, intensity } => {
                let d = Vec3A::from(position) - p;
                let r2 = d.length_squared();
                (d / r2.sqrt(), r2.sqrt(), intensity / r2)
            }
            Light::Spot { position, direction, intensity, inner, outer } => {
                let d = Vec3A::from(position) - p;
                let r2 = d.length_squared();
                let wi = d / r2.sqrt();
                (wi, r2.sqrt(), intensity * Light::spot_falloff(direction, inner, outer, (-wi).into()) / r2)
            }
            Light::Directional { direction, irradiance } => {
                (-Vec3A::from(direction), f32::INFINITY, irradiance)
            }
            Light::Profiled { position, intensity, ref profile } => {
                let d = Vec3A::from(position) - p;
                let r2 = d.length_squared();
                let wi = d / r2.sqrt();
                (wi, r2.sqrt(), intensity * profile.value((-wi).into()) / r2)
            }
        }
    }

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
