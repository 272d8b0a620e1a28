//! A ray R(t) = origin + t * direction (section 7), with its valid interval and a time.

use glam::Vec3A;

/// A ray with a unit direction, so `t` is distance. Hits count for `t_min <= t <= t_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3A,
    /// Unit length: the intersection routines rely on it (the sphere's A = 1).
    pub dir: Vec3A,
    pub t_min: f32,
    pub t_max: f32,
    /// Time within the shutter interval, for motion blur.
    pub time: f32,
}

impl Ray {
    /// A ray from `origin` along `dir` (normalised here), over (0, infinity), at time 0.
    #[inline]
    pub fn new(origin: impl Into<Vec3A>, dir: impl Into<Vec3A>) -> Self {
        Ray {
            origin: origin.into(),
            dir: dir.into().normalize(),
            t_min: 0.0,
            t_max: f32::INFINITY,
            time: 0.0,
        }
    }

    /// A segment from `from` to `to`, excluding a relative margin at both ends: the shadow
    /// feeler toward a light at `to`.
    #[inline]
    pub fn between(from: Vec3A, to: Vec3A) -> Self {
        let d = to - from;
        let len = d.length();
        Ray { origin: from, dir: d / len, t_min: 0.0, t_max: len * (1.0 - 1e-4), time: 0.0 }
    }

    #[inline]
    pub fn with_time(mut self, time: f32) -> Self {
        self.time = time;
        self
    }

    #[inline]
    pub fn with_t_max(mut self, t_max: f32) -> Self {
        self.t_max = t_max;
        self
    }

    #[inline]
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.dir * t
    }

    /// Whether `t` lies in the ray's valid interval.
    #[inline]
    pub fn contains(&self, t: f32) -> bool {
        t >= self.t_min && t <= self.t_max
    }
}

/// Move a surface point off the surface along `n` by an amount that scales with the point's
/// magnitude, so secondary rays neither re-hit their own surface nor skip thin gaps.
///
/// The offset is a few ulps of the largest coordinate (after Wächter and Binder, Ray Tracing
/// Gems ch. 6), not a fixed epsilon: it works at 1e-3 and at 1e6 scene units alike.
#[inline]
pub fn offset_origin(p: Vec3A, n: Vec3A) -> Vec3A {
    let scale = p.abs().max_element().max(1.0);
    p + n * (scale * 2e-5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_basics() {
        let r = Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 0.0, 2.0));
        assert!((r.dir.length() - 1.0).abs() < 1e-6);
        assert_eq!(r.at(3.0), Vec3A::new(0.0, 0.0, 3.0));
        assert!(!r.contains(-1.0));
        let s = Ray::between(Vec3A::ZERO, Vec3A::new(4.0, 0.0, 0.0));
        assert!(s.t_max < 4.0 && s.t_max > 3.99);
        let p = Vec3A::splat(1e6);
        assert!(offset_origin(p, Vec3A::X).x > p.x);
    }
}
