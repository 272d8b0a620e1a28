//! Every query of the common API against brute force, over triangle scenes with a cheap
//! bounding-sphere reject (brute force over 100,000 rays is otherwise the suite's time).
//! Included by path from the wide and sphere BVH tests.
#![allow(dead_code)]

use prism_accel::{BruteForce, Frustum, Primitives, Region, SpatialIndex};
use prism_core::mesh::{Mesh, icosphere};
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray, Vec3A};

/// Triangles as `Primitives`, with the watertight test behind a conservative sphere reject
/// (the index and the reference call the same test, so the comparison is unaffected).
pub struct Tris {
    pub tris: Vec<Triangle>,
    spheres: Vec<(Vec3A, f32)>,
}

impl Tris {
    pub fn new(tris: Vec<Triangle>) -> Self {
        let spheres = tris
            .iter()
            .map(|t| {
                let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
                let r = t.v.iter().map(|v| v.distance(c)).fold(0.0, f32::max);
                (c, r * 1.001 + 1e-6 * c.abs().max_element().max(1.0))
            })
            .collect();
        Tris { tris, spheres }
    }

    pub fn bounds(&self) -> Vec<Aabb> {
        (0..self.tris.len() as u32).map(|i| Primitives::bounds(self, i)).collect()
    }
}

impl Primitives for Tris {
    fn count(&self) -> usize {
        self.tris.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        let t = &self.tris[i as usize];
        Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
    }
    #[inline]
    fn intersect(&self, i: u32, r: &Ray) -> Option<f32> {
        let (c, rad) = self.spheres[i as usize];
        let oc = c - r.origin;
        let b = oc.dot(r.dir);
        if (oc - r.dir * b).length_squared() > rad * rad || b + rad < r.t_min || b - rad > r.t_max {
            return None;
        }
        self.tris[i as usize].intersect_watertight(&WatertightRay::new(r)).map(|h| h.t)
    }
}

pub fn mesh_triangles(m: &Mesh) -> Vec<Triangle> {
    (0..m.triangle_count()).map(|i| Triangle::from_array(m.triangle(i))).collect()
}

/// Six icospheres scattered around (the scene of `index_queries.rs`).
pub fn spheres_scene() -> Tris {
    let mut tris = Vec::new();
    for k in 0..6 {
        let m = icosphere(2);
        let c = Vec3A::new((k % 3) as f32 * 2.5 - 2.5, (k / 3) as f32 * 2.5 - 1.25, (k as f32 * 0.7).sin());
        for t in mesh_triangles(&m) {
            tris.push(Triangle { v: t.v.map(|v| v * 0.9 + c) });
        }
    }
    Tris::new(tris)
}

/// A random soup in [-4, 4]^3 of small and long triangles, zero-area ones, triangles in
/// axis planes on a grid (exact ties between stacked copies) and duplicates.
pub fn soup_scene(seed: u64, n: usize) -> Tris {
    let mut s = Sampler::new(seed, 7, 0);
    let mut v = |lo: f32, hi: f32| {
        Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * (hi - lo) + Vec3A::splat(lo)
    };
    let mut tris: Vec<Triangle> = Vec::with_capacity(n);
    for i in 0..n {
        let c = v(-4.0, 4.0);
        let mut t = Triangle { v: [c + v(-0.4, 0.4), c + v(-0.4, 0.4), c + v(-0.4, 0.4)] };
        match i % 16 {
            0 => t.v[2] = t.v[0] + (t.v[1] - t.v[0]) * 0.5,
            1 => t.v[1] = c + v(-3.0, 3.0),
            2 => {
                let z = (c.z * 2.0).round() / 2.0;
                t.v.iter_mut().for_each(|p| p.z = z);
            }
            3 if i > 0 => t = tris[i - 1],
            4 => t.v[1] = t.v[0],
            _ => {}
        }
        tris.push(t);
    }
    Tris::new(tris)
}

/// Rays from the box `[-6, 6]^3` in uniform directions, mixed with axis-parallel rays,
/// rays with a zero direction component from grid origins (on box planes), rays aimed at
/// the scene from afar, and rays with `t_min > 0` or a finite `t_max`.
pub fn rays(seed: u64, n: usize) -> Vec<Ray> {
    let mut s = Sampler::new(seed, 11, 0);
    (0..n)
        .map(|i| {
            let mut o = (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * 6.0;
            let mut d = uniform_sphere(s.next_2d());
            match i % 10 {
                0 => {
                    d = Vec3A::ZERO;
                    d[i / 10 % 3] = if i % 20 == 0 { 1.0 } else { -1.0 };
                }
                1 => {
                    d[i / 10 % 3] = 0.0;
                    o = (o * 4.0).round() / 4.0;
                }
                2 => {
                    let target = (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * 3.0;
                    o = uniform_sphere(s.next_2d()) * 40.0;
                    d = target - o;
                }
                _ => {}
            }
            let mut r = Ray::new(o, d);
            match i % 13 {
                0 => r.t_min = s.next_f32() * 2.0,
                1 => r.t_max = s.next_f32() * 5.0,
                _ => {}
            }
            r
        })
        .collect()
}

/// Check `index` against brute force on every query: closest hit (exactly the same
/// primitive and distance, or a tie at exactly the same distance), any hit on the full ray
/// and on one cut short, all hits, and `regions` rounds of box, sphere and frustum regions
/// and front-to-back orders.
pub fn check_all<I: SpatialIndex>(index: &I, prims: &Tris, rays: &[Ray], regions: usize) -> usize {
    let brute = BruteForce;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut hits = 0;
    for (i, r) in rays.iter().enumerate() {
        let (x, y) = (index.closest_hit(prims, r), brute.closest_hit(prims, r));
        match (x, y) {
            (None, None) => {}
            (Some((pi, ti)), Some((pb, tb))) => {
                hits += 1;
                assert!(
                    ti == tb && (pi == pb || prims.intersect(pi, r) == Some(ti)),
                    "ray {i} {r:?}: index {x:?}, brute force {y:?}"
                );
            }
            _ => panic!("ray {i}: hit/miss disagree: {x:?} vs {y:?} for {r:?}"),
        }
        assert_eq!(index.any_hit(prims, r), y.is_some(), "any hit of ray {i}");
        if i % 4 == 0 {
            let short =
                r.with_t_max(y.map_or(3.0, |h| h.1 * [0.5, 0.9999, 1.0001, 1.0][i / 4 % 4]).max(r.t_min));
            assert_eq!(index.any_hit(prims, &short), brute.any_hit(prims, &short), "short ray {i}");
            index.all_hits(prims, r, &mut a);
            brute.all_hits(prims, r, &mut b);
            assert_eq!(
                a.iter().map(|h| h.0).collect::<Vec<_>>(),
                b.iter().map(|h| h.0).collect::<Vec<_>>(),
                "all hits of ray {i}"
            );
        }
    }
    let mut s = Sampler::new(77, 3, 0);
    for k in 0..regions {
        let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 8.0 - 4.0;
        let f = (-c).normalize_or(Vec3A::Z);
        let up = Vec3A::Y.cross(c).normalize_or(Vec3A::X).cross(f).normalize_or(Vec3A::Y);
        let regions = [
            Region::Box(Aabb::new(c, c + Vec3A::splat(0.3 + k as f32 * 0.05))),
            Region::Sphere { center: c, radius: 0.2 + k as f32 * 0.04 },
            Region::Frustum(Frustum::perspective(c * 2.0, f, up, 0.5, 1.3, 0.1, 20.0)),
        ];
        for region in &regions {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            index.find_in(prims, region, &mut x);
            brute.find_in(prims, region, &mut y);
            assert_eq!(x, y, "{region:?}");
        }
        let (mut x, mut y) = (Vec::new(), Vec::new());
        index.front_to_back(prims, c, &mut x);
        brute.front_to_back(prims, c, &mut y);
        assert_eq!(x, y, "front to back from {c:?}");
    }
    hits
}
