//! Homogeneous participating media (fog, smoke) in boxes: attenuation along every ray and
//! single scattering of the lights toward the viewer by ray marching with shadow feelers.

use crate::local::Local;
use crate::stats::RayStats;
use glam::Vec3A;
use prism_core::sampling::Sampler;
use prism_core::{Aabb, Ray, Rgb};
use prism_scene::Medium;
use std::f32::consts::PI;

#[derive(Clone, Debug)]
struct Region {
    bounds: Aabb,
    sigma_s: Rgb,
    sigma_t: Rgb,
    g: f32,
}

/// All media of a scene. Overlapping boxes add their coefficients.
#[derive(Clone, Debug, Default)]
pub struct Media {
    regions: Vec<Region>,
    /// Ray-marching steps per ray segment for in-scattering.
    pub steps: u32,
}

/// Henyey-Greenstein phase function for the cosine between the light's direction of travel
/// and the scattered direction.
#[inline]
pub fn henyey_greenstein(cos: f32, g: f32) -> f32 {
    let d = 1.0 + g * g - 2.0 * g * cos;
    (1.0 - g * g) / (4.0 * PI * d * d.sqrt())
}

impl Media {
    pub fn new(media: &[Medium], steps: u32) -> Self {
        let regions = media
            .iter()
            .map(|m| Region {
                bounds: Aabb::new(m.min, m.max),
                sigma_s: m.sigma_s,
                sigma_t: m.sigma_a + m.sigma_s,
                g: m.g,
            })
            .collect();
        Media { regions, steps: steps.max(1) }
    }

    pub fn is_empty(&self) -> bool {
        self.regions.is_empty()
    }

    /// Fraction of light surviving along the ray from `t_min` to `t_max`: exp(-sigma_t * d)
    /// for the length d of the ray inside each box.
    #[inline]
    pub fn transmittance(&self, ray: &Ray) -> Rgb {
        if self.regions.is_empty() {
            return Rgb::ONE;
        }
        let mut tau = Rgb::ZERO;
        let inv = ray.dir.recip();
        for r in &self.regions {
            if let Some((t0, t1)) = r.bounds.intersect(ray, inv) {
                tau += r.sigma_t * (t1.min(ray.t_max) - t0).max(0.0);
            }
        }
        (-tau).exp()
    }

    /// Light scattered toward the ray's origin from the lights by the media along the ray
    /// between `t_min` and `t_max` (finite), by stratified ray marching.
    pub fn in_scattering(
        &self,
        ray: &Ray,
        local: &Local,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        let mut total = Rgb::ZERO;
        let inv = ray.dir.recip();
        for r in &self.regions {
            let Some((t0, t1)) = r.bounds.intersect(ray, inv) else { continue };
            let t1 = t1.min(ray.t_max);
            if t1 <= t0 || !t1.is_finite() {
                continue;
            }
            let n = self.steps;
            let dt = (t1 - t0) / n as f32;
            let jitter = sampler.next_f32();
            for k in 0..n {
                let t = t0 + (k as f32 + jitter) * dt;
                let x = ray.at(t);
                let to_eye = Ray { t_max: t, ..*ray };
                let tr_eye = self.transmittance(&to_eye);
                let s = self.light_at(x, -ray.dir, ray.time, r.g, local, sampler, stats);
                total += tr_eye * r.sigma_s * s * dt;
            }
        }
        total
    }

    /// Radiance arriving at medium point `x` from the lights, weighted by the phase function
    /// toward `wo`.
    #[allow(clippy::too_many_arguments)]
    fn light_at(
        &self,
        x: Vec3A,
        wo: Vec3A,
        time: f32,
        g: f32,
        local: &Local,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut add = |wi: Vec3A, dist: f32, e: Rgb, stats: &mut RayStats| {
            if e.max_element() <= 0.0 {
                return;
            }
            stats.shadow += 1;
            let feeler = Ray { origin: x, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time };
            if !local.world.occluded(&feeler) {
                l += e * self.transmittance(&feeler) * henyey_greenstein((-wi).dot(wo), g);
            }
        };
        for light in local.lights {
            let (wi, dist, e) = light.incident(x);
            add(wi, dist, e, stats);
        }
        if let Some(ls) = local.emitters.sample(sampler.next_f32(), sampler.next_2d())
            && let Some(inc) = ls.toward(x)
        {
            let dist = (inc.target - x).length();
            add(inc.wi, dist, ls.radiance * (inc.cos_l / (inc.r2 * ls.pdf_area)), stats);
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_function_integrates_to_one() {
        for g in [-0.7f32, 0.0, 0.3, 0.9] {
            // Integrate over the sphere in cos(theta): 2 pi * int_{-1}^{1} p(c) dc.
            let n = 200_000;
            let s: f64 = (0..n)
                .map(|i| henyey_greenstein(-1.0 + 2.0 * (i as f32 + 0.5) / n as f32, g) as f64)
                .sum::<f64>()
                * 2.0
                / n as f64
                * 2.0
                * std::f64::consts::PI;
            assert!((s - 1.0).abs() < 2e-3, "g = {g}: {s}");
        }
    }

    #[test]
    fn transmittance_is_beer_lambert_over_the_box_overlap() {
        let m = Media::new(
            &[Medium {
                min: glam::Vec3::splat(-1.0),
                max: glam::Vec3::splat(1.0),
                sigma_a: Rgb::new(0.1, 0.2, 0.3),
                sigma_s: Rgb::splat(0.1),
                g: 0.0,
            }],
            8,
        );
        let r = Ray::new(Vec3A::new(0.0, 0.0, -5.0), Vec3A::Z);
        let t = m.transmittance(&r);
        let want = (-(Rgb::new(0.2, 0.3, 0.4) * 2.0)).exp();
        assert!((t - want).length() < 1e-5);
        // A segment ending inside the box.
        let t = m.transmittance(&r.with_t_max(5.0));
        assert!((t - (-(Rgb::new(0.2, 0.3, 0.4))).exp()).length() < 1e-5);
        // Missing the box.
        assert_eq!(m.transmittance(&Ray::new(Vec3A::new(3.0, 0.0, -5.0), Vec3A::Z)), Rgb::ONE);
    }
}
