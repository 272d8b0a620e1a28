//! Every light of a scene as a place where light paths start: area lights, the
//! environment, point, spot and directional lights, chosen half in proportion to their
//! power and half uniformly.
//!
//! Lights at infinity (the environment, directional lights) shoot their paths from a disc
//! that covers the scene's bounding sphere, as in pbrt: the light vertex then stands for a
//! direction, and the density of the next vertex is the disc's 1 / (pi R^2) per unit area.

use super::vertex::{Kind, Source, Vertex, to_area};
use crate::emitters::{Emitters, LightSample};
use crate::envmap::EnvMap;
use crate::medium_stack::MediumStack;
use glam::{Vec2, Vec3, Vec3A};
use prism_core::color::luminance;
use prism_core::sampling::{concentric_disc, cosine_hemisphere, uniform_sphere};
use prism_core::shape::orthonormal_basis;
use prism_core::{Ray, Rgb};
use prism_scene::Light;
use std::f32::consts::{FRAC_1_PI, PI};

pub struct LightSet<'a> {
    pub emitters: &'a Emitters,
    pub env: Option<&'a EnvMap>,
    pub lights: &'a [Light],
    sources: Vec<Source>,
    /// Cumulative pick probabilities of `sources`, ending at 1.
    cdf: Vec<f32>,
    /// Pick probabilities of the area lights (as one group) and of the environment.
    p_area: f32,
    p_env: f32,
    center: Vec3A,
    radius: f32,
}

/// A light path's start: its first vertex, the ray leaving it, and the throughput the ray
/// carries (emitted radiance times cosine over the densities of position and direction).
pub struct Emission {
    pub vertex: Vertex,
    pub ray: Ray,
    pub beta: Rgb,
    /// Density of the ray's direction (per solid angle; 0 for a delta direction).
    pub pdf_dir: f32,
    /// For lights at infinity, the disc's density per unit area, which the next vertex
    /// takes instead of a converted direction density.
    pub pdf_disc: Option<f32>,
}

/// A light point drawn for a vertex to connect to (strategy s = 1).
pub struct Connection {
    pub vertex: Vertex,
    /// Unit direction toward the light, and the feeler to trace (to infinity for lights at
    /// infinity).
    pub wi: Vec3A,
    pub target: Option<Vec3A>,
    /// Radiance arriving along `wi`, over the density of the sample (per solid angle at
    /// the receiver, the pick included); for delta lights irradiance over the pick.
    pub weight: Rgb,
}

impl<'a> LightSet<'a> {
    /// `bounds`: the scene's box, which lights at infinity cover.
    pub fn new(
        emitters: &'a Emitters,
        env: Option<&'a EnvMap>,
        lights: &'a [Light],
        bounds: (Vec3A, Vec3A),
    ) -> Self {
        let (lo, hi) = bounds;
        let (center, radius) = if (hi - lo).is_finite() && hi.cmpge(lo).all() {
            ((lo + hi) * 0.5, ((hi - lo).length() * 0.5).max(1e-3))
        } else {
            (Vec3A::ZERO, 1e3)
        };
        let disc = PI * radius * radius;
        let mut sources = Vec::new();
        let mut power = Vec::new();
        if !emitters.is_empty() {
            sources.push(Source::Area);
            power.push(emitters.power());
        }
        if let Some(e) = env {
            sources.push(Source::Env);
            power.push(disc * e.power());
        }
        for (i, l) in lights.iter().enumerate() {
            let p = match *l {
                Light::Point { intensity, .. } => 4.0 * PI * luminance(intensity),
                Light::Spot { intensity, inner, outer, .. } => {
                    2.0 * PI * (1.0 - 0.5 * (inner.cos() + outer.cos())) * luminance(intensity)
                }
                Light::Directional { irradiance, .. } => disc * luminance(irradiance),
                Light::Profiled { intensity, ref profile, .. } => profile.power() * luminance(intensity),
            };
            sources.push(Source::Delta(i as u32));
            power.push(p);
        }
        let power: Vec<f32> = power.iter().map(|&p| if p.is_finite() && p > 0.0 { p } else { 0.0 }).collect();
        let total: f32 = power.iter().sum();
        let mut cdf = Vec::with_capacity(power.len());
        let mut acc = 0.0;
        // Half in proportion to power, half uniformly: power alone starves a dim light that
        // lights much of what the camera sees (a spot beside an environment map got 1% of
        // the picks, and its light came out in rare bright samples, 9% low in some blocks
        // at 256 spp).
        let uniform = 1.0 / power.len().max(1) as f32;
        for &p in &power {
            acc += if total > 0.0 { 0.5 * p / total + 0.5 * uniform } else { uniform };
            cdf.push(acc);
        }
        let prob = |s: Source| {
            sources
                .iter()
                .position(|&x| x == s)
                .map_or(0.0, |i| cdf[i] - if i == 0 { 0.0 } else { cdf[i - 1] })
        };
        let (p_area, p_env) = (prob(Source::Area), prob(Source::Env));
        LightSet { emitters, env, lights, sources, cdf, p_area, p_env, center, radius }
    }

    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }

    /// Pick a light by `u`: the light, its probability, and `u` rescaled to [0, 1) within
    /// its share (a fresh number for choosing inside the group).
    #[inline]
    fn pick(&self, u: f32) -> Option<(Source, f32, f32)> {
        let i = self.cdf.partition_point(|&c| c <= u).min(self.sources.len().checked_sub(1)?);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let p = self.cdf[i] - lo;
        (p > 0.0).then(|| (self.sources[i], p, ((u - lo) / p).clamp(0.0, 1.0 - f32::EPSILON)))
    }

    fn prob(&self, s: Source) -> f32 {
        match s {
            Source::Area => self.p_area,
            Source::Env => self.p_env,
            Source::Delta(i) => {
                let i = self.sources.iter().position(|&x| x == s).unwrap_or(i as usize);
                self.cdf.get(i).map_or(0.0, |c| c - if i == 0 { 0.0 } else { self.cdf[i - 1] })
            }
        }
    }

    /// Whether vertex `v` is a directional light's (a delta direction).
    #[inline]
    pub fn is_directional(&self, v: &Vertex) -> bool {
        matches!(v.kind, Kind::Light(Source::Delta(i))
            if matches!(self.lights.get(i as usize), Some(Light::Directional { .. })))
    }

    /// Whether the light of vertex `v` is a delta (point, spot, directional): no path from
    /// the camera can find it.
    #[inline]
    pub fn is_delta_light(&self, v: &Vertex) -> bool {
        matches!(v.kind, Kind::Light(Source::Delta(_)))
    }

    /// A point on the disc of the bounding sphere facing direction `w` (toward the light),
    /// from which a path along `-w` starts.
    fn disc_origin(&self, w: Vec3A, u: Vec2) -> Vec3A {
        let (a, b) = orthonormal_basis(w);
        let d = concentric_disc(u) * self.radius;
        self.center + (w + a * (d.x / self.radius) + b * (d.y / self.radius)) * self.radius
    }

    /// Start a light path: pick a light (`u_pick`), a point on it (`u_pos`) and a
    /// direction (`u_dir`).
    pub fn sample_emission(&self, u_pick: f32, u_pos: Vec2, u_dir: Vec2, time: f32) -> Option<Emission> {
        let (source, pick, u_in) = self.pick(u_pick)?;
        let disc_pdf = 1.0 / (PI * self.radius * self.radius);
        let none = MediumStack::VACUUM;
        match source {
            Source::Area => {
                let e = self.emitters.sample_emission(u_in, u_pos)?;
                // A two-sided light picks its side with the first number.
                let (n, ux, side_pdf) = if e.two_sided {
                    if u_dir.x < 0.5 {
                        (e.normal, u_dir.x * 2.0, 0.5)
                    } else {
                        (-e.normal, u_dir.x * 2.0 - 1.0, 0.5)
                    }
                } else {
                    (e.normal, u_dir.x, 1.0)
                };
                let local = cosine_hemisphere(Vec2::new(ux.min(1.0 - f32::EPSILON), u_dir.y));
                let (a, b) = orthonormal_basis(n);
                let dir = (a * local.x + b * local.y + n * local.z).normalize();
                let pdf_pos = pick * e.pdf_area;
                let pdf_dir = side_pdf * local.z * FRAC_1_PI;
                if pdf_dir <= 0.0 || pdf_pos <= 0.0 {
                    return None;
                }
                let mut v =
                    Vertex::endpoint(Kind::Light(Source::Area), e.point, n, e.radiance, pdf_pos, none);
                v.two_sided = e.two_sided;
                v.ng_out = n;
                let origin = prism_core::ray::offset_origin(e.point, n);
                let beta = e.radiance * (local.z / (pdf_pos * pdf_dir));
                Some(Emission {
                    vertex: v,
                    ray: Ray::new(origin, dir).with_time(time),
                    beta,
                    pdf_dir,
                    pdf_disc: None,
                })
            }
            Source::Env => {
                let env = self.env?;
                let (w, le, pdf) = env.sample(u_in, u_dir)?;
                let origin = self.disc_origin(w, u_pos);
                let v = Vertex::endpoint(Kind::Light(Source::Env), origin, w, le, pick * pdf, none);
                let beta = le / (pick * pdf * disc_pdf);
                Some(Emission {
                    vertex: v,
                    ray: Ray::new(origin, -w).with_time(time),
                    beta,
                    pdf_dir: pdf,
                    pdf_disc: Some(disc_pdf),
                })
            }
            Source::Delta(i) => match self.lights[i as usize] {
                Light::Point { position, intensity } => {
                    let dir = uniform_sphere(u_dir);
                    let p = Vec3A::from(position);
                    let v = Vertex::endpoint(Kind::Light(source), p, Vec3A::ZERO, intensity, pick, none);
                    let pdf_dir = 0.25 * FRAC_1_PI;
                    Some(Emission {
                        vertex: v,
                        ray: Ray::new(p, dir).with_time(time),
                        beta: intensity / (pick * pdf_dir),
                        pdf_dir,
                        pdf_disc: None,
                    })
                }
                Light::Spot { position, direction, intensity, inner, outer } => {
                    let cos_max = outer.cos();
                    let cos = 1.0 - u_dir.x * (1.0 - cos_max);
                    let sin = (1.0 - cos * cos).max(0.0).sqrt();
                    let phi = 2.0 * PI * u_dir.y;
                    let axis = Vec3A::from(direction).normalize();
                    let (a, b) = orthonormal_basis(axis);
                    let dir = a * (sin * phi.cos()) + b * (sin * phi.sin()) + axis * cos;
                    let pdf_dir = 1.0 / (2.0 * PI * (1.0 - cos_max)).max(1e-12);
                    let le = intensity * Light::spot_falloff(direction, inner, outer, Vec3::from(dir));
                    let p = Vec3A::from(position);
                    let v = Vertex::endpoint(Kind::Light(source), p, Vec3A::ZERO, intensity, pick, none);
                    Some(Emission {
                        vertex: v,
                        ray: Ray::new(p, dir).with_time(time),
                        beta: le / (pick * pdf_dir),
                        pdf_dir,
                        pdf_disc: None,
                    })
                }
                Light::Profiled { position, intensity, ref profile } => {
                    // The picture's texels by their power: the first number picks one.
                    let (dir, value, pdf_dir) = profile.sample(u_pos.x, u_dir)?;
                    let p = Vec3A::from(position);
                    let v = Vertex::endpoint(Kind::Light(source), p, Vec3A::ZERO, intensity, pick, none);
                    Some(Emission {
                        vertex: v,
                        ray: Ray::new(p, Vec3A::from(dir)).with_time(time),
                        beta: intensity * value / (pick * pdf_dir),
                        pdf_dir,
                        pdf_disc: None,
                    })
                }
                Light::Directional { direction, irradiance } => {
                    let w = -Vec3A::from(direction).normalize();
                    let origin = self.disc_origin(w, u_pos);
                    let v =
                        Vertex::endpoint(Kind::Light(source), origin, w, irradiance, pick * disc_pdf, none);
                    Some(Emission {
                        vertex: v,
                        ray: Ray::new(origin, -w).with_time(time),
                        beta: irradiance / (pick * disc_pdf),
                        pdf_dir: 0.0,
                        pdf_disc: Some(disc_pdf),
                    })
                }
            },
        }
    }

    /// The density with which light paths start at the emitting camera-path end `v` (an
    /// area light's point, or an escaped direction on the environment): 0 when it is not
    /// sampled as a light.
    pub fn pdf_origin(&self, v: &Vertex) -> f32 {
        match v.kind {
            Kind::Escaped => self.env.map_or(0.0, |e| self.p_env * e.pdf(v.ng)),
            Kind::Light(Source::Env) => self.env.map_or(0.0, |e| self.p_env * e.pdf(v.ng)),
            Kind::Surface | Kind::Light(Source::Area) => self.p_area * v.emit_pdf,
            Kind::Light(s @ Source::Delta(_)) => {
                let p = self.prob(s);
                if self.is_directional(v) { p / (PI * self.radius * self.radius) } else { p }
            }
            _ => 0.0,
        }
    }

    /// The density per unit area at `next` with which a light path leaving the light
    /// point `v` (a light vertex, or an emitting camera-path end) reaches it.
    pub fn pdf_next(&self, v: &Vertex, next: &Vertex) -> f32 {
        let disc = |next: &Vertex, w: Vec3A| {
            let cos = if next.on_surface() { next.ng.dot(w).abs() } else { 1.0 };
            cos / (PI * self.radius * self.radius)
        };
        match v.kind {
            Kind::Escaped | Kind::Light(Source::Env) => disc(next, v.ng),
            Kind::Light(Source::Delta(i)) => match self.lights[i as usize] {
                Light::Directional { .. } => disc(next, v.ng),
                Light::Point { .. } => to_area(0.25 * FRAC_1_PI, v.p, next, false),
                Light::Spot { direction, outer, .. } => {
                    let w = (next.p - v.p).normalize();
                    let cos_max = outer.cos();
                    if Vec3A::from(direction).normalize().dot(w) < cos_max {
                        return 0.0;
                    }
                    to_area(1.0 / (2.0 * PI * (1.0 - cos_max)).max(1e-12), v.p, next, false)
                }
                Light::Profiled { ref profile, .. } => {
                    let w = (next.p - v.p).normalize();
                    to_area(profile.pdf(w.into()), v.p, next, false)
                }
            },
            Kind::Surface | Kind::Light(Source::Area) => {
                let w = (next.p - v.p).normalize();
                let cos = v.ng.dot(w);
                let cos = if v.two_sided { 0.5 * cos.abs() } else { cos.max(0.0) };
                to_area(cos * FRAC_1_PI, v.p, next, false)
            }
            _ => 0.0,
        }
    }

    /// The share of a light vertex's emission that leaves toward `w` (unit): 1 or 0 for
    /// area lights by their sides, a spot light's falloff, 1 for a point light, a
    /// profiled light's picture toward `w`.
    pub fn emitted_toward(&self, v: &Vertex, w: Vec3A) -> Rgb {
        match v.kind {
            Kind::Light(Source::Area) => {
                if v.two_sided || v.ng.dot(w) > 0.0 {
                    Rgb::ONE
                } else {
                    Rgb::ZERO
                }
            }
            Kind::Light(Source::Delta(i)) => match self.lights[i as usize] {
                Light::Spot { direction, inner, outer, .. } => {
                    Rgb::splat(Light::spot_falloff(direction, inner, outer, Vec3::from(w)))
                }
                Light::Point { .. } => Rgb::ONE,
                Light::Profiled { ref profile, .. } => profile.value(w.into()),
                Light::Directional { .. } => Rgb::ZERO,
            },
            _ => Rgb::ZERO,
        }
    }

    /// Draw a light point for the vertex at `p` to connect to (strategy s = 1): pick a
    /// light by `u_pick` and a point on it by `u`, sampled toward `p` where the light
    /// allows (by solid angle).
    pub fn sample_connection(&self, p: Vec3A, u_pick: f32, u: Vec2) -> Option<Connection> {
        let (source, pick, u_in) = self.pick(u_pick)?;
        let none = MediumStack::VACUUM;
        match source {
            Source::Area => {
                let LightSample { wi, target, radiance, pdf, normal, pdf_area, two_sided } =
                    self.emitters.sample(p, u_in, u)?;
                let mut v = Vertex::endpoint(Kind::Light(Source::Area), target, normal, radiance, 0.0, none);
                v.ng_out = normal;
                v.emit_pdf = pdf_area;
                v.two_sided = two_sided;
                v.pdf_fwd = self.p_area * pdf_area;
                Some(Connection { vertex: v, wi, target: Some(target), weight: radiance / (pick * pdf) })
            }
            Source::Env => {
                let env = self.env?;
                let (wi, le, pdf) = env.sample(u_in, u)?;
                let mut v = Vertex::endpoint(Kind::Light(Source::Env), p + wi, wi, le, 0.0, none);
                v.pdf_fwd = self.pdf_origin(&v);
                Some(Connection { vertex: v, wi, target: None, weight: le / (pick * pdf) })
            }
            Source::Delta(i) => {
                let light = &self.lights[i as usize];
                let (wi, dist, e) = light.incident(p);
                if e.max_element() <= 0.0 {
                    return None;
                }
                let directional = matches!(light, Light::Directional { .. });
                let (at, ng, target) = if directional {
                    (p + wi, wi, None)
                } else {
                    (p + wi * dist, Vec3A::ZERO, Some(p + wi * dist))
                };
                let mut v = Vertex::endpoint(Kind::Light(source), at, ng, e, 0.0, none);
                v.pdf_fwd = self.pdf_origin(&v);
                Some(Connection { vertex: v, wi, target, weight: e / pick })
            }
        }
    }
}
