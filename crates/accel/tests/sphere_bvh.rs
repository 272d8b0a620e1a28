//! The bounding-sphere BVH against brute force on every query, and its node-test count
//! against the box BVH of the same topology.

#[path = "common/check_all.rs"]
mod check_all;

use check_all::*;
use prism_accel::sphere_bvh::box_node_tests;
use prism_accel::{Bvh, SpatialIndex, SphereBvh, TraversalCounts};
use prism_core::mesh::icosphere;
use prism_core::shape::WatertightRay;
use prism_core::{Aabb, Ray, Vec3A};

#[test]
fn sphere_bvh_answers_every_query_like_brute_force() {
    let prims = spheres_scene();
    let bounds = prims.bounds();
    let sb = SphereBvh::build(&bounds);
    let hits = check_all(&sb, &prims, &rays(1, 100_000), 50);
    assert!(hits > 5000, "{hits}");
    let soup = soup_scene(3, 3000);
    check_all(&SphereBvh::build(&soup.bounds()), &soup, &rays(4, 30_000), 20);
    let st = sb.index_stats();
    assert_eq!(st.nodes, Bvh::build(&bounds).nodes().len());
}

/// Same answers as the box BVH of the same topology, more node tests: printed for the
/// report (`cargo test --test sphere_bvh -- --nocapture`).
#[test]
fn node_tests_against_the_box_bvh() {
    let mesh = icosphere(5);
    let tris = mesh_triangles(&mesh);
    let bounds: Vec<Aabb> = tris.iter().map(prism_accel::wide::triangle_bounds).collect();
    let bvh = Bvh::build(&bounds);
    let sb = SphereBvh::from_bvh(&bvh, &bounds);
    for (what, rays) in [
        (
            "random",
            rays(7, 100_000)
                .into_iter()
                .map(|mut r| {
                    r.origin *= 0.3;
                    r
                })
                .collect::<Vec<_>>(),
        ),
        ("primary", primary(256)),
    ] {
        let (mut bx, mut sp) = (TraversalCounts::default(), TraversalCounts::default());
        for r in &rays {
            let wr = WatertightRay::new(r);
            let test = |p: u32, r: &Ray| {
                let mut w = wr;
                w.t_max = r.t_max;
                tris[p as usize].intersect_watertight(&w).map(|h| h.t)
            };
            let (a, ca) = box_node_tests(&bvh, r, test);
            let (b, cb) = sb.closest_hit_counted(r, test);
            assert_eq!(a, b, "{r:?}");
            assert_eq!(a, bvh.closest_hit(r, test));
            bx += ca;
            sp += cb;
        }
        let n = rays.len() as f64;
        println!(
            "{what} rays on icosphere(5): box BVH {:.1} node + {:.1} triangle tests per ray, sphere BVH {:.1} + {:.1}",
            bx.node_tests as f64 / n,
            bx.prim_tests as f64 / n,
            sp.node_tests as f64 / n,
            sp.prim_tests as f64 / n
        );
        assert!(sp.node_tests > bx.node_tests, "spheres fit boxes of triangles more loosely");
    }
}

fn primary(res: usize) -> Vec<Ray> {
    let eye = Vec3A::new(0.0, 0.0, 3.0);
    let tan = (15f32).to_radians().tan();
    (0..res * res)
        .map(|i| {
            let (x, y) = ((i % res) as f32 + 0.5, (i / res) as f32 + 0.5);
            let d = Vec3A::new((x / res as f32 * 2.0 - 1.0) * tan, (1.0 - y / res as f32 * 2.0) * tan, -1.0);
            Ray::new(eye, d)
        })
        .collect()
}
