//! Local illumination at a surface point: emission, ambient, and every light through a
//! shadow feeler (section 6, step 2), with Lambert diffuse and a normalised Phong lobe.
//!
//! Area lights are sampled over their surface. With several samples per shading point the
//! shadows are soft; the adaptive scheme first fires a few stratified probe feelers and only
//! fires the rest where the probes disagree, i.e. in the penumbra near a shadow boundary.

use crate::emitters::{Emitters, LightSample};
use crate::media::Media;
use crate::stats::RayStats;
use crate::world::{Hit, World};
use glam::{Vec2, Vec3A};
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};
use prism_scene::Light;
use std::f32::consts::{FRAC_1_PI, PI};

/// How area lights are sampled at each shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSampling {
    /// Shadow feelers per area light sample set (1 = one per camera sample).
    pub samples: u32,
    /// Fire 4 probes first and the remaining `samples - 4` only where they disagree.
    pub adaptive: bool,
}

impl Default for LightSampling {
    fn default() -> Self {
        LightSampling { samples: 1, adaptive: false }
    }
}

/// The specular lobe of the local illumination model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpecularModel {
    /// Phong: (R . V)^n, normalised by (n + 2) / (2 pi).
    #[default]
    Phong,
    /// Blinn-Phong: (N . H)^n with the half vector H, normalised by (n + 8) / (8 pi).
    BlinnPhong,
}

/// Everything local illumination reads.
pub struct Local<'a> {
    pub world: &'a World,
    pub emitters: &'a Emitters,
    pub lights: &'a [Light],
    pub media: &'a Media,
    pub ambient: Rgb,
    pub sampling: LightSampling,
    pub specular: SpecularModel,
    /// A pixel's ray-cone width at distance d is `footprint.0 + footprint.1 * d`.
    pub footprint: (f32, f32),
}

impl Local<'_> {
    /// Radiance leaving `hit` toward `wo` (unit, toward the viewer) by local illumination.
    /// `distance` is how far the ray travelled from the eye (all segments), for texture
    /// filtering.
    pub fn shade(
        &self,
        hit: &Hit,
        wo: Vec3A,
        distance: f32,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        let m = &self.world.materials[hit.material as usize];
        let front = hit.ng.dot(wo) > 0.0;
        if !front && !m.two_sided {
            return Rgb::ZERO; // one-sided surfaces are black from behind (as Mitsuba)
        }
        let (ng, ns) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
        // The ray cone's width, stretched by the obliqueness of the surface (isotropic filter).
        let width = (self.footprint.0 + self.footprint.1 * distance) / ns.dot(wo).abs().max(0.2);
        let kd = self.world.diffuse(hit, width);
        let p = offset_origin(hit.point, ng);
        let brdf = |wi: Vec3A| -> Rgb {
            let mut f = kd * FRAC_1_PI;
            if m.specular.max_element() > 0.0 {
                let n = m.shininess;
                f += m.specular
                    * match self.specular {
                        SpecularModel::Phong => {
                            let r = (2.0 * ns.dot(wi)) * ns - wi;
                            (n + 2.0) / (2.0 * PI) * r.dot(wo).max(0.0).powf(n)
                        }
                        SpecularModel::BlinnPhong => {
                            let h = (wi + wo).normalize_or_zero();
                            (n + 8.0) / (8.0 * PI) * ns.dot(h).max(0.0).powf(n)
                        }
                    };
            }
            f
        };
        let mut l = m.emission + self.ambient * kd;
        for light in self.lights {
            let (wi, dist, e) = light.incident(p);
            let cos = ns.dot(wi);
            if cos <= 0.0 || ng.dot(wi) <= 0.0 || e.max_element() <= 0.0 {
                continue;
            }
            stats.shadow += 1;
            let feeler = Ray { origin: p, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time: hit.time };
            if !self.world.occluded(&feeler) {
                l += brdf(wi) * e * cos * self.media.transmittance(&feeler);
            }
        }
        if !self.emitters.is_empty() {
            l += self.area_lights(p, ng, ns, hit.time, &brdf, sampler, stats);
        }
        l
    }

    /// The area-light term, estimated with `sampling.samples` stratified feelers (or
    /// adaptively).
    #[allow(clippy::too_many_arguments)]
    fn area_lights(
        &self,
        p: Vec3A,
        ng: Vec3A,
        ns: Vec3A,
        time: f32,
        brdf: &impl Fn(Vec3A) -> Rgb,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        // Light sample k: its unshadowed contribution and its shadow feeler, or `None` when
        // it cannot contribute at all (behind the surface or the light).
        let n = self.sampling.samples.max(1);
        let side = (n as f32).sqrt() as u32;
        let stratified = side * side == n;
        let base = sampler.next_u64();
        let sample = |k: u32| -> Option<(Rgb, Ray)> {
            let mut r = Sampler::new(base, k as u64, 0);
            let u_pick = r.next_f32();
            let u = if stratified {
                (Vec2::new((k % side) as f32, (k / side) as f32) + r.next_2d()) / side as f32
            } else {
                r.next_2d()
            };
            let LightSample { wi, target, radiance, pdf, .. } = self.emitters.sample(p, u_pick, u)?;
            let cos = ns.dot(wi);
            if cos <= 0.0 || ng.dot(wi) <= 0.0 {
                return None;
            }
            let feeler = Ray::between(p, target).with_time(time);
            let c = brdf(wi) * radiance * (cos / pdf);
            Some((c, feeler))
        };
        let visible = |feeler: &Ray, stats: &mut RayStats| -> Option<Rgb> {
            stats.shadow += 1;
            (!self.world.occluded(feeler)).then(|| self.media.transmittance(feeler))
        };
        let mut sum = Rgb::ZERO;
        if self.sampling.adaptive && stratified && side >= 4 {
            // Probe the four corner strata of the light. If they agree the point is fully lit
            // or fully in shadow: use every sample's unshadowed value (no more feelers) or
            // nothing. Otherwise it is in a penumbra: send a feeler for every sample.
            let probes = [0, side - 1, side * (side - 1), side * side - 1];
            let (mut lit, mut dark) = (false, false);
            for &k in &probes {
                if let Some((_, f)) = sample(k) {
                    let v = visible(&f, stats);
                    lit |= v.is_some();
                    dark |= v.is_none();
                }
            }
            if !(lit && dark) {
                if dark {
                    return Rgb::ZERO;
                }
                for k in 0..n {
                    if let Some((c, f)) = sample(k) {
                        sum += c * self.media.transmittance(&f);
                    }
                }
                return sum / n as f32;
            }
        }
        for k in 0..n {
            if let Some((c, f)) = sample(k)
                && let Some(tr) = visible(&f, stats)
            {
                sum += c * tr;
            }
        }
        sum / n as f32
    }
}
