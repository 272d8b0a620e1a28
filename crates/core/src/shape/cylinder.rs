//! A cylinder around the local y axis, optionally closed by caps.

use super::{SurfaceHit, solve_quadratic};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};
use std::f32::consts::TAU;

/// `x^2 + z^2 = radius^2` for `y_min <= y <= y_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub radius: f32,
    pub y_min: f32,
    pub y_max: f32,
    pub capped: bool,
}

impl Cylinder {
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let (o, d) = (ray.origin, ray.dir);
        let mut best: Option<SurfaceHit> = None;
        let mut consider = |t: f32, normal: Vec3A, uv: Vec2| {
            if ray.contains(t) && best.is_none_or(|b| t < b.t) {
                best = Some(SurfaceHit { t, point: ray.at(t), normal, uv });
            }
        };
        let a = d.x * d.x + d.z * d.z;
        if a > 0.0 {
            let b = o.x * d.x + o.z * d.z;
            let c = o.x * o.x + o.z * o.z - self.radius * self.radius;
            if let Some((t0, t1)) = solve_quadratic(a, b, c) {
                for t in [t0, t1] {
                    let p = o + d * t;
                    if p.y >= self.y_min && p.y <= self.y_max {
                        let n = Vec3A::new(p.x, 0.0, p.z) / self.radius;
                        let u = p.z.atan2(p.x).rem_euclid(TAU) / TAU;
                        consider(t, n, Vec2::new(u, (p.y - self.y_min) / (self.y_max - self.y_min)));
                    }
                }
            }
        }
        if self.capped && d.y != 0.0 {
            for (y, ny) in [(self.y_min, -1.0), (self.y_max, 1.0)] {
                let t = (y - o.y) / d.y;
                let p = o + d * t;
                let r2 = p.x * p.x + p.z * p.z;
                if r2 <= self.radius * self.radius {
                    consider(t, Vec3A::new(0.0, ny, 0.0), Vec2::new(p.x, p.z) / (2.0 * self.radius) + 0.5);
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_caps_and_inside() {
        let c = Cylinder { radius: 1.0, y_min: -1.0, y_max: 1.0, capped: true };
        let h = c.intersect(&Ray::new(Vec3A::new(0.0, 0.0, 5.0), Vec3A::NEG_Z)).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5 && (h.normal - Vec3A::Z).length() < 1e-5);
        let h = c.intersect(&Ray::new(Vec3A::new(0.2, 5.0, 0.0), Vec3A::NEG_Y)).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5 && h.normal == Vec3A::Y);
        let h = c.intersect(&Ray::new(Vec3A::ZERO, Vec3A::X)).unwrap();
        assert!((h.t - 1.0).abs() < 1e-5);
        // Above the top, going sideways: miss. Open tube seen along its axis: miss.
        assert!(c.intersect(&Ray::new(Vec3A::new(0.0, 2.0, 5.0), Vec3A::NEG_Z)).is_none());
        let open = Cylinder { capped: false, ..c };
        assert!(open.intersect(&Ray::new(Vec3A::new(0.2, 5.0, 0.0), Vec3A::NEG_Y)).is_none());
        // Grazing slanted ray through the open end hits the inside wall.
        let h = open.intersect(&Ray::new(Vec3A::new(0.0, 3.0, 0.0), Vec3A::new(1.0, -2.0, 0.0))).unwrap();
        assert!((h.point.x - 1.0).abs() < 1e-4 && (h.point.y - 1.0).abs() < 1e-4);
    }
}
