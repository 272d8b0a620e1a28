//! `--method bdpt`: bidirectional path tracing (Veach 1997, chapter 10; pbrt's `bdpt`).
//!
//! Each sample traces a subpath from the camera and one from a light, then joins every
//! prefix of one to every prefix of the other: s light vertices and t camera vertices make
//! one path of s + t vertices, by strategy (s, t). Light that reaches the camera only
//! through a specular surface or a small opening, which camera paths find by chance, is
//! found by the light paths, and the strategies are combined by multiple importance
//! sampling with the power heuristic. The weights use Veach's recursive ratios of the
//! vertices' forward and reverse densities, not an enumeration of paths.
//!
//! Strategies with t = 1 join a light-path vertex to the camera itself and land anywhere
//! on the film: they are splatted into a [`SplatBuffer`] that every thread adds to, in
//! fixed point, so the image does not depend on the thread count.
//!
//! Participating media give medium vertices, sampled by free-flight distance; connections
//! carry the transmittance through media and media interfaces. Past a few vertices both
//! subpaths end by Russian roulette on their throughput (relative to the light's for light
//! paths), as Mitsuba's BDPT does: the MIS weights leave the survival probabilities out,
//! which keeps them a partition of unity, and each strategy stays unbiased. Without it a
//! scene with a high depth limit (the smoke box's 64) joins thousands of vertex pairs per
//! sample for almost no light.

pub mod camera;
pub mod lights;
pub mod mis;
pub mod splat;
pub mod strategies;
pub mod vertex;

use crate::material_bsdf::bsdf_for;
use crate::media::{Flight, sample_henyey_greenstein};
use crate::medium_stack::MediumStack;
use crate::path::PathTracer;
use crate::stats::RayStats;
use camera::CameraImportance;
use glam::{Vec2, Vec3A};
use lights::LightSet;
use prism_core::ray::offset_origin;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};
use splat::SplatBuffer;
use std::cell::RefCell;
use strategies::StrategyImages;
use vertex::{Kind, Mode, Vertex, adjoint_scale_sampled, to_area};

/// Most interfaces one subpath crosses between two vertices.
const MAX_CROSSINGS: u32 = 256;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BdptOptions {
    /// Most path segments, as for the path tracer: 1 shows emitters only, 2 adds direct light.
    pub max_depth: u32,
    /// Blinn-Phong instead of Phong for glossy lobes.
    pub blinn: bool,
    /// Russian roulette starts past this many segments of a subpath.
    pub rr_depth: u32,
}

impl Default for BdptOptions {
    fn default() -> Self {
        BdptOptions { max_depth: 8, blinn: false, rr_depth: 5 }
    }
}

pub struct Bdpt<'a> {
    /// The path tracer's scene access (world, media, background) and shadow feelers.
    pub pt: PathTracer<'a>,
    pub lights: LightSet<'a>,
    pub camera: CameraImportance,
    pub splats: &'a SplatBuffer,
    /// When set, each strategy's contribution is also kept as its own image.
    pub strategies: Option<&'a StrategyImages>,
    pub opts: BdptOptions,
}

thread_local! {
    /// Each thread's camera and light subpaths, reused from sample to sample.
    static PATHS: RefCell<(Vec<Vertex>, Vec<Vertex>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

impl Bdpt<'_> {
    /// The light arriving along camera ray `ray` by the strategies with t >= 2; those
    /// with t = 1 go to the splat buffer.
    pub fn radiance(&self, ray: &Ray, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb {
        PATHS.with(|cell| {
            let mut paths = cell.borrow_mut();
            let (cam, light) = &mut *paths;
            self.sample(ray, sampler, stats, cam, light)
        })
    }

    fn sample(
        &self,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut RayStats,
        cam: &mut Vec<Vertex>,
        light: &mut Vec<Vertex>,
    ) -> Rgb {
        let max = self.opts.max_depth as usize;
        let hero = if self.pt.media.is_vacuum() { 0 } else { ((sampler.next_f32() * 3.0) as usize).min(2) };
        // The camera subpath: the camera and up to `max` vertices.
        cam.clear();
        let mut c0 = Vertex::endpoint(
            Kind::Camera,
            ray.origin,
            self.camera.forward(),
            Rgb::ONE,
            1.0,
            MediumStack::VACUUM,
        );
        // A camera that light paths cannot reach takes no part in the weights' t = 1 terms.
        c0.delta = !self.camera.connectible;
        cam.push(c0);
        let pdf_cam = if self.camera.connectible { self.camera.pdf_dir(ray.dir) } else { 1.0 };
        self.walk(
            *ray,
            Rgb::ONE,
            pdf_cam,
            Mode::Radiance,
            max + 1,
            hero,
            MediumStack::VACUUM,
            sampler,
            stats,
            cam,
        );
        // The light subpath: the light and up to `max - 1` vertices.
        light.clear();
        let u_pick = sampler.next_f32();
        let (u_pos, u_dir) = (sampler.next_2d(), sampler.next_2d());
        if let Some(e) = self.lights.sample_emission(u_pick, u_pos, u_dir, ray.time) {
            let mut v = e.vertex;
            v.beta /= v.pdf_fwd;
            light.push(v);
            if e.beta.max_element() > 0.0 && e.beta.is_finite() {
                let media = self.media_at(e.ray.origin, ray.origin);
                light[0].media = media;
                self.walk(
                    e.ray,
                    e.beta,
                    e.pdf_dir,
                    Mode::Importance,
                    max,
                    hero,
                    media,
                    sampler,
                    stats,
                    light,
                );
            }
            if let (Some(disc), Some(v1)) = (e.pdf_disc, light.get_mut(1)) {
                let cos = if v1.on_surface() { v1.ng.dot(e.ray.dir).abs() } else { 1.0 };
                v1.pdf_fwd = disc * cos;
            }
        }
        // Every strategy.
        let mut l = Rgb::ZERO;
        for t in 1..=cam.len() {
            for s in 0..=light.len() {
                if s + t < 2 || s + t - 1 > max {
                    continue;
                }
                let (c, raster) = match (s, t) {
                    (_, 1) => self.connect_camera(cam, light, s, stats),
                    (0, _) => (self.emitted(cam, t), None),
                    (1, _) => (self.connect_light(cam, t, sampler, stats), None),
                    _ => (self.connect(cam, light, s, t, stats), None),
                };
                if let Some(images) = self.strategies {
                    let at = raster.or_else(|| self.camera.raster(ray.origin + ray.dir));
                    if let Some(at) = at {
                        images.add(s, t, at, c.0, c.1);
                    }
                }
                let weighted = c.0 * c.1;
                match raster {
                    Some(p) => self.splats.add(p, weighted),
                    None => l += weighted,
                }
            }
        }
        l
    }

    /// Extend `path` by a random walk along `ray` until it holds `max` vertices, leaves
    /// the scene, or is absorbed. `beta` is the throughput the ray carries and `pdf_dir`
    /// the density of its direction, per solid angle at the last vertex.
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        mut ray: Ray,
        mut beta: Rgb,
        mut pdf_dir: f32,
        mode: Mode,
        max: usize,
        hero: usize,
        mut media_in: MediumStack,
        sampler: &mut Sampler,
        stats: &mut RayStats,
        path: &mut Vec<Vertex>,
    ) {
        let pt = &self.pt;
        let world = pt.world;
        // Roulette weighs the throughput against the subpath's start.
        let start = beta.max_element();
        let roulette = |beta: &mut Rgb, vertices: usize, sampler: &mut Sampler| -> bool {
            if vertices <= self.opts.rr_depth as usize {
                return true;
            }
            let q = (beta.max_element() / start).min(0.95);
            if sampler.next_f32() >= q {
                return false;
            }
            *beta /= q;
            true
        };
        let mut crossings = 0u32;
        let mut travelled = 0.0f32;
        while path.len() < max {
            let hit = world.intersect(&ray);
            if !pt.media.is_vacuum() {
                let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
                let flight =
                    pt.media.sample_flight(&ray, t_end, media_in.current(), hero, sampler.next_f32());
                let (value, pdf) = match flight {
                    Flight::Pass { tr } => (tr, tr),
                    Flight::Scatter { tr, sigma_t, sigma_s, .. } => (sigma_s * tr, sigma_t * tr),
                };
                if pdf[hero].is_nan() || pdf[hero] <= 0.0 {
                    return;
                }
                beta *= value / pdf[hero];
                if let Flight::Scatter { t, g, .. } = flight {
                    let x = ray.at(t);
                    travelled += t;
                    let prev = path.len() - 1;
                    let mut v = Vertex::medium(x, -ray.dir, g, beta, media_in);
                    v.pdf_fwd = to_area(pdf_dir, path[prev].p, &v, false);
                    path.push(v);
                    if path.len() >= max {
                        return;
                    }
                    let wi = sample_henyey_greenstein(ray.dir, g, sampler.next_2d());
                    let pdf = crate::media::henyey_greenstein(wi.dot(ray.dir), g);
                    let prev_inf = self.infinite(&path[prev]);
                    path[prev].pdf_rev = to_area(pdf, x, &path[prev], prev_inf);
                    pdf_dir = pdf;
                    stats.reflection += 1;
                    if !roulette(&mut beta, path.len(), sampler) {
                        return;
                    }
                    ray = Ray { origin: x, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
                    continue;
                }
            }
            let Some(mut hit) = hit else {
                if mode == Mode::Radiance {
                    let le = match pt.env {
                        Some(env) => env.radiance(ray.dir),
                        None => pt.background,
                    };
                    let mut v = Vertex::endpoint(Kind::Escaped, ray.origin, ray.dir, beta, pdf_dir, media_in);
                    v.le = le;
                    v.wo = -ray.dir;
                    path.push(v);
                }
                return;
            };
            hit.material = world.resolve_mix(hit.material, hit.point, ray.dir);
            travelled += hit.t;
            if pt.media.is_interface(hit.material) {
                if let Some(m) = pt.media.interior_of(hit.material) {
                    media_in = media_in.crossed(m, ray.dir.dot(hit.ng) < 0.0);
                }
                crossings += 1;
                if crossings > MAX_CROSSINGS {
                    return;
                }
                let side = if ray.dir.dot(hit.ng) > 0.0 { hit.ng } else { -hit.ng };
                ray = Ray { origin: offset_origin(hit.point, side), t_min: 0.0, t_max: f32::INFINITY, ..ray };
                continue;
            }
            crossings = 0;
            let wo = -ray.dir;
            let width =
                if mode == Mode::Radiance { pt.footprint.0 + pt.footprint.1 * travelled } else { 0.0 };
            let prev = path.len() - 1;
            let mut v = surface_vertex(pt, &hit, wo, beta, media_in, width, self.opts.blinn);
            let (ng, bsdf) = (v.ng, v.bsdf);
            v.pdf_fwd = to_area(pdf_dir, path[prev].p, &v, false);
            path.push(v);
            if path.len() >= max || bsdf.is_black() {
                return;
            }
            let bsdf = &bsdf;
            let [tx, ty, nz] = v.frame;
            let wo_l = Vec3A::new(wo.dot(tx), wo.dot(ty), wo.dot(nz));
            let u_lobe = if bsdf.uses_lobe_sample() { sampler.next_f32() } else { 0.5 };
            let Some(s) = bsdf.sample(wo_l, u_lobe, sampler.next_2d()) else { return };
            let wi = tx * s.wi.x + ty * s.wi.y + nz * s.wi.z;
            let transmits = s.wi.z * wo_l.z < 0.0;
            if (wi.dot(ng) * wo.dot(ng) < 0.0) != transmits {
                return;
            }
            let mut weight = s.weight;
            if mode == Mode::Importance {
                // The adjoint BSDF: no radiance scaling at refraction, and the correction
                // for shading normals (Veach 1997, section 5.3).
                let num = wo.dot(nz).abs() * wi.dot(ng).abs();
                let den = wo.dot(ng).abs() * wi.dot(nz).abs();
                let shading = if den > 0.0 { num / den } else { 0.0 };
                weight *= adjoint_scale_sampled(bsdf, wo_l, s.wi) * shading;
            }
            beta *= weight;
            if !(beta.max_element() > 0.0 && beta.is_finite()) {
                return;
            }
            let here = path.len() - 1;
            path[here].delta = s.delta;
            let (fwd, rev) = if s.delta { (0.0, 0.0) } else { (s.pdf, bsdf.pdf(s.wi, wo_l)) };
            let prev_inf = self.infinite(&path[prev]);
            path[prev].pdf_rev = to_area(rev, hit.point, &path[prev], prev_inf);
            pdf_dir = fwd;
            if transmits {
                stats.refraction += 1;
                if let Some(m) = pt.media.interior_of(hit.material) {
                    media_in = media_in.crossed(m, wi.dot(hit.ng) < 0.0);
                }
            } else {
                stats.reflection += 1;
            }
            stats.max_depth = stats.max_depth.max(path.len() as u32);
            if !roulette(&mut beta, path.len(), sampler) {
                return;
            }
            let origin = offset_origin(hit.point, if wi.dot(ng) > 0.0 { ng } else { -ng });
            ray = Ray { origin, dir: wi, t_min: 0.0, t_max: f32::INFINITY, time: ray.time };
        }
    }

    /// The media enclosing point `p` (where a light path starts), found by crossing every
    /// surface that bounds a medium on the way from the camera at `eye`, which is outside
    /// them all (as the path tracer assumes). Media in boxes need no stack.
    fn media_at(&self, p: Vec3A, eye: Vec3A) -> MediumStack {
        let media = self.pt.media;
        let mut stack = MediumStack::VACUUM;
        if !media.has_interfaces() {
            return stack;
        }
        let mut seg = Ray::between(eye, p);
        for _ in 0..MAX_CROSSINGS {
            let Some(h) = self.pt.world.intersect(&seg) else { break };
            let entering = seg.dir.dot(h.ng) < 0.0;
            if let Some(m) = media.interior_of(h.material) {
                stack = stack.crossed(m, entering);
            }
            let origin = offset_origin(h.point, if entering { -h.ng } else { h.ng });
            let t_max = seg.t_max - (origin - seg.origin).dot(seg.dir);
            if t_max <= 0.0 {
                break;
            }
            seg = Ray { origin, t_min: 0.0, t_max, ..seg };
        }
        stack
    }

    /// Whether vertex `v` lies at infinity (its `ng` a direction).
    #[inline]
    fn infinite(&self, v: &Vertex) -> bool {
        v.infinite(self.lights.is_directional(v))
    }

    /// Whether a connection can end at `v`: not a delta lobe, not a delta direction.
    #[inline]
    fn connectible(&self, v: &Vertex) -> bool {
        match v.kind {
            Kind::Surface => !v.bsdf.is_black() && !v.bsdf.is_delta(),
            Kind::Medium => true,
            Kind::Camera => self.camera.connectible,
            Kind::Light(_) => !self.lights.is_directional(v),
            Kind::Escaped => false,
        }
    }

    /// What of the light leaving `a` toward `b` arrives (transmittance through media and
    /// interfaces), or `None` when something blocks it.
    fn visible(&self, a: &Vertex, b: &Vertex, stats: &mut RayStats) -> Option<Rgb> {
        stats.shadow += 1;
        let b_inf = self.infinite(b);
        let d = if b_inf { b.ng } else { (b.p - a.p).normalize() };
        let (o, media) = a.leave(d);
        let feeler = if b_inf {
            Ray { origin: o, dir: d, t_min: 0.0, t_max: f32::INFINITY, time: 0.0 }
        } else {
            let (target, _) = b.leave(-d);
            Ray::between(o, target)
        };
        if feeler.t_max.is_nan() || feeler.t_max <= 0.0 {
            return None;
        }
        self.pt.feeler(&feeler, media)
    }

    /// Strategy s = 0: the camera path's end glows (an emitter, or the environment).
    /// Returns the unweighted contribution and its weight.
    fn emitted(&self, cam: &[Vertex], t: usize) -> (Rgb, f32) {
        let pt = &cam[t - 1];
        if pt.le.max_element() <= 0.0 || !matches!(pt.kind, Kind::Surface | Kind::Escaped) {
            return (Rgb::ZERO, 0.0);
        }
        let c = pt.beta * pt.le;
        (c, mis::weight(self, cam, &[], 0, t, None))
    }

    /// Strategy s = 1: a light point drawn for the camera path's end.
    fn connect_light(&self, cam: &[Vertex], t: usize, sampler: &mut Sampler, stats: &mut RayStats) -> Rgb2 {
        let pt = &cam[t - 1];
        let (u_pick, u) = (sampler.next_f32(), sampler.next_2d());
        if !self.connectible(pt) {
            return (Rgb::ZERO, 0.0);
        }
        let Some(conn) = self.lights.sample_connection(pt.p, u_pick, u) else { return (Rgb::ZERO, 0.0) };
        let f = pt.f(pt.wo, conn.wi, Mode::Radiance) * pt.cos_shading(conn.wi);
        let c = pt.beta * f * conn.weight;
        if c.max_element() <= 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let Some(tr) = self.visible(pt, &conn.vertex, stats) else { return (Rgb::ZERO, 0.0) };
        (c * tr, mis::weight(self, cam, &[], 1, t, Some(&conn.vertex)))
    }

    /// Strategy t = 1: the light path's vertex s - 1 seen by the camera, splatted where it
    /// lands on the film.
    fn connect_camera(
        &self,
        cam: &[Vertex],
        light: &[Vertex],
        s: usize,
        stats: &mut RayStats,
    ) -> (Rgb2, Option<Vec2>) {
        let none = ((Rgb::ZERO, 0.0), None);
        let qs = &light[s - 1];
        if !self.camera.connectible || !self.connectible(qs) || self.infinite(qs) {
            return none;
        }
        let Some(raster) = self.camera.raster(qs.p) else { return none };
        let to_cam = self.camera.position() - qs.p;
        let d2 = to_cam.length_squared();
        let w = to_cam / d2.sqrt();
        let f = if s == 1 { self.lights.emitted_toward(qs, w) } else { qs.f(qs.wo, w, Mode::Importance) };
        let cos_q = if qs.on_surface() {
            if qs.kind == Kind::Surface { qs.cos_shading(w) } else { qs.ng.dot(w).abs() }
        } else {
            1.0
        };
        let cos_cam = self.camera.forward().dot(-w);
        let c = qs.beta * f * (cos_q * self.camera.importance(-w) * cos_cam / d2);
        if c.max_element() <= 0.0 {
            return none;
        }
        let Some(tr) = self.visible(qs, &cam[0], stats) else { return none };
        ((c * tr, mis::weight(self, cam, light, s, 1, None)), Some(raster))
    }

    /// The general strategy: light vertex s - 1 joined to camera vertex t - 1.
    fn connect(&self, cam: &[Vertex], light: &[Vertex], s: usize, t: usize, stats: &mut RayStats) -> Rgb2 {
        let (qs, pt) = (&light[s - 1], &cam[t - 1]);
        if !self.connectible(qs) || !self.connectible(pt) || self.infinite(qs) || self.infinite(pt) {
            return (Rgb::ZERO, 0.0);
        }
        let d = pt.p - qs.p;
        let d2 = d.length_squared();
        if d2.is_nan() || d2 <= 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let w = d / d2.sqrt();
        let fq = qs.f(qs.wo, w, Mode::Importance);
        let fp = pt.f(pt.wo, -w, Mode::Radiance);
        let g = qs.cos_shading(w) * pt.cos_shading(w) / d2;
        let c = qs.beta * fq * fp * pt.beta * g;
        if c.max_element() <= 0.0 {
            return (Rgb::ZERO, 0.0);
        }
        let Some(tr) = self.visible(pt, qs, stats) else { return (Rgb::ZERO, 0.0) };
        (c * tr, mis::weight(self, cam, light, s, t, None))
    }
}

/// The vertex where a subpath meets a surface, travelling toward `-wo`, with throughput
/// `beta`, in media `media`: its shading frame (facing the path unless the surface
/// refracts), its BSDF (black on the back of a one-sided surface; textures filtered over a
/// ray cone `width` wide, 0 for light paths) and what it emits toward `wo`.
pub(crate) fn surface_vertex(
    pt: &PathTracer,
    hit: &crate::world::Hit,
    wo: Vec3A,
    beta: Rgb,
    media: MediumStack,
    width: f32,
    blinn: bool,
) -> Vertex {
    let world = pt.world;
    let m = &world.materials[hit.material as usize];
    let front = hit.ng.dot(wo) > 0.0;
    let refracting = m.transparency > 0.0;
    let (ng, ns) = if front || refracting { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
    let bsdf = if !front && !m.two_sided && !refracting {
        crate::bsdf::Bsdf::new(&[])
    } else {
        match world.constant_bsdf(hit, blinn) {
            Some(b) => *b,
            None => bsdf_for(m, world.diffuse(hit, width / ns.dot(wo).abs().max(0.2)), blinn),
        }
    };
    let mut v = Vertex {
        kind: Kind::Surface,
        p: hit.point,
        ng,
        ng_out: hit.ng,
        frame: Vertex::frame_of(ns),
        wo,
        bsdf,
        beta,
        media,
        interior: pt.media.interior_of(hit.material),
        ..Vertex::endpoint(Kind::Surface, hit.point, ng, beta, 0.0, media)
    };
    if m.is_emissive() && (front || m.two_sided) {
        v.le = m.emission;
        if let Some((pdf, two_sided)) = pt.emitters.emission_pdf(hit) {
            v.emit_pdf = pdf;
            v.two_sided = two_sided;
        }
    }
    v
}

/// An unweighted contribution and its MIS weight.
type Rgb2 = (Rgb, f32);
