//! Axis-aligned bounding box and its slab test.

use crate::ray::Ray;
use glam::{Vec3, Vec3A};

/// An axis-aligned box `[min, max]`. [`Aabb::EMPTY`] is the identity of [`Aabb::union`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3A,
    pub max: Vec3A,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb { min: Vec3A::splat(f32::INFINITY), max: Vec3A::splat(f32::NEG_INFINITY) };

    pub fn new(a: impl Into<Vec3A>, b: impl Into<Vec3A>) -> Self {
        let (a, b) = (a.into(), b.into());
        Aabb { min: a.min(b), max: a.max(b) }
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    pub fn union(self, o: Aabb) -> Aabb {
        Aabb { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    /// The common part of two boxes ([`Aabb::is_empty`] when they do not overlap).
    pub fn intersection(self, o: Aabb) -> Aabb {
        Aabb { min: self.min.max(o.min), max: self.max.min(o.max) }
    }

    pub fn union_point(self, p: impl Into<Vec3A>) -> Aabb {
        let p = p.into();
        Aabb { min: self.min.min(p), max: self.max.max(p) }
    }

    pub fn center(&self) -> Vec3A {
        (self.min + self.max) * 0.5
    }

    pub fn extent(&self) -> Vec3A {
        self.max - self.min
    }

    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    pub fn contains(&self, p: Vec3A) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The eight corners, for transforming a box.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (Vec3::from(self.min), Vec3::from(self.max));
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { a.x } else { b.x },
                if i & 2 == 0 { a.y } else { b.y },
                if i & 4 == 0 { a.z } else { b.z },
            )
        })
    }

    pub fn transformed(&self, m: &glam::Affine3A) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        self.corners().iter().fold(Aabb::EMPTY, |b, &c| b.union_point(m.transform_point3(c)))
    }

    /// The slab test: the parametric interval `(t_enter, t_exit)` where the ray is inside the
    /// box, clipped to the ray's own interval, or `None`.
    ///
    /// `inv_dir` is `ray.dir.recip()`. A zero direction component is decided exactly: the ray
    /// is inside that slab for all `t` if its origin is (boundary included), else never. No
    /// `0 * inf = NaN` reaches the comparisons, so the box is closed and the answer does not
    /// depend on operand order.
    #[inline]
    pub fn intersect(&self, ray: &Ray, inv_dir: Vec3A) -> Option<(f32, f32)> {
        let t0 = (self.min - ray.origin) * inv_dir;
        let t1 = (self.max - ray.origin) * inv_dir;
        let zero = ray.dir.cmpeq(Vec3A::ZERO);
        let inside = ray.origin.cmpge(self.min) & ray.origin.cmple(self.max);
        let inf = Vec3A::INFINITY;
        let tnear = Vec3A::select(zero, Vec3A::select(inside, -inf, inf), t0.min(t1));
        let tfar = Vec3A::select(zero, Vec3A::select(inside, inf, -inf), t0.max(t1));
        let enter = ray.t_min.max(tnear.max_element());
        // Rounding in the divisions may shrink the interval by an ulp; grow the exit a little
        // so rays grazing a face are not lost (Ize 2013).
        let exit = ray.t_max.min(tfar.min_element() * (1.0 + 4.0 * f32::EPSILON));
        (enter <= exit).then_some((enter, exit))
    }

    /// Outward unit normal of the face nearest to `p` (for shading a box hit).
    pub fn normal_at(&self, p: Vec3A) -> Vec3A {
        let c = self.center();
        let h = self.extent() * 0.5;
        let d = (p - c) / h.max(Vec3A::splat(f32::MIN_POSITIVE));
        let a = d.abs();
        if a.x >= a.y && a.x >= a.z {
            Vec3A::new(d.x.signum(), 0.0, 0.0)
        } else if a.y >= a.z {
            Vec3A::new(0.0, d.y.signum(), 0.0)
        } else {
            Vec3A::new(0.0, 0.0, d.z.signum())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit(b: &Aabb, o: Vec3A, d: Vec3A) -> Option<(f32, f32)> {
        let r = Ray { origin: o, dir: d, t_min: 0.0, t_max: f32::INFINITY, time: 0.0 };
        b.intersect(&r, d.recip())
    }

    #[test]
    fn slab_test_basic_and_axis_parallel() {
        let b = Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0));
        let (t0, t1) = hit(&b, Vec3A::new(0.0, 0.0, -5.0), Vec3A::Z).unwrap();
        assert!((t0 - 4.0).abs() < 1e-5 && (t1 - 6.0).abs() < 1e-4);
        // Direction with zero components, origin inside the slabs of those axes.
        assert!(hit(&b, Vec3A::new(0.5, 0.5, -5.0), Vec3A::Z).is_some());
        // Zero components, origin outside the x slab: must miss.
        assert!(hit(&b, Vec3A::new(2.0, 0.0, -5.0), Vec3A::Z).is_none());
        // Origin exactly on a slab boundary with a zero component (0 * inf = NaN case).
        assert!(hit(&b, Vec3A::new(1.0, 0.0, -5.0), Vec3A::Z).is_some());
        assert!(hit(&b, Vec3A::new(-1.0, -1.0, -5.0), Vec3A::Z).is_some());
        // Inside: enter is t_min.
        let (t0, _) = hit(&b, Vec3A::ZERO, Vec3A::X).unwrap();
        assert_eq!(t0, 0.0);
        // Behind.
        assert!(hit(&b, Vec3A::new(0.0, 0.0, 5.0), Vec3A::Z).is_none());
    }

    #[test]
    fn union_area_normal() {
        let b = Aabb::EMPTY.union_point(Vec3::ZERO).union_point(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(b.surface_area(), 22.0);
        assert!(Aabb::EMPTY.is_empty());
        assert_eq!(b.union(Aabb::EMPTY), b);
        assert_eq!(b.normal_at(Vec3A::new(1.0, 1.0, 1.5)), Vec3A::X);
    }
}
