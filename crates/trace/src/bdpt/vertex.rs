//! A vertex of a camera or light subpath, with what connecting it and weighting the
//! connection need: its throughput, and the densities (per unit area, or per unit solid
//! angle at infinity) with which either end's sampling would have produced it.

use crate::bsdf::{Bsdf, Lobe};
use crate::media::henyey_greenstein;
use crate::medium_stack::MediumStack;
use glam::Vec3A;
use prism_core::Rgb;
use prism_core::ray::offset_origin;
use prism_core::shape::orthonormal_basis;

/// Which light a light vertex belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// One of the area lights (`Emitters`).
    Area,
    /// The environment map.
    Env,
    /// Scene light `i`: a point, spot or directional light.
    Delta(u32),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Camera,
    /// A point on a light. Area lights keep their normal in `ng`; for the environment and
    /// directional lights `ng` is the unit direction from the scene toward the light.
    Light(Source),
    /// A directional light (delta in direction), among the `Light` vertices.
    Surface,
    Medium,
    /// A camera path that left the scene along `ng`.
    Escaped,
}

/// Whether a light scatters radiance (camera paths) or importance (light paths); they
/// differ at refraction, whose radiance scaling only radiance takes, and at shading
/// normals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Radiance,
    Importance,
}

#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    pub kind: Kind,
    pub p: Vec3A,
    /// The geometric normal on the side of the local frame (see `frame`); a light's normal;
    /// a direction for vertices at infinity.
    pub ng: Vec3A,
    /// The surface's outward geometric normal, as found (which side a crossing enters).
    pub ng_out: Vec3A,
    /// The shading frame (z: the shading normal, facing the arriving path unless the
    /// surface refracts).
    pub frame: [Vec3A; 3],
    /// Unit direction toward the previous vertex.
    pub wo: Vec3A,
    pub bsdf: Bsdf,
    /// A medium vertex's phase asymmetry.
    pub g: f32,
    /// Throughput from the subpath's start up to here.
    pub beta: Rgb,
    /// Density of this vertex by the subpath's own sampling, and by sampling from the
    /// other end (the next vertex on its path), per unit area.
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    /// Scattered by a delta lobe: no connection can reach it.
    pub delta: bool,
    /// Radiance emitted toward `wo` (a surface that glows, an escaped ray's environment).
    pub le: Rgb,
    /// The density per unit area with which light paths start here (0: the surface is not
    /// sampled as a light), and whether that light emits from both sides.
    pub emit_pdf: f32,
    pub two_sided: bool,
    /// The media on the side the path arrived from, and the medium the surface encloses.
    pub media: MediumStack,
    pub interior: Option<u32>,
}

impl Vertex {
    /// A vertex with no scattering, for endpoints.
    pub fn endpoint(kind: Kind, p: Vec3A, ng: Vec3A, beta: Rgb, pdf_fwd: f32, media: MediumStack) -> Self {
        Vertex {
            kind,
            p,
            ng,
            ng_out: ng,
            frame: [Vec3A::X, Vec3A::Y, ng],
            wo: Vec3A::ZERO,
            bsdf: Bsdf::new(&[]),
            g: 0.0,
            beta,
            pdf_fwd,
            pdf_rev: 0.0,
            delta: false,
            le: Rgb::ZERO,
            emit_pdf: 0.0,
            two_sided: false,
            media,
            interior: None,
        }
    }

    /// A point in a medium, reached travelling along `-wo`.
    pub fn medium(p: Vec3A, wo: Vec3A, g: f32, beta: Rgb, media: MediumStack) -> Self {
        Vertex { wo, g, ..Vertex::endpoint(Kind::Medium, p, Vec3A::ZERO, beta, 0.0, media) }
    }

    /// The local frame around shading normal `ns`.
    pub fn frame_of(ns: Vec3A) -> [Vec3A; 3] {
        let (tx, ty) = orthonormal_basis(ns);
        [tx, ty, ns]
    }

    #[inline]
    pub fn on_surface(&self) -> bool {
        matches!(self.kind, Kind::Surface | Kind::Light(Source::Area))
    }

    /// At infinity: `ng` is then a direction (toward the light).
    #[inline]
    pub fn infinite(&self, directional: bool) -> bool {
        matches!(self.kind, Kind::Escaped | Kind::Light(Source::Env)) || directional
    }

    #[inline]
    fn local(&self, v: Vec3A) -> Vec3A {
        let [x, y, z] = self.frame;
        Vec3A::new(v.dot(x), v.dot(y), v.dot(z))
    }

    /// The BSDF's value f(wo, wi) for world directions (the phase function in a medium),
    /// zero where the geometric and shading normals disagree about which side `wi` is on.
    /// For importance, refraction drops the radiance scaling (n_o / n_i)^2.
    pub fn f(&self, wo: Vec3A, wi: Vec3A, mode: Mode) -> Rgb {
        match self.kind {
            Kind::Surface => {
                let (wo_l, wi_l) = (self.local(wo), self.local(wi));
                let transmits = wo_l.z * wi_l.z < 0.0;
                if (wi.dot(self.ng) * wo.dot(self.ng) < 0.0) != transmits {
                    return Rgb::ZERO;
                }
                let f = self.bsdf.eval(wo_l, wi_l);
                if mode == Mode::Importance && transmits { f * adjoint_scale(&self.bsdf, wo_l) } else { f }
            }
            Kind::Medium => Rgb::splat(henyey_greenstein(-wo.dot(wi), self.g)),
            _ => Rgb::ZERO,
        }
    }

    /// The density per unit solid angle of scattering toward `wi` having arrived from
    /// `wo` (world directions).
    pub fn pdf_dir(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        match self.kind {
            Kind::Surface => self.bsdf.pdf(self.local(wo), self.local(wi)),
            Kind::Medium => henyey_greenstein(-wo.dot(wi), self.g),
            _ => 0.0,
        }
    }

    /// |cos| between `w` and the shading normal (1 off surfaces).
    #[inline]
    pub fn cos_shading(&self, w: Vec3A) -> f32 {
        if self.kind == Kind::Surface { w.dot(self.frame[2]).abs() } else { 1.0 }
    }

    /// Where a ray toward direction `d` leaves this vertex: off the surface on the side
    /// of `d`, and in the media on that side.
    pub fn leave(&self, d: Vec3A) -> (Vec3A, MediumStack) {
        if !self.on_surface() {
            return (self.p, self.media);
        }
        let towards_wo = d.dot(self.ng_out) * self.wo.dot(self.ng_out) >= 0.0;
        let side = if d.dot(self.ng_out) >= 0.0 { self.ng_out } else { -self.ng_out };
        let media = match self.interior {
            Some(m) if !towards_wo && self.kind == Kind::Surface => {
                self.media.crossed(m, d.dot(self.ng_out) < 0.0)
            }
            _ => self.media,
        };
        (offset_origin(self.p, side), media)
    }
}

/// The factor (n_i / n_o)^2 that turns a refracting lobe's radiance value into its
/// adjoint's: `Dielectric` and `RoughDielectric` scale by (n_o / n_i)^2, with `eta` the
/// inside over the outside index and the outside where the local z is positive.
#[inline]
fn adjoint_scale(bsdf: &Bsdf, wo_l: Vec3A) -> f32 {
    for l in bsdf.lobes() {
        if let Lobe::Dielectric { eta, .. } | Lobe::RoughDielectric { eta, .. } = *l {
            let e2 = eta * eta;
            return if wo_l.z > 0.0 { e2 } else { 1.0 / e2 };
        }
    }
    1.0
}

/// The adjoint scale of a sampled transmission, for the light path's throughput.
#[inline]
pub fn adjoint_scale_sampled(bsdf: &Bsdf, wo_l: Vec3A, wi_l: Vec3A) -> f32 {
    if wo_l.z * wi_l.z < 0.0 { adjoint_scale(bsdf, wo_l) } else { 1.0 }
}

/// The density of reaching `next` from `from` by a direction drawn with solid-angle
/// density `pdf_dir`, per unit area at `next` (per solid angle when it lies at infinity).
#[inline]
pub fn to_area(pdf_dir: f32, from: Vec3A, next: &Vertex, next_infinite: bool) -> f32 {
    if next_infinite {
        return pdf_dir;
    }
    let d = next.p - from;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return 0.0;
    }
    let mut pdf = pdf_dir / d2;
    if next.on_surface() {
        pdf *= next.ng.dot(d).abs() / d2.sqrt();
    }
    pdf
}
