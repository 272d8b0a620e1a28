//! Scenes, rays and the brute-force reference shared by the integration tests.
#![allow(dead_code)]

use prism_accel::Bvh;
use prism_core::mesh::Mesh;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Sphere, Triangle, WatertightRay};
use prism_core::{Aabb, Ray, Vec3A};

pub fn rng(seed: u64) -> Sampler {
    Sampler::new(seed, 0xacce1, 0)
}

pub fn vec_in(s: &mut Sampler, lo: f32, hi: f32) -> Vec3A {
    Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * (hi - lo) + Vec3A::splat(lo)
}

pub fn mesh_triangles(m: &Mesh) -> Vec<Triangle> {
    (0..m.triangle_count()).map(|i| Triangle::from_array(m.triangle(i))).collect()
}

pub fn tri_bounds(t: &Triangle) -> Aabb {
    Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
}

pub fn sphere_bounds(s: &Sphere) -> Aabb {
    Aabb::new(s.center - Vec3A::splat(s.radius), s.center + Vec3A::splat(s.radius))
}

/// A random soup in [-1, 1]^3: small triangles, long slivers, zero-area ones and triangles
/// lying exactly in axis planes.
pub fn triangle_soup(seed: u64, n: usize) -> Vec<Triangle> {
    let mut s = rng(seed);
    (0..n)
        .map(|i| {
            let c = vec_in(&mut s, -1.0, 1.0);
            let mut v = [0; 3].map(|_| c + vec_in(&mut s, -0.15, 0.15));
            match i % 20 {
                0 => v[2] = v[0] + (v[1] - v[0]) * 0.5,
                1 => v[1] = c + vec_in(&mut s, -1.0, 1.0),
                2 => {
                    let z = (c.z * 4.0).round() / 4.0;
                    v.iter_mut().for_each(|p| p.z = z);
                }
                3 => v[1] = v[0],
                _ => {}
            }
            Triangle { v }
        })
        .collect()
}

/// Rays from outside aimed at the scene, from outside in random directions, from inside
/// (some with `t_min > 0`), along the axes, and with one zero direction component.
/// `scale` is the scene's radius.
pub fn random_rays(seed: u64, n: usize, scale: f32) -> Vec<Ray> {
    let mut s = rng(seed);
    (0..n)
        .map(|i| {
            let (origin, dir) = match i % 8 {
                0..=2 => {
                    let o = uniform_sphere(s.next_2d()) * 3.0 * scale;
                    let target = vec_in(&mut s, -1.2, 1.2) * scale;
                    (o, target - o)
                }
                3 => (uniform_sphere(s.next_2d()) * 3.0 * scale, uniform_sphere(s.next_2d())),
                4 | 5 => {
                    (uniform_sphere(s.next_2d()) * s.next_f32() * 0.8 * scale, uniform_sphere(s.next_2d()))
                }
                6 => {
                    let mut d = Vec3A::ZERO;
                    d[(s.next_f32() * 3.0) as usize % 3] = if s.next_f32() < 0.5 { -1.0 } else { 1.0 };
                    (vec_in(&mut s, -1.5, 1.5) * scale, d)
                }
                _ => {
                    let mut d = uniform_sphere(s.next_2d());
                    d[(s.next_f32() * 3.0) as usize % 3] = 0.0;
                    (vec_in(&mut s, -1.5, 1.5) * scale, d)
                }
            };
            let mut ray = Ray::new(origin, dir);
            if i % 16 == 5 {
                ray.t_min = s.next_f32() * 0.3 * scale;
            }
            ray
        })
        .collect()
}

/// Axis-parallel rays through mesh vertices exactly: they hit edges and vertices shared by
/// several triangles, and their origins lie on box faces.
pub fn vertex_rays(m: &Mesh, n: usize) -> Vec<Ray> {
    let step = (m.vertex_count() / n).max(1);
    (0..m.vertex_count())
        .step_by(step)
        .take(n)
        .enumerate()
        .map(|(i, v)| {
            let p = Vec3A::from(m.positions[v]);
            let axis = i % 3;
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let mut o = p;
            o[axis] = -3.0 * sign;
            let mut d = Vec3A::ZERO;
            d[axis] = sign;
            Ray::new(o, d)
        })
        .collect()
}

/// The reference: every primitive in id order, keeping the first of exact ties (the same
/// rule as the BVH), with `t_max` shrinking as the BVH does.
pub fn brute_closest(
    n: usize,
    ray: &Ray,
    mut test: impl FnMut(u32, &Ray) -> Option<f32>,
) -> Option<(u32, f32)> {
    let mut r = *ray;
    let mut best = None;
    for p in 0..n as u32 {
        if let Some(t) = test(p, &r) {
            if t >= r.t_min && t <= r.t_max && best.is_none_or(|(_, bt)| t < bt) {
                best = Some((p, t));
                r.t_max = t;
            }
        }
    }
    best
}

#[derive(Debug, Default)]
pub struct Tally {
    pub rays: usize,
    pub hits: usize,
    pub shadow_hits: usize,
    /// Closest hits where the BVH chose another primitive at the same distance.
    pub ties: usize,
}

/// Whether two closest-hit answers agree: the same primitive at the same distance, or, for a
/// tie, distances within 1e-5 relative where `retest` confirms the other primitive's hit.
/// Returns `Some(is_tie)` when they agree.
pub fn same_hit(
    a: Option<(u32, f32)>,
    b: Option<(u32, f32)>,
    retest: impl Fn(u32) -> Option<f32>,
) -> Option<bool> {
    match (a, b) {
        (None, None) => Some(false),
        (Some(a), Some(b)) if a == b => Some(false),
        (Some((pa, ta)), Some((_, tb))) => {
            let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * x.abs().max(y.abs());
            (close(ta, tb) && retest(pa).is_some_and(|t| t == ta)).then_some(true)
        }
        _ => None,
    }
}

/// Compare closest hit and any hit against brute force on every ray. `prep` computes the
/// per-ray part of the primitive test once; `hit` tests primitive `p` against the interval
/// of the ray it is handed. Any-hit rays are cut at fractions of the true hit distance
/// (including just before and just after it).
pub fn compare<P>(
    bvh: &Bvh,
    n: usize,
    rays: &[Ray],
    prep: impl Fn(&Ray) -> P,
    hit: impl Fn(&P, u32, &Ray) -> Option<f32>,
) -> Tally {
    let mut tally = Tally::default();
    for (i, ray) in rays.iter().enumerate() {
        let p = prep(ray);
        let want = brute_closest(n, ray, |q, r| hit(&p, q, r));
        let got = bvh.closest_hit(ray, |q, r| hit(&p, q, r));
        let Some(tie) = same_hit(got, want, |q| hit(&p, q, ray)) else {
            panic!("closest hit of ray {i}: {ray:?}: BVH {got:?}, brute force {want:?}");
        };
        let shadow = match want {
            Some((_, t)) => {
                let f = [0.5, 0.999, 1.001, 2.0][i % 4];
                ray.with_t_max((t * f).max(ray.t_min))
            }
            None => *ray,
        };
        let want_any = want.is_some_and(|(_, t)| t <= shadow.t_max);
        let got_any = bvh.any_hit(&shadow, |q, r| hit(&p, q, r).is_some());
        assert_eq!(got_any, want_any, "any hit of ray {i}: {shadow:?}");
        tally.rays += 1;
        tally.hits += want.is_some() as usize;
        tally.shadow_hits += want_any as usize;
        tally.ties += tie as usize;
    }
    tally
}

pub fn tri_prep(ray: &Ray) -> WatertightRay {
    WatertightRay::new(ray)
}

/// Triangles with bounding spheres, which the test uses as a cheap conservative reject:
/// brute force over 100,000 rays is otherwise most of the suite's time. The BVH and the
/// reference call the same test, so the comparison is unaffected.
pub struct TriSet {
    pub tris: Vec<Triangle>,
    spheres: Vec<(Vec3A, f32)>,
}

impl TriSet {
    pub fn new(tris: Vec<Triangle>) -> Self {
        let spheres = tris
            .iter()
            .map(|t| {
                let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
                let r = t.v.iter().map(|v| v.distance(c)).fold(0.0, f32::max);
                (c, r * 1.001 + 1e-6 * c.abs().max_element().max(1.0))
            })
            .collect();
        TriSet { tris, spheres }
    }

    pub fn len(&self) -> usize {
        self.tris.len()
    }

    pub fn bounds(&self) -> Vec<Aabb> {
        self.tris.iter().map(tri_bounds).collect()
    }

    /// The watertight test over the handed ray's interval.
    #[inline]
    pub fn hit(&self, wr: &WatertightRay, p: u32, r: &Ray) -> Option<f32> {
        let (c, rad) = self.spheres[p as usize];
        let oc = c - r.origin;
        let b = oc.dot(r.dir);
        if (oc - r.dir * b).length_squared() > rad * rad || b + rad < r.t_min || b - rad > r.t_max {
            return None;
        }
        let mut w = *wr;
        w.t_min = r.t_min;
        w.t_max = r.t_max;
        self.tris[p as usize].intersect_watertight(&w).map(|h| h.t)
    }
}
