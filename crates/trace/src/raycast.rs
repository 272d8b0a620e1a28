//! `--method raycast`: primary rays only, shaded by local illumination from every light with
//! a shadow feeler each (section 6, steps 1-2), Lambert diffuse plus a normalised Phong lobe,
//! and an ambient term. Area lights get one shadow feeler per camera sample, so more samples
//! per pixel soften their shadows; point, spot and directional lights cast hard shadows.

use crate::emitters::Emitters;
use crate::stats::RayStats;
use crate::world::{Hit, World};
use glam::Vec3A;
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};
use prism_scene::{Light, Scene};
use std::f32::consts::{FRAC_1_PI, PI};

/// Everything the raycast integrator reads, built once per render.
pub struct Raycast<'a> {
    pub world: &'a World,
    pub emitters: &'a Emitters,
    pub lights: &'a [Light],
    pub background: Rgb,
    pub ambient: Rgb,
}

impl<'a> Raycast<'a> {
    pub fn new(scene: &'a Scene, world: &'a World, emitters: &'a Emitters) -> Self {
        Raycast {
            world,
            emitters,
            lights: &scene.lights,
            background: scene.settings.background,
            ambient: scene.settings.ambient,
        }
    }

    /// Radiance along a camera ray.
    pub fn radiance(&self, ray: &Ray, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let Some(hit) = self.world.intersect(ray) else {
            return self.background;
        };
        stats.max_depth = stats.max_depth.max(1);
        self.shade(&hit, -ray.dir, sampler, stats)
    }

    /// Local illumination at a hit seen from direction `wo` (unit, toward the viewer).
    pub fn shade(&self, hit: &Hit, wo: Vec3A, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let m = &self.world.materials[hit.material as usize];
        let front = hit.ng.dot(wo) > 0.0;
        if !front && !m.two_sided {
            return Rgb::ZERO; // one-sided surfaces are black from behind (as Mitsuba)
        }
        let (ng, ns) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
        let mut l = m.emission;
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
            let feeler =
                Ray { origin: p, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time: hit_time(hit) };
            if !self.world.occluded(&feeler) {
                l += brdf(wi) * e * cos;
            }
        }
        if let Some(ls) = self.emitters.sample(sampler.next_f32(), sampler.next_2d()) {
            let d = ls.point - p;
            let r2 = d.length_squared();
            let wi = d / r2.sqrt();
            let cos = ns.dot(wi);
            let cos_l = -ls.normal.dot(wi);
            let cos_l = if ls.two_sided { cos_l.abs() } else { cos_l };
            if cos > 0.0 && ng.dot(wi) > 0.0 && cos_l > 0.0 && r2 > 0.0 {
                stats.shadow += 1;
                let target =
                    offset_origin(ls.point, if ls.normal.dot(wi) < 0.0 { ls.normal } else { -ls.normal });
                let feeler = Ray::between(p, target).with_time(hit_time(hit));
                if !self.world.occluded(&feeler) {
                    l += brdf(wi) * ls.radiance * (cos * cos_l / (r2 * ls.pdf_area));
                }
            }
        }
        l + self.ambient * kd
    }
}

fn hit_time(_hit: &Hit) -> f32 {
    0.0
}
