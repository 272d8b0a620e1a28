//! The kd-tree against brute force on every query of the common API, over curved, random,
//! flat, degenerate, empty and single-primitive scenes.

mod common;

use common::{TriSet, mesh_triangles, random_rays, rng, triangle_soup, vec_in, vertex_rays};
use glam::Vec3A;
use prism_accel::{BruteForce, Frustum, KdConfig, KdTree, Primitives, Region, SpatialIndex};
use prism_core::mesh::icosphere;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray};
use std::cell::Cell;
use std::time::Instant;

/// Triangles as a `Primitives` set (with a bounding-sphere reject to keep brute force fast;
/// both sides call the same test).
struct Tris(TriSet);

impl Tris {
    fn new(tris: Vec<Triangle>) -> Self {
        Tris(TriSet::new(tris))
    }
}

impl Primitives for Tris {
    fn count(&self) -> usize {
        self.0.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        let t = &self.0.tris[i as usize];
        Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
    }
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
        self.0.hit(&WatertightRay::new(ray), i, ray)
    }
}

/// Six icospheres, as in `index_queries.rs`.
fn spheres_scene() -> Tris {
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
    Tris::new(tris)
}

/// Rays from a cube of half-size `6 * scale / 4` in uniform directions (as in
/// `index_queries.rs`), then the shared mix of aimed, inside, axis-parallel and
/// zero-component rays.
fn rays_for(scale: f32, n: usize, seed: u64) -> Vec<Ray> {
    let mut s = Sampler::new(77 + seed, 0, 0);
    let mut v: Vec<Ray> = (0..n / 2)
        .map(|_| {
            let o = (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * 1.5 * scale;
            Ray::new(o, uniform_sphere(s.next_2d()))
        })
        .collect();
    v.extend(random_rays(seed, n - n / 2, scale));
    v
}

/// Check `index` against brute force on every query (after `index_queries.rs`'s helper,
/// generic over the primitives and the rays). `scale` is the scene's radius.
fn check_all<I: SpatialIndex, P: Primitives>(index: &I, prims: &P, rays: &[Ray], scale: f32) -> usize {
    let brute = BruteForce;
    let mut s = Sampler::new(77, 0, 0);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut hits = 0;
    for r in rays {
        let (x, y) = (index.closest_hit(prims, r), brute.closest_hit(prims, r));
        match (x, y) {
            (None, None) => {}
            (Some((pi, ti)), Some((pb, tb))) => {
                hits += 1;
                assert!((ti - tb).abs() <= 1e-5 * tb.abs().max(1.0), "t {ti} vs {tb} for {r:?}");
                assert!(pi == pb || ti == tb, "prim {pi} vs {pb} for {r:?}");
            }
            _ => panic!("hit/miss disagree: {x:?} vs {y:?} for {r:?}"),
        }
        assert_eq!(index.any_hit(prims, r), y.is_some(), "{r:?}");
        let short = r.with_t_max(y.map_or(3.0 * scale, |h| (h.1 * 0.5).max(r.t_min)));
        assert_eq!(index.any_hit(prims, &short), brute.any_hit(prims, &short), "{short:?}");
        index.all_hits(prims, r, &mut a);
        brute.all_hits(prims, r, &mut b);
        assert_eq!(
            a.iter().map(|h| h.0).collect::<Vec<_>>(),
            b.iter().map(|h| h.0).collect::<Vec<_>>(),
            "{r:?}"
        );
    }
    let k4 = scale / 4.0;
    for k in 0..50 {
        let c = (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0) * scale;
        let regions = [
            Region::Box(Aabb::new(c, c + Vec3A::splat((0.3 + k as f32 * 0.05) * k4))),
            Region::Sphere { center: c, radius: (0.2 + k as f32 * 0.04) * k4 },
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
                0.1 * k4,
                20.0 * k4,
            )),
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

#[test]
fn kdtree_matches_brute_force_on_spheres_with_100k_rays() {
    let prims = spheres_scene();
    let t0 = Instant::now();
    let kd = KdTree::build(&prims);
    let build = t0.elapsed();
    let st = kd.index_stats();
    assert!(st.nodes > 100 && st.leaves > 50, "{st:?}");
    assert!(st.references >= prims.count());
    let rays = rays_for(4.0, 120_000, 1);
    let t0 = Instant::now();
    let hits = check_all(&kd, &prims, &rays, 4.0);
    assert!(hits > 10_000, "only {hits} hits");
    eprintln!(
        "spheres: {} tris, build {build:?}, {st:?}, check_all of {} rays {:?}",
        prims.count(),
        rays.len(),
        t0.elapsed()
    );
}

#[test]
fn kdtree_matches_brute_force_on_a_random_soup() {
    // Slivers, zero-area triangles and triangles lying exactly in axis planes.
    let prims = Tris::new(triangle_soup(5, 3000));
    let kd = KdTree::build(&prims);
    let rays = rays_for(1.0, 40_000, 2);
    check_all(&kd, &prims, &rays, 1.0);
}

#[test]
fn kdtree_axis_parallel_rays_through_vertices() {
    let m = icosphere(3);
    let prims = Tris::new(mesh_triangles(&m));
    let kd = KdTree::build(&prims);
    let mut rays = vertex_rays(&m, 600);
    // And axis rays on a lattice, whose origins lie on split planes at box boundaries.
    let mut s = rng(9);
    for i in 0..6000 {
        let mut o = vec_in(&mut s, -1.1, 1.1);
        let axis = i % 3;
        o[axis] = if i % 2 == 0 { -3.0 } else { 3.0 };
        // Snap some origins to vertex coordinates.
        if i % 4 == 0 {
            let v = Vec3A::from(m.positions[i % m.vertex_count()]);
            o[(axis + 1) % 3] = v[(axis + 1) % 3];
        }
        let mut d = Vec3A::ZERO;
        d[axis] = -o[axis].signum();
        rays.push(Ray::new(o, d));
    }
    check_all(&kd, &prims, &rays, 1.0);
}

#[test]
fn kdtree_flat_scenes() {
    // Everything in the plane z = 0.25: the root cell has no depth.
    let mut s = rng(3);
    let flat: Vec<Triangle> = (0..1500)
        .map(|_| {
            let c = vec_in(&mut s, -1.0, 1.0);
            let v = [0; 3].map(|_| {
                let mut p = c + vec_in(&mut s, -0.1, 0.1);
                p.z = 0.25;
                p
            });
            Triangle { v }
        })
        .collect();
    let prims = Tris::new(flat);
    let kd = KdTree::build(&prims);
    assert!(kd.index_stats().leaves > 10, "a flat scene still splits in x and y");
    let mut rays = rays_for(1.0, 20_000, 3);
    // Rays lying in the plane, and rays straight down onto it.
    for i in 0..2000 {
        let o = vec_in(&mut s, -1.2, 1.2);
        rays.push(Ray::new(
            Vec3A::new(o.x, o.y, 0.25),
            uniform_sphere(s.next_2d()) * Vec3A::new(1.0, 1.0, 0.0),
        ));
        rays.push(Ray::new(
            Vec3A::new(o.x, o.y, if i % 2 == 0 { 2.0 } else { -2.0 }),
            Vec3A::Z * -o.z.signum(),
        ));
    }
    rays.retain(|r| r.dir.is_finite());
    check_all(&kd, &prims, &rays, 1.0);

    // Axis-aligned quads on a lattice: many planar events at shared positions, every
    // orientation.
    let mut quads = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            let (x, y) = (i as f32 * 0.2 - 1.0, j as f32 * 0.2 - 1.0);
            let axis = (i + j) % 3;
            let p = |a: f32, b: f32| {
                let mut v = Vec3A::new(x, y, 0.0);
                v[(axis + 1) % 3] += a;
                v[(axis + 2) % 3] += b;
                v
            };
            quads.push(Triangle::new(p(0.0, 0.0), p(0.2, 0.0), p(0.2, 0.2)));
            quads.push(Triangle::new(p(0.0, 0.0), p(0.2, 0.2), p(0.0, 0.2)));
        }
    }
    let prims = Tris::new(quads);
    let kd = KdTree::build(&prims);
    check_all(&kd, &prims, &rays_for(1.2, 20_000, 4), 1.2);
}

#[test]
fn kdtree_empty_single_and_duplicate_inputs() {
    let empty = Tris::new(Vec::new());
    let kd = KdTree::build(&empty);
    assert!(kd.is_empty());
    assert_eq!(kd.index_stats().nodes, 0);
    check_all(&kd, &empty, &rays_for(1.0, 200, 5), 1.0);

    let one =
        Tris::new(vec![Triangle::new(Vec3A::new(-0.5, -0.5, 0.0), Vec3A::new(0.5, -0.5, 0.1), Vec3A::Y)]);
    let kd = KdTree::build(&one);
    assert_eq!(kd.index_stats().leaves, 1);
    check_all(&kd, &one, &rays_for(1.0, 5000, 6), 1.0);

    // The same triangle 200 times, plus one big triangle over everything: no split pays
    // for the copies; ties must go to the lowest id.
    let t =
        Triangle::new(Vec3A::new(-0.3, -0.3, 0.2), Vec3A::new(0.4, -0.2, 0.0), Vec3A::new(0.0, 0.5, -0.1));
    let mut v = vec![t; 200];
    v.push(Triangle::new(
        Vec3A::new(-1.0, -1.0, -1.0),
        Vec3A::new(1.0, -1.0, 1.0),
        Vec3A::new(0.0, 1.0, 0.0),
    ));
    let dup = Tris::new(v);
    let kd = KdTree::build(&dup);
    check_all(&kd, &dup, &rays_for(1.0, 5000, 7), 1.0);

    // Degenerate boxes (NaN) are left out, like brute force's `find_in` does.
    let nan = Triangle::new(Vec3A::splat(f32::NAN), Vec3A::splat(f32::NAN), Vec3A::splat(f32::NAN));
    let inf = Triangle::new(Vec3A::splat(f32::INFINITY), Vec3A::ZERO, Vec3A::X);
    let mixed = Tris::new(vec![nan, t, inf]);
    let kd = KdTree::build(&mixed);
    assert_eq!(kd.index_stats().references, 1);
    let mut out = Vec::new();
    kd.front_to_back(&mixed, Vec3A::splat(3.0), &mut out);
    assert_eq!(out, vec![1]);
}

#[test]
fn kdtree_configs_and_limits() {
    let prims = Tris::new(triangle_soup(11, 1500));
    let rays = rays_for(1.0, 5000, 8);
    for cfg in [
        KdConfig { max_depth: Some(0), ..Default::default() },
        KdConfig { max_depth: Some(4), ..Default::default() },
        KdConfig { leaf_size: 16, ..Default::default() },
        KdConfig { empty_bonus: 0.0, ..Default::default() },
        KdConfig { intersection_cost: 80.0, empty_bonus: 0.5, ..Default::default() },
    ] {
        let kd = KdTree::build_with(&prims, cfg);
        let st = kd.index_stats();
        if let Some(d) = cfg.max_depth {
            assert!(st.max_depth <= d, "{cfg:?}: {st:?}");
        }
        check_all(&kd, &prims, &rays, 1.0);
    }
}

#[test]
fn kdtree_saves_primitive_tests() {
    let prims = spheres_scene();
    let kd = KdTree::build(&prims);
    let rays = rays_for(4.0, 20_000, 9);
    let tests = Cell::new(0usize);
    let t0 = Instant::now();
    let mut hits = 0;
    for r in &rays {
        let wr = WatertightRay::new(r);
        hits += kd
            .closest_hit(r, |p, rr| {
                tests.set(tests.get() + 1);
                prims.0.hit(&wr, p, rr)
            })
            .is_some() as usize;
    }
    let el = t0.elapsed();
    let per_ray = tests.get() as f64 / rays.len() as f64;
    eprintln!(
        "kd closest hit: {:.1} primitive tests per ray of {}, {hits} hits, {:.0} ns/ray",
        per_ray,
        prims.count(),
        el.as_nanos() as f64 / rays.len() as f64
    );
    assert!(per_ray < prims.count() as f64 / 40.0, "{per_ray} tests per ray");
}

/// Many more seeds and rays than the default run (`cargo test -- --ignored`).
#[test]
#[ignore]
fn kdtree_stress_many_seeds() {
    for seed in 100..110u64 {
        let prims = Tris::new(triangle_soup(seed, 2000));
        let cfg = [
            KdConfig::default(),
            KdConfig { intersection_cost: 80.0, empty_bonus: 0.5, ..Default::default() },
        ][seed as usize % 2];
        let kd = KdTree::build_with(&prims, cfg);
        check_all(&kd, &prims, &rays_for(1.0, 60_000, seed), 1.0);
        let m = icosphere(3 + (seed % 2) as u32);
        let prims = Tris::new(mesh_triangles(&m));
        let kd = KdTree::build_with(&prims, cfg);
        let mut rays = vertex_rays(&m, 2000);
        rays.extend(rays_for(1.0, 20_000, seed + 1000));
        check_all(&kd, &prims, &rays, 1.0);
    }
}

/// Building big nodes' subtrees on two threads gives the serial build's tree exactly (same
/// nodes, primitive order and statistics), however many threads run it.
#[test]
fn parallel_build_is_the_serial_build() {
    let prims = Tris::new(triangle_soup(5, 6000));
    let serial = KdTree::build_with(&prims, KdConfig { parallel_min: usize::MAX, ..Default::default() });
    for threads in [2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let parallel =
            pool.install(|| KdTree::build_with(&prims, KdConfig { parallel_min: 200, ..Default::default() }));
        assert_eq!(parallel.nodes(), serial.nodes(), "{threads} threads");
        assert_eq!(parallel.prim_indices(), serial.prim_indices());
        assert_eq!(format!("{:?}", parallel.index_stats()), format!("{:?}", serial.index_stats()));
        // And it answers every query as brute force does (the node boxes too).
        check_all(&parallel, &prims, &rays_for(1.0, 3000, 21), 1.0);
    }
    assert!(serial.nodes().len() > 1000, "{} nodes: too few to split in parallel", serial.nodes().len());
}
