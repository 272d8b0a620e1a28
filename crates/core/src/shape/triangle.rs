//! Watertight ray-triangle intersection (Woop, Benthin and Wald, JCGT 2013).
//!
//! The ray is sheared so it runs along +z through the origin; the triangle's 2D edge
//! functions are then evaluated on the transformed vertices. Because each edge function only
//! depends on the edge's two endpoints (in the same order for both triangles that share it),
//! a ray cannot slip between two triangles through their common edge. Edge functions that
//! come out exactly zero are recomputed in f64, as the paper prescribes.

use crate::ray::Ray;
use glam::{Vec3, Vec3A};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub v: [Vec3A; 3],
}

/// A hit with barycentric weights `b` of the three vertices (they sum to 1), for
/// interpolating normals, uvs and colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    pub t: f32,
    pub b: [f32; 3],
}

/// The per-ray part of the watertight test, computed once and reused for every triangle.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    pub origin: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
    pub t_min: f32,
    pub t_max: f32,
}

impl WatertightRay {
    pub fn new(ray: &Ray) -> Self {
        let ([kx, ky, kz], [sx, sy, sz]) = watertight_shear(ray.dir);
        WatertightRay { origin: ray.origin, kx, ky, kz, sx, sy, sz, t_min: ray.t_min, t_max: ray.t_max }
    }
}

/// The watertight test's shear for direction `d`: the axes `[kx, ky, kz]` (kz the dominant
/// one; kx, ky the next two, swapped when `d[kz] < 0` to keep the winding) and
/// `[sx, sy, sz] = [d[kx] / d[kz], d[ky] / d[kz], 1 / d[kz]]`. Chosen without branches or
/// indexed `Vec3A` reads (whose matches compile to branches): ray directions are random to
/// the branch predictor. The SIMD triangle packets of `prism-accel` share it.
#[inline(always)]
pub fn watertight_shear(d: Vec3A) -> ([usize; 3], [f32; 3]) {
    let a = d.abs();
    let x_max = (a.x >= a.y) & (a.x >= a.z);
    let y_max = a.y >= a.z;
    let kz = (!x_max) as usize * (1 + (!y_max) as usize);
    let da = [d.x, d.y, d.z, 0.0];
    let dz = da[kz & 3];
    // (kz + 1) % 3 and (kz + 2) % 3, swapped when the dominant component is negative.
    let (next, prev) = ([1usize, 2, 0, 0][kz & 3], [2usize, 0, 1, 0][kz & 3]);
    let neg = dz < 0.0;
    let kx = if neg { prev } else { next };
    let ky = if neg { next } else { prev };
    ([kx, ky, kz], [da[kx & 3] / dz, da[ky & 3] / dz, 1.0 / dz])
}

impl Triangle {
    pub fn new(a: impl Into<Vec3A>, b: impl Into<Vec3A>, c: impl Into<Vec3A>) -> Self {
        Triangle { v: [a.into(), b.into(), c.into()] }
    }

    pub fn from_array(v: [Vec3; 3]) -> Self {
        Triangle { v: v.map(Vec3A::from) }
    }

    pub fn area(&self) -> f32 {
        0.5 * (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0]).length()
    }

    /// Unit geometric normal by the right-hand rule of the vertex order.
    pub fn normal(&self) -> Vec3A {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0]).normalize_or_zero()
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<TriangleHit> {
        self.intersect_watertight(&WatertightRay::new(ray))
    }

    /// Both faces are hit (culling is the caller's choice, from the normal).
    #[inline]
    pub fn intersect_watertight(&self, r: &WatertightRay) -> Option<TriangleHit> {
        // The axes are picked by array index, not `Vec3A` indexing, which compiles to branches
        // that random ray directions mispredict (`& 3` keeps the index provably in bounds).
        let (kx, ky, kz) = (r.kx & 3, r.ky & 3, r.kz & 3);
        let rel = |v: Vec3A| {
            let d = v - r.origin;
            [d.x, d.y, d.z, 0.0]
        };
        let (a, b, c) = (rel(self.v[0]), rel(self.v[1]), rel(self.v[2]));
        let ax = a[kx] - r.sx * a[kz];
        let ay = a[ky] - r.sy * a[kz];
        let bx = b[kx] - r.sx * b[kz];
        let by = b[ky] - r.sy * b[kz];
        let cx = c[kx] - r.sx * c[kz];
        let cy = c[ky] - r.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let az = r.sz * a[kz];
        let bz = r.sz * b[kz];
        let cz = r.sz * c[kz];
        let t_scaled = u * az + v * bz + w * cz;
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        if !(t >= r.t_min && t <= r.t_max) {
            return None;
        }
        Some(TriangleHit { t, b: [u * inv, v * inv, w * inv] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hit_with_barycentrics() {
        let tri =
            Triangle::new(Vec3A::new(0.0, 0.0, -2.0), Vec3A::new(1.0, 0.0, -2.0), Vec3A::new(0.0, 1.0, -2.0));
        let h = tri.intersect(&Ray::new(Vec3A::new(0.25, 0.25, 0.0), Vec3A::NEG_Z)).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.b[0] - 0.5).abs() < 1e-6 && (h.b[1] - 0.25).abs() < 1e-6 && (h.b[2] - 0.25).abs() < 1e-6);
        // Back face is hit too.
        let h = tri.intersect(&Ray::new(Vec3A::new(0.25, 0.25, -4.0), Vec3A::Z)).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!(tri.intersect(&Ray::new(Vec3A::new(0.75, 0.75, 0.0), Vec3A::NEG_Z)).is_none());
        assert!(tri.intersect(&Ray::new(Vec3A::new(0.25, 0.25, 0.0), Vec3A::Z)).is_none());
        assert!(
            tri.intersect(&Ray::new(Vec3A::new(0.25, 0.25, 0.0), Vec3A::NEG_Z).with_t_max(1.0)).is_none()
        );
    }

    proptest! {
        /// The hit point rebuilt from barycentrics equals the point along the ray.
        #[test]
        fn barycentrics_reconstruct_the_point(
            p in prop::array::uniform9(-5f32..5.0), o in prop::array::uniform3(-5f32..5.0),
            w in prop::array::uniform3(0.01f32..1.0),
        ) {
            let tri = Triangle::new(Vec3A::new(p[0], p[1], p[2]), Vec3A::new(p[3], p[4], p[5]), Vec3A::new(p[6], p[7], p[8]));
            let area = (tri.v[1] - tri.v[0]).cross(tri.v[2] - tri.v[0]).length();
            prop_assume!(area > 0.5);
            let s = w[0] + w[1] + w[2];
            let target = (tri.v[0] * w[0] + tri.v[1] * w[1] + tri.v[2] * w[2]) / s;
            let origin = Vec3A::new(o[0], o[1], o[2]);
            prop_assume!((target - origin).length() > 0.1);
            let ray = Ray::new(origin, target - origin);
            let h = tri.intersect(&ray);
            prop_assert!(h.is_some());
            let h = h.unwrap();
            let q = tri.v[0] * h.b[0] + tri.v[1] * h.b[1] + tri.v[2] * h.b[2];
            prop_assert!((q - ray.at(h.t)).length() < 1e-3);
            prop_assert!((h.b.iter().sum::<f32>() - 1.0).abs() < 1e-4);
        }
    }
}
