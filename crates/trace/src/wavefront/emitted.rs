//! Emitted-light stage: what each path's ray found before it scatters. A miss adds the
//! environment (MIS-weighted against its light samples) or the background and ends the path; an emitter adds its radiance, weighted by MIS against the
//! light sample of the vertex before (power heuristic, as `path::PathTracer`); paths at the
//! depth limit or on a surface's black back end here. The rest are regrouped by material
//! into the queues of the two shading kernels: a single constant Lambertian lobe (SIMD
//! lanes) and everything else (one lane at a time).

use super::Wavefront;
use super::batch::PathBatch;

#[inline]
pub(super) fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

impl Wavefront<'_> {
    #[inline(never)] // (a stage of its own in profiles)
    pub(super) fn emitted(&self, batch: &mut PathBatch) {
        batch.lambertian.clear();
        batch.general.clear();
        for &i in &batch.live {
            let i = i as usize;
            let ray = batch.ray[i];
            let Some(hit) = &mut batch.hit[i] else {
                batch.l[i] += batch.beta[i]
                    * match self.env {
                        None => self.background,
                        Some(env) => {
                            let w = if batch.specular[i] {
                                1.0
                            } else {
                                power_heuristic(batch.prev_pdf[i], self.env_pick() * env.pdf(ray.dir))
                            };
                            env.radiance(ray.dir) * w
                        }
                    };
                continue;
            };
            hit.material = self.world.resolve_mix(hit.material, hit.point, ray.dir);
            batch.travelled[i] += hit.t;
            let m = &self.world.materials[hit.material as usize];
            let front = hit.ng.dot(-ray.dir) > 0.0;
            if m.is_emissive() && (front || m.two_sided) {
                let light_pdf = || self.emitters.pdf(hit.point - ray.dir * hit.t, hit);
                let w = match (!batch.specular[i]).then(light_pdf).flatten() {
                    Some(pdf) => power_heuristic(batch.prev_pdf[i], (1.0 - self.env_pick()) * pdf),
                    None => 1.0,
                };
                batch.l[i] += batch.beta[i] * m.emission * w;
            }
            if batch.depth[i] >= self.opts.max_depth || (!front && !m.two_sided && m.transparency == 0.0) {
                continue;
            }
            let lambertian = self.lambertian.get(hit.material as usize).is_some_and(|a| a.is_some())
                && hit.color == glam::Vec3::ONE;
            if lambertian { batch.lambertian.push(i as u32) } else { batch.general.push(i as u32) }
        }
    }
}
