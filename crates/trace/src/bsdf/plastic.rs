//! Mitsuba 3's `plastic` and `roughplastic`: a diffuse base under a dielectric interface,
//! in Mitsuba's closed form rather than by random walks (compare [`super::Layered`]).
//!
//! The surface reflects at its interface (a smooth mirror weighted by the dielectric Fresnel
//! term, or a GGX microfacet reflection with separable Smith masking) and lets the rest into
//! a Lambertian base of reflectance R_d. Light reaching the base bounces between it and the
//! inside of the interface; the geometric series of those bounces gives the diffuse part
//!
//! f_d = R_d / (1 - F_int) T(cos_o) T(cos_i) / (pi eta^2)          (`nonlinear` false)
//! f_d = R_d / (1 - R_d F_int) T(cos_o) T(cos_i) / (pi eta^2)      (`nonlinear` true)
//!
//! where T(mu) is the fraction of light that crosses the interface from outside at cosine mu
//! and F_int the interface's hemispherical reflectance from inside. The smooth surface has
//! T = 1 - F(mu) and Mitsuba's fitted `fresnel_diffuse_reflectance(1 / eta)` for F_int. The
//! rough one has no closed form for either: Mitsuba 3 tabulates T as the directional albedo
//! of the GGX interface's transmission ((1 - F) times the masking of the refracted
//! direction, averaged over visible normals; not 1 - the reflection albedo, which would
//! ignore the light the microsurface masks) at 64 cosines j / 63 and interpolates linearly,
//! and F_int = 2 mean_j (reflection albedo from inside at mu_j) mu_j. [`PlasticTable`] does the same quadrature here, once
//! per (alpha, eta), so `eval` matches Mitsuba pointwise.
//!
//! Tables are interned: a [`Plastic`] lobe is `Copy` and built per hit, so it holds a
//! `&'static` reference to a table shared by every material with the same (alpha, eta)
//! (256 bytes each, kept for the life of the process), never a copy of it.

use super::conductor::{rough_pdf, rough_sample};
use super::microfacet::{Ggx, reflect, refract};
use crate::optics::{FresnelMode, fresnel_dielectric};
use glam::{Vec2, Vec3A};
use prism_core::Rgb;
use prism_core::sampling::{concentric_disc, cosine_hemisphere};
use std::cell::RefCell;
use std::f32::consts::FRAC_1_PI;
use std::sync::Mutex;

/// The number of cosines Mitsuba tabulates T at (`MI_ROUGH_TRANSMITTANCE_RES`).
pub const TABLE_SIZE: usize = 64;

/// A rough interface's transmittance table and internal reflectance.
#[derive(Clone, PartialEq)]
pub struct PlasticTable {
    /// T(mu_j) at mu_j = max(1e-6, j / 63).
    pub t: [f32; TABLE_SIZE],
    /// The interface's hemispherical (cosine-weighted) reflectance from inside.
    pub fdr_int: f32,
}

impl std::fmt::Debug for PlasticTable {
    /// The ends of the table only: BSDFs in assertion messages stay one line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = TABLE_SIZE - 1;
        write!(f, "PlasticTable {{ t[0] {}, t[{n}] {}, fdr_int {} }}", self.t[0], self.t[n], self.fdr_int)
    }
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton's method on P_n, in f64).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                // P_n(x) and P_n'(x) by the three-term recurrence.
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The directional albedo of a GGX dielectric interface of relative index `eta`
/// (transmitted side over incident side) seen from the cosine `mu`, by reflection
/// (`transmit` false: the mean of F(wo.m) G1(wi) over the visible normals m) or by
/// refraction (the mean of (1 - F(wo.m)) G1(wt), wt refracted through m). Both by tensor
/// Gauss-Legendre quadrature of the visible-normal sampling map over its unit square, as
/// Mitsuba integrates it (32 nodes per axis from outside, 128 from inside where total
/// internal reflection makes the integrand jump), through the concentric map of the square
/// onto the disc: 32 x 32 nodes leave a quadrature error of a few 1e-4 near normal
/// incidence, which the sampling probabilities (proportional to 1 - T ~ 0.04) magnify
/// tenfold, so the same nodes through the same map are what reproduces Mitsuba's pdf.
fn interface_albedo(ggx: &Ggx, mu: f32, eta: f32, transmit: bool, nodes: &[(f64, f64)]) -> f64 {
    let wo = Vec3A::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let mut sum = 0.0;
    for &(x, wx) in nodes {
        for &(y, wy) in nodes {
            let u = Vec2::new((0.5 * x + 0.5) as f32, (0.5 * y + 0.5) as f32);
            let m = ggx.visible_normal(wo, concentric_disc(u));
            let f = fresnel_dielectric(wo.dot(m), 1.0 / eta, FresnelMode::Exact);
            let v = if transmit {
                match refract(wo, m, eta) {
                    Some((wt, _)) if wt.z < 0.0 => (1.0 - f) * ggx.g1(wt),
                    _ => 0.0,
                }
            } else {
                let wi = reflect(wo, m);
                if wi.z > 0.0 { f * ggx.g1(wi) } else { 0.0 }
            };
            sum += v as f64 * wx * wy;
        }
    }
    0.25 * sum
}

impl PlasticTable {
    /// The table of a GGX interface of roughness `alpha` and index `eta` (inside / outside).
    pub fn new(alpha: f32, eta: f32) -> Self {
        let ggx = Ggx::new(alpha, alpha, true);
        let outside = gauss_legendre(if eta > 1.0 { 32 } else { 128 });
        let inside = gauss_legendre(if eta < 1.0 { 32 } else { 128 });
        let mu = |j: usize| (j as f32 / (TABLE_SIZE - 1) as f32).max(1e-6);
        let mut t = [0.0; TABLE_SIZE];
        let mut fdr = 0.0;
        for (j, tj) in t.iter_mut().enumerate() {
            *tj = interface_albedo(&ggx, mu(j), eta, true, &outside) as f32;
            fdr += interface_albedo(&ggx, mu(j), 1.0 / eta, false, &inside) * mu(j) as f64;
        }
        PlasticTable { t, fdr_int: (2.0 * fdr / TABLE_SIZE as f64) as f32 }
    }

    /// T(mu), interpolated linearly between the nodes as Mitsuba does.
    #[inline]
    pub fn transmittance(&self, mu: f32) -> f32 {
        let x = mu.clamp(0.0, 1.0) * (TABLE_SIZE - 1) as f32;
        let i = (x as usize).min(TABLE_SIZE - 2);
        let w = x - i as f32;
        (1.0 - w) * self.t[i] + w * self.t[i + 1]
    }

    /// The shared table for (alpha, eta): computed on first use, then looked up (per
    /// thread without locking, so per-hit construction of textured plastics stays cheap).
    pub fn shared(alpha: f32, eta: f32) -> &'static PlasticTable {
        static ALL: Mutex<Vec<(u64, &'static PlasticTable)>> = Mutex::new(Vec::new());
        thread_local! {
            static LOCAL: RefCell<Vec<(u64, &'static PlasticTable)>> = const { RefCell::new(Vec::new()) };
        }
        let key = (u64::from(alpha.to_bits()) << 32) | u64::from(eta.to_bits());
        let find = |v: &[(u64, &'static PlasticTable)]| v.iter().find(|e| e.0 == key).map(|e| e.1);
        if let Some(t) = LOCAL.with_borrow(|l| find(l)) {
            return t;
        }
        let t = {
            let mut all = ALL.lock().unwrap_or_else(|e| e.into_inner());
            match find(&all) {
                Some(t) => t,
                None => {
                    let t: &'static PlasticTable = Box::leak(Box::new(PlasticTable::new(alpha, eta)));
                    all.push((key, t));
                    t
                }
            }
        };
        LOCAL.with_borrow_mut(|l| l.push((key, t)));
        t
    }
}

/// Mitsuba's `fresnel_diffuse_reflectance(eta)`: the hemispherical reflectance of a smooth
/// dielectric boundary of relative index `eta`, by Egan and Hilgeman's fit below 1 and
/// d'Eon and Irving's above (what `plastic` divides by, so using the fit keeps it Mitsuba's).
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let x = 1.0 / eta;
        0.919317 + x * (-3.4793 + x * (6.75335 + x * (-7.80989 + x * (4.98554 - 1.36881 * x))))
    }
}

/// A plastic surface, smooth (`table` is `None`: a delta specular reflection) or rough.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plastic {
    /// Diffuse reflectance of the base (Mitsuba's `diffuse_reflectance`).
    pub kd: Rgb,
    /// Factor on the specular reflection (Mitsuba's `specular_reflectance`).
    pub ks: Rgb,
    /// Interior / exterior index of refraction.
    pub eta: f32,
    /// GGX roughness (unused when smooth).
    pub alpha: f32,
    /// Internal scattering shifts colour: divide by 1 - R_d F_int instead of 1 - F_int.
    pub nonlinear: bool,
    /// The rough interface's table.
    pub table: Option<&'static PlasticTable>,
}

impl Plastic {
    /// A smooth plastic (`alpha` None) or a rough one; the rough table is shared.
    pub fn new(kd: Rgb, ks: Rgb, eta: f32, alpha: Option<f32>, nonlinear: bool) -> Self {
        let table = alpha.map(|a| PlasticTable::shared(a, eta));
        Plastic { kd, ks, eta, alpha: alpha.unwrap_or(0.0), nonlinear, table }
    }

    #[inline]
    fn ggx(&self) -> Ggx {
        Ggx::new(self.alpha, self.alpha, true)
    }

    #[inline]
    fn fresnel(&self, cos: f32) -> f32 {
        fresnel_dielectric(cos, 1.0 / self.eta, FresnelMode::Exact)
    }

    /// Fraction of light crossing the interface from outside at cosine `mu`.
    #[inline]
    fn transmittance(&self, mu: f32) -> f32 {
        match self.table {
            Some(t) => t.transmittance(mu),
            None => 1.0 - self.fresnel(mu),
        }
    }

    /// Mitsuba's `specular_sampling_weight`: the specular factor's mean over the two means.
    #[inline]
    fn specular_weight(&self) -> f32 {
        let (d, s) = (self.kd.element_sum() / 3.0, self.ks.element_sum() / 3.0);
        if d + s > 0.0 { s / (d + s) } else { 0.0 }
    }

    /// The probability of sampling the specular part when viewed from `wo`: the specular
    /// weight times the light the interface reflects (1 - T), against the diffuse weight
    /// times what it lets through.
    #[inline]
    fn prob_specular(&self, wo: Vec3A) -> f32 {
        let t = self.transmittance(wo.z);
        let ws = self.specular_weight();
        let (ps, pd) = ((1.0 - t) * ws, t * (1.0 - ws));
        if ps + pd > 0.0 { ps / (ps + pd) } else { 0.0 }
    }

    /// The diffuse part of f (cosine-free).
    #[inline]
    fn diffuse(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        let fdr = match self.table {
            Some(t) => t.fdr_int,
            None => fresnel_diffuse_reflectance(1.0 / self.eta),
        };
        let denom = if self.nonlinear { Rgb::ONE - self.kd * fdr } else { Rgb::splat(1.0 - fdr) };
        let scale = self.transmittance(wo.z) * self.transmittance(wi.z) * FRAC_1_PI / (self.eta * self.eta);
        self.kd / denom * scale
    }

    /// f(wo, wi) without the cosine: the diffuse part, plus the microfacet reflection when
    /// rough (a smooth surface's specular part is a delta that only `sample` produces).
    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let mut f = self.diffuse(wo, wi);
        if self.table.is_some() {
            let h = (wo + wi).normalize();
            let ggx = self.ggx();
            let spec = self.fresnel(wo.dot(h)) * ggx.d(h) * ggx.g(wo, wi) / (4.0 * wo.z * wi.z);
            f += self.ks * spec;
        }
        f
    }

    /// The solid-angle density of `sample`'s non-delta directions.
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.prob_specular(wo);
        let diffuse = (1.0 - ps) * wi.z * FRAC_1_PI;
        match self.table {
            Some(_) => diffuse + ps * rough_pdf(wo, wi, &self.ggx()),
            None => diffuse,
        }
    }

    /// Pick the specular part (below the probability of [`Plastic::pdf`]) or the diffuse
    /// one by `uc`, then a direction by `u`. Returns the direction, f |cos| / pdf, the pdf,
    /// and whether it is the smooth surface's delta reflection.
    pub fn sample(&self, wo: Vec3A, uc: f32, u: Vec2) -> Option<(Vec3A, Rgb, f32, bool)> {
        if wo.z <= 0.0 {
            return None;
        }
        let ps = self.prob_specular(wo);
        let wi = if uc < ps {
            if self.table.is_none() {
                let wi = Vec3A::new(-wo.x, -wo.y, wo.z);
                return Some((wi, self.ks * (self.fresnel(wo.z) / ps), 0.0, true));
            }
            rough_sample(wo, u, &self.ggx())?
        } else {
            cosine_hemisphere(u)
        };
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some((wi, self.eval(wo, wi) * wi.z / pdf, pdf, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [4, 32, 128] {
            let q = gauss_legendre(n);
            let w: f64 = q.iter().map(|p| p.1).sum();
            let x4: f64 = q.iter().map(|p| p.1 * p.0.powi(4)).sum();
            assert!((w - 2.0).abs() < 1e-12 && (x4 - 0.4).abs() < 1e-12, "{n}: {w} {x4}");
        }
    }

    #[test]
    fn smooth_fit_is_mitsubas() {
        // Mitsuba 3.9.1's fresnel_diffuse_reflectance(1 / 1.5).
        assert!((fresnel_diffuse_reflectance(1.0 / 1.5) - 0.596_811).abs() < 1e-5);
    }

    #[test]
    fn tables_are_shared() {
        let a = PlasticTable::shared(0.2, 1.5);
        let b = std::thread::spawn(|| PlasticTable::shared(0.2, 1.5) as *const _ as usize).join().unwrap();
        assert_eq!(a as *const _ as usize, b);
        assert!(!std::ptr::eq(a, PlasticTable::shared(0.2, 1.4)));
    }
}
