//! Local illumination at a surface point: emission, ambient, and every light through a
//! shadow feeler (section 6, step 2), with Lambert diffuse and a normalised Phong lobe.
//!
//! Area lights are sampled over their surface. With several samples per shading point the
//! shadows are soft; the adaptive scheme first fires a few stratified probe feelers and only
//! fires the rest where the probes disagree, i.e. in the penumbra near a shadow boundary.

use crate::emitters::Emitters;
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

/// Everything local illumination reads.
pub struct Local<'a> {
    pub world: &'a World,
    pub emitters: &'a Emitters,
    pub lights: &'a [Light],
    pub media: &'a Media,
    pub ambient: Rgb,
    pub sampling: LightSampling,
}

impl Local<'_> {
    /// Radiance leaving `hit` toward `wo` (unit, toward the viewer) by local illumination.
    pub fn shade(&self, hit: &Hit, wo: Vec3A, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let m = &self.world.materials[hit.material as usize];
        let front = hit.ng.dot(wo) > 0.0;
        if !front && !m.two_sided {
            return Rgb::ZERO; // one-sided surfaces are black from behind (as Mitsuba)
        }
        let (ng, ns) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
        let kd = self.world.diffuse(hit);
        let p = offset_origin(hit.point, ng);
        let brdf = |wi: Vec3A| -> Rgb {
            let mut f = kd * FRAC_1_PI;
            if m.specular.max_element() > 0.0 {
                let r = (2.0 * ns.dot(wi)) * ns - wi;
                let c = r.dot(wo).max(0.0);
                f += m.specular * ((m.shininess + 2.0) / (2.0 * PI)) * c.powf(m.shininess);
            }
            f
        };
        let mut l = m.emission + self.ambient * kd;
        for light in self.lights {
            let (wi, dist, e) = match *light {
                Light::Point { position, intensity } => {
                    let d = Vec3A::from(position) - p;
                    let r2 = d.length_squared();
                    (d / r2.sqrt(), r2.sqrt(), intensity / r2)
                }
                Light::Spot { position, direction, intensity, inner, outer } => {
                    let d = Vec3A::from(position) - p;
                    let r2 = d.length_squared();
                    let wi = d / r2.sqrt();
                    let fall = Light::spot_falloff(direction, inner, outer, (-wi).into());
                    (wi, r2.sqrt(), intensity * fall / r2)
                }
                Light::Directional { direction, irradiance } => {
                    (-Vec3A::from(direction), f32::INFINITY, irradiance)
                }
            };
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
        // One light sample: (contribution, visible?). `None` when it cannot contribute at all
        // (behind the surface or the light), which is no evidence of a shadow edge.
        let one = |u_pick: f32, u: Vec2, stats: &mut RayStats| -> Option<(Rgb, bool)> {
            let ls = self.emitters.sample(u_pick, u)?;
            let d = ls.point - p;
            let r2 = d.length_squared();
            let wi = d / r2.sqrt();
            let cos = ns.dot(wi);
            let cos_l = -ls.normal.dot(wi);
            let cos_l = if ls.two_sided { cos_l.abs() } else { cos_l };
            if cos <= 0.0 || ng.dot(wi) <= 0.0 || cos_l <= 0.0 || r2 <= 0.0 {
                return None;
            }
            stats.shadow += 1;
            let target =
                offset_origin(ls.point, if ls.normal.dot(wi) < 0.0 { ls.normal } else { -ls.normal });
            let feeler = Ray::between(p, target).with_time(time);
            if self.world.occluded(&feeler) {
                return Some((Rgb::ZERO, false));
            }
            let tr = self.media.transmittance(&feeler);
            Some((brdf(wi) * ls.radiance * tr * (cos * cos_l / (r2 * ls.pdf_area)), true))
        };
        let n = self.sampling.samples.max(1);
        if n == 1 {
            return one(sampler.next_f32(), sampler.next_2d(), stats).map_or(Rgb::ZERO, |s| s.0);
        }
        let mut sum = Rgb::ZERO;
        let mut taken = 0u32;
        if self.sampling.adaptive && n > 4 {
            // Four probes, one per quadrant of the light's sample square.
            let (mut lit, mut dark) = (false, false);
            for k in 0..4 {
                let u = (Vec2::new((k % 2) as f32, (k / 2) as f32) + sampler.next_2d()) * 0.5;
                if let Some((c, vis)) = one(sampler.next_f32(), u, stats) {
                    sum += c;
                    lit |= vis;
                    dark |= !vis;
                }
                taken += 1;
            }
            if !(lit && dark) {
                return sum / taken as f32;
            }
        }
        let rest = n - taken;
        let side = (rest as f32).sqrt() as u32;
        for k in 0..rest {
            let u = if side * side == rest {
                (Vec2::new((k % side) as f32, (k / side) as f32) + sampler.next_2d()) / side as f32
            } else {
                sampler.next_2d()
            };
            if let Some((c, _)) = one(sampler.next_f32(), u, stats) {
                sum += c;
            }
            taken += 1;
        }
        sum / taken as f32
    }
}
