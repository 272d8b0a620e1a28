//! BSDFs behind one interface: evaluate, sample a direction, pdf (sections 4-5 of the notes).
//!
//! Everything works in the local shading frame, where the normal is +z; `wo` (toward the
//! viewer) and `wi` (toward the light) are unit vectors. `eval` returns f(wo, wi) without the
//! cosine; `sample` returns the cosine-weighted throughput `f |cos| / pdf` ready to multiply.
//! A material is a mixture of lobes whose weights never sum past one, so it conserves
//! energy: the notes' Figure 3 (diffuse + glossy + mirror) is a [`Bsdf`] of three lobes.

use glam::{Vec2, Vec3A};
use prism_core::color::luminance;
use prism_core::sampling::cosine_hemisphere;
use prism_core::{Rgb, shape::orthonormal_basis};
use std::f32::consts::{FRAC_1_PI, PI};

/// One scattering lobe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lobe {
    /// Lambertian: f = albedo / pi.
    Diffuse { albedo: Rgb },
    /// Energy-conserving Phong about the mirror direction: f = ks (n + 2) / (2 pi) cos^n(alpha).
    Phong { ks: Rgb, n: f32 },
    /// Normalised Blinn-Phong about the normal: f = ks (n + 8) / (8 pi) (N.H)^n.
    BlinnPhong { ks: Rgb, n: f32 },
    /// GGX microfacet conductor with Schlick Fresnel from the normal-incidence colour `f0`,
    /// roughness `alpha`; sampled by visible normals (Heitz 2018).
    Ggx { f0: Rgb, alpha: f32 },
    /// A perfect mirror of colour `r`.
    Mirror { r: Rgb },
    /// A smooth dielectric boundary (glass): Fresnel-weighted reflection and refraction,
    /// `eta` = inside / outside index.
    Dielectric { eta: f32, tint: Rgb },
    /// A rough dielectric boundary (frosted glass): GGX microfacet reflection and refraction
    /// (Walter et al. 2007) with the exact Fresnel equations, Smith masking G1(wo) G1(wi),
    /// sampled by visible normals (Heitz 2018). `eta` = inside / outside index as for
    /// `Dielectric`; `wo` may be on either side. Transmission carries the same radiance
    /// scaling as the smooth lobe, (n_o / n_i)^2 with n_o the index on `wo`'s side and n_i on
    /// `wi`'s, so `alpha -> 0` gives `Dielectric` back.
    RoughDielectric { eta: f32, alpha: f32, tint: Rgb },
}

/// A direction sampled from a BSDF.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3A,
    /// f |cos theta_i| / pdf.
    pub weight: Rgb,
    /// Solid-angle pdf (meaningless for delta lobes).
    pub pdf: f32,
    pub delta: bool,
}

const MAX_LOBES: usize = 4;

/// A mixture of up to four lobes with selection probabilities.
#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    lobes: [Lobe; MAX_LOBES],
    /// Probability of sampling each lobe (sums to 1 over `len`).
    prob: [f32; MAX_LOBES],
    len: usize,
}

impl Bsdf {
    pub fn new(lobes: &[Lobe]) -> Self {
        let mut b =
            Bsdf { lobes: [Lobe::Diffuse { albedo: Rgb::ZERO }; MAX_LOBES], prob: [0.0; MAX_LOBES], len: 0 };
        let mut total = 0.0;
        for &l in lobes.iter().take(MAX_LOBES) {
            let w = l.sampling_weight();
            if w > 0.0 {
                b.lobes[b.len] = l;
                b.prob[b.len] = w;
                b.len += 1;
                total += w;
            }
        }
        for p in &mut b.prob[..b.len] {
            *p /= total;
        }
        b
    }

    pub fn is_black(&self) -> bool {
        self.len == 0
    }

    /// Whether every lobe is a delta (no point in light sampling).
    pub fn is_delta(&self) -> bool {
        self.lobes[..self.len].iter().all(|l| l.is_delta())
    }

    /// Whether some non-delta lobe scatters through the surface (a rough dielectric), so that
    /// light sampling must look at both sides: `eval` and `pdf` are non-zero for `wi` on
    /// the other side of `wo`.
    pub fn transmits_non_delta(&self) -> bool {
        self.lobes[..self.len].iter().any(|l| matches!(l, Lobe::RoughDielectric { .. }))
    }

    pub fn lobes(&self) -> &[Lobe] {
        &self.lobes[..self.len]
    }

    /// The albedo when the BSDF is a single Lambertian lobe, the common case that `eval`,
    /// `pdf` and `sample` take a short way for (with the same arithmetic as the general one).
    #[inline(always)]
    fn lambertian(&self) -> Option<Rgb> {
        match (self.len, &self.lobes[0]) {
            (1, Lobe::Diffuse { albedo }) => Some(*albedo),
            _ => None,
        }
    }

    /// f(wo, wi), summed over the non-delta lobes.
    #[inline]
    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        if let Some(albedo) = self.lambertian() {
            return if same_side(wo, wi) { albedo * FRAC_1_PI } else { Rgb::ZERO };
        }
        self.lobes[..self.len].iter().map(|l| l.eval(wo, wi)).sum()
    }

    /// The pdf of `sample` producing `wi` (non-delta lobes).
    #[inline]
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if self.lambertian().is_some() {
            return if same_side(wo, wi) { self.prob[0] * (wi.z * FRAC_1_PI) } else { 0.0 };
        }
        self.lobes[..self.len].iter().zip(&self.prob).map(|(l, p)| p * l.pdf(wo, wi)).sum()
    }

    /// Pick a lobe by `u_lobe`, then a direction from it by `u`. The weight accounts for the
    /// whole mixture (one-sample MIS over lobes), so it is unbiased for `eval`.
    pub fn sample(&self, wo: Vec3A, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if self.len == 0 {
            return None;
        }
        if let Some(albedo) = self.lambertian() {
            // The general path below for one diffuse lobe (chosen whatever `u_lobe`).
            if wo.z <= 0.0 {
                return None;
            }
            let wi = cosine_hemisphere(u);
            if wi.z <= 0.0 || wi.z.is_nan() {
                return None;
            }
            let pdf = self.prob[0] * (wi.z * FRAC_1_PI);
            if pdf.is_nan() || pdf <= 0.0 || !pdf.is_finite() {
                return None;
            }
            let f = albedo * FRAC_1_PI;
            return Some(BsdfSample { wi, weight: f * wi.z.abs() / pdf, pdf, delta: false });
        }
        let mut acc = 0.0;
        let mut k = self.len - 1;
        // Where lobe k's share of [0, 1) starts, so that `u_lobe` rescaled to it is a fresh
        // uniform number (the rough dielectric's choice between reflection and refraction).
        let mut start = 1.0 - self.prob[k];
        for i in 0..self.len {
            let before = acc;
            acc += self.prob[i];
            if u_lobe < acc {
                k = i;
                start = before;
                break;
            }
        }
        let lobe = self.lobes[k];
        if lobe.is_delta() {
            let (wi, f_cos_over_pdf) = lobe.sample_delta(wo, u.x)?;
            return Some(BsdfSample { wi, weight: f_cos_over_pdf / self.prob[k], pdf: 0.0, delta: true });
        }
        let u_choice = ((u_lobe - start) / self.prob[k]).clamp(0.0, 1.0 - f32::EPSILON);
        let wi = lobe.sample_dir(wo, u, u_choice)?;
        let pdf = self.pdf(wo, wi);
        if pdf.is_nan() || pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        let f = self.eval(wo, wi);
        Some(BsdfSample { wi, weight: f * wi.z.abs() / pdf, pdf, delta: false })
    }
}

#[inline]
fn same_side(wo: Vec3A, wi: Vec3A) -> bool {
    wo.z > 0.0 && wi.z > 0.0
}

#[inline]
fn reflect_z(w: Vec3A) -> Vec3A {
    Vec3A::new(-w.x, -w.y, w.z)
}

/// Schlick's Fresnel for a conductor of normal-incidence colour `f0`.
#[inline]
fn schlick(f0: Rgb, cos: f32) -> Rgb {
    f0 + (Rgb::ONE - f0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

/// The GGX normal distribution D(h).
#[inline]
pub fn ggx_d(h: Vec3A, alpha: f32) -> f32 {
    // cos^2 (a^2 - 1) + 1 written as a^2 cos^2 + sin^2 (h is a unit vector), which keeps its
    // precision near the normal when alpha is small.
    let a2 = alpha * alpha;
    let d = a2 * (h.z * h.z) + (h.x * h.x + h.y * h.y);
    a2 / (PI * d * d)
}

/// Smith's masking for GGX, G1(v).
#[inline]
pub fn ggx_g1(v: Vec3A, alpha: f32) -> f32 {
    let c2 = v.z * v.z;
    if c2 <= 0.0 {
        return 0.0;
    }
    let t2 = (1.0 - c2).max(0.0) / c2;
    2.0 / (1.0 + (1.0 + alpha * alpha * t2).sqrt())
}

/// Sample a visible normal of GGX seen from `v` (upper hemisphere), Heitz 2018.
fn ggx_sample_vndf(v: Vec3A, alpha: f32, u: Vec2) -> Vec3A {
    let vh = Vec3A::new(alpha * v.x, alpha * v.y, v.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len2 > 0.0 { Vec3A::new(-vh.y, vh.x, 0.0) / len2.sqrt() } else { Vec3A::X };
    let t2 = vh.cross(t1);
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    let p1 = r * phi.cos();
    let mut p2 = r * phi.sin();
    let s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    Vec3A::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize()
}

/// The generalized half vector of a rough dielectric (Walter et al. 2007), with `etap`
/// = n_i / n_o (the index on `wi`'s side over the one on `wo`'s; 1 for reflection):
/// wm = normalize(etap wi + wo), turned to +z. `None` for grazing directions, a degenerate
/// half vector, or a microfacet that either direction sees from behind.
#[inline]
fn rough_dielectric_half(wo: Vec3A, wi: Vec3A, eta: f32) -> Option<(Vec3A, f32, bool)> {
    if wo.z == 0.0 || wi.z == 0.0 {
        return None;
    }
    let reflect = wo.z * wi.z > 0.0;
    let etap = if reflect {
        1.0
    } else if wo.z > 0.0 {
        eta
    } else {
        1.0 / eta
    };
    let wm = wi * etap + wo;
    let l2 = wm.length_squared();
    if l2.is_nan() || l2 <= 1e-12 {
        return None;
    }
    let wm = wm * (l2.sqrt().recip() * if wm.z < 0.0 { -1.0 } else { 1.0 });
    if wm.dot(wi) * wi.z <= 0.0 || wm.dot(wo) * wo.z <= 0.0 {
        return None;
    }
    Some((wm, etap, reflect))
}

/// Fresnel reflectance at the microfacet `wm` for light leaving along `wo`: n_o / n_t is
/// 1 / eta from outside (wo.z > 0), eta from inside.
#[inline]
fn rough_dielectric_fresnel(wo: Vec3A, wm: Vec3A, eta: f32) -> f32 {
    let eta_rel = if wo.z > 0.0 { 1.0 / eta } else { eta };
    crate::optics::fresnel_dielectric(wo.dot(wm).abs(), eta_rel, crate::optics::FresnelMode::Exact)
}

/// f(wo, wi) of the rough dielectric without its tint: Walter's BRDF D G F / (4 |cos_o cos_i|)
/// on the same side, and across the boundary his BTDF
/// (1 - F) D G |wi.wm wo.wm| / (|cos_i cos_o| (wi.wm + wo.wm / etap)^2) / etap^2,
/// whose last factor is the (n_o / n_i)^2 radiance scaling of `Dielectric`.
#[inline]
fn rough_dielectric_f(wo: Vec3A, wi: Vec3A, eta: f32, alpha: f32) -> f32 {
    let Some((wm, etap, reflect)) = rough_dielectric_half(wo, wi, eta) else { return 0.0 };
    let f = rough_dielectric_fresnel(wo, wm, eta);
    let dg = ggx_d(wm, alpha) * ggx_g1(wo, alpha) * ggx_g1(wi, alpha);
    if reflect {
        f * dg / (4.0 * (wo.z * wi.z).abs())
    } else {
        let (ci, co) = (wi.dot(wm), wo.dot(wm));
        let denom = ci + co / etap;
        (1.0 - f) * dg * (ci * co / (wi.z * wo.z * denom * denom)).abs() / (etap * etap)
    }
}

/// The pdf of the rough dielectric's sampling: a visible normal of `wo` (seen from its side),
/// then reflection with probability F or refraction with 1 - F; the Jacobians are
/// 1 / (4 |wo.wm|) for reflection and |wi.wm| / (wi.wm + wo.wm / etap)^2 for refraction.
#[inline]
fn rough_dielectric_pdf(wo: Vec3A, wi: Vec3A, eta: f32, alpha: f32) -> f32 {
    let Some((wm, etap, reflect)) = rough_dielectric_half(wo, wi, eta) else { return 0.0 };
    let f = rough_dielectric_fresnel(wo, wm, eta);
    let co = wo.dot(wm);
    let visible = ggx_g1(wo, alpha) * co.abs() * ggx_d(wm, alpha) / wo.z.abs();
    if reflect {
        f * visible / (4.0 * co.abs())
    } else {
        let ci = wi.dot(wm);
        let denom = ci + co / etap;
        (1.0 - f) * visible * ci.abs() / (denom * denom)
    }
}

/// A direction from the rough dielectric's sampling routine; `uc` picks reflection (below F)
/// or refraction.
#[inline]
fn rough_dielectric_sample(wo: Vec3A, eta: f32, alpha: f32, u: Vec2, uc: f32) -> Option<Vec3A> {
    if wo.z == 0.0 || wo.z.is_nan() {
        return None;
    }
    let up = wo.z > 0.0;
    // Visible normals as seen from wo's side (the distribution is symmetric about the plane).
    let wm = ggx_sample_vndf(if up { wo } else { -wo }, alpha, u);
    let n = if up { wm } else { -wm }; // the microfacet normal on wo's side
    let eta_rel = if up { 1.0 / eta } else { eta };
    let f = crate::optics::fresnel_dielectric(wo.dot(n), eta_rel, crate::optics::FresnelMode::Exact);
    if uc < f {
        let wi = 2.0 * wo.dot(wm) * wm - wo;
        (wi.z * wo.z > 0.0).then_some(wi)
    } else {
        let wi = crate::optics::refract(-wo, n, eta_rel)?;
        (wi.z * wo.z < 0.0).then_some(wi)
    }
}

impl Lobe {
    pub fn is_delta(&self) -> bool {
        matches!(self, Lobe::Mirror { .. } | Lobe::Dielectric { .. })
    }

    /// How often this lobe is chosen when sampling: its reflectance, roughly.
    fn sampling_weight(&self) -> f32 {
        match *self {
            Lobe::Diffuse { albedo } => luminance(albedo),
            Lobe::Phong { ks, .. } | Lobe::BlinnPhong { ks, .. } => luminance(ks),
            Lobe::Ggx { f0, .. } => luminance(f0).max(0.04),
            Lobe::Mirror { r } => luminance(r),
            Lobe::Dielectric { tint, .. } | Lobe::RoughDielectric { tint, .. } => luminance(tint).max(1e-3),
        }
    }

    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        if let Lobe::RoughDielectric { eta, alpha, tint } = *self {
            return tint * rough_dielectric_f(wo, wi, eta, alpha);
        }
        if !same_side(wo, wi) {
            return Rgb::ZERO;
        }
        match *self {
            Lobe::Diffuse { albedo } => albedo * FRAC_1_PI,
            Lobe::Phong { ks, n } => {
                let c = reflect_z(wo).dot(wi).max(0.0);
                ks * ((n + 2.0) / (2.0 * PI) * c.powf(n))
            }
            Lobe::BlinnPhong { ks, n } => {
                let h = (wo + wi).normalize();
                ks * ((n + 8.0) / (8.0 * PI) * h.z.max(0.0).powf(n))
            }
            Lobe::Ggx { f0, alpha } => {
                let h = (wo + wi).normalize();
                let d = ggx_d(h, alpha);
                let g = ggx_g1(wo, alpha) * ggx_g1(wi, alpha);
                schlick(f0, wo.dot(h)) * (d * g / (4.0 * wo.z * wi.z))
            }
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } | Lobe::RoughDielectric { .. } => Rgb::ZERO,
        }
    }

    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if let Lobe::RoughDielectric { eta, alpha, .. } = *self {
            return rough_dielectric_pdf(wo, wi, eta, alpha);
        }
        if !same_side(wo, wi) {
            return 0.0;
        }
        match *self {
            Lobe::Diffuse { .. } => wi.z * FRAC_1_PI,
            Lobe::Phong { n, .. } => {
                let c = reflect_z(wo).dot(wi).max(0.0);
                (n + 1.0) / (2.0 * PI) * c.powf(n)
            }
            Lobe::BlinnPhong { n, .. } => {
                let h = (wo + wi).normalize();
                (n + 1.0) / (2.0 * PI) * h.z.max(0.0).powf(n) / (4.0 * wo.dot(h).abs())
            }
            Lobe::Ggx { alpha, .. } => {
                let h = (wo + wi).normalize();
                let dv = ggx_g1(wo, alpha) * wo.dot(h).max(0.0) * ggx_d(h, alpha) / wo.z;
                dv / (4.0 * wo.dot(h).abs())
            }
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } | Lobe::RoughDielectric { .. } => 0.0,
        }
    }

    /// A direction from this lobe's own distribution (non-delta lobes). `uc` is a third
    /// uniform number for lobes that choose between reflection and refraction.
    fn sample_dir(&self, wo: Vec3A, u: Vec2, uc: f32) -> Option<Vec3A> {
        if let Lobe::RoughDielectric { eta, alpha, .. } = *self {
            return rough_dielectric_sample(wo, eta, alpha, u, uc);
        }
        if wo.z <= 0.0 {
            return None;
        }
        let wi = match *self {
            Lobe::Diffuse { .. } => cosine_hemisphere(u),
            Lobe::Phong { n, .. } => {
                // cos^n about the mirror direction.
                let c = u.x.powf(1.0 / (n + 1.0));
                let s = (1.0 - c * c).max(0.0).sqrt();
                let phi = 2.0 * PI * u.y;
                let r = reflect_z(wo);
                let (a, b) = orthonormal_basis(r);
                a * (s * phi.cos()) + b * (s * phi.sin()) + r * c
            }
            Lobe::BlinnPhong { n, .. } => {
                let c = u.x.powf(1.0 / (n + 1.0));
                let s = (1.0 - c * c).max(0.0).sqrt();
                let phi = 2.0 * PI * u.y;
                let h = Vec3A::new(s * phi.cos(), s * phi.sin(), c);
                2.0 * wo.dot(h) * h - wo
            }
            Lobe::Ggx { alpha, .. } => {
                let h = ggx_sample_vndf(wo, alpha, u);
                2.0 * wo.dot(h) * h - wo
            }
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } | Lobe::RoughDielectric { .. } => return None,
        };
        (wi.z > 0.0).then_some(wi)
    }

    /// A delta lobe's direction and f |cos| / pdf. `u` picks reflection or refraction.
    fn sample_delta(&self, wo: Vec3A, u: f32) -> Option<(Vec3A, Rgb)> {
        match *self {
            Lobe::Mirror { r } => (wo.z > 0.0).then(|| (reflect_z(wo), r)),
            Lobe::Dielectric { eta, tint } => {
                // Entering when wo is above the surface.
                let (eta_rel, cos_o) = if wo.z > 0.0 { (1.0 / eta, wo.z) } else { (eta, -wo.z) };
                let f = crate::optics::fresnel_dielectric(cos_o, eta_rel, crate::optics::FresnelMode::Exact);
                if u < f {
                    Some((reflect_z(wo), tint))
                } else {
                    let n = if wo.z > 0.0 { Vec3A::Z } else { Vec3A::NEG_Z };
                    let t = crate::optics::refract(-wo, n, eta_rel)?;
                    // Radiance is scaled by eta^2 across the boundary (non-symmetric transport).
                    Some((t, tint * (eta_rel * eta_rel)))
                }
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::{Sampler, uniform_sphere};

    fn lobes() -> Vec<Lobe> {
        vec![
            Lobe::Diffuse { albedo: Rgb::new(0.8, 0.5, 0.2) },
            Lobe::Phong { ks: Rgb::splat(0.9), n: 20.0 },
            Lobe::BlinnPhong { ks: Rgb::splat(0.9), n: 50.0 },
            Lobe::Ggx { f0: Rgb::new(0.95, 0.64, 0.54), alpha: 0.3 },
            Lobe::Ggx { f0: Rgb::splat(1.0), alpha: 0.05 },
        ]
    }

    fn dir(s: &mut Sampler) -> Vec3A {
        let mut w = uniform_sphere(s.next_2d());
        w.z = w.z.abs().max(1e-3);
        w.normalize()
    }

    #[test]
    fn reciprocity() {
        let mut s = Sampler::new(1, 0, 0);
        for l in lobes() {
            for _ in 0..1000 {
                let (a, b) = (dir(&mut s), dir(&mut s));
                let (f, g) = (l.eval(a, b), l.eval(b, a));
                assert!((f - g).abs().max_element() <= 1e-3 * f.max_element().max(1.0), "{l:?}: {f} vs {g}");
            }
        }
    }

    /// Directional albedo (the integral of f cos over the hemisphere) is at most 1, and the
    /// pdf integrates to at most 1 (exactly 1 when no sample falls below the horizon).
    #[test]
    fn energy_conservation_and_pdf_normalisation() {
        let n = 400_000;
        for l in lobes() {
            for theta in [0.1f32, 0.7, 1.2, 1.5] {
                let wo = Vec3A::new(theta.sin(), 0.0, theta.cos());
                let mut s = Sampler::new(2, 0, 0);
                let (mut albedo, mut pdf_sum) = (Rgb::ZERO, 0.0f64);
                for _ in 0..n {
                    // Uniform hemisphere sampling, pdf 1 / (2 pi).
                    let wi = dir(&mut s);
                    albedo += l.eval(wo, wi) * wi.z * (2.0 * PI) / n as f32;
                    pdf_sum += (l.pdf(wo, wi) * 2.0 * PI) as f64 / n as f64;
                }
                assert!(albedo.max_element() <= 1.02, "{l:?} at {theta}: albedo {albedo}");
                assert!(pdf_sum <= 1.03, "{l:?} at {theta}: pdf integrates to {pdf_sum}");
                // Exactly 1 where no sampled direction falls below the horizon (GGX's heavy
                // tail sends some there even at normal incidence).
                if matches!(l, Lobe::Diffuse { .. }) || (theta < 0.2 && !matches!(l, Lobe::Ggx { .. })) {
                    assert!((pdf_sum - 1.0).abs() < 0.03, "{l:?} at {theta}: pdf integrates to {pdf_sum}");
                }
            }
        }
    }

    /// Chi-square statistic of `bsdf`'s samples from `wo` against its pdf over a grid of
    /// `nt` x `np` (cos theta, phi) cells, cos theta from `cos_min` (0: the upper hemisphere,
    /// -1: the whole sphere) to 1, expected counts from the pdf at `sub` x `sub` midpoints per
    /// cell; cells expecting fewer than 5 are pooled. Returns (chi2, cells, limit): the limit
    /// is the mean (the degrees of freedom) plus 5 sd, sqrt(2 dof), plus a little for the
    /// midpoint integration.
    fn chi_square(
        bsdf: &Bsdf,
        wo: Vec3A,
        cos_min: f32,
        (nt, np, n, sub): (usize, usize, usize, usize),
        seed: u64,
    ) -> (f64, usize, f64) {
        let span = 1.0 - cos_min;
        let mut hist = vec![0f64; nt * np];
        let mut s = Sampler::new(seed, 0, 0);
        for _ in 0..n {
            if let Some(x) = bsdf.sample(wo, s.next_f32(), s.next_2d()) {
                if x.wi.z < cos_min {
                    continue;
                }
                let ct = ((x.wi.z - cos_min) / span).clamp(0.0, 0.999_999);
                let phi = x.wi.y.atan2(x.wi.x).rem_euclid(2.0 * PI);
                hist[(ct * nt as f32) as usize * np + ((phi / (2.0 * PI)) * np as f32) as usize % np] += 1.0;
            }
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        let mut pooled = (0.0, 0.0);
        for it in 0..nt {
            for ip in 0..np {
                let mut e = 0.0f64;
                for a in 0..sub {
                    for b in 0..sub {
                        let ct = cos_min + span * (it as f32 + (a as f32 + 0.5) / sub as f32) / nt as f32;
                        let phi = (ip as f32 + (b as f32 + 0.5) / sub as f32) / np as f32 * 2.0 * PI;
                        let st = (1.0 - ct * ct).max(0.0).sqrt();
                        let wi = Vec3A::new(st * phi.cos(), st * phi.sin(), ct);
                        e += bsdf.pdf(wo, wi) as f64;
                    }
                }
                // Cell solid angle = d(cos) d(phi) = (span / nt)(2 pi / np).
                let e = e / (sub * sub) as f64
                    * (span as f64 / nt as f64)
                    * (2.0 * std::f64::consts::PI / np as f64)
                    * n as f64;
                let o = hist[it * np + ip];
                if e < 5.0 {
                    pooled.0 += e;
                    pooled.1 += o;
                } else {
                    chi2 += (o - e) * (o - e) / e;
                    dof += 1;
                }
            }
        }
        if pooled.0 > 0.0 {
            chi2 += (pooled.1 - pooled.0) * (pooled.1 - pooled.0) / pooled.0.max(1.0);
            dof += 1;
        }
        let limit = dof as f64 + 5.0 * (2.0 * dof as f64).sqrt() + 0.002 * n as f64 / 10.0;
        (chi2, dof, limit)
    }

    /// The sampling routine's histogram matches its pdf: a chi-square test over a grid of
    /// (cos theta, phi) cells, as pbrt and Mitsuba do.
    #[test]
    fn sampling_matches_pdf_chi_square() {
        for l in lobes() {
            let wo = Vec3A::new(0.5, 0.2, 0.84).normalize();
            let (chi2, dof, limit) = chi_square(&Bsdf::new(&[l]), wo, 0.0, (16, 32, 400_000, 4), 3);
            assert!(chi2 < limit, "{l:?}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})");
        }
    }

    // ---- the rough dielectric -------------------------------------------------------------

    fn rough_dielectrics() -> Vec<Lobe> {
        vec![
            Lobe::RoughDielectric { eta: 1.5, alpha: 0.3, tint: Rgb::ONE },
            Lobe::RoughDielectric { eta: 1.5, alpha: 0.1, tint: Rgb::ONE },
            Lobe::RoughDielectric { eta: 1.33, alpha: 0.6, tint: Rgb::new(1.0, 0.9, 0.8) },
            // Less dense inside (an air bubble in glass).
            Lobe::RoughDielectric { eta: 1.0 / 1.5, alpha: 0.3, tint: Rgb::ONE },
        ]
    }

    /// Index of refraction on the side of `w` for a lobe of inside / outside index `eta`.
    fn index(w: Vec3A, eta: f32) -> f32 {
        if w.z > 0.0 { 1.0 } else { eta }
    }

    /// Directions from `wo` at polar angle `theta`, above and below the surface.
    fn both_sides(theta: f32) -> [Vec3A; 2] {
        let w = Vec3A::new(theta.sin(), 0.0, theta.cos());
        [w, Vec3A::new(-w.x, 0.3 * w.x, -w.z).normalize()]
    }

    /// Stratified (jittered) integration of `g(wi)` over the whole sphere: `nt` x `np` cells
    /// in (theta, phi), one random direction in each, weighted by its solid angle. Cells in
    /// theta (not cos theta) stay small at the poles, where narrow lobes sit at normal incidence.
    fn integrate_sphere(mut g: impl FnMut(Vec3A) -> f64, seed: u64) -> f64 {
        let (nt, np) = (1024usize, 512usize);
        let mut s = Sampler::new(seed, 0, 0);
        let mut sum = 0.0;
        for it in 0..nt {
            for ip in 0..np {
                let u = s.next_2d();
                let theta = PI * (it as f32 + u.x) / nt as f32;
                let phi = 2.0 * PI * (ip as f32 + u.y) / np as f32;
                let (st, ct) = theta.sin_cos();
                sum += g(Vec3A::new(st * phi.cos(), st * phi.sin(), ct)) * st as f64;
            }
        }
        sum * (PI as f64 / nt as f64) * (2.0 * std::f64::consts::PI / np as f64)
    }

    /// Generalized reciprocity of a radiance BSDF with refraction (Veach 1997, eq. 5.14):
    /// f(wo, wi) / n_o^2 = f(wi, wo) / n_i^2, n_o and n_i the indices on the sides of wo and
    /// wi (so plain reciprocity for reflection). The code's transmission carries the radiance
    /// scaling (n_o / n_i)^2, as `Dielectric`'s weight does. The pdf is finite and >= 0.
    #[test]
    fn rough_dielectric_generalized_reciprocity() {
        let mut s = Sampler::new(11, 0, 0);
        for l in rough_dielectrics() {
            let Lobe::RoughDielectric { eta, .. } = l else { unreachable!() };
            let bsdf = Bsdf::new(&[l]);
            let (mut transmitted, mut reflected) = (0, 0);
            for i in 0..4000 {
                let a = uniform_sphere(s.next_2d());
                // Half the pairs at random, half from sampling (where f is large).
                let b = if i % 2 == 0 {
                    uniform_sphere(s.next_2d())
                } else {
                    match bsdf.sample(a, s.next_f32(), s.next_2d()) {
                        Some(x) => x.wi,
                        None => continue,
                    }
                };
                let (f, g) = (l.eval(a, b), l.eval(b, a));
                let (na, nb) = (index(a, eta), index(b, eta));
                let (lhs, rhs) = (f / (na * na), g / (nb * nb));
                assert!(
                    (lhs - rhs).abs().max_element() <= 2e-3 * lhs.max_element().max(rhs.max_element()) + 1e-6,
                    "{l:?} {a} {b}: f(wo, wi) / n_o^2 = {lhs} vs f(wi, wo) / n_i^2 = {rhs}"
                );
                let p = l.pdf(a, b);
                assert!(p.is_finite() && p >= 0.0, "{l:?}: pdf {p}");
                if f.max_element() > 0.0 {
                    if a.z * b.z < 0.0 { transmitted += 1 } else { reflected += 1 }
                }
            }
            assert!(transmitted > 500 && reflected > 200, "{l:?}: {transmitted} / {reflected} pairs tested");
        }
    }

    /// Energy: for light arriving along wo, the power scattered into the whole sphere,
    /// R + T = the integral of f(wo, wi) (n_i / n_o)^2 |cos wi| (f with its radiance scaling
    /// undone: by the reciprocity above, the integral of f(wi, wo) |cos wi| over outgoing
    /// directions), is at most 1 from both sides. Single-scattering microfacets lose some
    /// (light sent to the wrong side, masking G1(wi)), little from the less dense side at
    /// moderate angles, more from the denser side (microfacet total internal reflection), so
    /// the exact balance checked is R + T = E[G1(wi)] over sampled directions (the sample
    /// weight times (n_i / n_o)^2 is G1(wi) for visible-normal sampling). The pdf integrates
    /// to the share of samples that return a direction.
    #[test]
    fn rough_dielectric_energy_and_pdf_over_the_sphere() {
        for l in rough_dielectrics() {
            let Lobe::RoughDielectric { eta, alpha, tint } = l else { unreachable!() };
            for theta in [0.1f32, 0.7, 1.2, 1.5] {
                for wo in both_sides(theta) {
                    let undo = |wi: Vec3A| {
                        let (no, ni) = (index(wo, eta), index(wi, eta));
                        (ni * ni) / (no * no)
                    };
                    let albedo =
                        integrate_sphere(|wi| (l.eval(wo, wi).x / tint.x * undo(wi) * wi.z.abs()) as f64, 5);
                    let pdf = integrate_sphere(|wi| l.pdf(wo, wi) as f64, 6);
                    let mut s = Sampler::new(7, 0, 0);
                    let n = 200_000;
                    let (mut valid, mut g1) = (0.0f64, 0.0f64);
                    for _ in 0..n {
                        if let Some(wi) = l.sample_dir(wo, s.next_2d(), s.next_f32()) {
                            valid += 1.0 / n as f64;
                            g1 += ggx_g1(wi, alpha) as f64 / n as f64;
                        }
                    }
                    let what = format!("{l:?} from {wo}");
                    assert!(albedo <= 1.005, "{what}: R + T = {albedo}");
                    assert!((albedo - g1).abs() < 0.01, "{what}: R + T = {albedo}, E[G1(wi)] = {g1}");
                    assert!(pdf <= 1.005, "{what}: pdf integrates to {pdf}");
                    assert!(
                        (pdf - valid).abs() < 0.01,
                        "{what}: pdf integrates to {pdf}, {valid} of samples valid"
                    );
                    if theta <= 0.7 && (wo.z > 0.0) == (eta > 1.0) {
                        let floor = if alpha <= 0.3 { 0.97 } else { 0.9 };
                        assert!(albedo > floor, "{what}: R + T = {albedo}");
                    }
                }
            }
        }
    }

    /// Sampling against the pdf over the whole sphere (reflection and refraction, from
    /// outside and from inside, below and beyond the critical angle).
    #[test]
    fn rough_dielectric_sampling_matches_pdf_chi_square() {
        for l in rough_dielectrics() {
            for theta in [0.3f32, 1.0] {
                for wo in both_sides(theta) {
                    let (chi2, dof, limit) = chi_square(&Bsdf::new(&[l]), wo, -1.0, (32, 32, 400_000, 24), 8);
                    assert!(
                        chi2 < limit,
                        "{l:?} from {wo}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})"
                    );
                }
            }
        }
    }

    /// With alpha = 1e-3 the rough dielectric is the smooth one: the same split of the sample
    /// weights between reflection and refraction (including the (n_o / n_i)^2 scaling and
    /// total internal reflection), the same refracted direction. Both choose reflection by
    /// the same uniform number (the smooth lobe reads it from u.x, the rough one from the
    /// rescaled lobe choice), so the comparison is free of sampling noise but for the
    /// microfacets.
    #[test]
    fn nearly_smooth_rough_dielectric_is_the_smooth_one() {
        let n = 100_000;
        for eta in [1.5f32, 1.0 / 1.33] {
            let rough = Bsdf::new(&[Lobe::RoughDielectric { eta, alpha: 1e-3, tint: Rgb::ONE }]);
            let smooth = Bsdf::new(&[Lobe::Dielectric { eta, tint: Rgb::ONE }]);
            for theta in [0.05f32, 0.5, 0.8, 1.0, 1.4] {
                for wo in both_sides(theta) {
                    let split = |smooth_lobe: bool| {
                        let mut s = Sampler::new(9, 0, 0);
                        let (mut r, mut t, mut dir) = (0.0f64, 0.0f64, Vec3A::ZERO);
                        for _ in 0..n {
                            let (v, u) = (s.next_f32(), s.next_2d());
                            let x = if smooth_lobe {
                                smooth.sample(wo, 0.5, Vec2::new(v, u.y))
                            } else {
                                rough.sample(wo, v, u)
                            };
                            if let Some(x) = x {
                                if x.wi.z * wo.z > 0.0 {
                                    r += x.weight.x as f64 / n as f64;
                                } else {
                                    t += x.weight.x as f64 / n as f64;
                                    dir += x.wi;
                                }
                            }
                        }
                        (r, t, dir.normalize_or_zero())
                    };
                    let ((r1, t1, d1), (r0, t0, d0)) = (split(false), split(true));
                    let what = format!("eta {eta} from {wo}");
                    assert!((r1 - r0).abs() < 0.01 * r0.max(0.05), "{what}: R {r1} vs smooth {r0}");
                    assert!((t1 - t0).abs() < 0.01 * t0.max(0.05), "{what}: T {t1} vs smooth {t0}");
                    if t0 > 0.0 {
                        assert!(d1.dot(d0) > 0.9999, "{what}: refracted {d1} vs smooth {d0}");
                    } else {
                        // Only the GGX tail's steepest microfacets escape.
                        assert!(t1 < 1e-3, "{what}: total internal reflection, T {t1}");
                    }
                }
            }
        }
    }

    #[test]
    fn mixture_weights_are_unbiased() {
        // E[weight] over samples = directional albedo of the mixture.
        let b = Bsdf::new(&[Lobe::Diffuse { albedo: Rgb::splat(0.5) }, Lobe::Mirror { r: Rgb::splat(0.3) }]);
        let wo = Vec3A::new(0.3, 0.0, 0.95).normalize();
        let mut s = Sampler::new(4, 0, 0);
        let n = 200_000;
        let mut sum = Rgb::ZERO;
        for _ in 0..n {
            if let Some(x) = b.sample(wo, s.next_f32(), s.next_2d()) {
                sum += x.weight / n as f32;
            }
        }
        assert!((sum - Rgb::splat(0.8)).abs().max_element() < 0.01, "{sum}");
        // Glass: reflection + refraction weights average to 1 (before the eta^2 factor).
        let g = Bsdf::new(&[Lobe::Dielectric { eta: 1.5, tint: Rgb::ONE }]);
        let mut e = 0.0;
        for _ in 0..n {
            let x = g.sample(wo, s.next_f32(), s.next_2d()).unwrap();
            e += if x.wi.z > 0.0 { x.weight.x } else { x.weight.x * 1.5 * 1.5 } / n as f32;
        }
        assert!((e - 1.0).abs() < 3e-3, "{e}");
    }
}
