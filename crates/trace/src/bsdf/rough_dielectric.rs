//! The GGX rough dielectric (Walter et al. 2007) with visible-normal sampling (Heitz 2018).

use super::*;

/// The generalized half vector of a rough dielectric (Walter et al. 2007), with `etap`
/// = n_i / n_o (the index on `wi`'s side over the one on `wo`'s; 1 for reflection):
/// wm = normalize(etap wi + wo), turned to +z. `None` for grazing directions, a degenerate
/// half vector, or a microfacet that either direction sees from behind.
#[inline]
pub(super) fn rough_dielectric_half(wo: Vec3A, wi: Vec3A, eta: f32) -> Option<(Vec3A, f32, bool)> {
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
pub(super) fn rough_dielectric_fresnel(wo: Vec3A, wm: Vec3A, eta: f32) -> f32 {
    let eta_rel = if wo.z > 0.0 { 1.0 / eta } else { eta };
    crate::optics::fresnel_dielectric(wo.dot(wm).abs(), eta_rel, crate::optics::FresnelMode::Exact)
}

/// f(wo, wi) of the rough dielectric without its tint: Walter's BRDF D G F / (4 |cos_o cos_i|)
/// on the same side, and across the boundary his BTDF
/// (1 - F) D G |wi.wm wo.wm| / (|cos_i cos_o| (wi.wm + wo.wm / etap)^2) / etap^2,
/// whose last factor is the (n_o / n_i)^2 radiance scaling of `Dielectric`.
#[inline]
pub(super) fn rough_dielectric_f(wo: Vec3A, wi: Vec3A, eta: f32, alpha: f32) -> f32 {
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
pub(super) fn rough_dielectric_pdf(wo: Vec3A, wi: Vec3A, eta: f32, alpha: f32) -> f32 {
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
pub(super) fn rough_dielectric_sample(wo: Vec3A, eta: f32, alpha: f32, u: Vec2, uc: f32) -> Option<Vec3A> {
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
