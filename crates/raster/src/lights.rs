//! The lights a rasterizer can use without shadow rays: the scene's point, spot and
//! directional lights, and (optionally) each emissive object as a point source.
//!
//! A rasterizer has no way to sample an area light's surface per pixel, but far from a small
//! emitter its radiant intensity in direction w is its radiance times its projected area,
//! `L * A_perp(w)`, so it lights the scene like a point light at its centroid. Without this,
//! scenes lit only by emitters (the Cornell box) would rasterize black.

use glam::Vec3A;
use prism_core::Rgb;
use prism_scene::Light;

/// An emissive object seen from afar: a point at its area-weighted centroid radiating
/// `radiance * projected_area(w)` W/sr in direction w.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitter {
    pub position: Vec3A,
    /// Sum of the triangles' area-weighted unit normals: for a flat emitter its length is the
    /// area, for a closed one it is zero.
    pub normal_area: Vec3A,
    /// Total area.
    pub area: f32,
    pub radiance: Rgb,
    pub two_sided: bool,
    /// The direction-independent part of the projected area, `(area - |normal_area|) / 4`
    /// (see [`Emitter::new`]).
    pub isotropic: f32,
}

impl Emitter {
    pub fn new(position: Vec3A, normal_area: Vec3A, area: f32, radiance: Rgb, two_sided: bool) -> Emitter {
        let isotropic = (area - normal_area.length()).max(0.0) * 0.25;
        Emitter { position, normal_area, area, radiance, two_sided, isotropic }
    }

    /// Area seen from direction `w` (unit, from the emitter outward). Flat: `|N| cos` (one
    /// side, or both); closed convex: a quarter of the area (the mean projection) whatever
    /// the direction; in between, the two parts mixed by how flat the emitter is.
    #[inline]
    pub fn projected_area(&self, w: Vec3A) -> f32 {
        let flat = self.normal_area.dot(w);
        let flat = if self.two_sided { flat.abs() } else { flat.max(0.0) };
        self.isotropic + flat
    }
}

/// A light as the rasterizer's shading sees it.
#[derive(Clone, Debug, PartialEq)]
pub enum RasterLight {
    Scene(Light),
    Emitter(Emitter),
}

impl RasterLight {
    /// The unit direction from `p` toward the light and the irradiance it delivers to a
    /// surface facing it (the light's colour in Appendix C, before the cosine).
    #[inline]
    pub fn incident(&self, p: Vec3A) -> (Vec3A, Rgb) {
        match self {
            RasterLight::Scene(l) => {
                let (wi, _, e) = l.incident(p);
                (wi, e)
            }
            RasterLight::Emitter(em) => {
                let d = em.position - p;
                let r2 = d.length_squared();
                if r2 <= 0.0 || !r2.is_finite() {
                    return (Vec3A::ZERO, Rgb::ZERO);
                }
                let wi = d / r2.sqrt();
                (wi, em.radiance * (em.projected_area(-wi) / r2))
            }
        }
    }
}

/// Lanes of point lights: the sum over them at a pixel is one loop of fixed length over
/// arrays, written for the compiler to vectorise (rooms lit by several lamps spend most of
/// their frame there). All eight lanes are summed however few lights there are: four for
/// the model world's one light measured no faster.
pub const LANES: usize = 8;

/// A frame's lights for shading: the point lights (up to [`LANES`]) as lanes, the others
/// as they are.
#[derive(Clone, Debug, Default)]
pub struct LightSet {
    /// Position and intensity of each lane (unused lanes are dark and far: they add zero).
    pub(crate) x: [f32; LANES],
    pub(crate) y: [f32; LANES],
    pub(crate) z: [f32; LANES],
    pub(crate) r: [f32; LANES],
    pub(crate) g: [f32; LANES],
    pub(crate) b: [f32; LANES],
    /// Point lights in lanes.
    pub(crate) points: usize,
    pub(crate) others: Vec<RasterLight>,
}

impl LightSet {
    pub fn new(lights: &[RasterLight]) -> LightSet {
        let mut s = LightSet { x: [1e30; LANES], ..Default::default() };
        for l in lights {
            match l {
                RasterLight::Scene(Light::Point { position, intensity })
                    if s.points < LANES
                        && intensity.max_element() > 0.0
                        && intensity.is_finite()
                        && position.is_finite() =>
                {
                    let k = s.points;
                    (s.x[k], s.y[k], s.z[k]) = (position.x, position.y, position.z);
                    (s.r[k], s.g[k], s.b[k]) = (intensity.x, intensity.y, intensity.z);
                    s.points += 1;
                }
                _ => s.others.push(l.clone()),
            }
        }
        s
    }

    /// Whether no light depends on the point it lights (directional lights only).
    pub fn uniform(&self) -> bool {
        self.points == 0
            && self.others.iter().all(|l| matches!(l, RasterLight::Scene(Light::Directional { .. })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emitter_intensity_follows_projected_area() {
        // A one-sided unit square facing down at y = 1.
        let e = Emitter::new(Vec3A::Y, Vec3A::NEG_Y, 1.0, Rgb::splat(2.0), false);
        let l = RasterLight::Emitter(e);
        let (wi, irr) = l.incident(Vec3A::new(0.0, -1.0, 0.0));
        assert!((wi - Vec3A::Y).length() < 1e-6);
        assert!((irr - Rgb::splat(2.0 / 4.0)).abs().max_element() < 1e-6);
        // 45 degrees off the axis: cos 45 / r^2 with r^2 = 2.
        let (_, irr) = l.incident(Vec3A::new(1.0, 0.0, 0.0));
        assert!((irr.x - 2.0 * std::f32::consts::FRAC_1_SQRT_2 / 2.0).abs() < 1e-5);
        // Above it (its back): nothing; two-sided: as much as below.
        assert_eq!(l.incident(Vec3A::new(0.0, 3.0, 0.0)).1, Rgb::ZERO);
        let two = RasterLight::Emitter(Emitter::new(Vec3A::Y, Vec3A::NEG_Y, 1.0, Rgb::splat(2.0), true));
        assert!((two.incident(Vec3A::new(0.0, 3.0, 0.0)).1.x - 0.5).abs() < 1e-6);
        // A closed emitter (a sphere of radius r): L pi r^2 / d^2 in every direction.
        let r = 0.5f32;
        let s =
            Emitter::new(Vec3A::Y, Vec3A::ZERO, 4.0 * std::f32::consts::PI * r * r, Rgb::splat(2.0), false);
        let (_, irr) = RasterLight::Emitter(s).incident(Vec3A::new(0.0, 1.0, 2.0));
        assert!((irr.x - 2.0 * std::f32::consts::PI * r * r / 4.0).abs() < 1e-5);
    }
}
