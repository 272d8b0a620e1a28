//! Reflection and refraction directions and the dielectric Fresnel equations.

use glam::Vec3A;

/// Mirror `d` (travelling toward the surface) about the unit normal `n`.
#[inline]
pub fn reflect(d: Vec3A, n: Vec3A) -> Vec3A {
    d - 2.0 * d.dot(n) * n
}

/// Snell's law: the refracted direction of `d` (unit, toward the surface) through a surface
/// with unit normal `n` facing the incoming side, where `eta = n_incident / n_transmitted`.
/// `None` on total internal reflection.
#[inline]
pub fn refract(d: Vec3A, n: Vec3A, eta: f32) -> Option<Vec3A> {
    let cos_i = -d.dot(n);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t > 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((eta * d + (eta * cos_i - cos_t) * n).normalize())
}

/// How the reflected fraction of light at a dielectric is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FresnelMode {
    /// The full Fresnel equations for unpolarised light.
    #[default]
    Exact,
    /// Schlick's approximation, R0 + (1 - R0)(1 - cos)^5.
    Schlick,
}

/// Fraction of light reflected at a dielectric boundary, for the incident cosine `cos_i`
/// (> 0) and `eta = n_incident / n_transmitted`. 1 under total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32, mode: FresnelMode) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    match mode {
        FresnelMode::Exact => {
            let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
            let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
            0.5 * (rs * rs + rp * rp)
        }
        FresnelMode::Schlick => {
            let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            // Use the cosine on the denser side so the curve rises toward TIR correctly.
            let c = if eta > 1.0 { cos_t } else { cos_i };
            r0 + (1.0 - r0) * (1.0 - c).powi(5)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snell_and_reflection() {
        let n = Vec3A::Y;
        let d = Vec3A::new(1.0, -1.0, 0.0).normalize();
        assert!((reflect(d, n) - Vec3A::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
        let eta = 1.0 / 1.5;
        let t = refract(d, n, eta).unwrap();
        // n1 sin(theta1) = n2 sin(theta2).
        let sin_i = (1.0f32 - d.dot(n).powi(2)).sqrt();
        let sin_t = (1.0f32 - t.dot(n).powi(2)).sqrt();
        assert!((sin_i - 1.5 * sin_t).abs() < 1e-5);
        assert!(t.y < 0.0);
    }

    #[test]
    fn total_internal_reflection_at_exactly_the_critical_angle() {
        let eta = 1.5f32; // from glass to air
        let critical = (1.0 / eta).asin();
        let n = Vec3A::Y;
        let at = |theta: f32| Vec3A::new(theta.sin(), -theta.cos(), 0.0);
        assert!(refract(at(critical - 1e-3), n, eta).is_some());
        assert!(refract(at(critical + 1e-3), n, eta).is_none());
        assert!(fresnel_dielectric((critical + 1e-3).cos(), eta, FresnelMode::Exact) == 1.0);
        let just_below = fresnel_dielectric((critical - 1e-4).cos(), eta, FresnelMode::Exact);
        assert!(just_below > 0.9 && just_below < 1.0, "{just_below}");
    }

    /// Reflected plus transmitted power is the incident power for a lossless dielectric:
    /// R from the reflection amplitudes (our function) plus T from the independent
    /// transmission amplitudes, T = (n2 cos t) / (n1 cos i) |t|^2, is 1 at every angle.
    #[test]
    fn reflected_plus_refracted_energy_is_the_incident_energy() {
        for (n1, n2) in [(1.0f32, 1.5f32), (1.5, 1.0), (1.0, 2.4), (1.33, 1.0)] {
            let eta = n1 / n2;
            for i in 0..90 {
                let ci = (i as f32).to_radians().cos();
                let r = fresnel_dielectric(ci, eta, FresnelMode::Exact);
                let s2t = eta * eta * (1.0 - ci * ci);
                if s2t >= 1.0 {
                    assert_eq!(r, 1.0);
                    continue;
                }
                let ct = (1.0 - s2t).sqrt();
                let ts = 2.0 * n1 * ci / (n1 * ci + n2 * ct);
                let tp = 2.0 * n1 * ci / (n2 * ci + n1 * ct);
                let t = (n2 * ct) / (n1 * ci) * 0.5 * (ts * ts + tp * tp);
                assert!((r + t - 1.0).abs() < 1e-5, "n {n1}->{n2} at {i} deg: R {r} + T {t}");
            }
        }
    }

    #[test]
    fn fresnel_known_values_and_schlick_close() {
        // Normal incidence on glass: ((1 - 1.5) / (1 + 1.5))^2 = 0.04.
        let f = fresnel_dielectric(1.0, 1.0 / 1.5, FresnelMode::Exact);
        assert!((f - 0.04).abs() < 1e-6);
        for i in 0..=89 {
            let c = (i as f32).to_radians().cos();
            let e = fresnel_dielectric(c, 1.0 / 1.5, FresnelMode::Exact);
            let s = fresnel_dielectric(c, 1.0 / 1.5, FresnelMode::Schlick);
            assert!((0.0..=1.0).contains(&e));
            assert!((e - s).abs() < 0.05, "{i} deg: exact {e}, schlick {s}");
        }
        // Grazing incidence reflects everything.
        assert!(fresnel_dielectric(1e-4, 1.0 / 1.5, FresnelMode::Exact) > 0.99);
    }
}
