//! From a scene material to the BSDF a path tracer samples.

use crate::bsdf::{Base, Bsdf, Ggx, Layered, Lobe, Plastic};
use prism_core::Rgb;
use prism_scene::{Bxdf, Coat, Material};

/// The lobes of `m` with diffuse reflectance `kd` (textured already): diffuse, a glossy lobe
/// (normalised Phong, or GGX for metallic glTF materials), a mirror, a dielectric (smooth, or a
/// GGX rough dielectric when `transmission_roughness > 0`).
/// If their weights add up past one they are scaled down together, so the material never
/// reflects more than it receives (the notes' Figure 3 in proportions that conserve energy).
pub fn bsdf_for(m: &Material, kd: Rgb, blinn: bool) -> Bsdf {
    if let Some(b) = &m.bxdf {
        return physical(b, kd);
    }
    let t = m.transparency.clamp(0.0, 1.0);
    let (mut kd, mut ks, mut mirror) = (kd * (1.0 - t), m.specular, m.mirror);
    let mut glossy_f0 = Rgb::ZERO;
    if m.metallic > 0.0 {
        // glTF metallic-roughness: a metal's base colour is its specular colour.
        glossy_f0 = kd * m.metallic + Rgb::splat(0.04 * (1.0 - m.metallic));
        kd *= 1.0 - m.metallic;
        ks = Rgb::ZERO;
    }
    let total = (kd + ks + mirror + glossy_f0).max_element() + t;
    if total > 1.0 {
        let s = 1.0 / total;
        kd *= s;
        ks *= s;
        mirror *= s;
        glossy_f0 *= s;
    }
    let mut lobes = [Lobe::Diffuse { albedo: Rgb::ZERO }; 4];
    let mut n = 0;
    let mut push = |l: Lobe| {
        lobes[n] = l;
        n += 1;
    };
    if kd.max_element() > 0.0 {
        push(Lobe::Diffuse { albedo: kd });
    }
    if ks.max_element() > 0.0 {
        let e = m.shininess.max(0.0);
        push(if blinn { Lobe::BlinnPhong { ks, n: e } } else { Lobe::Phong { ks, n: e } });
    } else if glossy_f0.max_element() > 0.0 {
        let alpha = (m.roughness * m.roughness).clamp(1e-3, 1.0);
        push(Lobe::Ggx { f0: glossy_f0, alpha });
    }
    if mirror.max_element() > 0.0 {
        push(Lobe::Mirror { r: mirror });
    }
    if t > 0.0 {
        let r = m.transmission_roughness;
        // An index-matched boundary (eta = 1) has no half vector for refraction: it lets light
        // straight through, which the smooth lobe does.
        if r > 0.0 && (m.ior - 1.0).abs() > 1e-4 {
            let alpha = (r * r).clamp(1e-3, 1.0);
            push(Lobe::RoughDielectric { eta: m.ior, alpha, tint: Rgb::splat(t) });
        } else {
            push(Lobe::Dielectric { eta: m.ior, tint: Rgb::splat(t) });
        }
    }
    Bsdf::new(&lobes[..n])
}

/// The lobe of a pbrt-v4 or Mitsuba 3 model; `kd` is the (textured) diffuse reflectance,
/// a coated diffuse surface's base.
fn physical(b: &Bxdf, kd: Rgb) -> Bsdf {
    let layered = |c: &Coat, base: Base| {
        Lobe::Layered(Layered {
            eta: c.eta,
            ax: c.roughness.ax,
            ay: c.roughness.ay,
            base,
            thickness: c.thickness,
            albedo: c.albedo,
            g: c.g,
            max_depth: c.max_depth,
            n_samples: c.n_samples,
        })
    };
    let lobe = match *b {
        Bxdf::Conductor { eta, k, roughness: r, separable, scale } => {
            if Ggx::smooth(r.ax, r.ay) {
                Lobe::ConductorMirror { eta, k, scale }
            } else {
                Lobe::Conductor { eta, k, ggx: Ggx::new(r.ax, r.ay, separable), scale }
            }
        }
        Bxdf::CoatedDiffuse(c) => layered(&c, Base::Diffuse { r: kd }),
        Bxdf::CoatedConductor { coat, eta, k, roughness: r } => {
            layered(&coat, Base::Conductor { eta, k, ax: r.ax, ay: r.ay })
        }
        Bxdf::DiffuseTransmission { t } => Lobe::DiffuseTransmission { r: kd, t },
        Bxdf::ThinDielectric { eta } => Lobe::ThinDielectric { eta },
        // (Resolved to one of its two materials at the hit, `World::resolve_mix`; never here
        // but for a direct call.)
        Bxdf::Mix { .. } => Lobe::Diffuse { albedo: kd },
        Bxdf::Plastic { eta, alpha, specular, nonlinear } => {
            // The rough interface's table is computed once per (alpha, eta) and shared.
            let alpha = (alpha > 0.0).then_some(alpha);
            Lobe::Plastic(Plastic::new(kd, specular, eta, alpha, nonlinear))
        }
    };
    Bsdf::new(&[lobe])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plastic_maps_to_mitsubas_model() {
        let bxdf = |alpha| Bxdf::Plastic { eta: 1.5, alpha, specular: Rgb::ONE, nonlinear: false };
        let kd = Rgb::new(0.6, 0.3, 0.1);
        for (alpha, rough) in [(0.0, false), (0.2, true)] {
            let m = Material { bxdf: Some(bxdf(alpha)), ..Material::diffuse("p", kd) };
            match bsdf_for(&m, kd, false).lobes() {
                [Lobe::Plastic(p)] => assert_eq!((p.kd, p.table.is_some()), (kd, rough)),
                l => panic!("{l:?}"),
            }
        }
    }

    #[test]
    fn transmission_roughness_picks_the_rough_dielectric() {
        let glass = Material { transparency: 1.0, ior: 1.5, ..Material::diffuse("g", Rgb::ZERO) };
        assert!(matches!(bsdf_for(&glass, Rgb::ZERO, false).lobes(), [Lobe::Dielectric { .. }]));
        let frosted = Material { transmission_roughness: 0.5, ..glass.clone() };
        assert!(!bsdf_for(&glass, Rgb::ZERO, false).transmits_non_delta());
        assert!(bsdf_for(&frosted, Rgb::ZERO, false).transmits_non_delta());
        match bsdf_for(&frosted, Rgb::ZERO, false).lobes() {
            [Lobe::RoughDielectric { eta, alpha, tint }] => {
                assert_eq!((*eta, *alpha, *tint), (1.5, 0.25, Rgb::ONE));
            }
            l => panic!("{l:?}"),
        }
        // Without transparency the roughness of transmission does nothing.
        let opaque = Material { transmission_roughness: 0.5, ..Material::diffuse("d", Rgb::ONE) };
        assert!(matches!(bsdf_for(&opaque, Rgb::ONE, false).lobes(), [Lobe::Diffuse { .. }]));
        // An index-matched boundary stays the smooth pass-through.
        let matched = Material { ior: 1.0, ..frosted };
        assert!(matches!(bsdf_for(&matched, Rgb::ZERO, false).lobes(), [Lobe::Dielectric { .. }]));
    }
}
