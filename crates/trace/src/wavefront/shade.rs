//! Shading eight paths per instruction: the kernel for hits whose BSDF is one constant
//! Lambertian lobe (the Cornell box's walls, most architectural scenes). Per lane it does
//! what `path::PathTracer` does at such a vertex, in the same order of operations: the
//! shading frame, next-event estimation (the BSDF's value and density toward the light
//! point, the power-heuristic weight, the feeler's contribution), the cosine-weighted
//! direction, the throughput, the next ray's origin and Russian roulette's survival
//! probability. The light point itself (an area light's or the environment's) comes from
//! `sample_light` per lane, as do the feelers to point lights and each lane's random
//! numbers, from its own sampler, drawn in the scalar tracer's order.
//!
//! The kernel is compiled twice, for the baseline and for AVX2, picked at run time. The
//! AVX2 copy gets VEX-encoded instructions (7% fewer in the kernel on the Cornell box) and
//! no fused multiply-add, so both give the scalar tracer's numbers.

use super::Wavefront;
use super::batch::{PathBatch, Shadow};
use super::lanes::{F, V3, W, cosine_hemisphere, gather, lane, offset_origin, orthonormal_basis};
use crate::stats::RayStats;
use glam::{Vec2, Vec3A};
use prism_core::{Ray, Rgb};
use std::f32::consts::FRAC_1_PI;

impl Wavefront<'_> {
    #[inline(never)] // (a stage of its own in profiles)
    pub(super) fn shade_lambertian(&self, batch: &mut PathBatch, stats: &mut RayStats) {
        let queue = std::mem::take(&mut batch.lambertian);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only on CPUs that have AVX2.
            unsafe { self.shade_queue_avx2(batch, &queue, stats) };
            batch.lambertian = queue;
            return;
        }
        self.shade_queue(batch, &queue, stats);
        batch.lambertian = queue;
    }

    /// The kernel compiled for AVX2 (VEX encoding; `wide`'s lanes stay as built).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn shade_queue_avx2(&self, batch: &mut PathBatch, queue: &[u32], stats: &mut RayStats) {
        self.shade_queue(batch, queue, stats);
    }

    #[inline(always)]
    fn shade_queue(&self, batch: &mut PathBatch, queue: &[u32], stats: &mut RayStats) {
        for chunk in queue.chunks(W) {
            self.shade_lanes(batch, chunk, stats);
        }
    }

    /// Shade the slots of `chunk` (one to eight; short chunks repeat their last slot in the
    /// spare lanes, whose results are dropped).
    #[inline(always)]
    fn shade_lanes(&self, batch: &mut PathBatch, chunk: &[u32], stats: &mut RayStats) {
        let n = chunk.len();
        let slot: [usize; W] = std::array::from_fn(|k| chunk[k.min(n - 1)] as usize);
        let hit: [&crate::world::Hit; W] =
            std::array::from_fn(|k| batch.hit[slot[k]].as_ref().expect("queued slots have hits"));
        let wo = V3::gather(|k| -batch.ray[slot[k]].dir);
        let hng = V3::gather(|k| hit[k].ng);
        let hns = V3::gather(|k| hit[k].ns);
        let point = V3::gather(|k| hit[k].point);
        let albedo =
            V3::gather(|k| Vec3A::from(self.lambertian[hit[k].material as usize].unwrap_or(Rgb::ZERO)));
        let beta = V3::gather(|k| Vec3A::from(batch.beta[slot[k]]));
        let zero = F::splat(0.0);
        // The normals face the viewer (a Lambertian surface does not refract).
        let front = hng.dot(wo).simd_gt(zero);
        let ng = V3::select(front, hng, -hng);
        let ns = V3::select(front, hns, -hns);
        let side = V3::select(wo.dot(ng).simd_ge(zero), ng, -ng);
        let p = offset_origin(point, side);

        // Each lane's numbers in the scalar tracer's order (light pick and point, then the
        // direction), and its light point.
        let mut u_dir = [Vec2::ZERO; W];
        let mut light = [None; W];
        for k in 0..n {
            let s = &mut batch.sampler[slot[k]];
            let u_pick = self.pick_sample(s);
            let u = s.next_2d();
            u_dir[k] = s.next_2d();
            light[k] = self.sample_light(p.get(k), u_pick, u);
        }
        let has_light = gather(|k| if light[k].is_some() { 1.0 } else { 0.0 }).simd_gt(zero);
        let lw = V3::gather(|k| light[k].map_or(Vec3A::Z, |l| l.wi));
        let le = V3::gather(|k| light[k].map_or(Vec3A::ZERO, |l| Vec3A::from(l.radiance)));
        let lpdf = gather(|k| light[k].map_or(1.0, |l| l.pdf));

        let (tx, ty) = orthonormal_basis(ns);
        let wo_z = wo.dot(ns);
        // Next-event estimation: f |cos| and the BSDF's density toward the light point.
        let wi_z = lw.dot(ns);
        let same_side = wo_z.simd_gt(zero) & wi_z.simd_gt(zero);
        let f = V3::select(same_side, albedo.scale(F::splat(FRAC_1_PI)), V3 { x: zero, y: zero, z: zero })
            .scale(wi_z.abs());
        let bsdf_pdf = same_side.select(F::splat(1.0) * (wi_z * F::splat(FRAC_1_PI)), zero);
        let (a2, b2) = (lpdf * lpdf, bsdf_pdf * bsdf_pdf);
        let mis = (a2 + b2).simd_gt(zero).select(a2 / (a2 + b2), zero);
        let contribution = beta * (f * le).scale(mis / lpdf);
        let feeler = has_light & lw.dot(side).simd_gt(zero) & f.max_element().simd_gt(zero);

        // The BSDF sample: a cosine-weighted direction, f |cos| / pdf = albedo.
        let d = cosine_hemisphere(gather(|k| u_dir[k].x), gather(|k| u_dir[k].y));
        let wi = tx.scale(d.x) + ty.scale(d.y) + ns.scale(d.z);
        let wi_ng = wi.dot(ng);
        let goes_on =
            wo_z.simd_gt(zero) & d.z.simd_gt(zero) & d.z.simd_eq(d.z) & !(wi_ng * wo.dot(ng)).simd_lt(zero);
        let pdf = d.z * F::splat(FRAC_1_PI);
        let origin = offset_origin(point, V3::select(wi_ng.simd_gt(zero), ng, -ng));
        let beta_in = beta;
        let beta = beta * albedo;

        let (feeler, goes_on) = (feeler.to_bitmask(), goes_on.to_bitmask());
        for k in 0..n {
            let i = slot[k];
            if feeler & (1 << k) != 0
                && let Some(l) = light[k]
            {
                let ray = l.feeler(p.get(k), hit[k].time);
                let contribution = Rgb::from(contribution.get(k));
                batch.shadows.push(Shadow { ray, path: i as u32, contribution });
            }
            if !self.lights.is_empty() {
                let (ns, side, wo_z) = (ns.get(k), side.get(k), lane(wo_z, k));
                let albedo = Rgb::from(albedo.get(k));
                let scatter = |wi: Vec3A| {
                    let z = wi.dot(ns);
                    if wi.dot(side) > 0.0 && wo_z > 0.0 && z > 0.0 {
                        albedo * FRAC_1_PI * z.abs()
                    } else {
                        Rgb::ZERO
                    }
                };
                let (p, b) = (p.get(k), Rgb::from(beta_in.get(k)));
                self.point_lights(&mut batch.shadows, i, (p, p, side), scatter, hit[k].time, b);
            }
            if goes_on & (1 << k) == 0 {
                continue;
            }
            stats.reflection += 1;
            batch.specular[i] = false;
            batch.prev_pdf[i] = lane(pdf, k);
            let time = batch.ray[i].time;
            batch.ray[i] =
                Ray { origin: origin.get(k), dir: wi.get(k), t_min: 0.0, t_max: f32::INFINITY, time };
            batch.depth[i] += 1;
            let mut b = Rgb::from(beta.get(k));
            if self.roulette(&mut b, batch.depth[i], &mut batch.sampler[i]) {
                batch.beta[i] = b;
                batch.next.push(i as u32);
            }
        }
    }
}
