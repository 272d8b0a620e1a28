//! The anisotropic Trowbridge-Reitz (GGX) microfacet distribution, as pbrt-v4 and Mitsuba 3
//! define it: `alpha_x` along the frame's x axis, `alpha_y` along y, normals sampled among
//! those visible from a direction (Heitz 2018).
//!
//! Two masking-shadowing terms are in use and both are kept, because the two renderers a
//! user compares with disagree: pbrt-v4 uses Smith's height-correlated form
//! `1 / (1 + Lambda(wo) + Lambda(wi))`, Mitsuba 3 the separable product `G1(wo) G1(wi)`.
//! They differ by a few percent at grazing angles, enough to fail a pointwise check.

use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

/// Below this roughness pbrt-v4 treats a surface as perfectly smooth (`EffectivelySmooth`).
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// An anisotropic GGX distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    pub ax: f32,
    pub ay: f32,
    /// Smith's separable masking (Mitsuba 3) instead of the height-correlated one (pbrt-v4).
    pub separable: bool,
}

impl Ggx {
    pub fn new(ax: f32, ay: f32, separable: bool) -> Self {
        Ggx { ax: ax.max(1e-4), ay: ay.max(1e-4), separable }
    }

    /// Whether the surface is a mirror for all practical purposes (delta scattering).
    pub fn smooth(ax: f32, ay: f32) -> bool {
        ax.max(ay) < SMOOTH_ALPHA
    }

    /// D(wm), the density of microfacet normals per unit projected area.
    #[inline]
    pub fn d(&self, wm: Vec3A) -> f32 {
        let (x, y) = (wm.x / self.ax, wm.y / self.ay);
        // (x/ax)^2 + (y/ay)^2 + z^2 from the unit normal, the stable form of 1 + tan^2 e.
        let s = x * x + y * y + wm.z * wm.z;
        if s <= 0.0 || wm.z <= 0.0 {
            return 0.0;
        }
        1.0 / (PI * self.ax * self.ay * s * s)
    }

    /// Smith's Lambda(w).
    #[inline]
    pub fn lambda(&self, w: Vec3A) -> f32 {
        let c2 = w.z * w.z;
        if c2 <= 0.0 {
            return f32::INFINITY;
        }
        let a2t2 = ((self.ax * w.x).powi(2) + (self.ay * w.y).powi(2)) / c2;
        0.5 * ((1.0 + a2t2).sqrt() - 1.0)
    }

    #[inline]
    pub fn g1(&self, w: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Masking-shadowing of the pair.
    #[inline]
    pub fn g(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if self.separable {
            self.g1(wo) * self.g1(wi)
        } else {
            1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
        }
    }

    /// The density of visible normals seen from `w`: G1(w) max(0, w.wm) D(wm) / |cos w|,
    /// the pdf of [`Ggx::sample_wm`].
    #[inline]
    pub fn pdf_wm(&self, w: Vec3A, wm: Vec3A) -> f32 {
        let c = w.z.abs();
        if c == 0.0 {
            return 0.0;
        }
        self.g1(w) / c * self.d(wm) * w.dot(wm).abs()
    }

    /// A normal visible from `w` (either hemisphere; the normal is in the upper one).
    pub fn sample_wm(&self, w: Vec3A, u: Vec2) -> Vec3A {
        // A uniform point on the disc.
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        self.visible_normal(w, Vec2::new(r * phi.cos(), r * phi.sin()))
    }

    /// The visible normal that the point `p` of the unit disc maps to (the map of
    /// [`Ggx::sample_wm`], which feeds it a uniform point; quadratures over the disc feed it
    /// their own nodes).
    pub fn visible_normal(&self, w: Vec3A, p: Vec2) -> Vec3A {
        let mut wh = Vec3A::new(self.ax * w.x, self.ay * w.y, w.z).normalize();
        if wh.z < 0.0 {
            wh = -wh;
        }
        let t1 = if wh.z < 0.99999 { Vec3A::Z.cross(wh).normalize() } else { Vec3A::X };
        let t2 = wh.cross(t1);
        // The disc point, its y squeezed onto the visible half.
        let px = p.x;
        let h = (1.0 - px * px).max(0.0).sqrt();
        let s = 0.5 * (1.0 + wh.z);
        let py = (1.0 - s) * h + s * p.y;
        let pz = (1.0 - px * px - py * py).max(0.0).sqrt();
        let nh = t1 * px + t2 * py + wh * pz;
        Vec3A::new(self.ax * nh.x, self.ay * nh.y, nh.z.max(1e-6)).normalize()
    }
}

/// Mirror `w` about `n`.
#[inline]
pub fn reflect(w: Vec3A, n: Vec3A) -> Vec3A {
    2.0 * w.dot(n) * n - w
}

/// Refract `w` (pointing away from the surface) through the surface of normal `n` with
/// relative index `eta` = inside / outside, where `n` points outside. Returns the direction
/// and the index ratio across it (`eta`, or `1 / eta` from inside), or `None` at total
/// internal reflection.
#[inline]
pub fn refract(w: Vec3A, n: Vec3A, eta: f32) -> Option<(Vec3A, f32)> {
    // The optics' Snell's law, for the incident direction -w and the normal on w's side.
    let (n, eta) = if n.dot(w) < 0.0 { (-n, 1.0 / eta) } else { (n, eta) };
    crate::optics::refract(-w, n, 1.0 / eta).map(|t| (t, eta))
}
