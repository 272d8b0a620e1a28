//! Light sampling for next-event estimation, as `path::PathTracer::direct` chooses: with an
//! environment map, half the samples (all of them without area lights) go to it, the rest
//! to the area lights picked by power. Densities include the pick, so the MIS weights of
//! the stages that meet lights along paths ([`super::emitted`]) match.

use super::Wavefront;
use glam::{Vec2, Vec3A};
use prism_core::{Ray, Rgb};

/// A light sample seen from a shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightPoint {
    /// Unit direction toward the light.
    pub wi: Vec3A,
    pub radiance: Rgb,
    /// Density per unit solid angle, the choice of light included.
    pub pdf: f32,
    /// Where the feeler ends (moved off the light), or `None` for the environment.
    pub target: Option<Vec3A>,
}

impl LightPoint {
    /// The shadow feeler from `origin` to the light.
    #[inline]
    pub fn feeler(&self, origin: Vec3A, time: f32) -> Ray {
        match self.target {
            Some(t) => Ray::between(origin, t).with_time(time),
            None => Ray { origin, dir: self.wi, t_min: 0.0, t_max: f32::INFINITY, time },
        }
    }
}

impl Wavefront<'_> {
    /// Probability that a light sample goes to the environment rather than the area lights.
    #[inline]
    pub(super) fn env_pick(&self) -> f32 {
        match (self.env.is_some(), self.emitters.is_empty()) {
            (false, _) => 0.0,
            (true, true) => 1.0,
            (true, false) => 0.5,
        }
    }

    /// The number that picks a light, drawn only when there is a choice (an environment, or
    /// more than one area light piece), as the scalar tracer draws it.
    #[inline]
    pub(super) fn pick_sample(&self, sampler: &mut prism_core::sampling::Sampler) -> f32 {
        if self.env.is_some() || self.emitters.len() > 1 { sampler.next_f32() } else { 0.5 }
    }

    /// A light point for the shading point `p`, chosen by `u_pick` and placed by `u`.
    #[inline]
    pub(super) fn sample_light(&self, p: Vec3A, u_pick: f32, u: Vec2) -> Option<LightPoint> {
        let p_env = self.env_pick();
        if let Some(env) = self.env
            && u_pick < p_env
        {
            let (wi, radiance, pdf) = env.sample(u_pick / p_env, u)?;
            return Some(LightPoint { wi, radiance, pdf: p_env * pdf, target: None });
        }
        let s = self.emitters.sample(p, (u_pick - p_env) / (1.0 - p_env), u)?;
        Some(LightPoint {
            wi: s.wi,
            radiance: s.radiance,
            pdf: (1.0 - p_env) * s.pdf,
            target: Some(s.target),
        })
    }
}
