//! Points on a light drawn uniformly over the solid angle it covers from a shading point,
//! not over its area. By area, a light's density per solid angle is r^2 / (A cos) and swings
//! widely over a light that is near or seen at a slant (and half of a sphere's points face
//! away); by solid angle it is constant, so the shadow feeler's weight varies only with the
//! BSDF and the cosine at the receiver.

use crate::shape::orthonormal_basis;
use glam::{Vec2, Vec3A};
use std::f32::consts::TAU;

/// Below this `sin^2` of a sphere's half-angle (1.5 degrees) `1 - cos` is taken from its
/// series: the subtraction would cancel in f32.
const SMALL_CONE: f32 = 0.000_685_23;

/// A point on a sphere seen from outside it, uniform over the cone of directions the sphere
/// covers: (point, outward normal there, density per unit solid angle). `None` from inside,
/// on or within 1e-4 of the squared radius outside the sphere, and for a sphere of no size.
#[inline]
pub fn sphere_cone(p: Vec3A, center: Vec3A, radius: f32, u: Vec2) -> Option<(Vec3A, Vec3A, f32)> {
    let (d2, sin2_max) = sphere_sin2(p, center, radius)?;
    let wc = (center - p) / d2.sqrt();
    let sin_max = sin2_max.sqrt();
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    let (mut cos_t, mut sin2_t) = {
        let c = 1.0 - u.x * (1.0 - cos_max);
        (c, 1.0 - c * c)
    };
    if sin2_max < SMALL_CONE {
        // Near the axis: sin^2 is uniform in [0, sin2_max] to first order, and exact there.
        sin2_t = sin2_max * u.x;
        cos_t = (1.0 - sin2_t).sqrt();
    }
    // The angle at the centre between the axis and the point whose direction makes angle t
    // with the axis (the nearer intersection of that direction with the sphere).
    let cos_a = sin2_t / sin_max + cos_t * (1.0 - sin2_t / sin2_max).max(0.0).sqrt();
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let (sin_phi, cos_phi) = (TAU * u.y).sin_cos();
    let (tx, ty) = orthonormal_basis(wc);
    let n = -(tx * (sin_a * cos_phi) + ty * (sin_a * sin_phi) + wc * cos_a);
    Some((center + n * radius, n, cone_pdf(sin2_max)))
}

/// The solid-angle density of [`sphere_cone`] from `p` (the same for every point it gives),
/// or `None` where it gives no points.
#[inline]
pub fn sphere_cone_pdf(p: Vec3A, center: Vec3A, radius: f32) -> Option<f32> {
    Some(cone_pdf(sphere_sin2(p, center, radius)?.1))
}

/// One over the solid angle of a cone whose half-angle has this `sin^2`.
#[inline]
fn cone_pdf(sin2_max: f32) -> f32 {
    let one_minus_cos =
        if sin2_max < SMALL_CONE { 0.5 * sin2_max } else { 1.0 - (1.0 - sin2_max).max(0.0).sqrt() };
    1.0 / (TAU * one_minus_cos)
}

/// Squared distance to the centre and `sin^2` of the cone's half-angle, when `p` is outside.
#[inline]
fn sphere_sin2(p: Vec3A, center: Vec3A, radius: f32) -> Option<(f32, f32)> {
    let d2 = (center - p).length_squared();
    let r2 = radius * radius;
    (r2 > 0.0 && d2 > r2 * (1.0 + 1e-4) && d2.is_finite()).then_some((d2, r2 / d2))
}

/// A rectangle as seen from a point: the spherical rectangle it projects to, ready to draw
/// points uniform in solid angle (Urena, Fajardo and King 2013, "An Area-Preserving
/// Parametrization for Spherical Rectangles").
#[derive(Clone, Copy, Debug)]
pub struct SphericalRect {
    origin: Vec3A,
    x: Vec3A,
    y: Vec3A,
    z: Vec3A,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    z0: f32,
    b0: f32,
    b1: f32,
    k: f32,
    solid_angle: f32,
}

impl SphericalRect {
    /// The rectangle `corner + s ex + t ey` (s, t in [0, 1]; `ex`, `ey` orthogonal, given as
    /// unit vectors with their lengths) seen from `origin`. `None` when the point is in the
    /// rectangle's plane or the rectangle covers no measurable solid angle.
    pub fn new(origin: Vec3A, corner: Vec3A, ex: Vec3A, lx: f32, ey: Vec3A, ly: f32) -> Option<Self> {
        let d = corner - origin;
        let (x, y) = (ex, ey);
        let mut z = ex.cross(ey);
        let mut z0 = d.dot(z);
        // The frame has the rectangle below the origin (z0 < 0).
        if z0 > 0.0 {
            z = -z;
            z0 = -z0;
        }
        let (x0, y0) = (d.dot(x), d.dot(y));
        let (x1, y1) = (x0 + lx, y0 + ly);
        // The spherical rectangle's interior angles, between the planes through the origin
        // and each edge: their cosines and sines in closed form (the planes' normals are
        // (0, z0, -y0), (-z0, 0, x1), (0, -z0, y1) and (z0, 0, -x0) over their lengths).
        let zz = z0 * z0;
        let (l0, l1, l2, l3) =
            ((zz + y0 * y0).sqrt(), (zz + x1 * x1).sqrt(), (zz + y1 * y1).sqrt(), (zz + x0 * x0).sqrt());
        let corner = |a: f32, b: f32| (a * a + b * b + zz).sqrt();
        let az = z0.abs();
        let cs = |cos_num: f32, sin_num: f32, la: f32, lb: f32| (cos_num / (la * lb), sin_num / (la * lb));
        let a0 = cs(y0 * x1, az * corner(x1, y0), l0, l1);
        let a1 = cs(-x1 * y1, az * corner(x1, y1), l1, l2);
        let a2 = cs(x0 * y1, az * corner(x0, y1), l2, l3);
        let a3 = cs(-x0 * y0, az * corner(x0, y0), l3, l0);
        // The sum of two angles in (0, 2 pi), by one atan2 of their rotations' product.
        let sum = |(c, s): (f32, f32), (cb, sb): (f32, f32)| {
            let t = (s * cb + c * sb).atan2(c * cb - s * sb);
            if t < 0.0 { t + TAU } else { t }
        };
        let k = TAU - sum(a2, a3);
        let solid_angle = sum(a0, a1) - k;
        (z0 < 0.0 && solid_angle > 0.0 && solid_angle.is_finite()).then_some(SphericalRect {
            origin,
            x,
            y,
            z,
            x0,
            x1,
            y0,
            y1,
            z0,
            b0: -y0 / l0,
            b1: y1 / l2,
            k,
            solid_angle,
        })
    }

    /// The solid angle the rectangle covers: the reciprocal of [`Self::sample`]'s density.
    pub fn solid_angle(&self) -> f32 {
        self.solid_angle
    }

    /// The point of the rectangle toward the direction that `u` picks, uniform in solid
    /// angle (the map is continuous, so stratified `u` stay stratified over the light).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec3A {
        // Choose the x coordinate by the solid angle to its left, then y along that column.
        let au = u.x * self.solid_angle + self.k;
        let (sin_au, cos_au) = au.sin_cos();
        let fu = (cos_au * self.b0 - self.b1) / sin_au;
        let cu = (1.0 / (fu * fu + self.b0 * self.b0).sqrt()).copysign(fu).clamp(-1.0, 1.0);
        let xu = -(cu * self.z0) / (1.0 - cu * cu).max(1e-12).sqrt();
        let xu = if xu.is_nan() { self.x0 } else { xu.clamp(self.x0, self.x1) };
        let d2 = xu * xu + self.z0 * self.z0;
        let h0 = self.y0 / (d2 + self.y0 * self.y0).sqrt();
        let h1 = self.y1 / (d2 + self.y1 * self.y1).sqrt();
        let hv = h0 + u.y * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-6 {
            (hv * d2.sqrt() / (1.0 - hv2).sqrt()).clamp(self.y0, self.y1)
        } else if hv < 0.0 {
            // Straight along the plane: the edge on that side.
            self.y0
        } else {
            self.y1
        };
        self.origin + self.x * xu + self.y * yv + self.z * self.z0
    }
}

/// A triangle as seen from a point: the spherical triangle it projects to, ready to draw
/// points uniform in solid angle (Arvo 1995, "Stratified Sampling of Spherical Triangles",
/// with the numerically careful angles of pbrt-v4).
#[derive(Clone, Copy, Debug)]
pub struct SphericalTri {
    origin: Vec3A,
    /// Unit directions to the vertices.
    a: Vec3A,
    b: Vec3A,
    c: Vec3A,
    /// The interior angle at `a`, its cosine and sine.
    alpha: (f32, f32),
    /// The plane of the triangle: a point on it and its normal.
    v0: Vec3A,
    normal: Vec3A,
    solid_angle: f32,
}

/// The angle between two unit vectors, accurate near 0 and pi.
#[inline]
fn angle_between(u: Vec3A, v: Vec3A) -> f32 {
    if u.dot(v) < 0.0 {
        std::f32::consts::PI - 2.0 * ((u + v).length() * 0.5).min(1.0).asin()
    } else {
        2.0 * ((v - u).length() * 0.5).min(1.0).asin()
    }
}

impl SphericalTri {
    /// The triangle `v0 v1 v2`, of unit normal `normal`, seen from `origin`; `None` when the
    /// point is in its plane or the triangle covers no measurable solid angle.
    pub fn new(origin: Vec3A, v: [Vec3A; 3], normal: Vec3A) -> Option<Self> {
        let [a, b, c] = v.map(|q| (q - origin).normalize_or_zero());
        let (n_ab, n_bc, n_ca) =
            (a.cross(b).normalize_or_zero(), b.cross(c).normalize_or_zero(), c.cross(a).normalize_or_zero());
        if n_ab == Vec3A::ZERO || n_bc == Vec3A::ZERO || n_ca == Vec3A::ZERO {
            return None;
        }
        // Interior angles: between the planes through the origin and each pair of vertices.
        let alpha = angle_between(n_ab, -n_ca);
        let beta = angle_between(n_bc, -n_ab);
        let gamma = angle_between(n_ca, -n_bc);
        let solid_angle = alpha + beta + gamma - std::f32::consts::PI;
        // The angle at `a` again, as its cosine and sine, straight from the plane normals.
        let cos_sin_alpha = (-n_ab.dot(n_ca), n_ab.cross(n_ca).length());
        (solid_angle > 0.0 && solid_angle.is_finite()).then_some(SphericalTri {
            origin,
            a,
            b,
            c,
            alpha: cos_sin_alpha,
            v0: v[0],
            normal,
            solid_angle,
        })
    }

    /// The solid angle the triangle covers: the reciprocal of [`Self::sample`]'s density.
    pub fn solid_angle(&self) -> f32 {
        self.solid_angle
    }

    /// The point of the triangle toward the direction that `u` picks, uniform in solid
    /// angle: `u.x` chooses the sub-triangle's area (which fixes a point c' on the arc from
    /// `a` to `c`), `u.y` the point on the arc from `b` to c'. `None` if the direction
    /// misses the plane in f32.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<Vec3A> {
        let (cos_a, sin_a) = self.alpha;
        // The sub-triangle a b c' of area u.x times the whole.
        let area_pi = std::f32::consts::PI + u.x * self.solid_angle;
        let (s, c) = area_pi.sin_cos();
        let sin_phi = s * cos_a - c * sin_a;
        let cos_phi = c * cos_a + s * sin_a;
        let k1 = cos_phi + cos_a;
        let k2 = sin_phi - sin_a * self.a.dot(self.b);
        let cos_bp = ((k2 + (k2 * cos_phi - k1 * sin_phi) * cos_a) / ((k2 * sin_phi + k1 * cos_phi) * sin_a))
            .clamp(-1.0, 1.0);
        let cos_bp = if cos_bp.is_nan() { 1.0 } else { cos_bp };
        let sin_bp = (1.0 - cos_bp * cos_bp).max(0.0).sqrt();
        let cp = self.a * cos_bp + self.c.reject_from_normalized(self.a).normalize_or_zero() * sin_bp;
        let cos_t = 1.0 - u.y * (1.0 - cp.dot(self.b));
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let w = self.b * cos_t + cp.reject_from_normalized(self.b).normalize_or_zero() * sin_t;
        let t = self.normal.dot(self.v0 - self.origin) / self.normal.dot(w);
        (t > 0.0 && t.is_finite()).then(|| self.origin + w * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampler;

    /// The solid angle of a triangle seen from the origin, in f64 (Van Oosterom and
    /// Strackee 1983).
    fn triangle_solid_angle(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
        let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
        let len = |p: [f64; 3]| dot(p, p).sqrt();
        let cross = |p: [f64; 3], q: [f64; 3]| {
            [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]]
        };
        let (la, lb, lc) = (len(a), len(b), len(c));
        let num = dot(a, cross(b, c)).abs();
        let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
        2.0 * num.atan2(den)
    }

    /// Solid angle of `corner + [s0, s1] ex + [t0, t1] ey` from `o`, in f64.
    fn rect_solid_angle(o: Vec3A, corner: Vec3A, ex: Vec3A, ey: Vec3A, s: [f32; 2], t: [f32; 2]) -> f64 {
        let at = |a: f32, b: f32| {
            let p = corner + ex * a + ey * b - o;
            [p.x as f64, p.y as f64, p.z as f64]
        };
        let (p00, p10, p11, p01) = (at(s[0], t[0]), at(s[1], t[0]), at(s[1], t[1]), at(s[0], t[1]));
        triangle_solid_angle(p00, p10, p11) + triangle_solid_angle(p00, p11, p01)
    }

    /// Rectangles near and far, straight below and at a slant, and origins on either side.
    fn cases() -> Vec<(Vec3A, Vec3A, Vec3A, Vec3A)> {
        let ex = Vec3A::new(0.8, 0.6, 0.0);
        let ey = Vec3A::new(-0.3, 0.4, 1.2);
        let corner = Vec3A::new(0.5, -0.2, 0.1);
        let n = ex.cross(ey).normalize();
        let centre = corner + 0.5 * (ex + ey);
        vec![
            (centre + n * 0.05, corner, ex, ey),
            (centre - n * 0.7, corner, ex, ey),
            (corner + n * 0.3 - ex * 0.5, corner, ex, ey),
            (centre + n * 2.0 + ex * 3.0, corner, ex, ey),
            (centre + n * 20.0, corner, ex, ey),
        ]
    }

    fn rect(o: Vec3A, corner: Vec3A, ex: Vec3A, ey: Vec3A) -> SphericalRect {
        SphericalRect::new(o, corner, ex.normalize(), ex.length(), ey.normalize(), ey.length()).unwrap()
    }

    #[test]
    fn rectangle_solid_angles_match_two_triangles() {
        for (o, c, ex, ey) in cases() {
            let want = rect_solid_angle(o, c, ex, ey, [0.0, 1.0], [0.0, 1.0]);
            let got = rect(o, c, ex, ey).solid_angle() as f64;
            assert!((got - want).abs() < 1e-4 * want.max(1e-2), "{o}: {got} against {want}");
        }
        // In the plane: nothing to sample.
        assert!(
            SphericalRect::new(Vec3A::new(3.0, 0.0, 0.0), Vec3A::ZERO, Vec3A::X, 1.0, Vec3A::Y, 1.0)
                .is_none()
        );
    }

    /// Points land on the rectangle, u's corners on its corners, and the counts in a 4 x 4
    /// grid of its cells follow the cells' solid angles (chi-square, 15 degrees of freedom:
    /// 37.7 is the 0.1% point).
    #[test]
    fn rectangle_samples_are_uniform_in_solid_angle() {
        for (o, c, ex, ey) in cases() {
            let r = rect(o, c, ex, ey);
            let (nx, ny) = (ex.normalize(), ey.normalize());
            let coords = |p: Vec3A| ((p - c).dot(nx) / ex.length(), (p - c).dot(ny) / ey.length());
            let (s, t) = coords(r.sample(Vec2::ZERO));
            assert!(s.abs() < 1e-3 && t.abs() < 1e-3, "{o}: corner at {s} {t}");
            let (s, t) = coords(r.sample(Vec2::ONE));
            assert!((s - 1.0).abs() < 1e-3 && (t - 1.0).abs() < 1e-3, "{o}: far corner at {s} {t}");
            let total = rect_solid_angle(o, c, ex, ey, [0.0, 1.0], [0.0, 1.0]);
            let n = 64_000;
            let mut counts = [0u32; 16];
            let mut sampler = Sampler::new(3, 0, 0);
            for _ in 0..n {
                let p = r.sample(sampler.next_2d());
                assert!((p - c).dot(ex.cross(ey).normalize()).abs() < 1e-4, "{o}: off the plane {p}");
                let (s, t) = coords(p);
                assert!((-1e-4..=1.0001).contains(&s) && (-1e-4..=1.0001).contains(&t), "{o}: {s} {t}");
                counts[((t * 4.0) as usize).min(3) * 4 + ((s * 4.0) as usize).min(3)] += 1;
            }
            let mut chi2 = 0.0;
            for (k, &got) in counts.iter().enumerate() {
                let (i, j) = ((k % 4) as f32, (k / 4) as f32);
                let cell =
                    rect_solid_angle(o, c, ex, ey, [i / 4.0, (i + 1.0) / 4.0], [j / 4.0, (j + 1.0) / 4.0]);
                let want = n as f64 * cell / total;
                chi2 += (got as f64 - want).powi(2) / want;
            }
            assert!(chi2 < 37.7, "{o}: chi-square {chi2} with counts {counts:?}");
        }
    }

    /// Cone samples lie on the near side of the sphere, their directions fill the cone with
    /// cos(theta) uniform between cos(theta_max) and 1 and the azimuth uniform (chi-square
    /// over 10 x 4 cells, 39 degrees of freedom: 72.1 is the 0.1% point), and the density
    /// integrates to one over the cone.
    #[test]
    fn sphere_samples_are_uniform_over_the_cone() {
        let (center, radius) = (Vec3A::new(0.3, -0.2, 0.5), 0.4);
        for dist in [0.41f32, 0.6, 2.0, 40.0] {
            let p = center + Vec3A::new(0.6, 0.0, 0.8) * dist;
            let wc = (center - p).normalize();
            let sin2 = (radius / dist).powi(2);
            let one_minus_cos = 1.0 - (1.0 - sin2 as f64).sqrt();
            let pdf = sphere_cone_pdf(p, center, radius).unwrap();
            let rel = (pdf as f64 * std::f64::consts::TAU * one_minus_cos - 1.0).abs();
            assert!(rel < 1e-3, "{dist}: pdf {pdf} is not 1 / the cone's solid angle");
            // Ten bands of cos(theta) by four quadrants of the azimuth.
            let mut counts = [0u32; 40];
            let (tx, ty) = orthonormal_basis(wc);
            let mut sampler = Sampler::new(5, 0, 0);
            let n = 80_000;
            for _ in 0..n {
                let (q, normal, density) = sphere_cone(p, center, radius, sampler.next_2d()).unwrap();
                assert_eq!(density, pdf, "{dist}: the sample's density is sphere_cone_pdf's");
                assert!(
                    ((q - center).length() - radius).abs() < 1e-4 * (1.0 + dist),
                    "{dist}: off the sphere"
                );
                assert!((normal - (q - center) / radius).length() < 1e-3, "{dist}: normal {normal}");
                assert!(normal.dot(p - q) >= -1e-3 * dist, "{dist}: a point facing away");
                let w = (q - p).normalize();
                let x = (1.0 - w.dot(wc) as f64) / one_minus_cos;
                assert!((-1e-2..=1.01).contains(&x), "{dist}: outside the cone ({x})");
                let phi = w.dot(ty).atan2(w.dot(tx)) + std::f32::consts::PI;
                let quadrant = ((phi / std::f32::consts::FRAC_PI_2) as usize).min(3);
                counts[quadrant * 10 + ((x * 10.0) as usize).min(9)] += 1;
            }
            let want = n as f64 / 40.0;
            let chi2: f64 = counts.iter().map(|&c| (c as f64 - want).powi(2) / want).sum();
            assert!(chi2 < 72.1, "{dist}: chi-square {chi2} with counts {counts:?}");
        }
        assert!(sphere_cone(center, center, radius, Vec2::splat(0.5)).is_none());
        assert!(sphere_cone_pdf(center + Vec3A::X * 0.2, center, radius).is_none());
    }

    fn tri_normal(v: [Vec3A; 3]) -> Vec3A {
        (v[1] - v[0]).cross(v[2] - v[0]).normalize()
    }

    /// Triangles near and far, at a slant, with a vertex nearly straight below.
    fn triangle_cases() -> Vec<(Vec3A, [Vec3A; 3])> {
        let v = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 0.2, 0.1), Vec3A::new(0.3, 0.9, -0.2)];
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        let centroid = (v[0] + v[1] + v[2]) / 3.0;
        vec![
            (centroid + n * 0.03, v),
            (centroid - n * 0.5, v),
            (v[0] + n * 0.2 + Vec3A::new(-0.01, 0.0, 0.0), v),
            (centroid + n * 0.5 + (v[1] - v[0]) * 2.0, v),
            (centroid + n * 30.0, v),
        ]
    }

    #[test]
    fn triangle_solid_angles_match_the_f64_formula() {
        for (o, v) in triangle_cases() {
            let f = |q: Vec3A| {
                let d = q - o;
                [d.x as f64, d.y as f64, d.z as f64]
            };
            let want = triangle_solid_angle(f(v[0]), f(v[1]), f(v[2]));
            let got = SphericalTri::new(o, v, tri_normal(v)).unwrap().solid_angle() as f64;
            assert!((got - want).abs() < 2e-4 * want.max(1e-2), "{o}: {got} against {want}");
        }
        let v = [Vec3A::ZERO, Vec3A::X, Vec3A::Y];
        assert!(SphericalTri::new(Vec3A::new(2.0, 2.0, 0.0), v, Vec3A::Z).is_none(), "in the plane");
    }

    /// Points land on the triangle, and the counts in its four midpoint sub-triangles follow
    /// their solid angles (chi-square, 3 degrees of freedom: 16.3 is the 0.1% point).
    #[test]
    fn triangle_samples_are_uniform_in_solid_angle() {
        for (o, v) in triangle_cases() {
            let t = SphericalTri::new(o, v, tri_normal(v)).unwrap();
            let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
            let n = e1.cross(e2);
            // Barycentric coordinates of a point in the plane.
            let bary = |p: Vec3A| {
                let d = p - v[0];
                let b1 = d.cross(e2).dot(n) / n.length_squared();
                let b2 = e1.cross(d).dot(n) / n.length_squared();
                (b1, b2)
            };
            let f = |q: Vec3A| {
                let d = q - o;
                [d.x as f64, d.y as f64, d.z as f64]
            };
            let m = [(v[0] + v[1]) * 0.5, (v[1] + v[2]) * 0.5, (v[2] + v[0]) * 0.5];
            let subs = [[v[0], m[0], m[2]], [m[0], v[1], m[1]], [m[2], m[1], v[2]], [m[0], m[1], m[2]]];
            let total = triangle_solid_angle(f(v[0]), f(v[1]), f(v[2]));
            let mut counts = [0u32; 4];
            let mut sampler = Sampler::new(7, 0, 0);
            let samples = 40_000;
            for _ in 0..samples {
                let p = t.sample(sampler.next_2d()).expect("a direction into the triangle meets its plane");
                let (b1, b2) = bary(p);
                let tol = 1e-3;
                assert!(
                    b1 > -tol && b2 > -tol && b1 + b2 < 1.0 + tol,
                    "{o}: {p} is off the triangle ({b1}, {b2})"
                );
                let k = if b1 > 0.5 {
                    1
                } else if b2 > 0.5 {
                    2
                } else if b1 + b2 < 0.5 {
                    0
                } else {
                    3
                };
                counts[k] += 1;
            }
            let chi2: f64 = subs
                .iter()
                .zip(counts)
                .map(|(s, got)| {
                    let want = samples as f64 * triangle_solid_angle(f(s[0]), f(s[1]), f(s[2])) / total;
                    (got as f64 - want).powi(2) / want
                })
                .sum();
            assert!(chi2 < 16.3, "{o}: chi-square {chi2} with counts {counts:?}");
        }
    }
}
