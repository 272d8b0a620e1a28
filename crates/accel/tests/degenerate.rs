//! Empty, single, coincident, invalid and extreme inputs, and exact ties on integer grids.

mod common;

use common::*;
use prism_accel::Bvh;
use prism_core::shape::Triangle;
use prism_core::{Aabb, Ray, Vec3A};
use proptest::prelude::*;

fn soup_bvh(tris: Vec<Triangle>) -> (TriSet, Bvh) {
    let set = TriSet::new(tris);
    let bvh = Bvh::build(&set.bounds());
    (set, bvh)
}

#[test]
fn empty_tree_misses_everything() {
    let bvh = Bvh::build(&[]);
    let ray = Ray::new(Vec3A::ZERO, Vec3A::X);
    assert!(bvh.is_empty() && bvh.bounds().is_empty());
    assert_eq!(bvh.closest_hit(&ray, |_, _| panic!("no primitive to test")), None);
    assert!(!bvh.any_hit(&ray, |_, _| panic!("no primitive to test")));
    let st = bvh.stats();
    assert_eq!((st.nodes, st.leaves, st.max_depth, st.bytes), (0, 0, 0, 0));
    // Only invalid boxes: also empty.
    let nan = Aabb { min: Vec3A::NAN, max: Vec3A::NAN };
    assert!(Bvh::build(&[nan, Aabb::EMPTY]).is_empty());
}

#[test]
fn single_triangle() {
    let (tris, bvh) = soup_bvh(vec![Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])]);
    assert_eq!(bvh.stats().nodes, 1);
    let rays = [
        Ray::new([0.25, 0.25, 1.0], [0.0, 0.0, -1.0]),
        Ray::new([0.25, 0.25, -1.0], [0.0, 0.0, 1.0]),
        Ray::new([2.0, 0.25, 1.0], [0.0, 0.0, -1.0]),
        Ray::new([-1.0, 0.25, 0.0], [1.0, 0.0, 0.0]),
    ];
    let wr = tri_prep(&rays[0]);
    assert_eq!(bvh.closest_hit(&rays[0], |p, r| tris.hit(&wr, p, r)), Some((0, 1.0)));
    compare(&bvh, 1, &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
}

#[test]
fn identical_primitives_tie_to_the_lowest_id() {
    let t = Triangle::new([-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]);
    let (tris, bvh) = soup_bvh(vec![t; 1000]);
    assert!(bvh.stats().max_depth <= 10, "coincident centroids must be split by the median");
    let rays = random_rays(21, 5000, 1.0);
    let tally = compare(&bvh, 1000, &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
    assert!(tally.hits > 0);
    let ray = Ray::new([0.0, 0.0, 2.0], [0.0, 0.0, -1.0]);
    let wr = tri_prep(&ray);
    assert_eq!(bvh.closest_hit(&ray, |p, r| tris.hit(&wr, p, r)), Some((0, 2.0)));
}

#[test]
fn invalid_primitives_are_left_out() {
    let mut tris = triangle_soup(22, 600);
    for t in tris.iter_mut().step_by(7) {
        t.v[1].y = f32::NAN;
    }
    tris[3].v[0].x = f32::INFINITY;
    let set = TriSet::new(tris);
    // `Aabb::new` would drop the NaNs (min/max ignore them): give those a NaN box.
    let mut bounds = set.bounds();
    for b in bounds.iter_mut().step_by(7) {
        b.max.y = f32::NAN;
    }
    let bvh = Bvh::build(&bounds);
    assert_eq!(bvh.prim_indices().len(), 600 - 600usize.div_ceil(7) - 1);
    let rays = random_rays(23, 5000, 1.0);
    compare(&bvh, 600, &rays, tri_prep, |w, p, r| set.hit(w, p, r));
}

/// Boxes as primitives (hit distance = entry distance): huge, flat, point-sized and nested
/// boxes, many containing the ray origin so that exact ties at `t_min` are common.
#[test]
fn box_primitives_with_extreme_sizes() {
    let mut s = rng(24);
    let mut boxes: Vec<Aabb> = (0..3000)
        .map(|i| {
            let c = vec_in(&mut s, -1.0, 1.0);
            let h = match i % 5 {
                0 => Vec3A::ZERO,
                1 => Vec3A::new(0.1, 0.0, 0.1) * s.next_f32(),
                2 => vec_in(&mut s, 0.0, 0.5),
                _ => vec_in(&mut s, 0.0, 0.05),
            };
            Aabb::new(c - h, c + h)
        })
        .collect();
    boxes[10] = Aabb::new(Vec3A::splat(-f32::MAX), Vec3A::splat(f32::MAX));
    boxes[20] = Aabb::new(Vec3A::new(-1e30, -1e-30, -1e30), Vec3A::new(1e30, 1e-30, 1e30));
    let bvh = Bvh::build(&boxes);
    let rays = random_rays(25, 10_000, 1.0);
    compare(
        &bvh,
        boxes.len(),
        &rays,
        |r| r.dir.recip(),
        |inv, p, r| boxes[p as usize].intersect(r, *inv).map(|(t0, _)| t0),
    );
}

fn grid_tri() -> impl Strategy<Value = Triangle> {
    prop::array::uniform9(-3i8..=3).prop_map(|a| {
        let v = |k: usize| Vec3A::new(a[k] as f32, a[k + 1] as f32, a[k + 2] as f32) * 0.5;
        Triangle::new(v(0), v(3), v(6))
    })
}

fn grid_ray() -> impl Strategy<Value = Ray> {
    (prop::array::uniform3(-5i8..=5), prop::array::uniform3(-2i8..=2))
        .prop_filter("non-zero direction", |(_, d)| d.iter().any(|&x| x != 0))
        .prop_map(|(o, d)| {
            let f = |a: [i8; 3]| Vec3A::new(a[0] as f32, a[1] as f32, a[2] as f32);
            Ray::new(f(o) * 0.5, f(d))
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    /// Grid-aligned triangles and rays: shared edges and vertices, axis-parallel rays and
    /// origins on box faces, zero-area triangles, duplicates.
    #[test]
    fn grid_soups_match_brute_force(
        tris in prop::collection::vec(grid_tri(), 0..40),
        rays in prop::collection::vec(grid_ray(), 1..24),
    ) {
        let (set, bvh) = soup_bvh(tris);
        compare(&bvh, set.len(), &rays, tri_prep, |w, p, r| set.hit(w, p, r));
    }
}
