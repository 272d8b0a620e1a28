//! Shading one lane at a time: every BSDF the SIMD kernel does not cover (glossy, glass,
//! conductors, layered and textured materials, vertex colours). The arithmetic of
//! `path::PathTracer` for a surface vertex without media: next-event estimation toward
//! one light point (queued as a shadow feeler), then the BSDF's sample continues the path,
//! with Russian roulette.

use super::Wavefront;
use super::batch::{PathBatch, Shadow};
use super::emitted::power_heuristic;
use crate::material_bsdf::bsdf_for;
use crate::stats::RayStats;
use glam::Vec3A;
use prism_core::ray::offset_origin;
use prism_core::shape::orthonormal_basis;
use prism_core::{Ray, Rgb};

impl Wavefront<'_> {
    #[inline(never)] // (a stage of its own in profiles)
    pub(super) fn shade_general(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        for k in 0..batch.general.len() {
            let i = batch.general[k] as usize;
            if self.shade_one(batch, i, stats) {
                batch.next.push(i as u32);
            }
        }
    }

    /// Shade slot `i` at its hit; whether the path goes on.
    fn shade_one(&self, batch: &mut PathBatch, i: usize, stats: &mut RayStats) -> bool {
        let Some(hit) = batch.hit[i] else { return false };
        let ray = batch.ray[i];
        let sampler = &mut batch.sampler[i];
        let wo = -ray.dir;
        let m = &self.world.materials[hit.material as usize];
        let front = hit.ng.dot(wo) > 0.0;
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
                let width =
                    (self.footprint.0 + self.footprint.1 * batch.travelled[i]) / ns.dot(wo).abs().max(0.2);
                computed = bsdf_for(m, self.world.diffuse(&hit, width), self.opts.blinn);
                &computed
            }
        };
        if bsdf.is_black() {
            return false;
        }
        let wo_l = to_local(wo);
        let side = if wo.dot(ng) >= 0.0 { ng } else { -ng };
        let p = offset_origin(hit.point, side);
        // The draws in `path::PathTracer`'s order: light pick and point, lobe, direction.
        let nee = (!bsdf.is_delta()).then(|| (self.pick_sample(sampler), sampler.next_2d()));
        let u_lobe = if bsdf.uses_lobe_sample() { sampler.next_f32() } else { 0.5 };
        let u_dir = sampler.next_2d();
        let sampled = bsdf.sample(wo_l, u_lobe, u_dir);
        let beta = batch.beta[i];
        if let Some((u_pick, u)) = nee
            && let Some(ls) = self.sample_light(p, u_pick, u)
        {
            // Lights behind the surface too when a lobe transmits diffusely (rough glass).
            let both_sides = bsdf.transmits_non_delta();
            if both_sides || ls.wi.dot(side) > 0.0 {
                let wi_l = to_local(ls.wi);
                let f = bsdf.eval(wo_l, wi_l) * wi_l.z.abs();
                if f.max_element() > 0.0 {
                    let o = if ls.wi.dot(side) >= 0.0 { p } else { offset_origin(hit.point, -side) };
                    let w = power_heuristic(ls.pdf, bsdf.pdf(wo_l, wi_l));
                    let contribution = beta * (f * ls.radiance * (w / ls.pdf));
                    let ray = ls.feeler(o, hit.time);
                    batch.shadows.push(Shadow { ray, path: i as u32, contribution });
                }
            }
        }
        if nee.is_some() {
            let both_sides = bsdf.transmits_non_delta();
            let scatter = |wi: Vec3A| {
                if !(both_sides || wi.dot(side) > 0.0) {
                    return Rgb::ZERO;
                }
                let wi_l = to_local(wi);
                bsdf.eval(wo_l, wi_l) * wi_l.z.abs()
            };
            let behind = offset_origin(hit.point, -side);
            self.point_lights(&mut batch.shadows, i, (p, behind, side), scatter, hit.time, beta);
        }
        let Some(s) = sampled else { return false };
        let wi = to_world(s.wi);
        // Reject directions that cross the geometric surface the wrong way.
        let transmits = s.wi.z * wo_l.z < 0.0;
        if (wi.dot(ng) * wo.dot(ng) < 0.0) != transmits {
            return false;
        }
        let mut beta = beta * s.weight;
        batch.specular[i] = s.delta;
        batch.prev_pdf[i] = s.pdf;
        let origin = offset_origin(hit.point, if wi.dot(ng) > 0.0 { ng } else { -ng });
        if transmits {
            stats.refraction += 1;
        } else {
            stats.reflection += 1;
        }
        batch.ray[i] = Ray { origin, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
        batch.depth[i] += 1;
        let survives = self.roulette(&mut beta, batch.depth[i], sampler);
        batch.beta[i] = beta;
        survives
    }

    /// A feeler toward every point, spot and directional light that lights `p` (which
    /// starts at `behind` for lights on the far side of `side`), carrying `beta f |cos| E`
    /// with `scatter(wi)` giving f |cos|. (Inlined: as a call from the SIMD kernel's lane
    /// loop it cost 9% more instructions in that kernel on Sponza under a sun.)
    #[inline(always)]
    pub(super) fn point_lights(
        &self,
        shadows: &mut Vec<Shadow>,
        path: usize,
        (p, behind, side): (Vec3A, Vec3A, Vec3A),
        scatter: impl Fn(Vec3A) -> Rgb,
        time: f32,
        beta: Rgb,
    ) {
        for light in self.lights {
            let (wi, dist, e) = light.incident(p);
            if e.max_element() <= 0.0 {
                continue;
            }
            let f = scatter(wi);
            if f.max_element() <= 0.0 {
                continue;
            }
            let origin = if wi.dot(side) >= 0.0 { p } else { behind };
            let ray = Ray { origin, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time };
            shadows.push(Shadow { ray, path: path as u32, contribution: beta * (f * e) });
        }
    }

    /// Russian roulette past `rr_depth` (`path::PathTracer`'s): whether the path goes on,
    /// its throughput then divided by the survival probability.
    #[inline]
    pub(super) fn roulette(
        &self,
        beta: &mut prism_core::Rgb,
        depth: u32,
        sampler: &mut prism_core::sampling::Sampler,
    ) -> bool {
        if depth > self.opts.rr_depth {
            let q = beta.max_element().min(0.95);
            if sampler.next_f32() >= q {
                return false;
            }
            *beta /= q;
        }
        true
    }
}
