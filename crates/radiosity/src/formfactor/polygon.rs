//! Geometry shared by the three methods: polygon normals and areas (in f64), uniform points on
//! a polygon, and the compact polygon-list input of the hemicube and of [`Visibility`].
//!
//! [`Visibility`]: super::Visibility

use glam::{DVec3, Vec2, Vec3};
use prism_core::sampling::{mix64, permute};

/// Most vertices a [`PolygonList`] polygon may have: radiosity elements are quads and triangles.
pub const MAX_VERTICES: usize = 4;

/// A list of convex polygons of 3 or 4 vertices, counter-clockwise seen from the front, indexed
/// `0..len()`: the index is the polygon's id in the hemicube's item buffer and output.
///
/// Generic (not a trait object) so the per-polygon call inlines into the hemicube's loop; the
/// radiosity element store can implement it directly without copying its elements.
pub trait PolygonList {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The vertices of polygon `i` (the first `n` are valid) and `n`, which is 3 or 4.
    fn polygon(&self, i: usize) -> ([Vec3; MAX_VERTICES], usize);
}

impl PolygonList for [[Vec3; 4]] {
    #[inline]
    fn len(&self) -> usize {
        <[_]>::len(self)
    }
    #[inline]
    fn polygon(&self, i: usize) -> ([Vec3; 4], usize) {
        (self[i], 4)
    }
}

impl PolygonList for [[Vec3; 3]] {
    #[inline]
    fn len(&self) -> usize {
        <[_]>::len(self)
    }
    #[inline]
    fn polygon(&self, i: usize) -> ([Vec3; 4], usize) {
        let [a, b, c] = self[i];
        ([a, b, c, c], 3)
    }
}

/// Quads and triangles in one list: `vertices[i]` holds polygon `i`, of which the first
/// `counts[i]` (3 or 4) vertices are used.
#[derive(Clone, Copy, Debug)]
pub struct MixedPolygons<'a> {
    pub vertices: &'a [[Vec3; 4]],
    pub counts: &'a [u8],
}

impl PolygonList for MixedPolygons<'_> {
    #[inline]
    fn len(&self) -> usize {
        self.vertices.len()
    }
    #[inline]
    fn polygon(&self, i: usize) -> ([Vec3; 4], usize) {
        (self.vertices[i], (self.counts[i] as usize).clamp(3, 4))
    }
}

#[inline]
pub(crate) fn d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Newell's normal: twice the vector area, right-hand rule of the vertex order. Exact for
/// planar polygons and a sensible average for slightly warped quads.
#[inline]
pub(crate) fn vector_area2(poly: &[Vec3]) -> DVec3 {
    let m = poly.len();
    let mut s = DVec3::ZERO;
    if m < 3 {
        return s;
    }
    let o = d(poly[0]);
    for k in 1..m - 1 {
        s += (d(poly[k]) - o).cross(d(poly[k + 1]) - o);
    }
    s
}

/// Area of a (planar) polygon.
pub fn polygon_area(poly: &[Vec3]) -> f64 {
    0.5 * vector_area2(poly).length()
}

/// Unit front normal (counter-clockwise winding), zero for degenerate polygons.
pub fn polygon_normal(poly: &[Vec3]) -> Vec3 {
    vector_area2(poly).normalize_or_zero().as_vec3()
}

/// The vertex average: a point on the polygon's plane.
#[inline]
pub(crate) fn centroid(poly: &[Vec3]) -> DVec3 {
    poly.iter().map(|&v| d(v)).sum::<DVec3>() / poly.len().max(1) as f64
}

/// Fan triangles whose cumulative areas a [`Fan`] keeps (larger polygons walk their edges).
const FAN_CACHE: usize = 8;

/// A polygon prepared for uniform sampling: the fan of triangles from its vertex average.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fan<'a> {
    poly: &'a [Vec3],
    centre: DVec3,
    /// Twice the area: the sum of the fan's cross-product lengths.
    pub area2: f64,
    /// Twice the cumulative area up to and including triangle k (k < FAN_CACHE).
    cumulative: [f64; FAN_CACHE],
}

impl<'a> Fan<'a> {
    pub fn new(poly: &'a [Vec3]) -> Self {
        let c = centroid(poly);
        let m = poly.len();
        let mut cumulative = [0.0; FAN_CACHE];
        let mut area2 = 0.0;
        for k in 0..m {
            area2 += Self::tri2(poly, c, k);
            if let Some(slot) = cumulative.get_mut(k) {
                *slot = area2;
            }
        }
        Fan { poly, centre: c, area2, cumulative }
    }

    #[inline]
    fn tri2(poly: &[Vec3], c: DVec3, k: usize) -> f64 {
        (d(poly[k]) - c).cross(d(poly[(k + 1) % poly.len()]) - c).length()
    }

    /// A uniform point from `u` in the unit square. `u.x` walks around the polygon (picking a
    /// fan triangle by cumulative area, then a point along its outer edge) and `sqrt(u.y)` is
    /// the fraction of the way out from the centre, so a stratum of the square lands on a
    /// compact polar cell of the polygon (a fan from a corner would stretch strata into
    /// slivers across the whole polygon, and stratification would buy nothing on polygons of
    /// many sides). Needs a polygon star-shaped from its vertex average (convex ones are).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec3 {
        let m = self.poly.len();
        let target = u.x as f64 * self.area2;
        let mut k = 0;
        let mut before = 0.0;
        loop {
            let upto = if k < FAN_CACHE {
                self.cumulative[k]
            } else {
                before + Self::tri2(self.poly, self.centre, k)
            };
            if target < upto || k == m - 1 {
                let a2 = upto - before;
                let t = if a2 > 0.0 { ((target - before) / a2).clamp(0.0, 1.0) } else { 0.5 };
                let (a, b) = (d(self.poly[k]), d(self.poly[(k + 1) % m]));
                let edge = a + (b - a) * t;
                return (self.centre + (edge - self.centre) * (u.y as f64).sqrt()).as_vec3();
            }
            before = upto;
            k += 1;
        }
    }
}

/// `n` stratified points in the unit square, deterministic from a seed and a stream: a
/// jittered `sqrt(n) x sqrt(n)` grid when `n` is a square, otherwise Latin-hypercube pairs,
/// with the strata shuffled by `prism_core::sampling::permute`. The same construction as
/// `Sampler`'s stratified kind, set up once per batch instead of once per sample (one
/// permutation and one hash per point), because ray casting draws millions of them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Strata {
    n: u32,
    side: u32,
    keys: [u64; 3],
}

impl Strata {
    pub fn new(seed: u64, stream: u64, n: u32) -> Self {
        let n = n.max(1);
        let side = (n as f64).sqrt() as u32;
        let base = mix64(mix64(seed ^ 0x6666_6f72_6d66_6163).wrapping_add(stream));
        let keys = [mix64(base ^ 1), mix64(base ^ 2), mix64(base ^ 3)];
        Strata { n, side: if side * side == n { side } else { 0 }, keys }
    }

    #[inline]
    pub fn get(&self, i: u32) -> Vec2 {
        let j = mix64(self.keys[2].wrapping_add(i as u64));
        let jitter =
            Vec2::new((j >> 40) as f32, ((j >> 16) & 0xff_ffff) as f32) * (1.0 / (1u32 << 24) as f32);
        let u = if self.side > 0 {
            let cell = permute(i, self.n, self.keys[0] as u32);
            (Vec2::new((cell % self.side) as f32, (cell / self.side) as f32) + jitter) / self.side as f32
        } else {
            let sx = permute(i, self.n, self.keys[0] as u32);
            let sy = permute(i, self.n, self.keys[1] as u32);
            (Vec2::new(sx as f32, sy as f32) + jitter) / self.n as f32
        };
        u.min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
    }
}

/// Most Gauss-Legendre points per direction (fixed-size arrays keep quadrature allocation-free).
pub(crate) const MAX_GAUSS: usize = 64;

/// Gauss-Legendre nodes and weights on [0, 1] (first `n` entries), by Newton's iteration on
/// the Legendre polynomial. `n` is clamped to `1..=MAX_GAUSS`.
pub(crate) fn gauss_legendre(n: usize) -> ([f64; MAX_GAUSS], [f64; MAX_GAUSS], usize) {
    let n = n.clamp(1, MAX_GAUSS);
    let (mut x, mut w) = ([0.0; MAX_GAUSS], [0.0; MAX_GAUSS]);
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p1, mut p2) = (1.0f64, 0.0f64);
            for j in 1..=n {
                let p3 = p2;
                p2 = p1;
                p1 = ((2 * j - 1) as f64 * z * p2 - (j - 1) as f64 * p3) / j as f64;
            }
            dp = n as f64 * (z * p1 - p2) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        let wi = 1.0 / ((1.0 - z * z) * dp * dp);
        x[i] = 0.5 * (1.0 - z);
        x[n - 1 - i] = 0.5 * (1.0 + z);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1usize, 2, 3, 7, 16, 64] {
            let (x, w, n) = gauss_legendre(n);
            assert!((w[..n].iter().sum::<f64>() - 1.0).abs() < 1e-13);
            // Degree 2n - 1 is exact: the integral of t^k over [0, 1] is 1 / (k + 1).
            let k = 2 * n - 1;
            let q: f64 = (0..n).map(|i| w[i] * x[i].powi(k as i32)).sum();
            assert!((q - 1.0 / (k as f64 + 1.0)).abs() < 1e-12, "n {n}: {q}");
        }
    }

    #[test]
    fn strata_cover_every_cell_once() {
        for n in [1u32, 16, 64, 10] {
            let s = Strata::new(5, 2, n);
            let side = (n as f64).sqrt() as u32;
            let mut seen = vec![0u32; n as usize];
            for i in 0..n {
                let u = s.get(i);
                assert!(u.x >= 0.0 && u.x < 1.0 && u.y >= 0.0 && u.y < 1.0);
                let cell = if side * side == n {
                    (u.y * side as f32) as u32 * side + (u.x * side as f32) as u32
                } else {
                    (u.x * n as f32) as u32
                };
                seen[cell as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "n {n}: {seen:?}");
        }
        assert_ne!(Strata::new(5, 2, 16).get(3), Strata::new(5, 3, 16).get(3));
        assert_eq!(Strata::new(5, 2, 16).get(3), Strata::new(5, 2, 16).get(3));
    }

    #[test]
    fn normals_follow_the_winding_and_samples_stay_inside() {
        let quad = [Vec3::ZERO, Vec3::X * 2.0, Vec3::new(2.0, 1.0, 0.0), Vec3::Y];
        assert_eq!(polygon_normal(&quad), Vec3::Z);
        assert!((polygon_area(&quad) - 2.0).abs() < 1e-12);
        let tri = [Vec3::ZERO, Vec3::Y, Vec3::X];
        assert_eq!(polygon_normal(&tri), Vec3::NEG_Z);
        // Uniform: the mean of a grid of samples is the centroid of the quad.
        let fan = Fan::new(&quad);
        assert!((fan.area2 - 4.0).abs() < 1e-12);
        let mut mean = Vec3::ZERO;
        let n = 64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let p = fan.sample(u);
                assert!(p.x >= -1e-6 && p.x <= 2.0 + 1e-6 && p.y >= -1e-6 && p.y <= 1.0 + 1e-6);
                mean += p / (n * n) as f32;
            }
        }
        assert!((mean - Vec3::new(1.0, 0.5, 0.0)).length() < 2e-3, "{mean}");
    }
}
