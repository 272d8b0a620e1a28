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
    /// A thin dielectric sheet (pbrt-v4's `thindielectric`: a window pane, a soap film): the
    /// light bounces inside it, leaving by reflection R' = R + T^2 R / (1 - R^2) and otherwise
    /// straight through, undeflected.
    ThinDielectric { eta: f32 },
    /// A rough dielectric boundary (frosted glass): GGX microfacet reflection and refraction
    /// (Walter et al. 2007) with the exact Fresnel equations, Smith masking G1(wo) G1(wi),
    /// sampled by visible normals (Heitz 2018). `eta` = inside / outside index as for
    /// `Dielectric`; `wo` may be on either side. Transmission carries the same radiance
    /// scaling as the smooth lobe, (n_o / n_i)^2 with n_o the index on `wo`'s side and n_i on
    /// `wi`'s, so `alpha -> 0` gives `Dielectric` back.
    RoughDielectric { eta: f32, alpha: f32, tint: Rgb },
    /// A rough conductor: anisotropic GGX with the complex Fresnel equations of `eta + i k`
    /// per channel (pbrt-v4's `conductor`, Mitsuba 3's `roughconductor`), times `scale`
    /// (Mitsuba's `specular_reflectance`).
    Conductor { eta: Rgb, k: Rgb, ggx: Ggx, scale: Rgb },
    /// A smooth conductor: a mirror of reflectance F(eta + i k, cos) per channel.
    ConductorMirror { eta: Rgb, k: Rgb, scale: Rgb },
    /// A dielectric coat over a diffuse or conductor base, evaluated stochastically
    /// (pbrt-v4's `coateddiffuse` and `coatedconductor`). Always a BSDF's only lobe.
    Layered(Layered),
    /// Mitsuba 3's `plastic` (smooth: a delta reflection over a diffuse base) or
    /// `roughplastic` (GGX), in closed form with Mitsuba's tables and sampling weights.
    /// Always a BSDF's only lobe, as `Layered`.
    Plastic(Plastic),
    /// Lambertian reflection `r` on the viewer's side and Lambertian transmission `t` through
    /// to the other (pbrt-v4's `diffusetransmission`: leaves, paper, lamp shades).
    DiffuseTransmission { r: Rgb, t: Rgb },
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
        self.lobes[..self.len]
            .iter()
            .any(|l| matches!(l, Lobe::RoughDielectric { .. } | Lobe::DiffuseTransmission { .. }))
    }

    /// Whether `sample` reads its `u_lobe` (to pick a lobe, or a rough dielectric's choice
    /// between reflection and refraction); callers draw none otherwise.
    #[inline]
    pub fn uses_lobe_sample(&self) -> bool {
        self.len > 1
            || matches!(
                self.lobes[0],
                Lobe::RoughDielectric { .. }
                    | Lobe::Layered(_)
                    | Lobe::Plastic(_)
                    | Lobe::DiffuseTransmission { .. }
            )
    }

    pub fn lobes(&self) -> &[Lobe] {
        &self.lobes[..self.len]
    }

    /// The albedo when the BSDF is a single Lambertian lobe, the common case that `eval`,
    /// `pdf` and `sample` take a short way for (the general one's values, to rounding).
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
            // f |cos| / pdf is the albedo itself (prob[0] is 1 for a lone lobe).
            let pdf = wi.z * FRAC_1_PI;
            return Some(BsdfSample { wi, weight: albedo, pdf, delta: false });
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
        if let Lobe::Layered(l) = lobe {
            // Alone in its BSDF (see `Lobe::Layered`): the walk's own weight and MIS density.
            let s = l.sample(wo, u_lobe, u)?;
            let ok = s.weight.is_finite() && (s.delta || (s.pdf > 0.0 && s.pdf.is_finite()));
            return ok.then_some(BsdfSample { wi: s.wi, weight: s.weight, pdf: s.pdf, delta: s.delta });
        }
        if let Lobe::Plastic(p) = lobe {
            // Alone in its BSDF too: its own choice between the specular and diffuse parts.
            let (wi, weight, pdf, delta) = p.sample(wo, u_lobe, u)?;
            return weight.is_finite().then_some(BsdfSample { wi, weight, pdf, delta });
        }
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

/// The probability that diffuse transmission samples its reflection, from the two albedos'
/// largest channels; `None` when it scatters nothing.
#[inline]
fn reflect_share(r: Rgb, t: Rgb) -> Option<f32> {
    let (pr, pt) = (r.max_element(), t.max_element());
    (pr + pt > 0.0).then(|| pr / (pr + pt))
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

pub mod conductor;
pub mod layered;
pub mod microfacet;
pub mod plastic;
mod rough_dielectric;
pub use layered::{Base, Layered};
pub use microfacet::Ggx;
pub use plastic::{Plastic, PlasticTable};
use rough_dielectric::{rough_dielectric_f, rough_dielectric_pdf, rough_dielectric_sample};

impl Lobe {
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Lobe::Mirror { .. }
                | Lobe::Dielectric { .. }
                | Lobe::ThinDielectric { .. }
                | Lobe::ConductorMirror { .. }
        )
    }

    /// How often this lobe is chosen when sampling: its reflectance, roughly.
    fn sampling_weight(&self) -> f32 {
        match *self {
            Lobe::Diffuse { albedo } => luminance(albedo),
            Lobe::Phong { ks, .. } | Lobe::BlinnPhong { ks, .. } => luminance(ks),
            Lobe::Ggx { f0, .. } => luminance(f0).max(0.04),
            Lobe::Mirror { r } => luminance(r),
            Lobe::Dielectric { tint, .. } | Lobe::RoughDielectric { tint, .. } => luminance(tint).max(1e-3),
            Lobe::Conductor { eta, k, scale, .. } | Lobe::ConductorMirror { eta, k, scale } => {
                luminance(conductor::fresnel_complex_rgb(1.0, eta, k) * scale).max(0.04)
            }
            Lobe::Layered(_) | Lobe::Plastic(_) | Lobe::ThinDielectric { .. } => 1.0,
            Lobe::DiffuseTransmission { r, t } => luminance(r + t),
        }
    }

    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        match *self {
            Lobe::RoughDielectric { eta, alpha, tint } => {
                return tint * rough_dielectric_f(wo, wi, eta, alpha);
            }
            Lobe::Layered(l) => return l.eval(wo, wi),
            Lobe::Plastic(p) => return p.eval(wo, wi),
            Lobe::DiffuseTransmission { r, t } => {
                return if wo.z * wi.z > 0.0 { r * FRAC_1_PI } else { t * FRAC_1_PI };
            }
            _ => {}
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
            Lobe::Conductor { eta, k, ggx, scale } => scale * conductor::rough_f(wo, wi, eta, k, &ggx),
            Lobe::Mirror { .. }
            | Lobe::Dielectric { .. }
            | Lobe::ThinDielectric { .. }
            | Lobe::RoughDielectric { .. }
            | Lobe::ConductorMirror { .. }
            | Lobe::Layered(_)
            | Lobe::Plastic(_)
            | Lobe::DiffuseTransmission { .. } => Rgb::ZERO,
        }
    }

    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        match *self {
            Lobe::RoughDielectric { eta, alpha, .. } => return rough_dielectric_pdf(wo, wi, eta, alpha),
            Lobe::Layered(l) => return l.pdf(wo, wi),
            Lobe::Plastic(p) => return p.pdf(wo, wi),
            Lobe::DiffuseTransmission { r, t } => {
                let Some(pr) = reflect_share(r, t) else { return 0.0 };
                let p = if wo.z * wi.z > 0.0 { pr } else { 1.0 - pr };
                return p * wi.z.abs() * FRAC_1_PI;
            }
            _ => {}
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
            Lobe::Conductor { ggx, .. } => conductor::rough_pdf(wo, wi, &ggx),
            Lobe::Mirror { .. }
            | Lobe::Dielectric { .. }
            | Lobe::ThinDielectric { .. }
            | Lobe::RoughDielectric { .. }
            | Lobe::ConductorMirror { .. }
            | Lobe::Layered(_)
            | Lobe::Plastic(_)
            | Lobe::DiffuseTransmission { .. } => 0.0,
        }
    }

    /// A direction from this lobe's own distribution (non-delta lobes). `uc` is a third
    /// uniform number for lobes that choose between reflection and refraction.
    fn sample_dir(&self, wo: Vec3A, u: Vec2, uc: f32) -> Option<Vec3A> {
        match *self {
            Lobe::RoughDielectric { eta, alpha, .. } => {
                return rough_dielectric_sample(wo, eta, alpha, u, uc);
            }
            Lobe::DiffuseTransmission { r, t } => {
                // Reflect or transmit in proportion to the two albedos, then cosine-weighted.
                let pr = reflect_share(r, t)?;
                let mut wi = cosine_hemisphere(u);
                if (wo.z < 0.0) == (uc < pr) {
                    wi.z = -wi.z;
                }
                return (wi.z != 0.0).then_some(wi);
            }
            _ => {}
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
            Lobe::Conductor { ggx, .. } => conductor::rough_sample(wo, u, &ggx)?,
            Lobe::Mirror { .. }
            | Lobe::Dielectric { .. }
            | Lobe::ThinDielectric { .. }
            | Lobe::RoughDielectric { .. }
            | Lobe::ConductorMirror { .. }
            | Lobe::Layered(_)
            | Lobe::Plastic(_)
            | Lobe::DiffuseTransmission { .. } => return None,
        };
        (wi.z > 0.0).then_some(wi)
    }

    /// A delta lobe's direction and f |cos| / pdf. `u` picks reflection or refraction.
    fn sample_delta(&self, wo: Vec3A, u: f32) -> Option<(Vec3A, Rgb)> {
        match *self {
            Lobe::Mirror { r } => (wo.z > 0.0).then(|| (reflect_z(wo), r)),
            Lobe::ConductorMirror { eta, k, scale } => {
                (wo.z > 0.0).then(|| (reflect_z(wo), scale * conductor::fresnel_complex_rgb(wo.z, eta, k)))
            }
            Lobe::ThinDielectric { eta } => {
                let c = wo.z.abs();
                let r = crate::optics::fresnel_dielectric(c, 1.0 / eta, crate::optics::FresnelMode::Exact);
                let t = 1.0 - r;
                // Every internal round trip: the sum of the geometric series of reflections.
                let r_all = if r < 1.0 { r + t * t * r / (1.0 - r * r) } else { 1.0 };
                // Each outcome drawn with its own probability: the weight is one.
                Some(if u < r_all { (reflect_z(wo), Rgb::ONE) } else { (-wo, Rgb::ONE) })
            }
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
mod tests;
