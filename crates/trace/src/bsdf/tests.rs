//! BSDF checks: reciprocity, energy, pdf normalisation, chi-square tests of sampling.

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
                assert!(chi2 < limit, "{l:?} from {wo}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})");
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

// ---- plastic ------------------------------------------------------------------------------

fn plastics() -> Vec<Plastic> {
    let kd = Rgb::new(0.6, 0.3, 0.1);
    vec![
        Plastic::new(kd, Rgb::ONE, 1.5, Some(0.1), false),
        Plastic::new(kd, Rgb::new(0.9, 0.7, 0.5), 1.5, Some(0.3), true),
        Plastic::new(kd, Rgb::ONE, 1.5, None, false),
        Plastic::new(Rgb::splat(0.9), Rgb::ONE, 1.33, None, true),
    ]
}

/// The rough plastic's sampling (its own specular/diffuse choice) matches its pdf. The
/// expected counts take 12 x 12 pdf midpoints per cell: the alpha 0.1 lobe seen at grazing
/// angles is narrower than 4 x 4 of them resolve.
#[test]
fn plastic_sampling_matches_pdf_chi_square() {
    for p in plastics().into_iter().filter(|p| p.table.is_some()) {
        for wo in [Vec3A::new(0.5, 0.2, 0.84).normalize(), Vec3A::new(0.95, 0.0, 0.2).normalize()] {
            let (chi2, dof, limit) =
                chi_square(&Bsdf::new(&[Lobe::Plastic(p)]), wo, 0.0, (16, 32, 400_000, 12), 5);
            assert!(chi2 < limit, "{p:?} from {wo}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})");
        }
    }
}

/// The mean sample weight is the directional albedo: the integral of f cos (uniform
/// hemisphere quadrature of `eval`) plus, when smooth, the delta reflection's ks F(cos_o).
#[test]
fn plastic_sample_weights_are_unbiased() {
    let n = 400_000;
    for p in plastics() {
        let b = Bsdf::new(&[Lobe::Plastic(p)]);
        assert!(!b.is_delta() && b.uses_lobe_sample());
        for theta in [0.2f32, 0.9, 1.35] {
            let wo = Vec3A::new(theta.sin(), 0.0, theta.cos());
            let mut s = Sampler::new(6, 0, 0);
            let mut integral = Rgb::ZERO;
            let mut pdf_sum = 0.0f64;
            for _ in 0..n {
                let wi = dir(&mut s);
                integral += b.eval(wo, wi) * (wi.z * 2.0 * PI / n as f32);
                pdf_sum += (b.pdf(wo, wi) * 2.0 * PI) as f64 / n as f64;
            }
            let (mut mean, mut deltas) = (Rgb::ZERO, 0);
            for _ in 0..n {
                if let Some(x) = b.sample(wo, s.next_f32(), s.next_2d()) {
                    mean += x.weight / n as f32;
                    deltas += x.delta as usize;
                    assert!(x.delta || (x.pdf - b.pdf(wo, x.wi)).abs() <= 1e-4 * x.pdf, "{p:?}");
                }
            }
            let mut want = integral;
            if p.table.is_none() {
                let f =
                    crate::optics::fresnel_dielectric(wo.z, 1.0 / p.eta, crate::optics::FresnelMode::Exact);
                want += p.ks * f;
                assert!(deltas > 0, "{p:?}: no specular samples");
                // The non-delta part's pdf integrates to the probability of the diffuse part.
                assert!(pdf_sum < 0.999, "{p:?} at {theta}: {pdf_sum}");
            } else {
                assert_eq!(deltas, 0);
            }
            assert!(want.max_element() <= 1.0, "{p:?} at {theta}: albedo {want}");
            let err = (mean - want).abs().max_element();
            assert!(
                err < 0.01 * want.max_element().max(0.1),
                "{p:?} at {theta}: mean weight {mean} vs {want}"
            );
        }
    }
}

/// Lobes are copied per hit: a plastic (which holds its table by reference) must not make
/// them any larger than the layered lobe already does.
#[test]
fn plastic_keeps_lobes_small() {
    let layered = std::mem::size_of::<Layered>();
    assert!(std::mem::size_of::<Plastic>() <= layered, "{} > {layered}", std::mem::size_of::<Plastic>());
    eprintln!("Lobe {} bytes, Bsdf {} bytes", std::mem::size_of::<Lobe>(), std::mem::size_of::<Bsdf>());
}

// ---- diffuse transmission ---------------------------------------------------------------

/// pbrt-v4's `diffusetransmission`: sampling matches the pdf over the whole sphere (from
/// either side), the pdf integrates to one, and the albedo splits into r on the viewer's
/// side and t on the other: the integrals of f |cos| over each hemisphere.
#[test]
fn diffuse_transmission_reflects_r_transmits_t_and_samples_its_pdf() {
    let (r, t) = (Rgb::new(0.5, 0.2, 0.1), Rgb::new(0.1, 0.4, 0.3));
    let b = Bsdf::new(&[Lobe::DiffuseTransmission { r, t }]);
    assert!(b.transmits_non_delta() && b.uses_lobe_sample() && !b.is_delta());
    for wo in [Vec3A::new(0.3, 0.1, 0.95).normalize(), Vec3A::new(0.6, 0.0, -0.8)] {
        let (chi2, dof, limit) = chi_square(&b, wo, -1.0, (16, 16, 200_000, 4), 4);
        assert!(chi2 < limit, "from {wo}: chi2 {chi2:.1} with {dof} cells (limit {limit:.1})");
        let pdf = integrate_sphere(|wi| b.pdf(wo, wi) as f64, 2);
        assert!((pdf - 1.0).abs() < 2e-3, "pdf integrates to {pdf}");
        let same = integrate_sphere(
            |wi| if wi.z * wo.z > 0.0 { (b.eval(wo, wi).x * wi.z.abs()) as f64 } else { 0.0 },
            3,
        );
        let other = integrate_sphere(
            |wi| if wi.z * wo.z < 0.0 { (b.eval(wo, wi).y * wi.z.abs()) as f64 } else { 0.0 },
            3,
        );
        assert!((same - 0.5).abs() < 2e-3 && (other - 0.4).abs() < 2e-3, "{same} {other}");
    }
}
