//! Closest hit and any hit against brute force on meshes, soups and spheres.

mod common;

use common::*;
use prism_accel::Bvh;
use prism_core::mesh::icosphere;
use prism_core::shape::Sphere;
use std::time::Instant;

#[test]
fn icosphere_matches_brute_force() {
    let mesh = icosphere(4);
    let tris = TriSet::new(mesh_triangles(&mesh));
    let bounds = tris.bounds();
    let bvh = Bvh::build(&bounds);
    let mut rays = random_rays(1, 100_000, 1.0);
    rays.extend(vertex_rays(&mesh, 2000));
    let tally = compare(&bvh, tris.len(), &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
    // The sphere is closed: every ray from inside (with t_min = 0) hits it, as the
    // watertight test leaves no cracks; most aimed rays do too.
    let inside = random_rays(2, 8000, 1.0)
        .into_iter()
        .enumerate()
        .filter(|(i, r)| matches!(i % 8, 4 | 5) && r.t_min == 0.0);
    for (i, ray) in inside {
        let wr = tri_prep(&ray);
        assert!(bvh.closest_hit(&ray, |p, r| tris.hit(&wr, p, r)).is_some(), "inside ray {i} escaped");
    }
    println!("{tally:?}");
    assert!(tally.hits > tally.rays / 2, "{tally:?}");
    assert!(tally.shadow_hits > tally.hits / 4 && tally.shadow_hits < tally.hits, "{tally:?}");
}

#[test]
fn triangle_soup_matches_brute_force() {
    let tris = TriSet::new(triangle_soup(3, 1500));
    let bounds = tris.bounds();
    let bvh = Bvh::build(&bounds);
    let rays = random_rays(4, 100_000, 1.0);
    let tally = compare(&bvh, tris.len(), &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
    println!("{tally:?}");
    assert!(tally.hits > tally.rays / 4, "{tally:?}");
}

#[test]
fn spheres_match_brute_force() {
    let mut s = rng(5);
    let spheres: Vec<Sphere> =
        (0..800).map(|_| Sphere::new(vec_in(&mut s, -1.0, 1.0), 0.01 + 0.08 * s.next_f32())).collect();
    let bounds: Vec<_> = spheres.iter().map(sphere_bounds).collect();
    let bvh = Bvh::build(&bounds);
    let rays = random_rays(6, 100_000, 1.0);
    let tally =
        compare(&bvh, spheres.len(), &rays, |_| (), |_, p, r| spheres[p as usize].intersect(r).map(|h| h.t));
    println!("{tally:?}");
    assert!(tally.hits > tally.rays / 4, "{tally:?}");
}

/// The large mesh: a parallel build, checked on fewer rays (brute force is 81,920 tests a
/// ray). Run with `--nocapture` to see the build time and tree size.
#[test]
fn icosphere6_parallel_build() {
    let mesh = icosphere(6);
    let tris = TriSet::new(mesh_triangles(&mesh));
    let bounds = tris.bounds();
    let start = Instant::now();
    let bvh = Bvh::build(&bounds);
    let elapsed = start.elapsed();
    let st = bvh.stats();
    println!(
        "icosphere(6): {} triangles, built in {:.1} ms: {st:?}",
        tris.len(),
        elapsed.as_secs_f64() * 1e3
    );
    assert_eq!(bvh.prim_indices().len(), 81_920);
    assert_eq!(st.nodes, 2 * st.leaves - 1);
    let rays = random_rays(7, 1500, 1.0);
    compare(&bvh, tris.len(), &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
}
