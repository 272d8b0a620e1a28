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
        for i in 0..self.len {
            acc += self.prob[i];
            if u_lobe < acc {
                k = i;
                break;
            }
        }
        let lobe = self.lobes[k];
        if lobe.is_delta() {
            let (wi, f_cos_over_pdf) = lobe.sample_delta(wo, u.x)?;
            return Some(BsdfSample { wi, weight: f_cos_over_pdf / self.prob[k], pdf: 0.0, delta: true });
        }
        let wi = lobe.sample_dir(wo, u)?;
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
    let a2 = alpha * alpha;
    let c2 = h.z * h.z;
    let d = c2 * (a2 - 1.0) + 1.0;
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
            Lobe::Dielectric { tint, .. } => luminance(tint).max(1e-3),
        }
    }

    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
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
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } => Rgb::ZERO,
        }
    }

    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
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
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } => 0.0,
        }
    }

    /// A direction from this lobe's own distribution (non-delta lobes).
    fn sample_dir(&self, wo: Vec3A, u: Vec2) -> Option<Vec3A> {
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
            Lobe::Mirror { .. } | Lobe::Dielectric { .. } => return None,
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

    /// The sampling routine's histogram matches its pdf: a chi-square test over a grid of
    /// (cos theta, phi) cells, as pbrt and Mitsuba do.
    #[test]
    fn sampling_matches_pdf_chi_square() {
        let (nt, np, n) = (16usize, 32usize, 400_000usize);
        for l in lobes() {
            let wo = Vec3A::new(0.5, 0.2, 0.84).normalize();
            let bsdf = Bsdf::new(&[l]);
            let mut hist = vec![0f64; nt * np];
            let mut s = Sampler::new(3, 0, 0);
            for _ in 0..n {
                if let Some(x) = bsdf.sample(wo, s.next_f32(), s.next_2d()) {
                    let ct = x.wi.z.clamp(0.0, 0.999_999);
                    let phi = x.wi.y.atan2(x.wi.x).rem_euclid(2.0 * PI);
                    hist[(ct * nt as f32) as usize * np + ((phi / (2.0 * PI)) * np as f32) as usize % np] +=
                        1.0;
                }
            }
            // Expected counts by integrating the pdf over each cell (midpoint rule, 4x4 per cell).
            let mut chi2 = 0.0;
            let mut dof = 0;
            let mut pooled = (0.0, 0.0);
            for it in 0..nt {
                for ip in 0..np {
                    let mut e = 0.0f64;
                    for a in 0..4 {
                        for b in 0..4 {
                            let ct = (it as f32 + (a as f32 + 0.5) / 4.0) / nt as f32;
                            let phi = (ip as f32 + (b as f32 + 0.5) / 4.0) / np as f32 * 2.0 * PI;
                            let st = (1.0 - ct * ct).sqrt();
                            let wi = Vec3A::new(st * phi.cos(), st * phi.sin(), ct);
                            e += bsdf.pdf(wo, wi) as f64;
                        }
                    }
                    // Cell solid angle = d(cos) d(phi) = (1/nt)(2 pi / np).
                    let e =
                        e / 16.0 * (1.0 / nt as f64) * (2.0 * std::f64::consts::PI / np as f64) * n as f64;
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
            // Mean dof, sd sqrt(2 dof): allow 5 sd (the midpoint integration adds a little).
            let limit = dof as f64 + 5.0 * (2.0 * dof as f64).sqrt() + 0.002 * n as f64 / 10.0;
            assert!(chi2 < limit, "{l:?}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})");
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
