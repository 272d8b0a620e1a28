//! Form factors by ray casting (Wallace, Elmquist and Haines 1989): sample points on the
//! source, weight each by its differential form factor and test it with a shadow ray. Unlike
//! the hemicube it resolves occlusion per ray and has no aliasing, only noise; unlike the
//! contour integral it sees occluders. Samples are stratified and deterministic from a seed,
//! so a solution does not depend on thread count or order.

use super::analytic;
use super::polygon::{Fan, PolygonList, Strata, d, vector_area2};
use glam::{DVec3, Vec3, Vec3A};
use prism_accel::WideTriangleBvh8;
use prism_core::Ray;
use prism_core::sampling::mix64;
use prism_core::shape::Triangle;
use std::f64::consts::PI;

/// Which points see each other: the ray tracers' 8-wide BVH (SIMD box and triangle tests)
/// over the occluding triangles, answering shadow-ray queries with the watertight test.
#[derive(Clone, Default)]
pub struct Visibility {
    bvh: WideTriangleBvh8,
}

impl std::fmt::Debug for Visibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Visibility").field("triangles", &self.bvh.triangle_count()).finish()
    }
}

/// Relative part of the end margin: hits this close to either end (as a fraction of the
/// segment) are the endpoints' own surfaces, not occluders.
const END_REL: f32 = 1e-4;
/// Absolute part, in units of the endpoints' coordinate magnitude: a few dozen f32 ulps, the
/// rounding of points that were computed on a surface.
const END_ULPS: f32 = 4e-6;

impl Visibility {
    /// Occlusion by these triangles (both faces block).
    pub fn new(triangles: Vec<[Vec3; 3]>) -> Self {
        let tris: Vec<Triangle> = triangles.into_iter().map(Triangle::from_array).collect();
        Visibility { bvh: WideTriangleBvh8::build_spatial(&tris) }
    }

    /// Occlusion by the polygons of a list (each fanned into triangles).
    pub fn from_polygons<P: PolygonList + ?Sized>(polys: &P) -> Self {
        let mut t = Vec::with_capacity(polys.len() * 2);
        for i in 0..polys.len() {
            let (v, n) = polys.polygon(i);
            for k in 1..n - 1 {
                t.push([v[0], v[k], v[k + 1]]);
            }
        }
        Visibility::new(t)
    }

    /// Nothing occludes: every pair of points sees each other.
    pub fn none() -> Self {
        Visibility::default()
    }

    pub fn triangle_count(&self) -> usize {
        self.bvh.triangle_count()
    }

    /// Whether the open segment from `a` to `b` is unoccluded. Hits within a small margin of
    /// either end are ignored (the endpoints lie on surfaces, often in the occluder list
    /// themselves): `1e-4` of the length plus a few ulps of the coordinates' magnitude, so the
    /// test behaves the same at any scene scale.
    #[inline]
    pub fn visible(&self, a: Vec3, b: Vec3) -> bool {
        if self.bvh.is_empty() {
            return true;
        }
        let (a, b) = (Vec3A::from(a), Vec3A::from(b));
        let dvec = b - a;
        let len = dvec.length();
        if len == 0.0 || !len.is_finite() {
            return true;
        }
        let eps = len * END_REL + END_ULPS * a.abs().max(b.abs()).max_element();
        if 2.0 * eps >= len {
            return true;
        }
        let ray = Ray { origin: a, dir: dvec / len, t_min: eps, t_max: len - eps, time: 0.0 };
        !self.bvh.any_hit(&ray)
    }
}

/// What ray casting needs of a polygon, computed once per call.
struct Source<'a> {
    fan: Fan<'a>,
    area: f64,
    normal: DVec3,
}

impl<'a> Source<'a> {
    fn new(poly: &'a [Vec3]) -> Option<Self> {
        if poly.len() < 3 {
            return None;
        }
        let va = vector_area2(poly);
        let area2 = va.length();
        (area2 > 0.0).then(|| Source { fan: Fan::new(poly), area: 0.5 * area2, normal: va / area2 })
    }
}

/// The ray-cast estimate at one receiver point: `samples` stratified points on the source,
/// each worth Wallace's disc approximation cos θi cos θj ΔA / (π r² + ΔA) with ΔA = A / N,
/// which stays finite as r → 0 (the source sample treated as a disc of area ΔA facing p).
///
/// The price of finiteness is a bias, low by about ΔA / (π r²): negligible when the source is
/// farther than its sample spacing, but along an edge the polygons share it only falls as
/// N^(-1/2) (65536 samples for 0.5% on unit perpendicular squares). Shadow rays are cast only
/// for samples that would contribute.
#[inline]
fn point_estimate(
    p: Vec3,
    n: DVec3,
    src: &Source,
    samples: u32,
    seed: u64,
    stream: u64,
    vis: &Visibility,
) -> f64 {
    let dp = d(p);
    let da = src.area / samples as f64;
    let mut sum = 0.0;
    let strata = Strata::new(seed, stream, samples);
    for i in 0..samples {
        let q = src.fan.sample(strata.get(i));
        let r = d(q) - dp;
        let r2 = r.length_squared();
        if r2 == 0.0 {
            continue;
        }
        let rl = r2.sqrt();
        let (ci, cj) = (n.dot(r) / rl, -src.normal.dot(r) / rl);
        if ci <= 0.0 || cj <= 0.0 || !vis.visible(p, q) {
            continue;
        }
        sum += ci * cj * da / (PI * r2 + da);
    }
    sum
}

/// Ray-cast form factor from a differential area at `p` (normal `n`) to the polygon `src`
/// (counter-clockwise from its front), with `samples` stratified points on the source,
/// deterministic from `seed`. Occlusion by `vis`.
pub fn point_to_polygon(p: Vec3, n: Vec3, src: &[Vec3], samples: u32, seed: u64, vis: &Visibility) -> f64 {
    let Some(s) = Source::new(src) else { return 0.0 };
    if samples == 0 {
        return 0.0;
    }
    point_estimate(p, d(n).normalize_or_zero(), &s, samples, seed, 0, vis)
}

/// Ray-cast polygon-to-polygon form factor F(recv → src): the mean of [`point_to_polygon`]
/// over `recv_samples` stratified points on the receiver, each with its own stratification of
/// `src_samples` points on the source (`recv_samples * src_samples` shadow rays).
pub fn polygon_to_polygon(
    recv: &[Vec3],
    src: &[Vec3],
    recv_samples: u32,
    src_samples: u32,
    seed: u64,
    vis: &Visibility,
) -> f64 {
    let (Some(r), Some(s)) = (Source::new(recv), Source::new(src)) else { return 0.0 };
    if recv_samples == 0 || src_samples == 0 {
        return 0.0;
    }
    // A different seed for the receiver's points than for any source stratification.
    let rseed = mix64(seed ^ 0x7265_6365_6976_6572);
    let mut sum = 0.0;
    let strata = Strata::new(rseed, 0, recv_samples);
    for i in 0..recv_samples {
        let p = r.fan.sample(strata.get(i));
        sum += point_estimate(p, r.normal, &s, src_samples, seed, i as u64 + 1, vis);
    }
    sum / recv_samples as f64
}

/// The exact unoccluded form factor ([`analytic::point_to_polygon`]) times the fraction of
/// `shadow_samples` shadow rays from `p` to stratified points on `src` that are unoccluded.
///
/// The fraction is by area, not weighted by the kernel, so it is exact when the source is fully
/// visible or fully hidden and an approximation in between (the usual trade: the cheap part of
/// the form factor is exact, only visibility is sampled). The stratification is seeded from
/// `p`, so it is deterministic and differs between receiver points.
pub fn analytic_visible(p: Vec3, n: Vec3, src: &[Vec3], vis: &Visibility, shadow_samples: u32) -> f64 {
    let f = analytic::point_to_polygon(p, n, src);
    if f == 0.0 || shadow_samples == 0 {
        return f;
    }
    let Some(s) = Source::new(src) else { return 0.0 };
    let seed = mix64(((p.x.to_bits() as u64) << 32 | p.y.to_bits() as u64) ^ mix64(p.z.to_bits() as u64));
    let mut seen = 0u32;
    let strata = Strata::new(seed, 0, shadow_samples);
    for i in 0..shadow_samples {
        let q = s.fan.sample(strata.get(i));
        seen += vis.visible(p, q) as u32;
    }
    f * seen as f64 / shadow_samples as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f32, lo: f32, hi: f32) -> [Vec3; 4] {
        [Vec3::new(lo, lo, z), Vec3::new(hi, lo, z), Vec3::new(hi, hi, z), Vec3::new(lo, hi, z)]
    }

    #[test]
    fn visibility_sees_blockers_but_not_the_endpoints_surfaces() {
        let none = Visibility::none();
        assert!(none.visible(Vec3::ZERO, Vec3::Z));
        let q = square(0.5, -1.0, 1.0);
        let vis = Visibility::from_polygons(&[q][..]);
        assert_eq!(vis.triangle_count(), 2);
        assert!(!vis.visible(Vec3::ZERO, Vec3::Z));
        assert!(!vis.visible(Vec3::Z, Vec3::ZERO), "both faces block");
        assert!(vis.visible(Vec3::new(2.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 1.0)), "beside the blocker");
        // Endpoints on the blocker itself: the segment starts or ends there, not blocked.
        assert!(vis.visible(Vec3::new(0.2, 0.3, 0.5), Vec3::new(0.0, 0.0, 2.0)));
        assert!(vis.visible(Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.2, 0.3, 0.5)));
        // The same at a large scale and offset.
        let big: Vec<[Vec3; 3]> = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
            .iter()
            .map(|t| t.map(|v| v * 1000.0 + Vec3::splat(5e4)))
            .collect();
        let vis = Visibility::new(big);
        let o = Vec3::splat(5e4);
        assert!(vis.visible(o + Vec3::new(200.0, 300.0, 500.0), o + Vec3::new(0.0, 0.0, 2000.0)));
        assert!(!vis.visible(o, o + Vec3::new(0.0, 0.0, 1000.0)));
    }

    #[test]
    fn ray_cast_to_an_overhead_square_converges_to_the_exact_value() {
        let src = square(1.0, -0.5, 0.5);
        let src = [src[0], src[3], src[2], src[1]];
        let exact = analytic::point_to_polygon(Vec3::ZERO, Vec3::Z, &src);
        let f = point_to_polygon(Vec3::ZERO, Vec3::Z, &src, 1024, 3, &Visibility::none());
        assert!((f - exact).abs() < 3e-3 * exact, "{f} vs {exact}");
        // Deterministic from the seed, different across seeds.
        assert_eq!(f, point_to_polygon(Vec3::ZERO, Vec3::Z, &src, 1024, 3, &Visibility::none()));
        assert_ne!(f, point_to_polygon(Vec3::ZERO, Vec3::Z, &src, 1024, 4, &Visibility::none()));
        // Back face: nothing.
        assert_eq!(
            point_to_polygon(Vec3::ZERO, Vec3::Z, &square(1.0, -0.5, 0.5), 64, 3, &Visibility::none()),
            0.0
        );
    }
}
