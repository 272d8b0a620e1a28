//! A cone around the local y axis: base of `radius` at y = 0, apex at y = `height`.

use super::{SurfaceHit, solve_quadratic};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};
use std::f32::consts::TAU;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub radius: f32,
    pub height: f32,
    /// Close the base with a disc.
    pub capped: bool,
}

impl Cone {
    /// The implicit form `x^2 + z^2 - k (h - y)^2 = 0`, `k = (r / h)^2`, for `0 <= y <= h`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let (o, d) = (ray.origin, ray.dir);
        let (h, r) = (self.height, self.radius);
        let k = (r / h) * (r / h);
        let yy = h - o.y;
        let a = d.x * d.x + d.z * d.z - k * d.y * d.y;
        let b = o.x * d.x + o.z * d.z + k * yy * d.y;
        let c = o.x * o.x + o.z * o.z - k * yy * yy;
        let mut best: Option<SurfaceHit> = None;
        if let Some((t0, t1)) = solve_quadratic(a, b, c) {
            for t in [t0, t1] {
                let p = o + d * t;
                if ray.contains(t) && p.y >= 0.0 && p.y <= h && best.is_none_or(|b| t < b.t) {
                    let normal = Vec3A::new(p.x, k * (h - p.y), p.z).normalize_or(Vec3A::Y);
                    let u = p.z.atan2(p.x).rem_euclid(TAU) / TAU;
                    best = Some(SurfaceHit { t, point: p, normal, uv: Vec2::new(u, p.y / h) });
                }
            }
        }
        if self.capped && d.y != 0.0 {
            let t = -o.y / d.y;
            let p = o + d * t;
            if ray.contains(t) && p.x * p.x + p.z * p.z <= r * r && best.is_none_or(|b| t < b.t) {
                let uv = Vec2::new(p.x, p.z) / (2.0 * r) + 0.5;
                best = Some(SurfaceHit { t, point: p, normal: Vec3A::NEG_Y, uv });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cone_side_base_and_apex_region() {
        let c = Cone { radius: 1.0, height: 2.0, capped: true };
        // Horizontal ray at y = 1: radius there is 0.5.
        let h = c.intersect(&Ray::new(Vec3A::new(0.0, 1.0, 5.0), Vec3A::NEG_Z)).unwrap();
        assert!((h.t - 4.5).abs() < 1e-5);
        // The normal is perpendicular to the slant direction (0, 2, -1)/sqrt5 at that point.
        assert!(h.normal.dot(Vec3A::new(0.0, 2.0, -1.0)).abs() < 1e-5);
        assert!(h.normal.z > 0.0 && h.normal.y > 0.0);
        let h = c.intersect(&Ray::new(Vec3A::new(0.3, -5.0, 0.0), Vec3A::Y)).unwrap();
        assert!((h.t - 5.0).abs() < 1e-5 && h.normal == Vec3A::NEG_Y);
        // Above the apex (the mirrored nappe must not count).
        assert!(c.intersect(&Ray::new(Vec3A::new(0.0, 3.0, 5.0), Vec3A::NEG_Z)).is_none());
        // Beside the base.
        assert!(c.intersect(&Ray::new(Vec3A::new(0.0, 0.5, 5.0), Vec3A::X)).is_none());
    }
}
