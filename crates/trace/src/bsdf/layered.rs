//! pbrt-v4's layered BSDF (`coateddiffuse`, `coatedconductor`): a dielectric coat over a
//! diffuse or conductor base, with an optional scattering medium of some thickness between
//! them, evaluated stochastically (Guo et al. 2018, as pbrt-v4 does it).
//!
//! Nothing in closed form accounts for light bouncing between a coat and its base: each
//! `eval`, `pdf` and `sample` follows random walks between the two interfaces, which gives an
//! unbiased estimate of the layered BSDF. The walks use their own random numbers, hashed from
//! the directions, so a render does not depend on thread count, and the sampler's dimensions
//! stay those of the path.
//!
//! Coats lose energy the way real ones do: light that enters is partly trapped by total
//! internal reflection and meets the base again, which is why a coated diffuse surface is
//! darker than its base's reflectance (about 40% for `eta` 1.5 over a 0.58 white).

use super::conductor::{fresnel_complex_rgb, rough_f, rough_pdf, rough_sample};
use super::microfacet::{Ggx, reflect, refract};
use super::rough_dielectric::rough_dielectric_half;
use crate::media::{henyey_greenstein, sample_henyey_greenstein};
use crate::optics::{FresnelMode, fresnel_dielectric};
use glam::{Vec2, Vec3A};
use prism_core::Rgb;
use prism_core::sampling::{Sampler, cosine_hemisphere, mix64};
use std::f32::consts::{FRAC_1_PI, PI};

/// The base under the coat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Base {
    Diffuse { r: Rgb },
    Conductor { eta: Rgb, k: Rgb, ax: f32, ay: f32 },
}

/// A coat over a base, with pbrt-v4's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layered {
    /// The coat's index of refraction (inside / outside).
    pub eta: f32,
    /// The coat's GGX roughness (smooth below pbrt's 1e-3).
    pub ax: f32,
    pub ay: f32,
    pub base: Base,
    /// Thickness of the medium between coat and base, in units of its mean free path.
    pub thickness: f32,
    /// Single-scattering albedo of that medium (0: it only absorbs, by exp(-thickness / cos)).
    pub albedo: Rgb,
    /// Henyey-Greenstein asymmetry of the medium.
    pub g: f32,
    pub max_depth: u32,
    pub n_samples: u32,
}

/// Which way light flows: radiance (from lights to the eye, the path tracer's) or importance
/// (the adjoint); the dielectric's transmission differs by `1 / eta^2` between them.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Radiance,
    Importance,
}

impl Mode {
    fn flip(self) -> Mode {
        match self {
            Mode::Radiance => Mode::Importance,
            Mode::Importance => Mode::Radiance,
        }
    }
}

/// Which kinds of scattering a sample may choose.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Allow {
    All,
    Reflection,
    Transmission,
}

/// A direction sampled from one interface.
#[derive(Clone, Copy)]
struct Sample {
    f: Rgb,
    wi: Vec3A,
    pdf: f32,
    specular: bool,
    transmission: bool,
}

impl Sample {
    fn ok(&self) -> bool {
        self.pdf > 0.0 && self.f.max_element() > 0.0 && self.wi.z != 0.0
    }
}

/// One interface of the stack: the coat (a dielectric) or the base.
#[derive(Clone, Copy)]
enum Interface {
    Dielectric { eta: f32, ggx: Option<Ggx> },
    Diffuse { r: Rgb },
    Conductor { eta: Rgb, k: Rgb, ggx: Option<Ggx> },
}

/// The dielectric's Fresnel reflectance for a cosine on either side (negative: from
/// inside), `eta` = inside / outside: the optics' equations with the ratio for that side.
#[inline]
fn fr_dielectric(cos_i: f32, eta: f32) -> f32 {
    let (c, ratio) = if cos_i < 0.0 { (-cos_i, eta) } else { (cos_i, 1.0 / eta) };
    fresnel_dielectric(c.min(1.0), ratio, FresnelMode::Exact)
}

fn ggx_of(ax: f32, ay: f32) -> Option<Ggx> {
    (!Ggx::smooth(ax, ay)).then(|| Ggx::new(ax, ay, false))
}

impl Interface {
    /// Whether every lobe of it is a delta.
    fn specular(&self) -> bool {
        match self {
            Interface::Dielectric { ggx, .. } | Interface::Conductor { ggx, .. } => ggx.is_none(),
            Interface::Diffuse { .. } => false,
        }
    }

    fn f(&self, wo: Vec3A, wi: Vec3A, mode: Mode) -> Rgb {
        match *self {
            Interface::Diffuse { r } => {
                if wo.z * wi.z > 0.0 {
                    r * FRAC_1_PI
                } else {
                    Rgb::ZERO
                }
            }
            Interface::Conductor { eta, k, ggx } => match ggx {
                Some(g) => rough_f(wo, wi, eta, k, &g),
                None => Rgb::ZERO,
            },
            Interface::Dielectric { eta, ggx } => {
                let Some(g) = ggx else { return Rgb::ZERO };
                let Some((wm, etap, refl)) = rough_dielectric_half(wo, wi, eta) else { return Rgb::ZERO };
                let fr = fr_dielectric(wo.dot(wm), eta);
                let v = if refl {
                    g.d(wm) * g.g(wo, wi) * fr / (4.0 * wi.z * wo.z).abs()
                } else {
                    let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2) * wi.z * wo.z;
                    let mut ft = g.d(wm) * (1.0 - fr) * g.g(wo, wi) * (wi.dot(wm) * wo.dot(wm) / denom).abs();
                    if mode == Mode::Radiance {
                        ft /= etap * etap;
                    }
                    ft
                };
                Rgb::splat(v)
            }
        }
    }

    fn pdf(&self, wo: Vec3A, wi: Vec3A, allow: Allow) -> f32 {
        match *self {
            Interface::Diffuse { .. } => {
                if allow == Allow::Transmission || wo.z * wi.z <= 0.0 {
                    0.0
                } else {
                    wi.z.abs() * FRAC_1_PI
                }
            }
            Interface::Conductor { ggx, .. } => match ggx {
                Some(g) if allow != Allow::Transmission => rough_pdf(wo, wi, &g),
                _ => 0.0,
            },
            Interface::Dielectric { eta, ggx } => {
                let Some(g) = ggx else { return 0.0 };
                let Some((wm, etap, refl)) = rough_dielectric_half(wo, wi, eta) else { return 0.0 };
                let r = fr_dielectric(wo.dot(wm), eta);
                let (pr, pt) = split(r, 1.0 - r, allow);
                if pr + pt == 0.0 {
                    return 0.0;
                }
                if refl {
                    g.pdf_wm(wo, wm) / (4.0 * wo.dot(wm).abs()) * pr / (pr + pt)
                } else {
                    let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2);
                    g.pdf_wm(wo, wm) * (wi.dot(wm).abs() / denom) * pt / (pr + pt)
                }
            }
        }
    }

    fn sample(&self, wo: Vec3A, uc: f32, u: Vec2, mode: Mode, allow: Allow) -> Option<Sample> {
        match *self {
            Interface::Diffuse { r } => {
                if allow == Allow::Transmission {
                    return None;
                }
                let mut wi = cosine_hemisphere(u);
                if wo.z < 0.0 {
                    wi.z = -wi.z;
                }
                let pdf = wi.z.abs() * FRAC_1_PI;
                Some(Sample { f: r * FRAC_1_PI, wi, pdf, specular: false, transmission: false })
            }
            Interface::Conductor { eta, k, ggx } => {
                if allow == Allow::Transmission {
                    return None;
                }
                match ggx {
                    None => {
                        let wi = Vec3A::new(-wo.x, -wo.y, wo.z);
                        let c = wi.z.abs();
                        let f = fresnel_complex_rgb(c, eta, k) / c;
                        Some(Sample { f, wi, pdf: 1.0, specular: true, transmission: false })
                    }
                    Some(g) => {
                        let wi = rough_sample(wo, u, &g)?;
                        let pdf = rough_pdf(wo, wi, &g);
                        Some(Sample {
                            f: rough_f(wo, wi, eta, k, &g),
                            wi,
                            pdf,
                            specular: false,
                            transmission: false,
                        })
                    }
                }
            }
            Interface::Dielectric { eta, ggx } => match ggx {
                None => {
                    let r = fr_dielectric(wo.z, eta);
                    let (pr, pt) = split(r, 1.0 - r, allow);
                    if pr + pt == 0.0 {
                        return None;
                    }
                    if uc < pr / (pr + pt) {
                        let wi = Vec3A::new(-wo.x, -wo.y, wo.z);
                        let f = Rgb::splat(r / wi.z.abs());
                        Some(Sample { f, wi, pdf: pr / (pr + pt), specular: true, transmission: false })
                    } else {
                        let (wi, etap) = refract(wo, Vec3A::Z, eta)?;
                        let mut ft = (1.0 - r) / wi.z.abs();
                        if mode == Mode::Radiance {
                            ft /= etap * etap;
                        }
                        Some(Sample {
                            f: Rgb::splat(ft),
                            wi,
                            pdf: pt / (pr + pt),
                            specular: true,
                            transmission: true,
                        })
                    }
                }
                Some(g) => {
                    let wm = g.sample_wm(wo, u);
                    let r = fr_dielectric(wo.dot(wm), eta);
                    let (pr, pt) = split(r, 1.0 - r, allow);
                    if pr + pt == 0.0 {
                        return None;
                    }
                    if uc < pr / (pr + pt) {
                        let wi = reflect(wo, wm);
                        if wi.z * wo.z <= 0.0 {
                            return None;
                        }
                        let pdf = g.pdf_wm(wo, wm) / (4.0 * wo.dot(wm).abs()) * pr / (pr + pt);
                        let f = g.d(wm) * g.g(wo, wi) * r / (4.0 * wi.z * wo.z).abs();
                        Some(Sample { f: Rgb::splat(f), wi, pdf, specular: false, transmission: false })
                    } else {
                        let (wi, etap) = refract(wo, wm, eta)?;
                        if wi.z * wo.z >= 0.0 {
                            return None;
                        }
                        let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2);
                        let pdf = g.pdf_wm(wo, wm) * (wi.dot(wm).abs() / denom) * pt / (pr + pt);
                        let mut ft = (1.0 - r)
                            * g.d(wm)
                            * g.g(wo, wi)
                            * (wi.dot(wm) * wo.dot(wm) / (wi.z * wo.z * denom)).abs();
                        if mode == Mode::Radiance {
                            ft /= etap * etap;
                        }
                        Some(Sample { f: Rgb::splat(ft), wi, pdf, specular: false, transmission: true })
                    }
                }
            },
        }
    }
}

/// The reflection and transmission probabilities `r`, `t` with the disallowed one zeroed.
#[inline]
fn split(r: f32, t: f32, allow: Allow) -> (f32, f32) {
    match allow {
        Allow::All => (r, t),
        Allow::Reflection => (r, 0.0),
        Allow::Transmission => (0.0, t),
    }
}

/// Transmittance through a slab of height `dz` along `w`.
#[inline]
fn tr(dz: f32, w: Vec3A) -> f32 {
    if dz.abs() <= f32::MIN_POSITIVE { 1.0 } else { (-(dz / w.z).abs()).exp() }
}

#[inline]
fn power(f: f32, g: f32) -> f32 {
    let (f2, g2) = (f * f, g * g);
    if f2.is_infinite() {
        return 1.0;
    }
    if f2 + g2 == 0.0 { 0.0 } else { f2 / (f2 + g2) }
}

/// Henyey-Greenstein with pbrt's argument convention: both directions point away from the
/// scattering point, so forward scattering is `dot(wo, wi) = -1` (the media's function
/// takes the cosine to the direction of travel, `-wo`).
#[inline]
fn hg(wo: Vec3A, wi: Vec3A, g: f32) -> f32 {
    henyey_greenstein(-wo.dot(wi), g)
}

/// A direction from the phase function seen from `wo` (pbrt's convention), and its density.
fn hg_sample(wo: Vec3A, g: f32, u: Vec2) -> (Vec3A, f32) {
    let wi = sample_henyey_greenstein(-wo, g, u);
    (wi, hg(wo, wi, g))
}

/// Two-sided stacks: the pair mirrored so that `wo` is on the coat's side.
#[inline]
fn coat_side(wo: Vec3A, wi: Vec3A) -> (Vec3A, Vec3A) {
    if wo.z < 0.0 { (-wo, -wi) } else { (wo, wi) }
}

/// Random numbers for one walk: the project's counter-based sampler keyed by the bits of
/// what the walk depends on, so the estimate is a function of its arguments (no state
/// shared between threads, no draws taken from the path's own sampler).
fn walk_rng(a: Vec3A, b: Vec3A) -> Sampler {
    let bits = |v: Vec3A| {
        ((v.x.to_bits() as u64) << 32 | v.y.to_bits() as u64) ^ mix64(v.z.to_bits() as u64 ^ 0x9e37_79b9)
    };
    Sampler::new(bits(a), bits(b), 0)
}

/// A sample of the layered BSDF.
#[derive(Clone, Copy, Debug)]
pub struct LayeredSample {
    pub wi: Vec3A,
    /// f |cos| / pdf along the sampled walk.
    pub weight: Rgb,
    /// The pdf to weight this direction with in MIS (the stochastic estimate of
    /// [`Layered::pdf`]; meaningless when `delta`).
    pub pdf: f32,
    pub delta: bool,
}

impl Layered {
    fn top(&self) -> Interface {
        Interface::Dielectric { eta: self.eta, ggx: ggx_of(self.ax, self.ay) }
    }

    fn bottom(&self) -> Interface {
        match self.base {
            Base::Diffuse { r } => Interface::Diffuse { r },
            Base::Conductor { eta, k, ax, ay } => Interface::Conductor { eta, k, ggx: ggx_of(ax, ay) },
        }
    }

    /// f(wo, wi), an unbiased estimate (two-sided: the stack is mirrored for `wo` below).
    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> Rgb {
        let (wo, wi) = coat_side(wo, wi);
        let mode = Mode::Radiance;
        let (top, bottom) = (self.top(), self.bottom());
        // Light enters through the top (the stack is two-sided).
        let enter = top;
        let same = wo.z * wi.z > 0.0;
        let (exit, non_exit) = if same { (top, bottom) } else { (bottom, top) };
        let exit_z = if same { self.thickness } else { 0.0 };
        let ns = self.n_samples.max(1);
        let mut f = if same { enter.f(wo, wi, mode) * ns as f32 } else { Rgb::ZERO };
        let mut rng = walk_rng(wo, wi);
        let has_medium = self.albedo.max_element() > 0.0;
        for _ in 0..ns {
            // Into the layers through the entrance, and the path the light leaves by.
            let (uc, u) = (rng.next_f32(), rng.next_2d());
            let Some(wos) = enter.sample(wo, uc, u, mode, Allow::Transmission).filter(Sample::ok) else {
                continue;
            };
            let (uc, u) = (rng.next_f32(), rng.next_2d());
            let Some(wis) = exit.sample(wi, uc, u, mode.flip(), Allow::Transmission).filter(Sample::ok)
            else {
                continue;
            };
            let mut beta = wos.f * wos.wi.z.abs() / wos.pdf;
            let mut z = self.thickness;
            let mut w = wos.wi;
            for depth in 0..self.max_depth {
                if depth > 3 && beta.max_element() < 0.25 {
                    let q = (1.0 - beta.max_element()).max(0.0);
                    if rng.next_f32() < q {
                        break;
                    }
                    beta /= 1.0 - q;
                }
                if !has_medium {
                    z = if z == self.thickness { 0.0 } else { self.thickness };
                    beta *= tr(self.thickness, w);
                } else {
                    let dz = -(1.0 - rng.next_f32()).ln() * w.z.abs();
                    let zp = if w.z > 0.0 { z + dz } else { z - dz };
                    if zp == z {
                        continue;
                    }
                    if 0.0 < zp && zp < self.thickness {
                        // Scattering in the medium: light toward the exit along wis...
                        let wt = if exit.specular() { 1.0 } else { power(wis.pdf, hg(-w, -wis.wi, self.g)) };
                        f += beta
                            * self.albedo
                            * hg(-w, -wis.wi, self.g)
                            * wt
                            * tr(zp - exit_z, wis.wi)
                            * wis.f
                            / wis.pdf;
                        // ...then a new direction from the phase function.
                        let (wn, p) = hg_sample(-w, self.g, rng.next_2d());
                        if p <= 0.0 || wn.z == 0.0 {
                            continue;
                        }
                        beta *= self.albedo; // (p / pdf = 1 for HG)
                        w = wn;
                        z = zp;
                        if ((z < exit_z && w.z > 0.0) || (z > exit_z && w.z < 0.0)) && !exit.specular() {
                            let f_exit = exit.f(-w, wi, mode);
                            if f_exit.max_element() > 0.0 {
                                let exit_pdf = exit.pdf(wi, -w, Allow::Transmission);
                                let wt = power(p, exit_pdf);
                                f += beta * tr(zp - exit_z, w) * f_exit * wt;
                            }
                        }
                        continue;
                    }
                    z = zp.clamp(0.0, self.thickness);
                }
                if z == exit_z {
                    // Reflection back into the layers at the exit interface.
                    let (uc, u) = (rng.next_f32(), rng.next_2d());
                    let Some(bs) = exit.sample(-w, uc, u, mode, Allow::Reflection).filter(Sample::ok) else {
                        break;
                    };
                    beta *= bs.f * bs.wi.z.abs() / bs.pdf;
                    w = bs.wi;
                } else {
                    if !non_exit.specular() {
                        // Next-event estimation toward the presampled exit direction.
                        let wt = if exit.specular() {
                            1.0
                        } else {
                            power(wis.pdf, non_exit.pdf(-w, -wis.wi, Allow::All))
                        };
                        f += beta
                            * non_exit.f(-w, -wis.wi, mode)
                            * wis.wi.z.abs()
                            * wt
                            * tr(self.thickness, wis.wi)
                            * wis.f
                            / wis.pdf;
                    }
                    let (uc, u) = (rng.next_f32(), rng.next_2d());
                    let Some(bs) = non_exit.sample(-w, uc, u, mode, Allow::Reflection).filter(Sample::ok)
                    else {
                        break;
                    };
                    beta *= bs.f * bs.wi.z.abs() / bs.pdf;
                    w = bs.wi;
                    if !exit.specular() {
                        let f_exit = exit.f(-w, wi, mode);
                        if f_exit.max_element() > 0.0 {
                            let wt = if non_exit.specular() {
                                1.0
                            } else {
                                power(bs.pdf, exit.pdf(wi, -w, Allow::Transmission))
                            };
                            f += beta * tr(self.thickness, bs.wi) * f_exit * wt;
                        }
                    }
                }
            }
        }
        f / ns as f32
    }

    /// A direction by a random walk through the layers.
    pub fn sample(&self, wo: Vec3A, uc: f32, u: Vec2) -> Option<LayeredSample> {
        let flip = wo.z < 0.0;
        let wo = if flip { -wo } else { wo };
        let mode = Mode::Radiance;
        let (top, bottom) = (self.top(), self.bottom());
        let out = |wi: Vec3A| if flip { -wi } else { wi };
        let bs = top.sample(wo, uc, u, mode, Allow::All).filter(Sample::ok)?;
        if !bs.transmission {
            // Reflected by the coat: the walk ends before it starts.
            let weight = bs.f * bs.wi.z.abs() / bs.pdf;
            let pdf = if bs.specular { 0.0 } else { self.pdf(wo, bs.wi) };
            return Some(LayeredSample { wi: out(bs.wi), weight, pdf, delta: bs.specular });
        }
        let mut w = bs.wi;
        let mut specular = bs.specular;
        let mut rng = walk_rng(wo, Vec3A::new(uc, u.x, u.y));
        // f / pdf along the walk (pbrt keeps both, which overflow together on smooth-ish
        // coats; only their ratio is used).
        let mut beta = bs.f * bs.wi.z.abs() / bs.pdf;
        let mut z = self.thickness;
        let has_medium = self.albedo.max_element() > 0.0;
        for depth in 0..self.max_depth {
            let rr = beta.max_element();
            if depth > 3 && rr < 0.25 {
                let q = (1.0 - rr).max(0.0);
                if rng.next_f32() < q {
                    return None;
                }
                beta /= 1.0 - q;
            }
            if w.z == 0.0 {
                return None;
            }
            if has_medium {
                let dz = -(1.0 - rng.next_f32()).ln() * w.z.abs();
                let zp = if w.z > 0.0 { z + dz } else { z - dz };
                if zp == z {
                    return None;
                }
                if 0.0 < zp && zp < self.thickness {
                    let (wn, p) = hg_sample(-w, self.g, rng.next_2d());
                    if p <= 0.0 || wn.z == 0.0 {
                        return None;
                    }
                    beta *= self.albedo; // (the phase function's p / pdf is 1)
                    specular = false;
                    w = wn;
                    z = zp;
                    continue;
                }
                z = zp.clamp(0.0, self.thickness);
            } else {
                z = if z == self.thickness { 0.0 } else { self.thickness };
                beta *= tr(self.thickness, w);
            }
            let interface = if z == 0.0 { bottom } else { top };
            let (uc, u) = (rng.next_f32(), rng.next_2d());
            let bs = interface.sample(-w, uc, u, mode, Allow::All).filter(Sample::ok)?;
            beta *= bs.f / bs.pdf;
            specular &= bs.specular;
            w = bs.wi;
            beta *= w.z.abs();
            if bs.transmission {
                if w.z <= 0.0 {
                    // Out through the base: a coated conductor or diffuse base never transmits.
                    return None;
                }
                if !beta.is_finite() {
                    return None;
                }
                let mis_pdf = if specular { 0.0 } else { self.pdf(wo, w) };
                return Some(LayeredSample { wi: out(w), weight: beta, pdf: mis_pdf, delta: specular });
            }
        }
        None
    }

    /// An estimate of the pdf of `sample`, mixed with a uniform density as pbrt-v4 does (so
    /// that it is never zero where the walk can go).
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        let (wo, wi) = coat_side(wo, wi);
        let mode = Mode::Radiance;
        let (top, bottom) = (self.top(), self.bottom());
        let mut rng = walk_rng(wi, wo);
        let ns = self.n_samples.max(1);
        let mut sum = 0.0;
        if wo.z * wi.z > 0.0 {
            sum += ns as f32 * top.pdf(wo, wi, Allow::Reflection);
            for _ in 0..ns {
                // Transmission through the top, reflection at the base, transmission out.
                let (r_i, t_i) = (bottom, top);
                let (uc, u) = (rng.next_f32(), rng.next_2d());
                let wos = t_i.sample(wo, uc, u, mode, Allow::Transmission);
                let (uc, u) = (rng.next_f32(), rng.next_2d());
                let wis = t_i.sample(wi, uc, u, mode.flip(), Allow::Transmission);
                let (Some(wos), Some(wis)) = (wos.filter(Sample::ok), wis.filter(Sample::ok)) else {
                    continue;
                };
                if t_i.specular() {
                    sum += r_i.pdf(-wos.wi, -wis.wi, Allow::All);
                } else {
                    let (uc, u) = (rng.next_f32(), rng.next_2d());
                    let Some(rs) = r_i.sample(-wos.wi, uc, u, mode, Allow::All).filter(Sample::ok) else {
                        continue;
                    };
                    if r_i.specular() {
                        sum += t_i.pdf(-rs.wi, wi, Allow::All);
                    } else {
                        let r_pdf = r_i.pdf(-wos.wi, -wis.wi, Allow::All);
                        sum += power(wis.pdf, r_pdf) * r_pdf;
                        let t_pdf = t_i.pdf(-rs.wi, wi, Allow::All);
                        sum += power(rs.pdf, t_pdf) * t_pdf;
                    }
                }
            }
        }
        // (An opaque base transmits nothing: the TT term is zero.)
        0.1 / (4.0 * PI) + 0.9 * sum / ns as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::Sampler;

    fn coated(r: f32, eta: f32, alpha: f32) -> Layered {
        Layered {
            eta,
            ax: alpha,
            ay: alpha,
            base: Base::Diffuse { r: Rgb::splat(r) },
            thickness: 1e-6,
            albedo: Rgb::ZERO,
            g: 0.0,
            max_depth: 64,
            n_samples: 1,
        }
    }

    /// The cosine-weighted hemispherical average of the dielectric's reflectance from
    /// outside, F_avg = 2 int F(mu) mu dmu, by the midpoint rule.
    fn fresnel_average(eta: f32) -> f64 {
        let n = 20_000;
        (0..n)
            .map(|i| (i as f64 + 0.5) / n as f64)
            .map(|mu| 2.0 * fr_dielectric(mu as f32, eta) as f64 * mu / n as f64)
            .sum()
    }

    /// The albedo of a Lambertian base of reflectance r under a smooth coat, in closed form:
    /// light that enters, (1 - F(wo)), bounces between base and coat, leaving with the
    /// fraction (1 - F_in) at each meeting of the coat from inside, where
    /// 1 - F_in = (1 - F_avg) / eta^2.
    fn smooth_albedo(cos_o: f32, r: f64, eta: f32) -> f64 {
        let f = fr_dielectric(cos_o, eta) as f64;
        let out = (1.0 - fresnel_average(eta)) / (eta as f64 * eta as f64);
        f + (1.0 - f) * r * out / (1.0 - r * (1.0 - out))
    }

    /// Two independent estimators of the albedo: the mean weight of `sample` and the integral
    /// of `eval` cos over uniformly drawn directions.
    fn albedos(l: &Layered, wo: Vec3A, n: u32) -> (f64, f64) {
        let mut s = Sampler::new(7, 1, 0);
        let (mut by_sample, mut by_eval) = (0.0, 0.0);
        for _ in 0..n {
            if let Some(x) = l.sample(wo, s.next_f32(), s.next_2d()) {
                by_sample += x.weight.x as f64;
            }
            let u = s.next_2d();
            let z = u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * u.y;
            let wi = Vec3A::new(r * phi.cos(), r * phi.sin(), z);
            by_eval += (l.eval(wo, wi).x * z) as f64 * 2.0 * PI as f64;
        }
        (by_sample / n as f64, by_eval / n as f64)
    }

    #[test]
    fn smooth_coat_over_diffuse_has_the_closed_form_albedo() {
        for (r, eta) in [(0.58, 1.5), (1.0, 1.5), (0.3, 1.33)] {
            let l = coated(r, eta, 0.0);
            for cos_o in [0.95f32, 0.5, 0.2] {
                let wo = Vec3A::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
                let want = smooth_albedo(cos_o, r as f64, eta);
                // The specular reflection is a delta, which `eval` does not hold.
                let want_eval = want - fr_dielectric(cos_o, eta) as f64;
                let (s, e) = albedos(&l, wo, 200_000);
                assert!((s - want).abs() < 0.01 * want, "r {r} eta {eta} cos {cos_o}: sample {s} vs {want}");
                assert!(
                    (e - want_eval).abs() < 0.015 * want_eval,
                    "r {r} eta {eta} cos {cos_o}: eval {e} vs {want_eval}"
                );
            }
        }
    }

    /// Rough coats have no closed form: `eval` and `sample` (two independent random walks)
    /// must agree, never create energy, and a white base under a clear coat loses only what
    /// single-scattering microfacets lose, which grows with roughness and vanishes as the
    /// coat becomes smooth. (pbrt-v4's own `f` weights its exit-side next-event estimate with
    /// the pdf of the reverse direction, which makes it 8% brighter than its `Sample_f` at
    /// alpha 0.3 here; Prism weights with the density the direction was drawn from.)
    #[test]
    fn rough_coat_eval_and_sample_agree_and_conserve_energy() {
        let mut white = vec![];
        for (r, alpha) in [(1.0, 0.002), (1.0, 0.05), (1.0, 0.3), (0.58, 0.1), (0.58, 0.6)] {
            let l = coated(r, 1.5, alpha);
            for cos_o in [0.8f32, 0.4] {
                let wo = Vec3A::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
                let (s, e) = albedos(&l, wo, 200_000);
                assert!(s.is_finite() && e.is_finite(), "r {r} alpha {alpha}: {s} {e}");
                if alpha >= 0.05 {
                    // (Near-delta lobes are beyond uniform sampling of `eval`.)
                    assert!(
                        (s - e).abs() < 0.02 * s,
                        "r {r} alpha {alpha} cos {cos_o}: sample {s} vs eval {e}"
                    );
                }
                assert!(s < 1.0 + 0.005, "r {r} alpha {alpha}: albedo {s} > 1");
                if r == 1.0 && cos_o == 0.8 {
                    white.push(s);
                }
            }
        }
        assert!((white[0] - 1.0).abs() < 0.005, "nearly smooth white furnace {white:?}");
        assert!(white[0] > white[1] && white[1] > white[2] && white[1] > 0.95, "{white:?}");
    }

    /// A scattering medium between coat and base (pbrt's `albedo`, `g`, `thickness`): the
    /// two walks agree there too, and a medium that only scatters over a white base under a
    /// nearly smooth coat loses nothing.
    #[test]
    fn scattering_coats_agree_between_eval_and_sample() {
        for (alpha, albedo, r, g) in [(0.2f32, 0.8f32, 0.5f32, 0.3f32), (0.002, 1.0, 1.0, -0.4)] {
            let l = Layered { thickness: 0.5, albedo: Rgb::splat(albedo), g, ..coated(r, 1.5, alpha) };
            let wo = Vec3A::new(0.6, 0.0, 0.8);
            let (s, e) = albedos(&l, wo, 200_000);
            if alpha > 0.01 {
                assert!((s - e).abs() < 0.02 * s, "alpha {alpha}: sample {s} vs eval {e}");
            } else {
                assert!((s - 1.0).abs() < 0.01, "white furnace through a scattering coat: {s}");
            }
        }
    }
}

#[cfg(test)]
mod interface_tests {
    use super::*;
    use prism_core::sampling::Sampler;

    /// For each interface: the mean sample weight equals the integral of f |cos| over the
    /// sphere, the pdf integrates to the probability of a sample, and `sample`'s pdf is `pdf`.
    #[test]
    fn interfaces_sample_what_they_evaluate() {
        let g = Ggx::new(0.3, 0.3, false);
        let cases = [
            Interface::Dielectric { eta: 1.5, ggx: Some(g) },
            Interface::Dielectric { eta: 1.0 / 1.5, ggx: Some(g) },
            Interface::Conductor { eta: Rgb::splat(0.2), k: Rgb::splat(3.0), ggx: Some(g) },
            Interface::Diffuse { r: Rgb::ONE },
        ];
        for (ci, it) in cases.iter().enumerate() {
            for (wz, mode) in [(0.8f32, Mode::Radiance), (-0.6, Mode::Radiance), (0.3, Mode::Importance)] {
                let wo = Vec3A::new((1.0 - wz * wz).sqrt(), 0.0, wz);
                let mut s = Sampler::new(3, 2, 0);
                let n = 400_000;
                let (mut ws, mut wf, mut pint, mut hits, mut bad) = (0.0f64, 0.0f64, 0.0f64, 0u32, 0u32);
                for _ in 0..n {
                    if let Some(x) = it.sample(wo, s.next_f32(), s.next_2d(), mode, Allow::All)
                        && x.pdf > 0.0
                    {
                        ws += (x.f.x * x.wi.z.abs() / x.pdf) as f64;
                        hits += 1;
                        let p = it.pdf(wo, x.wi, Allow::All);
                        if (p - x.pdf).abs() > 1e-3 * x.pdf.max(1e-3) {
                            bad += 1;
                        }
                    }
                    let u = s.next_2d();
                    let z = 1.0 - 2.0 * u.x;
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let phi = 2.0 * PI * u.y;
                    let wi = Vec3A::new(r * phi.cos(), r * phi.sin(), z);
                    wf += (it.f(wo, wi, mode).x * z.abs()) as f64 * 4.0 * PI as f64;
                    pint += it.pdf(wo, wi, Allow::All) as f64 * 4.0 * PI as f64;
                }
                let (ws, wf, pint) = (ws / n as f64, wf / n as f64, pint / n as f64);
                let frac = hits as f64 / n as f64;
                assert!(bad < n / 1000, "case {ci} wz {wz}: {bad} samples whose pdf disagrees");
                assert!((ws - wf).abs() < 0.02 * ws.max(0.05), "case {ci} wz {wz}: sample {ws} vs f {wf}");
                assert!((pint - frac).abs() < 0.02, "case {ci} wz {wz}: pdf integral {pint} vs {frac}");
            }
        }
    }
}
