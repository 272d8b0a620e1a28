//! Every spatial index against brute force on every query of the common API.

use glam::Vec3A;
use prism_accel::{BruteForce, Bvh, Frustum, Primitives, Region, SpatialIndex};
use prism_core::mesh::icosphere;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray};

/// Triangles of a few icospheres scattered around, as a `Primitives` set.
pub struct Tris(pub Vec<Triangle>);

impl Primitives for Tris {
    fn count(&self) -> usize {
        self.0.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        let t = &self.0[i as usize];
        Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
    }
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
        self.0[i as usize].intersect_watertight(&WatertightRay::new(ray)).map(|h| h.t)
    }
}

pub fn scene() -> Tris {
    let mut tris = Vec::new();
    for k in 0..6 {
        let m = icosphere(2);
        let c = Vec3A::new((k % 3) as f32 * 2.5 - 2.5, (k / 3) as f32 * 2.5 - 1.25, (k as f32 * 0.7).sin());
        for i in 0..m.triangle_count() {
            let [a, b, d] = m.triangle(i);
            tris.push(Triangle::new(
                Vec3A::from(a) * 0.9 + c,
                Vec3A::from(b) * 0.9 + c,
                Vec3A::from(d) * 0.9 + c,
            ));
        }
    }
    Tris(tris)
}

pub fn random_ray(s: &mut Sampler) -> Ray {
    let o = (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * 6.0;
    Ray::new(o, uniform_sphere(s.next_2d()))
}

/// Check `index` against brute force on every query.
pub fn check_all<I: SpatialIndex>(index: &I, prims: &Tris, rays: usize) {
    let brute = BruteForce;
    let mut s = Sampler::new(77, 0, 0);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..rays {
        let r = random_ray(&mut s);
        let (x, y) = (index.closest_hit(prims, &r), brute.closest_hit(prims, &r));
        match (x, y) {
            (None, None) => {}
            (Some((pi, ti)), Some((pb, tb))) => {
                assert!((ti - tb).abs() <= 1e-5 * tb.abs().max(1.0), "t {ti} vs {tb}");
                assert!(pi == pb || ti == tb, "prim {pi} vs {pb}");
            }
            _ => panic!("hit/miss disagree: {x:?} vs {y:?} for {r:?}"),
        }
        assert_eq!(index.any_hit(prims, &r), y.is_some());
        let short = r.with_t_max(y.map_or(3.0, |h| h.1 * 0.5));
        assert_eq!(index.any_hit(prims, &short), brute.any_hit(prims, &short));
        index.all_hits(prims, &r, &mut a);
        brute.all_hits(prims, &r, &mut b);
        assert_eq!(a.iter().map(|h| h.0).collect::<Vec<_>>(), b.iter().map(|h| h.0).collect::<Vec<_>>());
    }
    for k in 0..50 {
        let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 8.0 - 4.0;
        let regions = [
            Region::Box(Aabb::new(c, c + Vec3A::splat(0.3 + k as f32 * 0.05))),
            Region::Sphere { center: c, radius: 0.2 + k as f32 * 0.04 },
            Region::Frustum(Frustum::perspective(
                c * 2.0,
                (-c).normalize_or(Vec3A::Z),
                Vec3A::Y
                    .cross(c)
                    .normalize_or(Vec3A::X)
                    .cross((-c).normalize_or(Vec3A::Z))
                    .normalize_or(Vec3A::Y),
                0.5,
                1.3,
                0.1,
                20.0,
            )),
        ];
        for region in &regions {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            index.find_in(prims, region, &mut x);
            brute.find_in(prims, region, &mut y);
            assert_eq!(x, y, "{region:?}");
        }
        // Also from inside primitives' boxes (distance 0 to several at once).
        let inside = prims.0[(k * 37) % prims.0.len()].v[0];
        for eye in [c, inside] {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            index.front_to_back(prims, eye, &mut x);
            brute.front_to_back(prims, eye, &mut y);
            assert_eq!(x, y, "front to back from {eye:?}");
        }
    }
}

#[test]
fn bvh_answers_every_query_like_brute_force() {
    let prims = scene();
    let bounds: Vec<Aabb> = (0..prims.count() as u32).map(|i| prims.bounds(i)).collect();
    let bvh = Bvh::build(&bounds);
    check_all(&bvh, &prims, 20_000);
    assert!(bvh.index_stats().nodes > 1);
}
