//! Homogeneous participating media (fog, smoke) in boxes or inside closed surfaces.
//!
//! The Whitted tracer attenuates its rays through the boxes and adds single scattering of the
//! lights by ray marching with shadow feelers. The path tracer samples free flights
//! ([`Media::sample_flight`]): along a ray the media are piecewise constant, so the distance
//! to a collision is drawn exactly (delta tracking with the true coefficient as its own
//! majorant never meets a null collision), and transmittance is the closed form that ratio
//! tracking estimates. Distances follow one colour channel, the path's hero, picked once per
//! path; the path is weighted by its pdf averaged over the three channels' choices
//! (path-space one-sample MIS over wavelengths, as pbrt-v4 does): choosing per collision
//! instead multiplies ratios along long paths, and the variance explodes.

use crate::grid_tracking::{self, Tracked};
use crate::local::Local;
use crate::stats::RayStats;
use glam::Vec3A;
use prism_core::sampling::Sampler;
use prism_core::{Aabb, Ray, Rgb};
use prism_scene::{DensityGrid, Medium};
use std::f32::consts::PI;
use std::sync::Arc;

#[derive(Clone, Debug)]
struct Region {
    bounds: Aabb,
    sigma_s: Rgb,
    sigma_t: Rgb,
    g: f32,
}

/// A medium filling the inside of the closed surfaces of one material: its coefficients,
/// times the densities of `grid` for a heterogeneous one.
#[derive(Clone, Debug)]
struct Interior {
    material: u32,
    sigma_s: Rgb,
    sigma_t: Rgb,
    g: f32,
    grid: Option<Arc<DensityGrid>>,
}

/// What happens to a path along one ray segment in the media (see [`Media::sample_flight`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Flight {
    /// The path reaches the segment's end, through transmittance `tr` (per channel, also
    /// each channel's probability of getting there when it samples the distances).
    Pass { tr: Rgb },
    /// The path collides at distance `t`: transmittance `tr` up to there, where the media's
    /// coefficients are `sigma_t` and `sigma_s` and their phase asymmetry `g`. Channel k
    /// samples this collision with density `sigma_t[k] tr[k]`.
    Scatter { t: f32, tr: Rgb, sigma_t: Rgb, sigma_s: Rgb, g: f32 },
}

/// All media of a scene. Overlapping boxes add their coefficients.
#[derive(Clone, Debug, Default)]
pub struct Media {
    regions: Vec<Region>,
    interiors: Vec<Interior>,
    /// Per material, whether it is an index-matched clear boundary that light crosses
    /// unchanged (see [`Media::with_interfaces`]); empty if no material is.
    interfaces: Vec<bool>,
    /// Ray-marching steps per ray segment for in-scattering.
    pub steps: u32,
}

/// Henyey-Greenstein phase function for the cosine between the light's direction of travel
/// and the scattered direction.
#[inline]
pub fn henyey_greenstein(cos: f32, g: f32) -> f32 {
    let d = 1.0 + g * g - 2.0 * g * cos;
    (1.0 - g * g) / (4.0 * PI * d * d.sqrt())
}

impl Media {
    pub fn new(media: &[Medium], steps: u32) -> Self {
        let regions = media
            .iter()
            .filter(|m| m.inside.is_none())
            .map(|m| Region {
                bounds: Aabb::new(m.min, m.max),
                sigma_s: m.sigma_s,
                sigma_t: m.sigma_a + m.sigma_s,
                g: m.g,
            })
            .collect();
        let interiors = media
            .iter()
            .filter_map(|m| {
                Some(Interior {
                    material: m.inside?,
                    sigma_s: m.sigma_s,
                    sigma_t: m.sigma_a + m.sigma_s,
                    g: m.g,
                    grid: m.density.clone(),
                })
            })
            .collect();
        Media { regions, interiors, interfaces: Vec::new(), steps: steps.max(1) }
    }

    /// Note which of the scene's materials are *interfaces*: clear (`transparency` 1),
    /// index-matched (`ior` 1) and nothing else, so light crosses them unchanged. The path
    /// tracer passes through them without a scattering vertex (and its shadow feelers too),
    /// as pbrt does with its `interface` material: a bare cloud is a closed surface of one.
    pub fn with_interfaces(mut self, materials: &[prism_scene::Material]) -> Self {
        let is = |m: &prism_scene::Material| {
            // (A physically modelled material, a thin pane say, scatters whatever its
            // classic fields, which only approximate it for other renderers.)
            m.bxdf.is_none()
                && m.transparency >= 1.0
                && (m.ior - 1.0).abs() < 1e-4
                && m.mirror.max_element() <= 0.0
                && m.specular.max_element() <= 0.0
                && m.metallic <= 0.0
                && !m.is_emissive()
        };
        let flags: Vec<bool> = materials.iter().map(is).collect();
        self.interfaces = if flags.iter().any(|&f| f) { flags } else { Vec::new() };
        self
    }

    /// Whether any material is an interface.
    pub fn has_interfaces(&self) -> bool {
        !self.interfaces.is_empty()
    }

    /// Whether `material` is an interface (see [`Media::with_interfaces`]).
    #[inline]
    pub fn is_interface(&self, material: u32) -> bool {
        self.interfaces.get(material as usize).copied().unwrap_or(false)
    }

    /// No boxes of media (the only kind the Whitted tracer sees).
    pub fn is_empty(&self) -> bool {
        self.regions.is_empty()
    }

    /// No media at all, boxes or interiors.
    pub fn is_vacuum(&self) -> bool {
        self.regions.is_empty() && self.interiors.is_empty()
    }

    /// The interior medium (an index for [`Media::sample_flight`]) that the closed surfaces
    /// of `material` enclose.
    pub fn interior_of(&self, material: u32) -> Option<u32> {
        self.interiors.iter().position(|m| m.material == material).map(|i| i as u32)
    }

    /// Transmittance along a shadow feeler that starts inside interior medium `interior`
    /// (if any) and is not occluded, so stays inside it, times that of the boxes.
    #[inline]
    pub fn transmittance_in(&self, ray: &Ray, interior: Option<u32>) -> Rgb {
        let boxes = self.transmittance(ray);
        match interior {
            None => boxes,
            Some(i) => {
                let m = &self.interiors[i as usize];
                let length = match &m.grid {
                    None => ray.t_max - ray.t_min,
                    Some(g) => grid_tracking::depth(g, ray, ray.t_min, ray.t_max),
                };
                boxes * optical_depth(m.sigma_t, length).neg_exp()
            }
        }
    }

    /// Sample the first collision of a path along `ray` (unit direction) before distance
    /// `t_end` (infinite when it escapes), inside interior medium `interior` (if any) and the
    /// boxes, by the distances of colour channel `channel`: the optical depth reached is
    /// exponential (`u_dist`), so a collision at t has density sigma_t(t) Tr(t) and passing
    /// has probability Tr(t_end), exactly, in that channel.
    pub fn sample_flight(
        &self,
        ray: &Ray,
        t_end: f32,
        interior: Option<u32>,
        channel: usize,
        u_dist: f32,
    ) -> Flight {
        let c = channel.min(2);
        let target = -(1.0 - u_dist).max(f32::MIN_POSITIVE).ln();
        let inv = ray.dir.recip();
        let interior = interior.map(|i| &self.interiors[i as usize]);
        let grid = interior.and_then(|m| Some((m, m.grid.as_deref()?)));
        let (mut t, mut tau) = (0.0f32, Rgb::ZERO);
        while t < t_end {
            let (next, sigma_t, sigma_s, g) = self.stretch(ray, inv, t, t_end, interior);
            if let Some((m, grid)) = grid {
                // The boxes' coefficients are constant over the stretch; the interior's
                // scale with the grid's density along it.
                let remaining = target - tau[c];
                match grid_tracking::find(grid, ray, t, next, sigma_t[c], m.sigma_t[c], remaining) {
                    Tracked::Collision { t: ts, depth, density } => {
                        let tr = (tau + optical_depth(sigma_t, ts - t) + optical_depth(m.sigma_t, depth))
                            .neg_exp();
                        let (ss_grid, ws) = (m.sigma_s * density, sigma_s.element_sum());
                        let wg = ss_grid.element_sum();
                        let g = if ws + wg > 0.0 { (g * ws + m.g * wg) / (ws + wg) } else { 0.0 };
                        let (sigma_t, sigma_s) = (sigma_t + m.sigma_t * density, sigma_s + ss_grid);
                        return Flight::Scatter { t: ts, tr, sigma_t, sigma_s, g };
                    }
                    Tracked::Passed { depth } => {
                        tau += optical_depth(sigma_t, next - t) + optical_depth(m.sigma_t, depth);
                        t = next;
                        continue;
                    }
                }
            }
            let depth = optical_depth(sigma_t, next - t);
            if sigma_t[c] > 0.0 && tau[c] + depth[c] >= target {
                let ts = (t + (target - tau[c]) / sigma_t[c]).min(next);
                let tr = (tau + optical_depth(sigma_t, ts - t)).neg_exp();
                return Flight::Scatter { t: ts, tr, sigma_t, sigma_s, g };
            }
            tau += depth;
            t = next;
        }
        Flight::Pass { tr: tau.neg_exp() }
    }

    /// The stretch of the ray from `t` on: where it ends (the next distance up to `t_end`
    /// where a box begins or ends) and the summed coefficients over it, from one slab test
    /// per box (and the interior's, unless a grid scales it). Where media of different
    /// asymmetry overlap, `g` is their average weighted by scattering: an approximation of
    /// their mixture, exact when they agree.
    fn stretch(
        &self,
        ray: &Ray,
        inv: Vec3A,
        t: f32,
        t_end: f32,
        interior: Option<&Interior>,
    ) -> (f32, Rgb, Rgb, f32) {
        let (mut sigma_t, mut sigma_s, mut gw, mut w) = (Rgb::ZERO, Rgb::ZERO, 0.0, 0.0);
        let mut add = |st: Rgb, ss: Rgb, g: f32| {
            sigma_t += st;
            sigma_s += ss;
            let s = ss.element_sum();
            gw += g * s;
            w += s;
        };
        if let Some(m) = interior.filter(|m| m.grid.is_none()) {
            add(m.sigma_t, m.sigma_s, m.g);
        }
        let whole = Ray { t_min: 0.0, t_max: f32::INFINITY, ..*ray };
        let mut next = t_end;
        for r in &self.regions {
            let Some((t0, t1)) = r.bounds.intersect(&whole, inv) else { continue };
            if t0 > t {
                next = next.min(t0);
            } else if t1 > t {
                // Inside this box from `t` until its exit (no box boundary comes sooner
                // than `next`, so it covers the whole stretch).
                next = next.min(t1);
                add(r.sigma_t, r.sigma_s, r.g);
            }
        }
        (next, sigma_t, sigma_s, if w > 0.0 { gw / w } else { 0.0 })
    }

    /// Fraction of light surviving along the ray from `t_min` to `t_max`: exp(-sigma_t * d)
    /// for the length d of the ray inside each box.
    #[inline]
    pub fn transmittance(&self, ray: &Ray) -> Rgb {
        if self.regions.is_empty() {
            return Rgb::ONE;
        }
        let mut tau = Rgb::ZERO;
        let inv = ray.dir.recip();
        for r in &self.regions {
            if let Some((t0, t1)) = r.bounds.intersect(ray, inv) {
                tau += r.sigma_t * (t1.min(ray.t_max) - t0).max(0.0);
            }
        }
        (-tau).exp()
    }

    /// Light scattered toward the ray's origin from the lights by the media along the ray
    /// between `t_min` and `t_max` (finite), by stratified ray marching.
    pub fn in_scattering(
        &self,
        ray: &Ray,
        local: &Local,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        let mut total = Rgb::ZERO;
        let inv = ray.dir.recip();
        for r in &self.regions {
            let Some((t0, t1)) = r.bounds.intersect(ray, inv) else { continue };
            let t1 = t1.min(ray.t_max);
            if t1 <= t0 || !t1.is_finite() {
                continue;
            }
            let n = self.steps;
            let dt = (t1 - t0) / n as f32;
            let jitter = sampler.next_f32();
            for k in 0..n {
                let t = t0 + (k as f32 + jitter) * dt;
                let x = ray.at(t);
                let to_eye = Ray { t_max: t, ..*ray };
                let tr_eye = self.transmittance(&to_eye);
                let s = self.light_at(x, -ray.dir, ray.time, r.g, local, sampler, stats);
                total += tr_eye * r.sigma_s * s * dt;
            }
        }
        total
    }

    /// Radiance arriving at medium point `x` from the lights, weighted by the phase function
    /// toward `wo`.
    #[allow(clippy::too_many_arguments)]
    fn light_at(
        &self,
        x: Vec3A,
        wo: Vec3A,
        time: f32,
        g: f32,
        local: &Local,
        sampler: &mut Sampler,
        stats: &mut RayStats,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut add = |wi: Vec3A, dist: f32, e: Rgb, stats: &mut RayStats| {
            if e.max_element() <= 0.0 {
                return;
            }
            stats.shadow += 1;
            let feeler = Ray { origin: x, dir: wi, t_min: 0.0, t_max: dist * (1.0 - 1e-4), time };
            if !local.world.occluded(&feeler) {
                l += e * self.transmittance(&feeler) * henyey_greenstein((-wi).dot(wo), g);
            }
        };
        for light in local.lights {
            let (wi, dist, e) = light.incident(x);
            add(wi, dist, e, stats);
        }
        let (u_pick, u) = (sampler.next_f32(), sampler.next_2d());
        if let Some(ls) = local.emitters.sample(x, u_pick, u) {
            add(ls.wi, (ls.target - x).length(), ls.radiance / ls.pdf, stats);
        }
        l
    }
}

/// `sigma * d` per channel, with a zero coefficient giving zero over an infinite distance.
#[inline]
fn optical_depth(sigma: Rgb, d: f32) -> Rgb {
    let f = |s: f32| if s > 0.0 { s * d } else { 0.0 };
    Rgb::new(f(sigma.x), f(sigma.y), f(sigma.z))
}

trait NegExp {
    fn neg_exp(self) -> Rgb;
}

impl NegExp for Rgb {
    /// exp(-x) per channel.
    #[inline]
    fn neg_exp(self) -> Rgb {
        (-self).exp()
    }
}

/// A direction scattered by the Henyey-Greenstein phase function of asymmetry `g` from a
/// path travelling along `dir`: the cosine between `dir` and the result has the density of
/// [`henyey_greenstein`] (forward scattering for g > 0), and the pdf of the result is
/// `henyey_greenstein(dir . result, g)`.
pub fn sample_henyey_greenstein(dir: Vec3A, g: f32, u: glam::Vec2) -> Vec3A {
    let cos = if g.abs() < 1e-3 {
        1.0 - 2.0 * u.x
    } else {
        let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x);
        ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
    };
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let (a, b) = prism_core::shape::orthonormal_basis(dir);
    (a * (sin * phi.cos()) + b * (sin * phi.sin()) + dir * cos).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_function_integrates_to_one() {
        for g in [-0.7f32, 0.0, 0.3, 0.9] {
            // Integrate over the sphere in cos(theta): 2 pi * int_{-1}^{1} p(c) dc.
            let n = 200_000;
            let s: f64 = (0..n)
                .map(|i| henyey_greenstein(-1.0 + 2.0 * (i as f32 + 0.5) / n as f32, g) as f64)
                .sum::<f64>()
                * 2.0
                / n as f64
                * 2.0
                * std::f64::consts::PI;
            assert!((s - 1.0).abs() < 2e-3, "g = {g}: {s}");
        }
    }

    #[test]
    fn transmittance_is_beer_lambert_over_the_box_overlap() {
        let m = Media::new(
            &[Medium {
                min: glam::Vec3::splat(-1.0),
                max: glam::Vec3::splat(1.0),
                inside: None,
                sigma_a: Rgb::new(0.1, 0.2, 0.3),
                sigma_s: Rgb::splat(0.1),
                g: 0.0,
                density: None,
            }],
            8,
        );
        let r = Ray::new(Vec3A::new(0.0, 0.0, -5.0), Vec3A::Z);
        let t = m.transmittance(&r);
        let want = (-(Rgb::new(0.2, 0.3, 0.4) * 2.0)).exp();
        assert!((t - want).length() < 1e-5);
        // A segment ending inside the box.
        let t = m.transmittance(&r.with_t_max(5.0));
        assert!((t - (-(Rgb::new(0.2, 0.3, 0.4))).exp()).length() < 1e-5);
        // Missing the box.
        assert_eq!(m.transmittance(&Ray::new(Vec3A::new(3.0, 0.0, -5.0), Vec3A::Z)), Rgb::ONE);
    }

    /// Sampled scattering angles have the Henyey-Greenstein density: the mean cosine is g,
    /// and a histogram over cos theta matches the pdf's integral per bin.
    #[test]
    fn henyey_greenstein_sampling_matches_its_pdf() {
        let dir = Vec3A::new(0.3, -0.5, 0.8).normalize();
        for g in [-0.6f32, 0.0, 0.4, 0.85] {
            let n = 200_000;
            let mut s = Sampler::new(11, 0, 0);
            let bins = 20;
            let mut hist = vec![0usize; bins];
            let mut mean = 0.0f64;
            for _ in 0..n {
                let w = sample_henyey_greenstein(dir, g, s.next_2d());
                assert!((w.length() - 1.0).abs() < 1e-4);
                let c = w.dot(dir).clamp(-1.0, 1.0);
                mean += c as f64 / n as f64;
                hist[(((c + 1.0) / 2.0 * bins as f32) as usize).min(bins - 1)] += 1;
            }
            assert!((mean - g as f64).abs() < 0.01, "g {g}: mean cosine {mean}");
            for (b, &count) in hist.iter().enumerate() {
                // 2 pi times the integral of the pdf over the bin's cosines (midpoint rule).
                let steps = 200;
                let (lo, w) = (-1.0 + 2.0 * b as f32 / bins as f32, 2.0 / bins as f32);
                let p: f32 = (0..steps)
                    .map(|k| henyey_greenstein(lo + w * (k as f32 + 0.5) / steps as f32, g))
                    .sum::<f32>()
                    * w
                    / steps as f32
                    * 2.0
                    * PI;
                let want = p as f64 * n as f64;
                assert!(
                    (count as f64 - want).abs() < 5.0 * want.sqrt() + 20.0,
                    "g {g}, bin {b}: {count} vs {want:.0}"
                );
            }
        }
    }

    /// In the hero channel, a path passes a box of medium with probability Tr and collides
    /// at the density sigma_t Tr; the weights the path tracer forms from a flight then
    /// average to Tr per channel (passing) and to 1 - Tr (colliding, for albedo 1).
    #[test]
    fn flights_pass_with_the_transmittance() {
        let sigma = Rgb::new(0.3, 1.0, 2.0);
        let m = Media::new(
            &[Medium {
                min: glam::Vec3::new(-1.0, -1.0, 0.0),
                max: glam::Vec3::new(1.0, 1.0, 1.0),
                inside: None,
                sigma_a: Rgb::ZERO,
                sigma_s: sigma,
                g: 0.0,
                density: None,
            }],
            8,
        );
        let ray = Ray::new(Vec3A::new(0.0, 0.0, -2.0), Vec3A::Z);
        let tr = (-sigma).exp();
        let n = 300_000;
        let mut s = Sampler::new(5, 0, 0);
        let (mut pass, mut collide) = (Rgb::ZERO, Rgb::ZERO);
        for _ in 0..n {
            let hero = ((s.next_f32() * 3.0) as usize).min(2);
            // The estimator of the path tracer: value over the mean of the channels' pdfs.
            match m.sample_flight(&ray, 10.0, None, hero, s.next_f32()) {
                Flight::Pass { tr } => pass += tr / (tr.element_sum() / 3.0),
                Flight::Scatter { t, tr, sigma_t, sigma_s, .. } => {
                    assert!((2.0..=3.0001).contains(&t), "collision outside the box at {t}");
                    let pdf = sigma_t * tr;
                    collide += sigma_s * tr / (pdf.element_sum() / 3.0);
                }
            }
        }
        let (pass, collide) = (pass / n as f32, collide / n as f32);
        assert!((pass - tr).abs().max_element() < 0.01, "{pass} vs {tr}");
        assert!((collide - (Rgb::ONE - tr)).abs().max_element() < 0.01, "{collide} vs {}", Rgb::ONE - tr);
    }
}
