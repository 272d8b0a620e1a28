//! `--method sppm`: stochastic progressive photon mapping (Hachisuka and Jensen 2009; pbrt's
//! `sppm`).
//!
//! Each iteration traces one camera path per pixel through specular surfaces to its first
//! non-specular one, the pixel's visible point, adding the light it sees there directly (a
//! light sample) and the emission met on the way. Then photons leave the lights, and every
//! non-specular surface they reach after their first bounce gives its flux, through the
//! visible point's BSDF, to the visible points within their search radius (found through a
//! hashed grid). A pixel's photon statistics shrink its radius each iteration by the factor
//! of the paper's alpha (2/3), so the estimate is consistent: its bias and noise both fall
//! as iterations go on, while memory stays one visible point per pixel.
//!
//! Light that reaches the camera along specular-diffuse-specular chains (a caustic on a
//! wall seen through water, lit by a light a few millimetres wide) is found this way; no
//! strategy of bidirectional path tracing samples it except by chance. Flux sums from all
//! threads are added in fixed point, so the image is the same at any thread count.
//! Participating media are not gathered in (the CLI refuses SPPM for scenes with media).

pub mod grid;

use crate::bdpt::lights::LightSet;
use crate::bdpt::surface_vertex;
use crate::bdpt::vertex::{Mode, Vertex, adjoint_scale_sampled};
use crate::medium_stack::MediumStack;
use crate::path::PathTracer;
use crate::render::RenderOutput;
use crate::stats::RayStats;
use glam::{Vec2, Vec3A};
use grid::HashGrid;
use prism_core::color::luminance;
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::{Camera, Film, Filter, Ray, Rgb};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Fixed-point scale of the flux sums.
const SCALE: f64 = (1u64 << 20) as f64;
/// Photons traced per parallel task.
const CHUNK: usize = 4096;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SppmOptions {
    /// Most segments of camera paths and of photon paths.
    pub max_depth: u32,
    /// Photons per iteration (0: one per pixel, as pbrt).
    pub photons: u64,
    /// The initial search radius in world units (0: 1/500 of the scene's size).
    pub radius: f32,
    pub blinn: bool,
}

impl Default for SppmOptions {
    fn default() -> Self {
        SppmOptions { max_depth: 8, photons: 0, radius: 0.0, blinn: false }
    }
}

pub struct Sppm<'a> {
    pub pt: PathTracer<'a>,
    pub lights: LightSet<'a>,
    pub camera: &'a Camera,
    pub opts: SppmOptions,
    pub seed: u64,
}

/// One pixel's state across iterations.
#[derive(Clone, Copy)]
struct Pixel {
    radius: f32,
    n: f64,
    tau: [f64; 3],
    /// Direct and emitted light, summed over iterations.
    ld: [f64; 3],
}

impl Sppm<'_> {
    /// Run iterations `first..first + count`, calling `progress` with a growing count that
    /// reaches `ticks` at the end.
    pub fn render(
        &self,
        count: u32,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
        ticks: usize,
    ) -> RenderOutput {
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        let n = w * h;
        let diag = (self.pt.world.bounds.max - self.pt.world.bounds.min).length();
        let r0 = if self.opts.radius > 0.0 {
            self.opts.radius
        } else if diag.is_finite() && diag > 0.0 {
            diag / 500.0
        } else {
            0.01
        };
        let photons = if self.opts.photons > 0 { self.opts.photons } else { n as u64 };
        let mut pixels = vec![Pixel { radius: r0, n: 0.0, tau: [0.0; 3], ld: [0.0; 3] }; n];
        let phi: Vec<AtomicU64> = (0..n * 3).map(|_| AtomicU64::new(0)).collect();
        let m: Vec<AtomicU64> = (0..n).map(|_| AtomicU64::new(0)).collect();
        let rays = self.camera.ray_generator();
        let mut stats = RayStats::default();
        let mut done = 0u32;
        let mut ticked = 0usize;
        for iter in 0..count {
            if cancel.load(Ordering::Relaxed) {
                break;
            }
            // Camera pass: each pixel's visible point and the light it sees directly.
            let pass: Vec<(Option<Vertex>, Rgb, RayStats)> = (0..n)
                .into_par_iter()
                .map(|i| {
                    let mut st = RayStats::default();
                    let mut sampler = Sampler::new(self.seed, i as u64, iter as u64);
                    let film = Vec2::new((i % w) as f32, (i / w) as f32) + sampler.next_2d();
                    let ray = rays.sample(film, &mut sampler);
                    st.primary += 1;
                    let (vp, ld) = self.visible_point(ray, &mut sampler, &mut st);
                    (vp, ld, st)
                })
                .collect();
            let mut points = Vec::with_capacity(n);
            for (i, (vp, ld, st)) in pass.iter().enumerate() {
                stats += *st;
                for c in 0..3 {
                    pixels[i].ld[c] += ld[c] as f64;
                }
                points.push(match vp {
                    Some(v) if v.beta.max_element() > 0.0 => (v.p, pixels[i].radius),
                    _ => (Vec3A::ZERO, 0.0),
                });
            }
            let grid = HashGrid::build(&points);
            // Photon pass.
            let chunks = photons.div_ceil(CHUNK as u64);
            let photon_stats: RayStats = (0..chunks)
                .into_par_iter()
                .map(|k| {
                    let mut st = RayStats::default();
                    let lo = k * CHUNK as u64;
                    for j in lo..(lo + CHUNK as u64).min(photons) {
                        let mut sampler = Sampler::new(self.seed ^ 0x5eed_9407_0000_0000, j, iter as u64);
                        self.trace_photon(&mut sampler, &grid, &pass, &points, &phi, &m, &mut st);
                    }
                    st
                })
                .reduce(RayStats::default, |mut a, b| {
                    a += b;
                    a
                });
            stats += photon_stats;
            // Progressive radius reduction (alpha = 2/3).
            for (i, px) in pixels.iter_mut().enumerate() {
                let mi = m[i].swap(0, Ordering::Relaxed) as f64;
                let f = [0, 1, 2].map(|c| phi[3 * i + c].swap(0, Ordering::Relaxed) as f64 / SCALE);
                if mi > 0.0 {
                    let n_new = px.n + (2.0 / 3.0) * mi;
                    let r_new = px.radius as f64 * (n_new / (px.n + mi)).sqrt();
                    let shrink = (r_new / px.radius as f64).powi(2);
                    for (t, f) in px.tau.iter_mut().zip(f) {
                        *t = (*t + f) * shrink;
                    }
                    px.n = n_new;
                    px.radius = r_new as f32;
                }
            }
            done += 1;
            let target = ticks * done as usize / count.max(1) as usize;
            while ticked < target {
                ticked += 1;
                progress(ticked);
            }
        }
        let mut film = Film::new(w, h, Filter::Box);
        if done > 0 {
            let total_photons = done as f64 * photons as f64;
            for (i, px) in pixels.iter().enumerate() {
                let area = std::f64::consts::PI * (px.radius as f64).powi(2);
                let l =
                    [0, 1, 2].map(|c| (px.ld[c] / done as f64 + px.tau[c] / (total_photons * area)) as f32);
                let p = Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
                film.add_sample(p, Rgb::new(l[0], l[1], l[2]));
            }
        }
        RenderOutput {
            film,
            stats,
            complete: done == count,
            tiles_done: done as usize,
            tiles_total: count as usize,
            strategies: Vec::new(),
        }
    }

    /// Follow a camera ray through specular surfaces to the first other one: that
    /// vertex (its `beta` the path's throughput), and the emission met on the way plus the
    /// light sampled directly there.
    fn visible_point(
        &self,
        mut ray: Ray,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> (Option<Vertex>, Rgb) {
        let pt = &self.pt;
        let mut beta = Rgb::ONE;
        let mut ld = Rgb::ZERO;
        let mut crossings = 0;
        let mut depth = 0;
        while depth < self.opts.max_depth {
            let Some(mut hit) = pt.world.intersect(&ray) else {
                ld += beta * pt.env.map_or(pt.background, |e| e.radiance(ray.dir));
                return (None, ld);
            };
            hit.material = pt.world.resolve_mix(hit.material, hit.point, ray.dir);
            if pt.media.is_interface(hit.material) {
                crossings += 1;
                if crossings > 256 {
                    break;
                }
                let side = if ray.dir.dot(hit.ng) > 0.0 { hit.ng } else { -hit.ng };
                ray = Ray { origin: offset_origin(hit.point, side), t_min: 0.0, t_max: f32::INFINITY, ..ray };
                continue;
            }
            depth += 1;
            let v = surface_vertex(pt, &hit, -ray.dir, beta, MediumStack::VACUUM, 0.0, self.opts.blinn);
            // Emission is seen directly or through specular surfaces only: past a diffuse
            // one the visible point's light sample and the photons carry it.
            ld += beta * v.le;
            if v.bsdf.is_black() || depth >= self.opts.max_depth {
                return (None, ld);
            }
            if !v.bsdf.is_delta() {
                let (u_pick, u) = (sampler.next_f32(), sampler.next_2d());
                if let Some(conn) = self.lights.sample_connection(v.p, u_pick, u) {
                    let f = v.f(v.wo, conn.wi, Mode::Radiance) * v.cos_shading(conn.wi);
                    if f.max_element() > 0.0 {
                        stats.shadow += 1;
                        let (o, media) = v.leave(conn.wi);
                        let feeler = match conn.target {
                            Some(t) => Ray::between(o, t),
                            None => {
                                Ray { origin: o, dir: conn.wi, t_min: 0.0, t_max: f32::INFINITY, time: 0.0 }
                            }
                        };
                        if let Some(tr) = pt.feeler(&feeler, media) {
                            ld += beta * f * conn.weight * tr;
                        }
                    }
                }
                return (Some(v), ld);
            }
            let Some((wi, w)) = scatter(&v, sampler, Mode::Radiance) else { return (None, ld) };
            beta *= w;
            stats.refraction += 1;
            ray = Ray {
                origin: offset_origin(v.p, if wi.dot(v.ng) > 0.0 { v.ng } else { -v.ng }),
                dir: wi,
                t_min: 0.0,
                t_max: f32::INFINITY,
                time: ray.time,
            };
        }
        (None, ld)
    }

    /// Trace one photon, adding its flux to the visible points it lands near.
    #[allow(clippy::too_many_arguments)]
    fn trace_photon(
        &self,
        sampler: &mut Sampler,
        grid: &HashGrid,
        pass: &[(Option<Vertex>, Rgb, RayStats)],
        points: &[(Vec3A, f32)],
        phi: &[AtomicU64],
        m: &[AtomicU64],
        stats: &mut RayStats,
    ) {
        let pt = &self.pt;
        let (u_pick, u_pos, u_dir) = (sampler.next_f32(), sampler.next_2d(), sampler.next_2d());
        let Some(e) = self.lights.sample_emission(u_pick, u_pos, u_dir, 0.0) else { return };
        let (mut ray, mut beta) = (e.ray, e.beta);
        if !(beta.max_element() > 0.0 && beta.is_finite()) {
            return;
        }
        let mut crossings = 0;
        let mut depth = 0;
        // A photon's segments plus the camera ray to a visible point seen directly make
        // the path: at most `max_depth` of them, as the other methods count.
        while depth + 1 < self.opts.max_depth {
            let Some(mut hit) = pt.world.intersect(&ray) else { return };
            hit.material = pt.world.resolve_mix(hit.material, hit.point, ray.dir);
            if pt.media.is_interface(hit.material) {
                crossings += 1;
                if crossings > 256 {
                    return;
                }
                let side = if ray.dir.dot(hit.ng) > 0.0 { hit.ng } else { -hit.ng };
                ray = Ray { origin: offset_origin(hit.point, side), t_min: 0.0, t_max: f32::INFINITY, ..ray };
                continue;
            }
            depth += 1;
            let v = surface_vertex(pt, &hit, -ray.dir, beta, MediumStack::VACUUM, 0.0, self.opts.blinn);
            if v.bsdf.is_black() {
                return;
            }
            // Direct light is the visible points' own light sample: photons give from
            // their second surface on.
            if depth > 1 && !v.bsdf.is_delta() {
                for &i in grid.near(v.p) {
                    let i = i as usize;
                    let (p, r) = points[i];
                    if (p - v.p).length_squared() >= r * r {
                        continue;
                    }
                    let Some(vp) = &pass[i].0 else { continue };
                    // Only photons on the visible point's own surface: near a corner the
                    // sphere reaches the other wall, whose light is not this one's.
                    if vp.ng_out.dot(v.ng_out).abs() < 0.9 {
                        continue;
                    }
                    let f = vp.beta * vp.f(vp.wo, v.wo, Mode::Radiance) * beta;
                    if !(f.max_element() > 0.0 && f.is_finite()) {
                        continue;
                    }
                    for c in 0..3 {
                        phi[3 * i + c].fetch_add((f[c].min(1e9) as f64 * SCALE) as u64, Ordering::Relaxed);
                    }
                    m[i].fetch_add(1, Ordering::Relaxed);
                }
            }
            let Some((wi, w)) = scatter(&v, sampler, Mode::Importance) else { return };
            let next = beta * w;
            // Roulette by the throughput's change (pbrt): paths that keep their flux go on.
            let q = (1.0 - luminance(next) / luminance(beta).max(1e-30)).max(0.0);
            if sampler.next_f32() < q {
                return;
            }
            beta = next / (1.0 - q);
            stats.reflection += 1;
            ray = Ray {
                origin: offset_origin(v.p, if wi.dot(v.ng) > 0.0 { v.ng } else { -v.ng }),
                dir: wi,
                t_min: 0.0,
                t_max: f32::INFINITY,
                time: 0.0,
            };
        }
    }
}

/// Sample the vertex's BSDF: the direction and the throughput factor (the adjoint's, with
/// the shading-normal correction, for photons).
fn scatter(v: &Vertex, sampler: &mut Sampler, mode: Mode) -> Option<(Vec3A, Rgb)> {
    let [tx, ty, nz] = v.frame;
    let wo = v.wo;
    let wo_l = Vec3A::new(wo.dot(tx), wo.dot(ty), wo.dot(nz));
    let u_lobe = if v.bsdf.uses_lobe_sample() { sampler.next_f32() } else { 0.5 };
    let s = v.bsdf.sample(wo_l, u_lobe, sampler.next_2d())?;
    let wi = tx * s.wi.x + ty * s.wi.y + nz * s.wi.z;
    if (wi.dot(v.ng) * wo.dot(v.ng) < 0.0) != (s.wi.z * wo_l.z < 0.0) {
        return None;
    }
    let mut w = s.weight;
    if mode == Mode::Importance {
        let num = wo.dot(nz).abs() * wi.dot(v.ng).abs();
        let den = wo.dot(v.ng).abs() * wi.dot(nz).abs();
        w *= adjoint_scale_sampled(&v.bsdf, wo_l, s.wi) * if den > 0.0 { num / den } else { 0.0 };
    }
    (w.max_element() > 0.0 && w.is_finite()).then_some((wi, w))
}
