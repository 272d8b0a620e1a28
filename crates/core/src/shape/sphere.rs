//! Ray-sphere intersection (section 7.1).

use super::{SurfaceHit, nearest_root};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3A,
    pub radius: f32,
}

impl Sphere {
    pub fn new(center: impl Into<Vec3A>, radius: f32) -> Self {
        Sphere { center: center.into(), radius }
    }

    /// The notes' quadratic with A = 1 (unit direction), written with half-B:
    /// `t^2 + 2 b t + c = 0`, `b = d . (o - c)`, `c = |o - c|^2 - r^2`.
    ///
    /// Two cheap rejections come before any square root: the origin is outside (`c > 0`)
    /// and the centre is behind it (`b > 0`); or the discriminant is negative. The
    /// discriminant is computed as `r^2 - |oc - b d|^2` (the squared distance from the centre
    /// to the ray's closest point), which keeps its precision when the sphere is far away or
    /// huge, where `b^2 - c` loses every digit to cancellation.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let oc = ray.origin - self.center;
        let b = oc.dot(ray.dir);
        let r2 = self.radius * self.radius;
        let c = oc.length_squared() - r2;
        if c > 0.0 && b > 0.0 {
            return None;
        }
        let perp = oc - ray.dir * b;
        let disc = r2 - perp.length_squared();
        if disc < 0.0 {
            return None;
        }
        let t = nearest_root(b, c, disc, ray.t_min, ray.t_max)?;
        let point = ray.at(t);
        let normal = (point - self.center) / self.radius;
        Some(SurfaceHit { t, point, normal, uv: sphere_uv(normal) })
    }

    /// Whether the cheap discriminant test alone says the infinite line misses.
    #[inline]
    pub fn line_misses(&self, ray: &Ray) -> bool {
        let oc = ray.origin - self.center;
        let b = oc.dot(ray.dir);
        (oc - ray.dir * b).length_squared() > self.radius * self.radius
    }
}

/// Longitude-latitude coordinates of a unit normal, y up: u around, v from bottom to top.
pub fn sphere_uv(n: Vec3A) -> Vec2 {
    let phi = n.z.atan2(n.x);
    let u = 0.5 - phi / (2.0 * PI);
    let v = 0.5 + n.y.clamp(-1.0, 1.0).asin() / PI;
    Vec2::new(u, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hits_front_and_from_inside() {
        let s = Sphere::new(Vec3A::new(0.0, 0.0, -5.0), 1.0);
        let h = s.intersect(&Ray::new(Vec3A::ZERO, Vec3A::NEG_Z)).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5);
        assert!((h.normal - Vec3A::Z).length() < 1e-5);
        // From inside: the far root, normal outward.
        let h = s.intersect(&Ray::new(Vec3A::new(0.0, 0.0, -5.0), Vec3A::X)).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.normal - Vec3A::X).length() < 1e-6);
        // Behind and beside.
        assert!(s.intersect(&Ray::new(Vec3A::ZERO, Vec3A::Z)).is_none());
        assert!(s.intersect(&Ray::new(Vec3A::new(2.0, 0.0, 0.0), Vec3A::NEG_Z)).is_none());
        assert!(s.line_misses(&Ray::new(Vec3A::new(2.0, 0.0, 0.0), Vec3A::NEG_Z)));
    }

    #[test]
    fn respects_interval() {
        let s = Sphere::new(Vec3A::new(0.0, 0.0, -5.0), 1.0);
        let r = Ray::new(Vec3A::ZERO, Vec3A::NEG_Z).with_t_max(3.0);
        assert!(s.intersect(&r).is_none());
        let mut r = Ray::new(Vec3A::ZERO, Vec3A::NEG_Z);
        r.t_min = 4.5;
        assert!((s.intersect(&r).unwrap().t - 6.0).abs() < 1e-5);
    }

    #[test]
    fn far_and_huge_spheres_keep_precision() {
        // A unit sphere 1e4 away: b^2 - c would cancel to garbage in f32.
        let s = Sphere::new(Vec3A::new(0.0, 0.0, -1.0e4), 1.0);
        let h = s.intersect(&Ray::new(Vec3A::new(0.5, 0.0, 0.0), Vec3A::NEG_Z)).unwrap();
        let expected = 1.0e4 - (1.0f64 - 0.25).sqrt();
        assert!(((h.t as f64) - expected).abs() < 2e-3, "t = {}", h.t);
        // A planet-sized sphere seen from just above its surface.
        let r = 6.4e6;
        let s = Sphere::new(Vec3A::new(0.0, -r, 0.0), r);
        let h = s.intersect(&Ray::new(Vec3A::new(0.0, 10.0, 0.0), Vec3A::NEG_Y)).unwrap();
        assert!((h.t - 10.0).abs() < 1.0, "t = {}", h.t);
    }

    proptest! {
        #[test]
        fn hit_points_lie_on_the_sphere(
            cx in -10f32..10.0, cy in -10f32..10.0, cz in -10f32..10.0, r in 0.1f32..5.0,
            dx in -1f32..1.0, dy in -1f32..1.0, dz in -1f32..1.0,
        ) {
            prop_assume!(Vec3A::new(dx, dy, dz).length() > 0.1);
            let s = Sphere::new(Vec3A::new(cx, cy, cz), r);
            let ray = Ray::new(Vec3A::ZERO, Vec3A::new(dx, dy, dz));
            if let Some(h) = s.intersect(&ray) {
                prop_assert!(((h.point - s.center).length() - r).abs() < 1e-3 * (1.0 + r));
                prop_assert!(h.t >= 0.0);
            } else {
                // A miss must really be a miss: distance from centre to the ray's half-line.
                let t = s.center.dot(ray.dir).max(0.0);
                let d = (ray.at(t) - s.center).length();
                prop_assert!(d >= r * (1.0 - 1e-4) || s.center.length() < r);
            }
        }
    }
}
