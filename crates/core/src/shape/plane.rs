//! Ray-plane intersection, the plane as `A x + B y + C z + D = 0` (section 7.2).

use super::{SurfaceHit, orthonormal_basis};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};

/// The plane `n . p + d = 0` with unit normal `n = (A, B, C)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3A,
    pub d: f32,
}

impl Plane {
    /// From coefficients `A x + B y + C z + D = 0`, normalised so `A^2 + B^2 + C^2 = 1`.
    /// `None` when `(A, B, C)` is zero or not finite.
    pub fn from_coefficients(a: f32, b: f32, c: f32, d: f32) -> Option<Self> {
        let n = Vec3A::new(a, b, c);
        let len = n.length();
        (len > 0.0 && len.is_finite() && d.is_finite()).then(|| Plane { normal: n / len, d: d / len })
    }

    pub fn from_point_normal(p: Vec3A, n: Vec3A) -> Self {
        let n = n.normalize();
        Plane { normal: n, d: -n.dot(p) }
    }

    /// Signed distance of `p` from the plane (positive on the normal's side).
    #[inline]
    pub fn signed_distance(&self, p: Vec3A) -> f32 {
        self.normal.dot(p) + self.d
    }

    /// `t = -(n . o + D) / (n . d)`. A zero denominator (ray parallel to the plane: it misses
    /// or lies in it "edge on") is no hit; a `t` behind the origin is no hit.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray) -> Option<f32> {
        let denom = self.normal.dot(ray.dir);
        if denom == 0.0 {
            return None;
        }
        let t = -(self.normal.dot(ray.origin) + self.d) / denom;
        ray.contains(t).then_some(t)
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let t = self.intersect_t(ray)?;
        let point = ray.at(t);
        let (u, v) = orthonormal_basis(self.normal);
        Some(SurfaceHit { t, point, normal: self.normal, uv: Vec2::new(point.dot(u), point.dot(v)) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_cases() {
        // y = -1, written as 0x + 2y + 0z + 2 = 0 (not normalised on input).
        let p = Plane::from_coefficients(0.0, 2.0, 0.0, 2.0).unwrap();
        let h = p.intersect(&Ray::new(Vec3A::new(0.0, 3.0, 0.0), Vec3A::NEG_Y)).unwrap();
        assert!((h.t - 4.0).abs() < 1e-6);
        assert!((h.point.y + 1.0).abs() < 1e-6);
        // Parallel: no hit, whether above the plane or in it.
        assert!(p.intersect(&Ray::new(Vec3A::new(0.0, 3.0, 0.0), Vec3A::X)).is_none());
        assert!(p.intersect(&Ray::new(Vec3A::new(0.0, -1.0, 0.0), Vec3A::X)).is_none());
        // Behind the origin.
        assert!(p.intersect(&Ray::new(Vec3A::new(0.0, 3.0, 0.0), Vec3A::Y)).is_none());
        // Hit from below counts too (planes are two-sided geometrically).
        let h = p.intersect(&Ray::new(Vec3A::new(0.0, -3.0, 0.0), Vec3A::Y)).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!(Plane::from_coefficients(0.0, 0.0, 0.0, 1.0).is_none());
        assert!(Plane::from_coefficients(f32::NAN, 1.0, 0.0, 1.0).is_none());
        assert!((p.signed_distance(Vec3A::ZERO) - 1.0).abs() < 1e-6);
    }
}
