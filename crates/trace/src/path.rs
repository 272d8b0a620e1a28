//! `--method path`: a Monte Carlo solution of the rendering equation (Kajiya 1986; sections
//! 4-5 of the notes). Unidirectional path tracing with next-event estimation (a shadow ray to
//! a light at every non-specular vertex) combined with BSDF sampling by multiple importance
//! sampling (power heuristic), and Russian roulette. Converges to the same image as Mitsuba
//! 3's `path` integrator with the same depth limit.

use crate::emitters::{Emitters, LightSample};
use crate::envmap::EnvMap;
use crate::material_bsdf::bsdf_for;
use crate::media::{Flight, Media, henyey_greenstein, sample_henyey_greenstein};
use crate::medium_stack::MediumStack;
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

/// Most interfaces one path or feeler crosses (a guard against rays caught between
/// coincident surfaces).
const MAX_CROSSINGS: u32 = 256;

/// The path's throughput: `beta` over the mean of the channels' pdf ratios (exactly `beta`
/// without media, where the ratios stay 1).
#[inline]
fn weighted(beta: Rgb, ratios: Rgb) -> Rgb {
    if ratios == Rgb::ONE { beta } else { beta / (ratios.element_sum() / 3.0) }
}

/// Russian roulette past depth `rr_depth`: whether the path goes on (its throughput then
/// divided by the survival probability).
#[inline]
fn roulette(beta: &mut Rgb, ratios: Rgb, depth: u32, rr_depth: u32, sampler: &mut Sampler) -> bool {
    if depth > rr_depth {
        let q = weighted(*beta, ratios).max_element().min(0.95);
        if sampler.next_f32() >= q {
            return false;
        }
        *beta /= q;
    }
    true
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
        // The interior media the path is in (the camera is outside every closed surface).
        let mut media_in = MediumStack::VACUUM;
        // Distance along the current segment skipped through interfaces (for the MIS weight
        // of an emitter hit beyond them), and interfaces crossed in all.
        let (mut skipped, mut crossings) = (0.0f32, 0u32);
        // With media: the colour channel whose distances the path samples, and each
        // channel's path pdf relative to it (the path's weight divides by their mean).
        let hero = if self.media.is_vacuum() { 0 } else { ((sampler.next_f32() * 3.0) as usize).min(2) };
        let mut ratios = Rgb::ONE;
        loop {
            stats.max_depth = stats.max_depth.max(depth);
            let hit = self.world.intersect(&ray);
            if !self.media.is_vacuum() {
                let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
                let flight =
                    self.media.sample_flight(&ray, t_end, media_in.current(), hero, sampler.next_f32());
                // Throughput over the hero channel's pdf; `ratios` carries each channel's
                // path pdf over the hero's.
                let (value, pdf) = match flight {
                    Flight::Pass { tr } => (tr, tr),
                    Flight::Scatter { tr, sigma_t, sigma_s, .. } => (sigma_s * tr, sigma_t * tr),
                };
                if pdf[hero] <= 0.0 {
                    break;
                }
                beta *= value / pdf[hero];
                ratios *= pdf / pdf[hero];
                if let Flight::Scatter { t, g, .. } = flight {
                    travelled += t;
                    if depth >= self.opts.max_depth {
                        break;
                    }
                    let (x, d) = (ray.at(t), ray.dir);
                    let u_nee = (self.pick_sample(sampler), sampler.next_2d());
                    let u_dir = sampler.next_2d();
                    let phase = |wi: Vec3A| {
                        let p = henyey_greenstein(wi.dot(d), g);
                        Some((Rgb::splat(p), p))
                    };
                    let origin = |_| (x, media_in);
                    l += weighted(beta, ratios) * self.direct(x, origin, phase, ray.time, u_nee, stats);
                    let wi = sample_henyey_greenstein(d, g, u_dir);
                    specular = false;
                    prev_pdf = henyey_greenstein(wi.dot(d), g);
                    stats.reflection += 1; // (scattered rays count with the reflected)
                    ray = Ray { origin: x, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
                    skipped = 0.0;
                    depth += 1;
                    if !roulette(&mut beta, ratios, depth, self.opts.rr_depth, sampler) {
                        break;
                    }
                    continue;
                }
            }
            let Some(hit) = hit else {
                l += weighted(beta, ratios)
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
            let mut hit = hit;
            hit.material = self.world.resolve_mix(hit.material, hit.point, ray.dir);
            travelled += hit.t;
            if self.media.is_interface(hit.material) {
                // An interface is no scattering vertex: go straight through, into or out of
                // the medium it encloses, keeping the last vertex's MIS state.
                if let Some(m) = self.media.interior_of(hit.material) {
                    media_in = media_in.crossed(m, ray.dir.dot(hit.ng) < 0.0);
                }
                skipped += hit.t;
                crossings += 1;
                if crossings > MAX_CROSSINGS {
                    break;
                }
                let side = if ray.dir.dot(hit.ng) > 0.0 { hit.ng } else { -hit.ng };
                ray = Ray { origin: offset_origin(hit.point, side), t_min: 0.0, t_max: f32::INFINITY, ..ray };
                continue;
            }
            let wo = -ray.dir;
            let m = &self.world.materials[hit.material as usize];
            let front = hit.ng.dot(wo) > 0.0;
            // Emission seen along the path, weighted against light sampling by MIS.
            if m.is_emissive() && (front || m.two_sided) {
                // The light density seen from the previous vertex, behind any interfaces
                // skipped on the way.
                let light_pdf = || self.emitters.pdf(hit.point - ray.dir * (hit.t + skipped), &hit);
                let w = match (!specular).then(light_pdf).flatten() {
                    Some(pdf) => power_heuristic(prev_pdf, (1.0 - self.env_pick()) * pdf),
                    None => 1.0,
                };
                l += weighted(beta, ratios) * m.emission * w;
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
            let nee = (!bsdf.is_delta()).then(|| (self.pick_sample(sampler), sampler.next_2d()));
            let u_lobe = if bsdf.uses_lobe_sample() { sampler.next_f32() } else { 0.5 };
            let u_dir = sampler.next_2d();
            let sampled = bsdf.sample(wo_l, u_lobe, u_dir);
            // Next-event estimation.
            if let Some((u_pick, u)) = nee {
                // Lights are sampled on the viewer's side, and behind the surface too when a
                // lobe transmits diffusely (rough glass): otherwise the MIS weights of
                // transmitted BSDF samples that find a light would not add up to one.
                let both_sides = bsdf.transmits_non_delta();
                let scatter = |wi: Vec3A| {
                    (both_sides || wi.dot(side) > 0.0).then(|| {
                        let wi_l = to_local(wi);
                        (bsdf.eval(wo_l, wi_l) * wi_l.z.abs(), bsdf.pdf(wo_l, wi_l))
                    })
                };
                // A feeler behind the surface starts there, in the medium on that side.
                let behind = || {
                    let inside = match self.media.interior_of(hit.material) {
                        Some(m) => media_in.crossed(m, side.dot(hit.ng) > 0.0),
                        None => media_in,
                    };
                    (offset_origin(hit.point, -side), inside)
                };
                let origin = |wi: Vec3A| if wi.dot(side) >= 0.0 { (p, media_in) } else { behind() };
                l += weighted(beta, ratios) * self.direct(p, origin, scatter, hit.time, (u_pick, u), stats);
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
                // Crossing a closed surface that encloses a medium: in going against its
                // outward normal, out otherwise.
                if let Some(m) = self.media.interior_of(hit.material) {
                    media_in = media_in.crossed(m, wi.dot(hit.ng) < 0.0);
                }
            } else {
                stats.reflection += 1;
            }
            ray = Ray { origin, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
            skipped = 0.0;
            depth += 1;
            if !roulette(&mut beta, ratios, depth, self.opts.rr_depth, sampler) {
                break;
            }
        }
        l
    }

    /// The number that picks a light for next-event estimation, drawn only when there is a
    /// choice (an environment, or more than one area light piece): with one piece it would
    /// cost a draw, and with Sobol samples a stratified dimension, for nothing.
    #[inline]
    fn pick_sample(&self, sampler: &mut Sampler) -> f32 {
        if self.env.is_some() || self.emitters.len() > 1 { sampler.next_f32() } else { 0.5 }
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
    /// BSDF or phase sampling) and from every point, spot and directional light, times the
    /// scattering. `scatter(wi)` gives f |cos| (a phase function's value in a medium) and the
    /// pdf of sampling `wi`, or `None` where it cannot scatter (below the surface).
    /// `u_pick` chooses between the environment and the area lights and then the light, `u`
    /// the point on it. `origin(wi)` is where a feeler toward `wi` starts and the medium
    /// there, which attenuates it.
    #[allow(clippy::too_many_arguments)]
    fn direct(
        &self,
        p: Vec3A,
        origin: impl Fn(Vec3A) -> (Vec3A, MediumStack),
        scatter: impl Fn(Vec3A) -> Option<(Rgb, f32)>,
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
                && let Some((f, scatter_pdf)) = scatter(wi)
                && f.max_element() > 0.0
            {
                stats.shadow += 1;
                let (o, media_in) = origin(wi);
                let feeler = Ray { origin: o, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time };
                if let Some(tr) = self.feeler(&feeler, media_in) {
                    let light_pdf = p_env * pdf;
                    let w = power_heuristic(light_pdf, scatter_pdf);
                    l += f * le * (w / light_pdf) * tr;
                }
            }
        } else if let Some(LightSample { wi, target, radiance, pdf, .. }) =
            self.emitters.sample(p, (u_pick - p_env) / (1.0 - p_env), u)
            && let Some((f, scatter_pdf)) = scatter(wi)
            && f.max_element() > 0.0
        {
            stats.shadow += 1;
            let (o, media_in) = origin(wi);
            let feeler = Ray::between(o, target).with_time(time);
            if let Some(tr) = self.feeler(&feeler, media_in) {
                let light_pdf = (1.0 - p_env) * pdf;
                let w = power_heuristic(light_pdf, scatter_pdf);
                l += f * radiance * (w / light_pdf) * tr;
            }
        }
        for light in self.lights {
            let (wi, dist, e) = light.incident(p);
            if e.max_element() <= 0.0 {
                continue;
            }
            let Some((f, _)) = scatter(wi) else { continue };
            if f.max_element() <= 0.0 {
                continue;
            }
            stats.shadow += 1;
            let (o, media_in) = origin(wi);
            let feeler = Ray { origin: o, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time };
            if let Some(tr) = self.feeler(&feeler, media_in) {
                l += f * e * tr;
            }
        }
        l
    }

    /// What of the light along a shadow feeler from a point inside media `media_in` arrives:
    /// `None` if a surface blocks it, else the media's transmittance, through any interfaces
    /// on the way (which switch the medium).
    #[inline]
    pub(crate) fn feeler(&self, feeler: &Ray, media_in: MediumStack) -> Option<Rgb> {
        if !self.media.has_interfaces() {
            if self.world.occluded(feeler) {
                return None;
            }
            return Some(if self.media.is_vacuum() {
                Rgb::ONE
            } else {
                self.media.transmittance_in(feeler, media_in.current())
            });
        }
        let (mut seg, mut inside, mut tr) = (*feeler, media_in, Rgb::ONE);
        for _ in 0..MAX_CROSSINGS {
            let Some(h) = self.world.intersect(&seg) else {
                return Some(tr * self.media.transmittance_in(&seg, inside.current()));
            };
            if !self.media.is_interface(h.material) {
                return None;
            }
            tr *= self.media.transmittance_in(&Ray { t_max: h.t, ..seg }, inside.current());
            let entering = seg.dir.dot(h.ng) < 0.0;
            if let Some(m) = self.media.interior_of(h.material) {
                inside = inside.crossed(m, entering);
            }
            let origin = offset_origin(h.point, if entering { -h.ng } else { h.ng });
            let t_max = seg.t_max - (origin - seg.origin).dot(seg.dir);
            if t_max <= 0.0 {
                return Some(tr);
            }
            seg = Ray { origin, t_min: 0.0, t_max, ..seg };
        }
        None
    }
}
