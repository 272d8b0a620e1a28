//! The gridcell and the octree against brute force on every query of the common API, plus
//! the cases that break uniform grids and octrees: axis-parallel rays on cell planes, rays
//! starting inside, one primitive spanning every cell, flat and coincident scenes, empty and
//! single inputs, and a count of primitive tests proving the grid's mailboxing.

use glam::Vec3A;
use prism_accel::{BruteForce, Frustum, Grid, Octree, Primitives, Region, SpatialIndex};
use prism_core::mesh::icosphere;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray};
use rayon::prelude::*;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};

/// Triangles as `Primitives`, with a conservative bounding-sphere reject before the
/// watertight test: brute force over 100,000 rays is otherwise most of the file's time. The
/// indices and the reference call the same test, so the comparison is unaffected.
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
}

impl Primitives for Tris {
    fn count(&self) -> usize {
        self.tris.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        let t = &self.tris[i as usize];
        Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
    }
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

/// Counts every primitive test, to prove mailboxing.
struct Counting<'a> {
    inner: &'a Tris,
    tests: Vec<AtomicU32>,
}

impl<'a> Counting<'a> {
    fn new(inner: &'a Tris) -> Self {
        Counting { inner, tests: (0..inner.count()).map(|_| AtomicU32::new(0)).collect() }
    }
    /// The per-primitive counts since the last call, and reset them.
    fn take(&self) -> Vec<u32> {
        self.tests.iter().map(|c| c.swap(0, Ordering::Relaxed)).collect()
    }
}

impl Primitives for Counting<'_> {
    fn count(&self) -> usize {
        self.inner.count()
    }
    fn bounds(&self, i: u32) -> Aabb {
        self.inner.bounds(i)
    }
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
        self.tests[i as usize].fetch_add(1, Ordering::Relaxed);
        self.inner.intersect(i, ray)
    }
}

fn rng(seed: u64) -> Sampler {
    Sampler::new(seed, 0x911d, 0)
}

fn vec_in(s: &mut Sampler, lo: f32, hi: f32) -> Vec3A {
    Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * (hi - lo) + Vec3A::splat(lo)
}

fn small_triangle(s: &mut Sampler, c: Vec3A, size: f32) -> Triangle {
    Triangle::new(c + vec_in(s, -size, size), c + vec_in(s, -size, size), c + vec_in(s, -size, size))
}

/// The scene of `index_queries.rs`: six icospheres of 320 triangles (1920 in all).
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

/// Id of the huge triangle of [`huge_scene`].
const HUGE: u32 = 700;

/// 1500 small triangles in [-2, 2]^3 and, as id [`HUGE`], one slanted triangle whose box is
/// the whole scene: it is in every cell of the grid and every leaf of the octree.
fn huge_scene() -> Tris {
    let mut s = rng(5);
    let mut tris: Vec<Triangle> = (0..1500)
        .map(|_| {
            let c = vec_in(&mut s, -2.0, 2.0);
            small_triangle(&mut s, c, 0.12)
        })
        .collect();
    tris[HUGE as usize] =
        Triangle::new(Vec3A::new(-2.2, -2.2, -2.2), Vec3A::new(2.2, -2.2, 2.2), Vec3A::new(0.0, 2.2, 0.0));
    Tris::new(tris)
}

/// 1500 triangles all in the plane z = 0.3: zero extent along z.
fn flat_scene() -> Tris {
    let mut s = rng(9);
    let tris = (0..1500)
        .map(|i| {
            let c = vec_in(&mut s, -2.0, 2.0);
            let size = if i % 50 == 0 { 0.8 } else { 0.1 };
            let mut t = small_triangle(&mut s, c, size);
            t.v.iter_mut().for_each(|v| v.z = 0.3);
            t
        })
        .collect();
    Tris::new(tris)
}

/// Rays of every kind for a scene of radius about `scale`: from a surrounding box in random
/// directions, aimed from outside, from inside (some with `t_min > 0`), along the axes, and
/// with one zero direction component.
fn random_rays(seed: u64, n: usize, scale: f32) -> Vec<Ray> {
    let mut s = rng(seed);
    (0..n)
        .map(|i| {
            let (o, d) = match i % 8 {
                0..=2 => (vec_in(&mut s, -1.5, 1.5) * scale, uniform_sphere(s.next_2d())),
                3 | 4 => {
                    let o = uniform_sphere(s.next_2d()) * 2.5 * scale;
                    (o, vec_in(&mut s, -1.0, 1.0) * scale - o)
                }
                5 => (vec_in(&mut s, -0.9, 0.9) * scale, uniform_sphere(s.next_2d())),
                6 => {
                    let mut d = Vec3A::ZERO;
                    d[i / 8 % 3] = if s.next_f32() < 0.5 { -1.0 } else { 1.0 };
                    (vec_in(&mut s, -1.2, 1.2) * scale, d)
                }
                _ => {
                    let mut d = uniform_sphere(s.next_2d());
                    d[i / 8 % 3] = 0.0;
                    (vec_in(&mut s, -1.2, 1.2) * scale, d)
                }
            };
            let mut r = Ray::new(o, d);
            if i % 16 == 5 {
                r.t_min = s.next_f32() * 0.3 * scale;
            }
            r
        })
        .collect()
}

/// Brute force's answers for one ray.
struct Expected {
    closest: Option<(u32, f32)>,
    short: Ray,
    any_short: bool,
    all: Vec<u32>,
}

fn expected(prims: &Tris, rays: &[Ray]) -> Vec<Expected> {
    rays.par_iter()
        .map(|r| {
            let brute = BruteForce;
            let closest = brute.closest_hit(prims, r);
            let short = r.with_t_max(closest.map_or(3.0, |h| h.1 * 0.5).max(r.t_min));
            let mut all = Vec::new();
            brute.all_hits(prims, r, &mut all);
            Expected {
                closest,
                short,
                any_short: brute.any_hit(prims, &short),
                all: all.iter().map(|h| h.0).collect(),
            }
        })
        .collect()
}

/// Every ray query of `index` against brute force's answers.
fn check_rays<I: SpatialIndex>(index: &I, prims: &Tris, rays: &[Ray], want: &[Expected]) {
    let mut hits = Vec::new();
    for (i, (r, w)) in rays.iter().zip(want).enumerate() {
        // Exactly brute force's answer, ties to the lowest id included.
        let got = index.closest_hit(prims, r);
        assert_eq!(got, w.closest, "closest hit of ray {i} {r:?}");
        assert_eq!(index.any_hit(prims, r), w.closest.is_some(), "any hit of ray {i} {r:?}");
        assert_eq!(index.any_hit(prims, &w.short), w.any_short, "any hit of short ray {i} {:?}", w.short);
        index.all_hits(prims, r, &mut hits);
        assert!(hits.windows(2).all(|p| p[0].1.total_cmp(&p[1].1).then(p[0].0.cmp(&p[1].0)).is_lt()));
        assert!(
            hits.iter().map(|h| h.0).eq(w.all.iter().copied()),
            "all hits of ray {i} {r:?}: {hits:?} vs {:?}",
            w.all
        );
    }
}

/// Rays checked against brute force computed on the spot.
fn check_fresh<I: SpatialIndex>(index: &I, prims: &Tris, rays: &[Ray]) {
    check_rays(index, prims, rays, &expected(prims, rays));
}

/// Boxes, spheres, frusta and front-to-back orders from eyes around a scene of radius
/// `scale`, against brute force.
fn check_regions<I: SpatialIndex>(index: &I, prims: &Tris, scale: f32, count: usize) {
    let brute = BruteForce;
    let mut s = rng(77);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for k in 0..count {
        let c = vec_in(&mut s, -1.0, 1.0) * scale;
        let f = k as f32 / count as f32;
        let forward = (-c).normalize_or(Vec3A::Z);
        let up = Vec3A::Y.cross(c).normalize_or(Vec3A::X).cross(forward).normalize_or(Vec3A::Y);
        let regions = [
            Region::Box(Aabb::new(c, c + Vec3A::splat((0.05 + f * 0.6) * scale))),
            Region::Box(Aabb::new(c, c + Vec3A::new(0.0, 0.3, 0.3) * scale)),
            Region::Sphere { center: c, radius: (0.05 + f * 0.5) * scale },
            Region::Frustum(Frustum::perspective(c * 2.0, forward, up, 0.5, 1.3, 0.1, 5.0 * scale)),
        ];
        for region in &regions {
            index.find_in(prims, region, &mut x);
            brute.find_in(prims, region, &mut y);
            assert_eq!(x, y, "{region:?}");
        }
        for eye in [c, c * 3.0] {
            index.front_to_back(prims, eye, &mut x);
            brute.front_to_back(prims, eye, &mut y);
            assert_eq!(x, y, "front to back from {eye:?}");
        }
    }
}

/// The shared fixture: the spheres scene, 100,000 rays and brute force's answers, computed
/// once for both structures.
fn fixture() -> &'static (Tris, Vec<Ray>, Vec<Expected>) {
    static F: OnceLock<(Tris, Vec<Ray>, Vec<Expected>)> = OnceLock::new();
    F.get_or_init(|| {
        let prims = spheres_scene();
        let rays = random_rays(77, 100_000, 4.0);
        let want = expected(&prims, &rays);
        (prims, rays, want)
    })
}

fn grid(prims: &Tris) -> Grid {
    Grid::build(prims, Grid::DEFAULT_DENSITY)
}

fn octree(prims: &Tris) -> Octree {
    Octree::build(prims, Octree::DEFAULT_MAX_PER_LEAF, Octree::DEFAULT_MAX_DEPTH)
}

/// Structural invariants of the grid: a primitive is listed in exactly the cells its box
/// overlaps, give or take the pad, each list sorted.
fn check_grid_cells(g: &Grid, prims: &Tris) {
    let r = g.resolution();
    let pad = g.cell_size().min_element() * 1e-2 + 1e-3;
    for z in 0..r[2] {
        for y in 0..r[1] {
            for x in 0..r[0] {
                let cell = g.cell_bounds([x, y, z]);
                let ids = g.cell([x, y, z]);
                assert!(ids.windows(2).all(|w| w[0] < w[1]));
                let near = Aabb { min: cell.min - Vec3A::splat(pad), max: cell.max + Vec3A::splat(pad) };
                for p in 0..prims.count() as u32 {
                    let b = prims.bounds(p);
                    if Region::Box(cell).overlaps_box(&b) {
                        assert!(ids.binary_search(&p).is_ok(), "prim {p} overlaps cell {x} {y} {z}");
                    } else if ids.binary_search(&p).is_ok() {
                        assert!(
                            Region::Box(near).overlaps_box(&b),
                            "prim {p} listed far from cell {x} {y} {z}"
                        );
                    }
                }
            }
        }
    }
}

/// Structural invariants of the octree: leaves tile the root within the depth limit, list
/// every primitive whose box overlaps them, and respect the leaf size unless too deep.
fn check_octree_leaves(o: &Octree, prims: &Tris, max_per_leaf: usize, max_depth: u32) {
    let mut volume = 0.0f64;
    let mut leaves = 0;
    // Check the listing of about 3000 leaves (all of them in small trees).
    let sample = o.index_stats().leaves / 3000 + 1;
    o.for_each_leaf(|cell, depth, ids| {
        leaves += 1;
        volume += cell.extent().to_array().iter().map(|&e| e as f64).product::<f64>();
        assert!(depth <= max_depth);
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
        let checked = if leaves % sample == 0 { prims.count() as u32 } else { 0 };
        for p in 0..checked {
            if Region::Box(*cell).overlaps_box(&prims.bounds(p)) {
                assert!(ids.binary_search(&p).is_ok(), "prim {p} overlaps leaf {cell:?}");
            }
        }
        if ids.len() > max_per_leaf && depth < max_depth {
            // Only a split that would separate nothing is refused: every octant that some
            // primitive clearly overlaps is overlapped by all of them.
            let c = cell.center();
            let tol = cell.extent().x * 1e-3 + 1e-3; // more than the octree's pad
            let octants = |b: Aabb, slack: f32| {
                (0..8)
                    .filter(|&k: &usize| {
                        (0..3).all(|a| {
                            if k >> a & 1 == 1 { b.max[a] >= c[a] - slack } else { b.min[a] <= c[a] + slack }
                        })
                    })
                    .fold(0u8, |m, k| m | 1 << k)
            };
            let some = ids.iter().fold(0u8, |m, &p| m | octants(prims.bounds(p), -tol));
            let unsplittable = ids.iter().all(|&p| octants(prims.bounds(p), tol) & some == some);
            // Or the octants would have received too many copies.
            let copies: u32 = ids.iter().map(|&p| octants(prims.bounds(p), tol).count_ones()).sum();
            let copying = copies as usize > Octree::SPLIT_GROWTH_LIMIT * ids.len();
            assert!(unsplittable || copying, "leaf at depth {depth} with {} prims was not split", ids.len());
        }
    });
    let root = o.bounds().extent().to_array().iter().map(|&e| e as f64).product::<f64>();
    assert!((volume - root).abs() <= 1e-4 * root, "leaves tile the root cube: {volume} vs {root}");
    let st = o.index_stats();
    assert_eq!(st.leaves, leaves);
    assert_eq!((st.nodes - 1) % 8, 0, "8 children per interior node");
    assert_eq!(st.leaves, st.nodes - (st.nodes - 1) / 8);
}

#[test]
fn grid_answers_every_query_like_brute_force() {
    let (prims, rays, want) = fixture();
    let t = std::time::Instant::now();
    let g = grid(prims);
    let built = t.elapsed();
    check_rays(&g, prims, rays, want);
    check_regions(&g, prims, 4.0, 60);
    check_grid_cells(&g, prims);
    let st = g.index_stats();
    eprintln!("grid {:?}: {st:?}, built in {built:?}, checked in {:?}", g.resolution(), t.elapsed());
    let cells = st.nodes as f32;
    let target = Grid::DEFAULT_DENSITY * prims.count() as f32;
    assert!(cells > 0.6 * target && cells < 1.5 * target, "{cells} cells for a target of {target}");
    assert!(st.references >= prims.count() && st.leaves <= st.nodes);
    assert!(st.bytes >= size_of::<Grid>() + 4 * (st.nodes + 1 + st.references));
}

#[test]
fn octree_answers_every_query_like_brute_force() {
    let (prims, rays, want) = fixture();
    let t = std::time::Instant::now();
    let o = octree(prims);
    let built = t.elapsed();
    check_rays(&o, prims, rays, want);
    check_regions(&o, prims, 4.0, 60);
    check_octree_leaves(&o, prims, Octree::DEFAULT_MAX_PER_LEAF, Octree::DEFAULT_MAX_DEPTH);
    let st = o.index_stats();
    eprintln!("octree: {st:?}, built in {built:?}, checked in {:?}", t.elapsed());
    assert!(st.max_depth > 2 && st.max_depth <= Octree::DEFAULT_MAX_DEPTH);
    assert!(st.references >= prims.count());
    // Other limits give other trees, answering the same.
    for (leaf, depth) in [(1, 6), (32, 3), (0, 30), (2, 30)] {
        let t = std::time::Instant::now();
        let o = Octree::build(prims, leaf, depth);
        let built = t.elapsed();
        check_rays(&o, prims, &rays[..5000], &want[..5000]);
        check_octree_leaves(&o, prims, leaf.max(1), depth.min(Octree::MAX_DEPTH));
        eprintln!(
            "octree ({leaf}, {depth}): {:?}, built in {built:?}, checked in {:?}",
            o.index_stats(),
            t.elapsed()
        );
    }
}

#[test]
fn other_densities_answer_the_same() {
    let (prims, rays, want) = fixture();
    for density in [0.0, 0.3, 12.0] {
        let g = Grid::build(prims, density);
        check_rays(&g, prims, &rays[..5000], &want[..5000]);
        check_regions(&g, prims, 4.0, 5);
    }
    assert_eq!(Grid::build(prims, 0.0).resolution(), [1, 1, 1]);
}

/// Axis-parallel rays on cell planes, through cell corners and through mesh vertices, both
/// directions, from outside and from inside.
fn axis_rays(bounds: Aabb, cell: Vec3A, vertices: &[Vec3A]) -> Vec<Ray> {
    let mut rays = Vec::new();
    let mut s = rng(3);
    for i in 0..3000 {
        let axis = i % 3;
        let sign = if i / 3 % 2 == 0 { 1.0 } else { -1.0 };
        let mut d = Vec3A::ZERO;
        d[axis] = sign;
        let mut o = match i / 6 % 3 {
            // On cell planes (and corners) exactly.
            0 => {
                let k = vec_in(&mut s, 0.0, 8.0).floor();
                bounds.min + k * cell
            }
            // Through a vertex shared by several triangles.
            1 => vertices[(s.next_f32() * vertices.len() as f32) as usize % vertices.len()],
            _ => vec_in(&mut s, 0.0, 1.0) * bounds.extent() + bounds.min,
        };
        if i % 4 != 0 {
            // From outside; otherwise from wherever it is (inside).
            o[axis] = if sign > 0.0 { bounds.min[axis] - 1.0 } else { bounds.max[axis] + 1.0 };
        }
        rays.push(Ray::new(o, d));
    }
    rays
}

#[test]
fn axis_parallel_rays_on_cell_planes_and_vertices() {
    for prims in [spheres_scene(), huge_scene()] {
        let g = grid(&prims);
        let o = octree(&prims);
        let vertices: Vec<Vec3A> = prims.tris.iter().map(|t| t.v[0]).collect();
        let rays = axis_rays(g.bounds(), g.cell_size(), &vertices);
        let want = expected(&prims, &rays);
        assert!(want.iter().filter(|w| w.closest.is_some()).count() > 500);
        check_rays(&g, &prims, &rays, &want);
        check_rays(&o, &prims, &rays, &want);
        // The octree's own planes: through its root's halving planes.
        let b = o.bounds();
        let rays = axis_rays(b, b.extent() / 16.0, &vertices);
        let want = expected(&prims, &rays);
        check_rays(&g, &prims, &rays, &want);
        check_rays(&o, &prims, &rays, &want);
    }
}

#[test]
fn rays_starting_inside() {
    let prims = spheres_scene();
    let (g, o) = (grid(&prims), octree(&prims));
    let mut s = rng(11);
    let b = g.bounds();
    let rays: Vec<Ray> = (0..20_000)
        .map(|i| {
            let p = vec_in(&mut s, 0.0, 1.0) * b.extent() + b.min;
            let mut r = Ray::new(p, uniform_sphere(s.next_2d()));
            match i % 4 {
                1 => r.t_min = s.next_f32() * 2.0,
                2 => r.t_max = s.next_f32() * 3.0,
                _ => {}
            }
            r
        })
        .collect();
    let want = expected(&prims, &rays);
    check_rays(&g, &prims, &rays, &want);
    check_rays(&o, &prims, &rays, &want);
    // Rays from the very corners and faces of the grid box, inward and outward.
    let corners: Vec<Ray> = (0..8)
        .flat_map(|k| {
            let c = Vec3A::new(
                if k & 1 == 0 { b.min.x } else { b.max.x },
                if k & 2 == 0 { b.min.y } else { b.max.y },
                if k & 4 == 0 { b.min.z } else { b.max.z },
            );
            [Ray::new(c, b.center() - c), Ray::new(c, c - b.center()), Ray::new(c, Vec3A::X)]
        })
        .collect();
    check_fresh(&g, &prims, &corners);
    check_fresh(&o, &prims, &corners);
}

#[test]
fn huge_triangle_spanning_every_cell() {
    let prims = huge_scene();
    let (g, o) = (grid(&prims), octree(&prims));
    let cells = g.cell_count();
    let r = g.resolution();
    let in_cells = (0..cells).filter(|&c| {
        let c = c as u32;
        g.cell([c % r[0], c / r[0] % r[1], c / (r[0] * r[1])]).binary_search(&HUGE).is_ok()
    });
    assert_eq!(in_cells.count(), cells, "the huge triangle is in every cell");
    let mut leaves = 0;
    o.for_each_leaf(|_, _, ids| {
        leaves += 1;
        assert!(ids.binary_search(&HUGE).is_ok());
    });
    assert!(leaves > 100);
    let rays = random_rays(21, 30_000, 2.2);
    let want = expected(&prims, &rays);
    let huge_first = want.iter().filter(|w| w.closest.is_some_and(|h| h.0 == HUGE)).count();
    assert!(huge_first > 1000, "the huge triangle is the closest hit of many rays ({huge_first})");
    check_rays(&g, &prims, &rays, &want);
    check_rays(&o, &prims, &rays, &want);
    check_regions(&g, &prims, 2.2, 20);
    check_regions(&o, &prims, 2.2, 20);
}

/// The huge slanted triangle A is met in the first cell a ray enters but hit far along it; a
/// small triangle B in a later cell is nearer. Stopping at the first cell with a hit returns A.
#[test]
fn a_hit_beyond_its_cell_does_not_end_the_walk() {
    let mut s = rng(13);
    let a =
        Triangle::new(Vec3A::new(0.0, -5.0, -10.0), Vec3A::new(16.0, -5.0, 10.0), Vec3A::new(8.0, 5.0, 0.0));
    let b =
        Triangle::new(Vec3A::new(3.0, -0.2, -0.2), Vec3A::new(3.0, 0.4, -0.2), Vec3A::new(3.0, -0.2, 0.4));
    let mut tris = vec![a, b];
    // Filler away from the ray, for a fine grid and a deep octree.
    while tris.len() < 400 {
        let c = vec_in(&mut s, 0.0, 1.0) * Vec3A::new(16.0, 10.0, 20.0) - Vec3A::new(0.0, 5.0, 10.0);
        if c.y.abs() > 1.0 || c.z.abs() > 1.0 {
            tris.push(small_triangle(&mut s, c, 0.2));
        }
    }
    let prims = Tris::new(tris);
    let (g, o) = (grid(&prims), octree(&prims));
    let forward = Ray::new(Vec3A::new(-1.0, 0.0, 0.0), Vec3A::X);
    let entry = g.cell_of(Vec3A::new(0.0, 0.0, 0.0));
    assert!(g.cell(entry).contains(&0) && !g.cell(entry).contains(&1), "A, not B, in the entry cell");
    let near = |x: Option<f32>, t: f32| x.is_some_and(|x| (x - t).abs() < 1e-4);
    assert!(near(prims.intersect(0, &forward), 9.0) && near(prims.intersect(1, &forward), 4.0));
    let want = BruteForce.closest_hit(&prims, &forward);
    assert_eq!(want.map(|h| h.0), Some(1));
    assert_eq!(g.closest_hit(&prims, &forward), want);
    assert_eq!(o.closest_hit(&prims, &forward), want);
    // The other way A is nearer, found in the first cell, and B is never needed.
    let back = Ray::new(Vec3A::new(20.0, 0.0, 0.0), -Vec3A::X);
    let want = BruteForce.closest_hit(&prims, &back);
    assert!(want.is_some_and(|h| h.0 == 0 && near(Some(h.1), 12.0)));
    assert_eq!(g.closest_hit(&prims, &back), want);
    assert_eq!(o.closest_hit(&prims, &back), want);
    // Same along many parallel rays near the axis, in both directions.
    let rays: Vec<Ray> = (0..2000)
        .map(|i| {
            let off = Vec3A::new(0.0, s.next_f32() * 0.3 - 0.15, s.next_f32() * 0.3 - 0.15);
            if i % 2 == 0 {
                Ray::new(forward.origin + off, Vec3A::X)
            } else {
                Ray::new(back.origin + off, -Vec3A::X)
            }
        })
        .collect();
    check_fresh(&g, &prims, &rays);
    check_fresh(&o, &prims, &rays);
}

/// Every primitive is tested at most once per ray by the grid, though the huge one is in
/// every cell the ray crosses; the octree's small per-ray cache keeps repeats rare.
#[test]
fn mailboxing_tests_each_primitive_once_per_ray() {
    let prims = huge_scene();
    let counting = Counting::new(&prims);
    let (g, o) = (grid(&prims), octree(&prims));
    let rays = random_rays(31, 5000, 2.2);
    let (mut multi_cell, mut grid_tests, mut octree_tests, mut octree_repeats) = (0, 0u64, 0u64, 0u64);
    let mut hits = Vec::new();
    for r in &rays {
        // Rays that cross several cells, all of which hold the huge triangle.
        let crosses = g.bounds().intersect(r, r.dir.recip()).is_some_and(|(t0, t1)| {
            let (a, b) = (g.cell_of(r.at(t0)), g.cell_of(r.at(t1)));
            (0..3).map(|k| a[k].abs_diff(b[k])).sum::<u32>() >= 2
        });
        g.all_hits(&counting, r, &mut hits);
        let c = counting.take();
        assert!(c.iter().all(|&n| n <= 1), "grid all hits tested a primitive twice: {r:?}");
        grid_tests += c.iter().map(|&n| u64::from(n)).sum::<u64>();
        if crosses {
            multi_cell += 1;
            assert_eq!(c[HUGE as usize], 1, "the huge triangle is tested exactly once");
        }
        g.closest_hit(&counting, r);
        assert!(counting.take().iter().all(|&n| n <= 1), "grid closest hit tested a primitive twice");
        g.any_hit(&counting, r);
        assert!(counting.take().iter().all(|&n| n <= 1), "grid any hit tested a primitive twice");
        o.all_hits(&counting, r, &mut hits);
        let c = counting.take();
        octree_tests += c.iter().map(|&n| u64::from(n)).sum::<u64>();
        octree_repeats += c.iter().map(|&n| u64::from(n.saturating_sub(1))).sum::<u64>();
    }
    eprintln!(
        "mailbox: {multi_cell} of {} rays cross 3+ cells; all-hits tests per ray: grid {:.1}, octree {:.1} \
         ({octree_repeats} repeats)",
        rays.len(),
        grid_tests as f64 / rays.len() as f64,
        octree_tests as f64 / rays.len() as f64,
    );
    assert!(multi_cell > 2000);
    assert!(octree_repeats * 20 < octree_tests, "octree repeats stay rare");
}

#[test]
fn empty_and_invalid_inputs() {
    struct Invalid;
    impl Primitives for Invalid {
        fn count(&self) -> usize {
            3
        }
        fn bounds(&self, i: u32) -> Aabb {
            [Aabb::EMPTY, Aabb { min: Vec3A::NAN, max: Vec3A::NAN }, Aabb::new(Vec3A::ZERO, Vec3A::INFINITY)]
                [i as usize]
        }
        fn intersect(&self, _: u32, _: &Ray) -> Option<f32> {
            panic!("nothing to test")
        }
    }
    let empty = Tris::new(Vec::new());
    let grids = [Grid::build(&empty, 3.0), Grid::build(&Invalid, 3.0)];
    let trees = [Octree::build(&empty, 4, 8), Octree::build(&Invalid, 4, 8)];
    let ray = Ray::new(Vec3A::ZERO, Vec3A::X);
    let region = Region::Sphere { center: Vec3A::ZERO, radius: 1e9 };
    let (mut hits, mut ids) = (vec![(9, 9.0)], vec![9]);
    for g in &grids {
        assert!(g.is_empty() && g.bounds().is_empty() && g.resolution() == [0; 3]);
        assert_eq!(g.closest_hit(&Invalid, &ray), None);
        assert!(!g.any_hit(&Invalid, &ray));
        g.all_hits(&Invalid, &ray, &mut hits);
        g.find_in(&Invalid, &region, &mut ids);
        assert!(hits.is_empty() && ids.is_empty());
        g.front_to_back(&Invalid, Vec3A::ZERO, &mut ids);
        assert!(ids.is_empty());
        let st = g.index_stats();
        assert_eq!((st.nodes, st.leaves, st.references), (0, 0, 0));
    }
    for o in &trees {
        assert!(o.is_empty() && o.bounds().is_empty());
        assert_eq!(o.closest_hit(&Invalid, &ray), None);
        assert!(!o.any_hit(&Invalid, &ray));
        o.all_hits(&Invalid, &ray, &mut hits);
        o.find_in(&Invalid, &region, &mut ids);
        assert!(hits.is_empty() && ids.is_empty());
        o.front_to_back(&Invalid, Vec3A::ZERO, &mut ids);
        assert!(ids.is_empty());
        let st = o.index_stats();
        assert_eq!((st.nodes, st.leaves, st.references, st.max_depth), (0, 0, 0, 0));
    }
}

#[test]
fn single_primitive_and_coincident_piles() {
    let tri =
        Triangle::new(Vec3A::new(-1.0, -0.5, 0.2), Vec3A::new(1.0, -0.4, -0.3), Vec3A::new(0.1, 0.9, 0.0));
    let one = Tris::new(vec![tri]);
    let g = grid(&one);
    let o = octree(&one);
    assert_eq!(g.index_stats().references, g.cell_count(), "the one primitive is in every cell");
    assert_eq!(o.index_stats().nodes, 1, "one primitive: a single leaf");
    let rays = random_rays(41, 5000, 1.0);
    check_fresh(&g, &one, &rays);
    check_fresh(&o, &one, &rays);
    check_regions(&g, &one, 1.0, 20);
    check_regions(&o, &one, 1.0, 20);
    // Fifty copies of it: the octree cannot separate them and keeps one leaf; the grid
    // lists them all in every cell they cover. Ties go to the lowest id.
    let pile = Tris::new(vec![tri; 50]);
    let (g, o) = (grid(&pile), Octree::build(&pile, 2, 12));
    assert_eq!(o.index_stats().nodes, 1);
    assert_eq!(o.index_stats().references, 50);
    let ray = Ray::new(Vec3A::new(0.0, 0.0, 5.0), -Vec3A::Z);
    let want = BruteForce.closest_hit(&pile, &ray);
    assert_eq!(want.map(|h| h.0), Some(0));
    assert_eq!(g.closest_hit(&pile, &ray), want);
    assert_eq!(o.closest_hit(&pile, &ray), want);
    check_fresh(&g, &pile, &rays[..1000]);
    check_fresh(&o, &pile, &rays[..1000]);
    check_regions(&g, &pile, 1.0, 5);
    check_regions(&o, &pile, 1.0, 5);
}

#[test]
fn flat_scene_has_one_cell_across_its_plane() {
    let prims = flat_scene();
    let g = grid(&prims);
    let o = octree(&prims);
    let r = g.resolution();
    assert_eq!(r[2], 1, "{r:?}");
    assert!(r[0] > 20 && r[1] > 20, "{r:?}");
    assert!(g.cell_size().is_finite() && g.cell_size().min_element() > 0.0);
    check_grid_cells(&g, &prims);
    check_octree_leaves(&o, &prims, Octree::DEFAULT_MAX_PER_LEAF, Octree::DEFAULT_MAX_DEPTH);
    // The plane is not on the octree's mid planes: no primitive is duplicated along z.
    o.for_each_leaf(|cell, _, ids| {
        if !ids.is_empty() {
            assert!(cell.min.z < 0.3 - 1e-4 && cell.max.z > 0.3 + 1e-4, "plane on a leaf face: {cell:?}");
        }
    });
    let mut rays = random_rays(51, 20_000, 2.0);
    // Rays in the plane itself and across it at grazing angles.
    let mut s = rng(52);
    for i in 0..4000 {
        let mut p = vec_in(&mut s, -2.0, 2.0);
        p.z = 0.3;
        let mut d = uniform_sphere(s.next_2d());
        d.z = if i % 2 == 0 { 0.0 } else { d.z.signum() * 1e-3 };
        let d = d.normalize();
        rays.push(Ray::new(p - d * 2.5, d));
    }
    let want = expected(&prims, &rays);
    assert!(want.iter().filter(|w| w.closest.is_some()).count() > 3000);
    check_rays(&g, &prims, &rays, &want);
    check_rays(&o, &prims, &rays, &want);
    check_regions(&g, &prims, 2.0, 20);
    check_regions(&o, &prims, 2.0, 20);
}

#[test]
fn collinear_scene_gets_a_line_of_cells() {
    // Degenerate triangles (segments) along the y axis: zero extent in x and z.
    let tris = (0..300)
        .map(|i| {
            let y = i as f32 * 0.01;
            Triangle::new(
                Vec3A::new(0.0, y, 0.0),
                Vec3A::new(0.0, y + 0.05, 0.0),
                Vec3A::new(0.0, y + 0.02, 0.0),
            )
        })
        .collect();
    let prims = Tris::new(tris);
    let g = grid(&prims);
    let r = g.resolution();
    assert_eq!((r[0], r[2]), (1, 1));
    assert_eq!(r[1], (Grid::DEFAULT_DENSITY * 300.0).round() as u32);
    let o = octree(&prims);
    check_fresh(&g, &prims, &random_rays(61, 2000, 1.5));
    check_fresh(&o, &prims, &random_rays(61, 2000, 1.5));
    check_regions(&g, &prims, 1.5, 10);
    check_regions(&o, &prims, 1.5, 10);
}

#[test]
fn parallel_queries_match_sequential_ones() {
    let (prims, rays, want) = fixture();
    let g = grid(prims);
    let o = octree(prims);
    // Rough closest-hit throughput, for the record (the test profile, shared cores).
    let bvh =
        prism_accel::Bvh::build(&(0..prims.count() as u32).map(|i| prims.bounds(i)).collect::<Vec<_>>());
    let time = |f: &dyn Fn(&Ray) -> Option<(u32, f32)>| {
        let t = std::time::Instant::now();
        let hits = rays.iter().filter(|r| f(r).is_some()).count();
        (hits, t.elapsed())
    };
    let (a, ta) = time(&|r| g.closest_hit(prims, r));
    let (b, tb) = time(&|r| o.closest_hit(prims, r));
    let (c, tc) = time(&|r| SpatialIndex::closest_hit(&bvh, prims, r));
    assert!(a == b && b == c);
    eprintln!("closest hit, {} rays: grid {ta:?}, octree {tb:?}, bvh {tc:?}", rays.len());
    let rays = &rays[..30_000];
    let par: Vec<_> = rays.par_iter().map(|r| (g.closest_hit(prims, r), o.closest_hit(prims, r))).collect();
    for ((r, w), (x, y)) in rays.iter().zip(want).zip(par) {
        assert_eq!(x, g.closest_hit(prims, r));
        assert_eq!(y, o.closest_hit(prims, r));
        assert_eq!(x.is_some(), w.closest.is_some());
    }
}
