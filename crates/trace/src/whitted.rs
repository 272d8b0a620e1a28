//! `--method whitted`: Whitted's recursive ray tracer (section 6, steps 1-6; Appendix A.3).
//!
//! At each hit: local illumination with a shadow feeler per light; a reflection ray for
//! mirrors; for transparent surfaces a refraction ray by Snell's law, the two weighted by the
//! dielectric Fresnel equations (total internal reflection included) and coloured by
//! Beer-Lambert absorption inside. A ray stops at the maximum depth or when its accumulated
//! weight (the most it can still add to the pixel) falls below a threshold.

use crate::local::Local;
use crate::media::Media;
use crate::optics::{FresnelMode, fresnel_dielectric, reflect, refract};
use crate::stats::RayStats;
use crate::world::World;
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WhittedOptions {
    /// Maximum number of ray segments from the eye (1 = primary rays only).
    pub max_depth: u32,
    /// Stop a ray whose weight's largest channel is below this.
    pub min_weight: f32,
    pub fresnel: FresnelMode,
}

impl Default for WhittedOptions {
    fn default() -> Self {
        WhittedOptions { max_depth: 8, min_weight: 1e-3, fresnel: FresnelMode::Exact }
    }
}

/// Where a ray stands in the tree of rays from one camera sample.
#[derive(Clone, Copy, Debug)]
struct Segment {
    /// Segments from the eye (the primary ray is 1).
    depth: u32,
    /// Distance from the eye to this ray's origin, for texture filtering.
    travelled: f32,
    /// What this ray's radiance is multiplied by in the pixel.
    weight: Rgb,
    /// Beer-Lambert coefficient of the medium the ray travels in (zero outside objects).
    absorption: Rgb,
}

impl Segment {
    fn next(self, travelled: f32, weight: Rgb, absorption: Rgb) -> Segment {
        Segment { depth: self.depth + 1, travelled, weight, absorption }
    }
}

pub struct Whitted<'a> {
    pub local: Local<'a>,
    pub world: &'a World,
    pub media: &'a Media,
    pub background: Rgb,
    /// Replaces `background` when set.
    pub env: Option<&'a crate::envmap::EnvMap>,
    pub opts: WhittedOptions,
}

impl Whitted<'_> {
    /// Radiance along a camera ray.
    pub fn radiance(&self, ray: &Ray, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let eye = Segment { depth: 1, travelled: 0.0, weight: Rgb::ONE, absorption: Rgb::ZERO };
        self.trace(ray, eye, sampler, stats)
    }

    fn trace(&self, ray: &Ray, seg: Segment, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let Segment { depth, travelled, weight, absorption } = seg;
        stats.max_depth = stats.max_depth.max(depth);
        let hit = self.world.intersect(ray);
        let t_end = hit.map_or(f32::INFINITY, |h| h.t);
        let segment = ray.with_t_max(t_end);
        let fog = if self.media.is_empty() {
            Rgb::ZERO
        } else {
            self.media.in_scattering(&segment, &self.local, sampler, stats)
        };
        let attenuation = self.media.transmittance(&segment);
        let Some(hit) = hit else {
            return fog + attenuation * self.env.map_or(self.background, |e| e.radiance(ray.dir));
        };
        let inside = (-absorption * hit.t).exp();
        let wo = -ray.dir;
        let m = &self.world.materials[hit.material as usize];
        let distance = travelled + hit.t;
        let mut l = self.local.shade(&hit, wo, distance, sampler, stats);
        if depth < self.opts.max_depth {
            let front = hit.ng.dot(wo) > 0.0;
            let (ng, ns) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
            let mut mirror = m.mirror;
            if m.transparency > 0.0 {
                // Entering from the front, leaving from the back.
                let eta = if front { 1.0 / m.ior } else { m.ior };
                let f = fresnel_dielectric(ns.dot(wo), eta, self.opts.fresnel);
                mirror += Rgb::splat(m.transparency * f);
                let wt = Rgb::splat(m.transparency * (1.0 - f));
                if let Some(dir) = refract(ray.dir, ns, eta).filter(|_| f < 1.0) {
                    let w = weight * wt;
                    if w.max_element() >= self.opts.min_weight && dir.dot(ng) < 0.0 {
                        stats.refraction += 1;
                        let origin = offset_origin(hit.point, -ng);
                        let r = Ray { origin, dir, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
                        let next_abs = if front { m.absorption } else { Rgb::ZERO };
                        l += wt * self.trace(&r, seg.next(distance, w, next_abs), sampler, stats);
                    }
                }
            }
            let w = weight * mirror;
            if w.max_element() >= self.opts.min_weight {
                stats.reflection += 1;
                let dir = reflect(ray.dir, ns);
                if dir.dot(ng) > 0.0 {
                    let r = Ray {
                        origin: offset_origin(hit.point, ng),
                        dir,
                        t_min: 0.0,
                        t_max: f32::INFINITY,
                        time: ray.time,
                    };
                    // A reflected ray stays in the medium it came from.
                    l += mirror * self.trace(&r, seg.next(distance, w, absorption), sampler, stats);
                }
            }
        }
        fog + attenuation * inside * l
    }
}
