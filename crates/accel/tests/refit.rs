//! Refitting after primitives move answers exactly as a rebuild does.

mod common;

use common::*;
use prism_accel::Bvh;
use prism_core::mesh::icosphere;
use prism_core::shape::Triangle;
use prism_core::{Aabb, Vec3A};

fn contains(outer: &Aabb, inner: &Aabb) -> bool {
    inner.is_empty() || (outer.min.cmple(inner.min).all() && outer.max.cmpge(inner.max).all())
}

/// Every node box holds its children's (or its primitives') boxes.
fn assert_nested(bvh: &Bvh, bounds: &[Aabb]) {
    let nodes = bvh.nodes();
    for (i, n) in nodes.iter().enumerate() {
        if n.is_leaf() {
            for &p in &bvh.prim_indices()[n.prim_range()] {
                assert!(contains(&n.bounds(), &bounds[p as usize]), "leaf {i} misses primitive {p}");
            }
        } else {
            let r = i + n.right_offset() as usize;
            assert!(
                contains(&n.bounds(), &nodes[i + 1].bounds()) && contains(&n.bounds(), &nodes[r].bounds())
            );
        }
    }
}

#[test]
fn refit_after_random_translations_answers_like_a_rebuild() {
    let original = triangle_soup(11, 2000);
    let bvh0 = Bvh::build(&TriSet::new(original.clone()).bounds());
    let mut s = rng(12);
    let moved: Vec<Triangle> = original
        .iter()
        .enumerate()
        .map(|(i, t)| {
            // Most move a little, some jump across the scene.
            let d = if i % 20 == 0 { vec_in(&mut s, -2.0, 2.0) } else { vec_in(&mut s, -0.3, 0.3) };
            Triangle { v: t.v.map(|v| v + d) }
        })
        .collect();
    let tris = TriSet::new(moved);
    let bounds = tris.bounds();
    let mut refit = bvh0.clone();
    refit.refit(&bounds);
    assert_nested(&refit, &bounds);
    assert_eq!(refit.stats().nodes, bvh0.stats().nodes, "same topology");
    let rebuilt = Bvh::build(&bounds);
    assert!(refit.stats().sah_cost >= rebuilt.stats().sah_cost * 0.9);

    let rays = random_rays(13, 30_000, 1.5);
    let mut hits = 0;
    for ray in &rays {
        let wr = tri_prep(ray);
        let a = refit.closest_hit(ray, |p, r| tris.hit(&wr, p, r));
        let b = rebuilt.closest_hit(ray, |p, r| tris.hit(&wr, p, r));
        assert!(same_hit(a, b, |p| tris.hit(&wr, p, ray)).is_some(), "{ray:?}: refit {a:?}, rebuilt {b:?}");
        let shadow = ray.with_t_max(1.0);
        assert_eq!(
            refit.any_hit(&shadow, |p, r| tris.hit(&wr, p, r).is_some()),
            rebuilt.any_hit(&shadow, |p, r| tris.hit(&wr, p, r).is_some())
        );
        hits += a.is_some() as usize;
    }
    assert!(hits > rays.len() / 5);
    compare(&refit, tris.len(), &rays[..3000], tri_prep, |w, p, r| tris.hit(w, p, r));

    // Refitting back to the original boxes restores the original tree exactly.
    refit.refit(&TriSet::new(original).bounds());
    assert_eq!(refit.nodes(), bvh0.nodes());
}

#[test]
fn refit_follows_a_scaled_and_moved_mesh() {
    let mesh = icosphere(3);
    let base = mesh_triangles(&mesh);
    let mut bvh = Bvh::build(&TriSet::new(base.clone()).bounds());
    let tris =
        TriSet::new(base.iter().map(|t| Triangle { v: t.v.map(|v| v * 1.7 + Vec3A::X * 0.4) }).collect());
    bvh.refit(&tris.bounds());
    let rays = random_rays(14, 20_000, 2.0);
    compare(&bvh, tris.len(), &rays, tri_prep, |w, p, r| tris.hit(w, p, r));
}

#[test]
#[should_panic(expected = "one box per primitive")]
fn refit_rejects_a_different_count() {
    let b = TriSet::new(triangle_soup(1, 10)).bounds();
    Bvh::build(&b).refit(&b[..9]);
}
