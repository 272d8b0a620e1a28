//! A flat disc: a plane hit, then a distance test.

use super::{SurfaceHit, orthonormal_basis, plane::Plane};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};
use std::f32::consts::TAU;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub center: Vec3A,
    pub normal: Vec3A,
    pub radius: f32,
}

impl Disc {
    pub fn new(center: impl Into<Vec3A>, normal: impl Into<Vec3A>, radius: f32) -> Self {
        Disc { center: center.into(), normal: normal.into().normalize(), radius }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let plane = Plane::from_point_normal(self.center, self.normal);
        let t = plane.intersect_t(ray)?;
        let point = ray.at(t);
        let r = point - self.center;
        let d2 = r.length_squared();
        if d2 > self.radius * self.radius {
            return None;
        }
        let (u, v) = orthonormal_basis(self.normal);
        let phi = r.dot(v).atan2(r.dot(u)).rem_euclid(TAU);
        Some(SurfaceHit { t, point, normal: self.normal, uv: Vec2::new(phi / TAU, d2.sqrt() / self.radius) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_hit_and_rim() {
        let d = Disc::new(Vec3A::new(0.0, 0.0, -2.0), Vec3A::Z, 1.0);
        let h = d.intersect(&Ray::new(Vec3A::new(0.5, 0.5, 0.0), Vec3A::NEG_Z)).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.uv.y - 0.5f32.sqrt()).abs() < 1e-5);
        assert!(d.intersect(&Ray::new(Vec3A::new(0.8, 0.8, 0.0), Vec3A::NEG_Z)).is_none());
        assert!(d.intersect(&Ray::new(Vec3A::new(0.0, 0.0, 0.0), Vec3A::X)).is_none());
    }
}
