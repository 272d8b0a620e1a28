//! From a scene material to the BSDF a path tracer samples.

use crate::bsdf::{Bsdf, Lobe};
use prism_core::Rgb;
use prism_scene::Material;

/// The lobes of `m` with diffuse reflectance `kd` (textured already): diffuse, a glossy lobe
/// (normalised Phong, or GGX for metallic glTF materials), a mirror, a smooth dielectric.
/// If their weights add up past one they are scaled down together, so the material never
/// reflects more than it receives (the notes' Figure 3 in proportions that conserve energy).
pub fn bsdf_for(m: &Material, kd: Rgb, blinn: bool) -> Bsdf {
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
        push(Lobe::Dielectric { eta: m.ior, tint: Rgb::splat(t) });
    }
    Bsdf::new(&lobes[..n])
}
