//! `--method path`: a Monte Carlo solution of the rendering equation (Kajiya 1986; sections
//! 4-5 of the notes). Unidirectional path tracing with next-event estimation (a shadow ray to
//! a light at every non-specular vertex) combined with BSDF sampling by multiple importance
//! sampling (power heuristic), and Russian roulette. Converges to the same image as Mitsuba
//! 3's `path` integrator with the same depth limit.

use crate::emitters::{Emitters, Incoming};
use crate::envmap::EnvMap;
use crate::material_bsdf::bsdf_for;
use crate::media::Media;
use crate::stats::RayStats;
use crate::world::World;
use glam::Vec3A;
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::shape::orthonormal_basis;
use prism_core::{Ray, Rgb};
use prism_scene::Light;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathOptions {
    /// Most path segments from the eye: 1 shows emitters only, 2 adds direct light.
    pub max_depth: u32,
    /// Russian roulette starts at this depth.
    pub rr_depth: u32,
    /// Blinn-Phong instead of Phong for glossy lobes.
    pub blinn: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions { max_depth: 8, rr_depth: 5, blinn: false }
    }
}

pub struct PathTracer<'a> {
    pub world: &'a World,
    pub emitters: &'a Emitters,
    pub lights: &'a [Light],
    pub media: &'a Media,
    /// Radiance of rays that leave the scene (a uniform environment), unless `env` is set.
    pub background: Rgb,
    pub env: Option<&'a EnvMap>,
    pub footprint: (f32, f32),
    pub opts: PathOptions,
}

#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

impl PathTracer<'_> {
    pub fn radiance(&self, camera_ray: &Ray, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut beta = Rgb::ONE;
        let mut ray = *camera_ray;
        // The previous vertex: whether it scattered by a delta lobe, and its BSDF pdf.
        let (mut specular, mut prev_pdf) = (true, 0.0f32);
        let mut travelled = 0.0;
        let mut depth = 1;
        loop {
            stats.max_depth = stats.max_depth.max(depth);
            let Some(hit) = self.world.intersect(&ray) else {
                l += beta
                    * match self.env {
                        None => self.background,
                        Some(env) => {
                            let w = if specular {
                                1.0
                            } else {
                                power_heuristic(prev_pdf, self.env_pick() * env.pdf(ray.dir))
                            };
                            env.radiance(ray.dir) * w
                        }
                    };
                break;
            };
            travelled += hit.t;
            let wo = -ray.dir;
            let m = &self.world.materials[hit.material as usize];
            let front = hit.ng.dot(wo) > 0.0;
            // Emission seen along the path, weighted against light sampling by MIS.
            if m.is_emissive() && (front || m.two_sided) {
                let w = if specular || !hit.samplable {
                    1.0
                } else {
                    let cos_l = hit.ng.dot(wo).abs();
                    let light_pdf =
                        (1.0 - self.env_pick()) * self.emitters.pdf_area(m.emission) * hit.t * hit.t
                            / cos_l.max(1e-12);
                    power_heuristic(prev_pdf, light_pdf)
                };
                l += beta * m.emission * w;
            }
            if depth >= self.opts.max_depth || (!front && !m.two_sided && m.transparency == 0.0) {
                break;
            }
            // Shading frame: the normal faces the viewer unless the surface refracts.
            let refracting = m.transparency > 0.0;
            let (ng, ns) = if front || refracting { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
            let (tx, ty) = orthonormal_basis(ns);
            let to_local = |v: Vec3A| Vec3A::new(v.dot(tx), v.dot(ty), v.dot(ns));
            let to_world = |v: Vec3A| tx * v.x + ty * v.y + ns * v.z;
            let computed;
            let bsdf = match self.world.constant_bsdf(&hit, self.opts.blinn) {
                Some(b) => b,
                None => {
                    let width = (self.footprint.0 + self.footprint.1 * travelled) / ns.dot(wo).abs().max(0.2);
                    computed = bsdf_for(m, self.world.diffuse(&hit, width), self.opts.blinn);
                    &computed
                }
            };
            if bsdf.is_black() {
                break;
            }
            let wo_l = to_local(wo);
            let side = if wo.dot(ng) >= 0.0 { ng } else { -ng };
            let p = offset_origin(hit.point, side);
            // The numbers of next-event estimation (when it runs), then those of the BSDF
            // sample. The BSDF sample is drawn first so that its long chain of dependent
            // operations overlaps the light sample's work; the sums are those of doing them
            // in order.
            let nee = (!bsdf.is_delta()).then(|| (sampler.next_f32(), sampler.next_2d()));
            let (u_lobe, u_dir) = (sampler.next_f32(), sampler.next_2d());
            let sampled = bsdf.sample(wo_l, u_lobe, u_dir);
            // Next-event estimation.
            if let Some((u_pick, u)) = nee {
                l += beta * self.direct(p, side, wo_l, &to_local, bsdf, hit.time, (u_pick, u), stats);
            }
            // Continue the path by sampling the BSDF.
            let Some(s) = sampled else { break };
            let wi = to_world(s.wi);
            // Reject directions that cross the geometric surface the wrong way.
            let transmits = s.wi.z * wo_l.z < 0.0;
            if (wi.dot(ng) * wo.dot(ng) < 0.0) != transmits {
                break;
            }
            beta *= s.weight;
            specular = s.delta;
            prev_pdf = s.pdf;
            let origin = offset_origin(hit.point, if wi.dot(ng) > 0.0 { ng } else { -ng });
            if transmits {
                stats.refraction += 1;
            } else {
                stats.reflection += 1;
            }
            ray = Ray { origin, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
            depth += 1;
            if depth > self.opts.rr_depth {
                let q = beta.max_element().min(0.95);
                if sampler.next_f32() >= q {
                    break;
                }
                beta /= q;
            }
        }
        l
    }

    /// Probability that a light sample goes to the environment rather than the area lights.
    #[inline]
    fn env_pick(&self) -> f32 {
        match (self.env.is_some(), self.emitters.is_empty()) {
            (false, _) => 0.0,
            (true, true) => 1.0,
            (true, false) => 0.5,
        }
    }

    /// Light arriving at `p` from one sampled point on the area lights (MIS-weighted against
    /// BSDF sampling) and from every point, spot and directional light, times the BSDF.
    /// `u_pick` chooses between the environment and the area lights and then the light, `u`
    /// the point on it.
    #[allow(clippy::too_many_arguments)]
    fn direct(
        &self,
        p: Vec3A,
        n: Vec3A,
        wo_l: Vec3A,
        to_local: &impl Fn(Vec3A) -> Vec3A,
        bsdf: &crate::bsdf::Bsdf,
        time: f32,
        (u_pick, u): (f32, glam::Vec2),
        stats: &mut RayStats,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        // Split light samples between the environment and the area lights.
        let p_env = self.env_pick();
        if let Some(env) = self.env
            && u_pick < p_env
        {
            if let Some((wi, le, pdf)) = env.sample(u_pick / p_env, u)
                && wi.dot(n) > 0.0
            {
                let wi_l = to_local(wi);
                let f = bsdf.eval(wo_l, wi_l);
                if f.max_element() > 0.0 {
                    stats.shadow += 1;
                    let feeler = Ray { origin: p, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time };
                    if !self.world.occluded(&feeler) {
                        let light_pdf = p_env * pdf;
                        let w = power_heuristic(light_pdf, bsdf.pdf(wo_l, wi_l));
                        l += f * le * (wi_l.z.abs() * w / light_pdf);
                    }
                }
            }
        } else if let Some(ls) = self.emitters.sample((u_pick - p_env) / (1.0 - p_env), u)
            && let Some(Incoming { wi, r2, cos_l, target }) = ls.toward(p)
        {
            let wi_l = to_local(wi);
            if wi.dot(n) > 0.0 {
                let f = bsdf.eval(wo_l, wi_l);
                if f.max_element() > 0.0 {
                    stats.shadow += 1;
                    let feeler = Ray::between(p, target).with_time(time);
                    if !self.world.occluded(&feeler) {
                        let light_pdf = (1.0 - p_env) * ls.pdf_area * r2 / cos_l;
                        let w = power_heuristic(light_pdf, bsdf.pdf(wo_l, wi_l));
                        l += f
                            * ls.radiance
                            * (wi_l.z.abs() * w / light_pdf)
                            * self.media.transmittance(&feeler);
                    }
                }
            }
        }
        for light in self.lights {
            let (wi, dist, e) = light.incident(p);
            if wi.dot(n) <= 0.0 || e.max_element() <= 0.0 {
                continue;
            }
            let wi_l = to_local(wi);
            let f = bsdf.eval(wo_l, wi_l);
            if f.max_element() <= 0.0 {
                continue;
            }
            stats.shadow += 1;
            let feeler = Ray { origin: p, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time };
            if !self.world.occluded(&feeler) {
                l += f * e * wi_l.z.abs() * self.media.transmittance(&feeler);
            }
        }
        l
    }
}
