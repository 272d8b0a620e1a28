//! Conductors (metals) as pbrt-v4's `conductor` and Mitsuba 3's `conductor` /
//! `roughconductor` define them: the Fresnel equations of a complex index of refraction
//! `eta + i k` per channel (not Schlick's curve, which misses the dip of real metals near
//! grazing angles), over a smooth mirror or an anisotropic GGX microfacet surface.

use super::microfacet::{Ggx, reflect};
use glam::{Vec2, Vec3A};
use prism_core::Rgb;

/// The unpolarised Fresnel reflectance of a conductor of index `eta + i k` (relative to the
/// outside) for the incident cosine `cos_i`.
pub fn fresnel_complex(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.clamp(0.0, 1.0);
    let (c2, s2) = (c * c, 1.0 - c * c);
    // With eta' = eta + i k: a^2 + b^2 = |eta'^2 - sin^2| and a^2 = (|..| + Re) / 2, the
    // closed form of the complex cos_t that keeps everything real (as in Mitsuba 3).
    let (e2, k2) = (eta * eta, k * k);
    let t0 = e2 - k2 - s2;
    let a2b2 = (t0 * t0 + 4.0 * e2 * k2).sqrt();
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t1 = a2b2 + c2;
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    0.5 * (rp + rs)
}

/// [`fresnel_complex`] per channel.
#[inline]
pub fn fresnel_complex_rgb(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Rgb::new(
        fresnel_complex(cos_i, eta.x, k.x),
        fresnel_complex(cos_i, eta.y, k.y),
        fresnel_complex(cos_i, eta.z, k.z),
    )
}

/// A rough conductor's f(wo, wi): D F G / (4 cos_o cos_i), both directions on one side.
#[inline]
pub fn rough_f(wo: Vec3A, wi: Vec3A, eta: Rgb, k: Rgb, ggx: &Ggx) -> Rgb {
    if wo.z * wi.z <= 0.0 {
        return Rgb::ZERO;
    }
    let wm = wo + wi;
    if wm.length_squared() == 0.0 {
        return Rgb::ZERO;
    }
    let wm = wm.normalize();
    let wm = if wm.z < 0.0 { -wm } else { wm };
    let f = fresnel_complex_rgb(wo.dot(wm).abs(), eta, k);
    f * (ggx.d(wm) * ggx.g(wo, wi) / (4.0 * wo.z.abs() * wi.z.abs()))
}

/// The pdf of [`rough_sample`] producing `wi`.
#[inline]
pub fn rough_pdf(wo: Vec3A, wi: Vec3A, ggx: &Ggx) -> f32 {
    if wo.z * wi.z <= 0.0 {
        return 0.0;
    }
    let wm = wo + wi;
    if wm.length_squared() == 0.0 {
        return 0.0;
    }
    let wm = wm.normalize();
    let wm = if wm.z < 0.0 { -wm } else { wm };
    ggx.pdf_wm(wo, wm) / (4.0 * wo.dot(wm).abs())
}

/// A direction reflected off a visible microfacet normal, on `wo`'s side.
#[inline]
pub fn rough_sample(wo: Vec3A, u: Vec2, ggx: &Ggx) -> Option<Vec3A> {
    if wo.z == 0.0 {
        return None;
    }
    let wm = ggx.sample_wm(wo, u);
    let wi = reflect(wo, wm);
    (wi.z * wo.z > 0.0).then_some(wi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against the textbook complex arithmetic (f64), and the limits.
    #[test]
    fn complex_fresnel_matches_complex_arithmetic() {
        fn direct(c: f64, eta: f64, k: f64) -> f64 {
            // (re, im) complex numbers.
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let div = |a: (f64, f64), b: (f64, f64)| {
                let d = b.0 * b.0 + b.1 * b.1;
                ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
            };
            let sqrt = |a: (f64, f64)| {
                let r = (a.0 * a.0 + a.1 * a.1).sqrt();
                let re = ((r + a.0) / 2.0).sqrt();
                let im = ((r - a.0) / 2.0).max(0.0).sqrt().copysign(a.1);
                (re, im)
            };
            let n = (eta, k);
            let s2 = (1.0 - c * c, 0.0);
            let n2 = mul(n, n);
            let sin2_t = div(s2, n2);
            let cos_t = sqrt((1.0 - sin2_t.0, -sin2_t.1));
            let nc = (n.0 * c, n.1 * c);
            let nct = mul(n, cos_t);
            let parl = div((nc.0 - cos_t.0, nc.1 - cos_t.1), (nc.0 + cos_t.0, nc.1 + cos_t.1));
            let perp = div((c - nct.0, -nct.1), (c + nct.0, nct.1));
            let norm = |a: (f64, f64)| a.0 * a.0 + a.1 * a.1;
            0.5 * (norm(parl) + norm(perp))
        }
        for (eta, k) in [(0.155, 4.83), (0.2, 3.91), (1.66, 9.22), (1.5, 0.0), (2.9, 0.88), (0.06, 3.18)] {
            for i in 0..=50 {
                let c = i as f64 / 50.0;
                let want = direct(c.max(1e-6), eta, k);
                let got = fresnel_complex(c as f32, eta as f32, k as f32) as f64;
                assert!(
                    (got - want).abs() < 2e-4 * want.max(1e-2),
                    "eta {eta} k {k} cos {c}: {got} vs {want}"
                );
            }
            // Normal incidence: ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2); grazing: 1.
            let f0 = ((eta - 1.0).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k);
            assert!((fresnel_complex(1.0, eta as f32, k as f32) as f64 - f0).abs() < 1e-5);
            assert!((fresnel_complex(0.0, eta as f32, k as f32) - 1.0).abs() < 1e-5);
        }
    }
}
