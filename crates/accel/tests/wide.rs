//! The wide BVH against brute force on every query, and its triangle path against the
//! closure path.

#[path = "common/check_all.rs"]
mod check_all;

use check_all::*;
use prism_accel::{
    Bvh, SpatialIndex, WideBvh, WideBvh8, WideBvhN, WideTriangleBvh, WideTriangleBvh8, WideTriangleBvhN,
};
use prism_core::mesh::icosphere;
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray, Vec3A};

#[test]
fn wide_bvh_answers_every_query_like_brute_force() {
    let prims = spheres_scene();
    let bvh = Bvh::build(&prims.bounds());
    let wide = WideBvh::from_bvh(&bvh);
    let hits = check_all(&wide, &prims, &rays(1, 100_000), 50);
    assert!(hits > 5000, "{hits}");
    assert!(wide.index_stats().nodes > 1);
    // The 8-wide tree (AVX2 where available, and without), and the greedy collapse with
    // merged leaves, answer the same.
    let wide8 = WideBvh8::from_bvh(&bvh);
    check_all(&wide8, &prims, &rays(2, 100_000), 20);
    check_all(&wide8.with_avx2(false), &prims, &rays(3, 20_000), 5);
    check_all(&WideBvh::from_bvh_greedy(&bvh, 8), &prims, &rays(2, 20_000), 10);
    check_all(&WideBvh8::from_bvh_greedy(&bvh, 0), &prims, &rays(2, 20_000), 10);
}

#[test]
fn wide_bvh_on_a_soup_with_ties_and_degenerate_triangles() {
    let prims = soup_scene(3, 3000);
    let wide = WideBvh::build(&prims.bounds());
    let hits = check_all(&wide, &prims, &rays(4, 100_000), 30);
    assert!(hits > 30_000, "{hits}");
    check_all(&WideBvh8::build(&prims.bounds()), &prims, &rays(5, 100_000), 10);
}

/// The closest hit through the closure (`tris[id]` scattered) and through the packed leaf
/// triangles agree exactly, and both with the binary BVH, on 100,000 rays and through
/// every vertex of the mesh along the axes.
#[test]
fn triangle_path_matches_the_closure_path() {
    let mesh = icosphere(5);
    let tris = mesh_triangles(&mesh);
    let bounds: Vec<Aabb> = tris.iter().map(prism_accel::wide::triangle_bounds).collect();
    let bvh = Bvh::build(&bounds);
    let wide = WideBvh::from_bvh(&bvh);
    let packed = [WideTriangleBvh::from_wide(&wide, &tris), WideTriangleBvh::build(&tris)];
    let packed8 = [WideTriangleBvh8::build(&tris), WideTriangleBvh8::build(&tris).with_avx2(false)];
    let wide8 = WideBvh8::from_bvh(&bvh);
    let mut all = rays(5, 100_000);
    // Scale the mixed rays to the unit sphere; add rays through vertices along the axes
    // (shared edges and vertices, origins on box planes).
    all.iter_mut().for_each(|r| r.origin *= 0.3);
    for (i, p) in mesh.positions.iter().enumerate().step_by(3) {
        let axis = i % 3;
        let mut o = Vec3A::from(*p);
        o[axis] = if i % 2 == 0 { -3.0 } else { 3.0 };
        let mut d = Vec3A::ZERO;
        d[axis] = if i % 2 == 0 { 1.0 } else { -1.0 };
        all.push(Ray::new(o, d));
    }
    let mut hits = 0;
    for (i, r) in all.iter().enumerate() {
        let wr = WatertightRay::new(r);
        let closure = wide.closest_hit(r, |p, r| {
            let mut w = wr;
            w.t_max = r.t_max;
            tris[p as usize].intersect_watertight(&w).map(|h| h.t)
        });
        let binary = bvh.closest_hit(r, |p, r| {
            let mut w = wr;
            w.t_max = r.t_max;
            tris[p as usize].intersect_watertight(&w).map(|h| h.t)
        });
        assert_eq!(closure, binary, "ray {i}: {r:?}");
        assert_eq!(wide.closest_hit_triangles(&tris, r), closure, "ray {i}");
        for pk in &packed {
            assert_eq!(pk.closest_hit(r), closure, "ray {i}: {r:?}");
        }
        for pk in &packed8 {
            assert_eq!(pk.closest_hit(r), closure, "8-wide, ray {i}: {r:?}");
            assert_eq!(pk.any_hit(r), closure.is_some(), "8-wide any hit, ray {i}: {r:?}");
        }
        assert_eq!(wide8.closest_hit_triangles(&tris, r), closure, "ray {i}");
        let any = closure.is_some();
        assert_eq!(wide.any_hit_triangles(&tris, r), any);
        assert_eq!(packed[0].any_hit(r), any, "any hit of ray {i}");
        if let Some((_, t)) = closure {
            hits += 1;
            let short = r.with_t_max(t * 0.99);
            let want = bvh.any_hit(&short, |p, _| tris[p as usize].intersect(&short).is_some());
            assert_eq!(packed[1].any_hit(&short), want, "short ray {i}");
        }
    }
    assert!(hits > all.len() / 4, "{hits}");
    // The sphere is closed: every ray from its centre hits it.
    for r in rays(6, 5000) {
        let r = Ray::new(Vec3A::ZERO, r.dir);
        assert!(packed[0].closest_hit(&r).is_some(), "{r:?} escaped");
    }
}

#[test]
fn degenerate_inputs() {
    let ray = Ray::new(Vec3A::new(0.25, 0.25, 1.0), Vec3A::NEG_Z);
    // Nothing at all, and only invalid primitives.
    let empty = WideBvh::build(&[]);
    assert!(empty.is_empty() && empty.bounds().is_empty());
    assert_eq!(empty.closest_hit(&ray, |_, _| panic!("no primitive")), None);
    assert!(!empty.any_hit(&ray, |_, _| panic!("no primitive")));
    let nan = Aabb { min: Vec3A::NAN, max: Vec3A::NAN };
    assert!(WideBvh::build(&[nan, Aabb::EMPTY]).is_empty());
    let none = WideTriangleBvh::build(&[]);
    assert_eq!(none.closest_hit(&ray), None);
    assert!(!none.any_hit(&ray));
    let nan_tri = Triangle::new(Vec3A::NAN, Vec3A::ONE, Vec3A::ZERO);
    assert!(WideTriangleBvh::build(&[nan_tri]).is_empty());

    // One triangle: the root is a single leaf.
    let tri = Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    let one = WideTriangleBvh::build(&[tri, nan_tri]);
    assert_eq!(one.closest_hit(&ray), Some((0, 1.0)));
    assert_eq!(one.closest_hit(&ray.with_t_max(0.5)), None);
    let wide = WideBvh::build(&[prism_accel::wide::triangle_bounds(&tri), nan]);
    assert_eq!(wide.closest_hit(&ray, |_, r| tri.intersect(r).map(|h| h.t)), Some((0, 1.0)));

    // A thousand copies of one triangle: ties go to the lowest id, whatever the tree.
    let copies = vec![tri; 1000];
    let many = WideTriangleBvh::build(&copies);
    let mut s = prism_core::sampling::Sampler::new(9, 0, 0);
    for _ in 0..2000 {
        let o = Vec3A::new(s.next_f32(), s.next_f32(), 1.0 + s.next_f32());
        let r = Ray::new(o, Vec3A::new(s.next_f32() * 0.4 - 0.2, s.next_f32() * 0.4 - 0.2, -1.0));
        let want = tri.intersect(&r).map(|h| (0, h.t));
        assert_eq!(many.closest_hit(&r), want);
        assert_eq!(many.any_hit(&r), want.is_some());
    }

    // A flat grid in z = 0 hit along the axes exactly at edges and vertices: the
    // watertight test leaves no cracks, in the packed path as in the scalar one.
    let mut grid = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            let (x, y) = (i as f32, j as f32);
            grid.push(Triangle::new([x, y, 0.0], [x + 1.0, y, 0.0], [x + 1.0, y + 1.0, 0.0]));
            grid.push(Triangle::new([x, y, 0.0], [x + 1.0, y + 1.0, 0.0], [x, y + 1.0, 0.0]));
        }
    }
    let g = WideTriangleBvh::build(&grid);
    for i in 0..=40 {
        for j in 0..=40 {
            let (x, y) = (i as f32 * 0.5, j as f32 * 0.5);
            let inside = x > 0.0 && y > 0.0 && x < 20.0 && y < 20.0;
            for d in [Vec3A::NEG_Z, Vec3A::new(0.0, 0.0, 1.0)] {
                let r = Ray::new(Vec3A::new(x, y, -2.0 * d.z), d);
                let h = g.closest_hit(&r);
                assert_eq!(h.is_some(), inside || h.is_some(), "{x} {y}");
                if inside {
                    assert_eq!(h.map(|h| h.1), Some(2.0), "{x} {y}");
                }
            }
            // Grazing rays in the plane of the grid.
            let r = Ray::new(Vec3A::new(-1.0, y, 0.0), Vec3A::X);
            let closure =
                WideBvh::build(&grid.iter().map(prism_accel::wide::triangle_bounds).collect::<Vec<_>>())
                    .closest_hit_triangles(&grid, &r);
            assert_eq!(g.closest_hit(&r), closure);
        }
    }

    // Huge and tiny coordinates: the same answer as testing every triangle.
    for scale in [1e-20f32, 1e-3, 1e6, 1e18] {
        let t: Vec<Triangle> = grid.iter().map(|t| Triangle { v: t.v.map(|v| v * scale) }).collect();
        let g = WideTriangleBvh::build(&t);
        let mut s = prism_core::sampling::Sampler::new(10, 0, 0);
        for _ in 0..500 {
            let o = Vec3A::new(s.next_f32() * 22.0 - 1.0, s.next_f32() * 22.0 - 1.0, 5.0) * scale;
            let r = Ray::new(o, Vec3A::new(s.next_f32() - 0.5, s.next_f32() - 0.5, -1.0));
            let want =
                t.iter().enumerate().filter_map(|(i, tri)| tri.intersect(&r).map(|h| (i as u32, h.t))).fold(
                    None,
                    |b: Option<(u32, f32)>, h| if b.is_some_and(|b| b.1 <= h.1) { b } else { Some(h) },
                );
            assert_eq!(g.closest_hit(&r), want, "scale {scale}");
        }
        // (At 1e18 the edge-function products overflow in the scalar test as well.)
        if (1e-3..=1e6).contains(&scale) {
            let r = Ray::new(Vec3A::new(3.3, 4.7, 5.0) * scale, Vec3A::NEG_Z);
            let t = g.closest_hit(&r).expect("hit").1;
            assert!((t / (5.0 * scale) - 1.0).abs() < 1e-6, "{t}");
        }
    }
}

#[test]
fn stats_and_layout() {
    let prims = spheres_scene();
    let wide = WideBvh::build(&prims.bounds());
    let st = wide.stats();
    assert!(st.mean_children > 3.0 && st.max_depth < 10, "{st:?}");
    assert_eq!(size_of::<prism_accel::WideNode>(), 128);
    assert_eq!(align_of::<prism_accel::WideNode>(), 64);
    let bytes: &[u8] = bytemuck::cast_slice(wide.nodes());
    assert_eq!(bytes.len(), st.nodes * 128);
}

/// Primary rays of a camera at `eye` looking at the origin, `res` x `res`, in row-major
/// order.
fn camera_rays(eye: Vec3A, res: usize, fov_deg: f32) -> Vec<Ray> {
    let f = (-eye).normalize();
    let right = f.cross(Vec3A::Y).normalize_or(Vec3A::X);
    let up = right.cross(f);
    let tan = (fov_deg.to_radians() * 0.5).tan();
    (0..res * res)
        .map(|i| {
            let (x, y) = ((i % res) as f32 + 0.5, (i / res) as f32 + 0.5);
            let (u, v) = ((x / res as f32 * 2.0 - 1.0) * tan, (1.0 - y / res as f32 * 2.0) * tan);
            Ray::new(eye, f + right * u + up * v)
        })
        .collect()
}

/// Group rays into packets of `N`: `tile` pixels wide blocks of a `res`-wide image (the
/// rest of the packet from the rows below), or consecutive rays for `tile == 0`.
fn packets<const N: usize>(rays: &[Ray], res: usize, tile: usize) -> Vec<[Ray; N]> {
    let order: Vec<usize> = match N.checked_div(tile) {
        None => (0..rays.len()).collect(),
        Some(h) => {
            let mut o = Vec::new();
            for by in (0..res).step_by(h) {
                for bx in (0..res).step_by(tile) {
                    for y in by..(by + h).min(res) {
                        for x in bx..(bx + tile).min(res) {
                            o.push(y * res + x);
                        }
                    }
                }
            }
            o
        }
    };
    order.chunks_exact(N).map(|c| std::array::from_fn(|k| rays[c[k]])).collect()
}

fn check_packets<const N: usize, const W: usize>(
    packed: &WideTriangleBvhN<W>,
    wide: &WideBvhN<W>,
    tris: &[Triangle],
    ps: &[[Ray; N]],
) -> usize {
    let mut hits = 0;
    for (i, p) in ps.iter().enumerate() {
        let got = packed.closest_hit_packet(p);
        let any = packed.any_hit_packet(p);
        let closure = if i % 4 == 0 { Some(wide.closest_hit_triangles_packet(tris, p)) } else { None };
        for k in 0..N {
            let want = packed.closest_hit(&p[k]);
            assert_eq!(got[k], want, "packet {i} ray {k}: {:?}", p[k]);
            assert_eq!(any >> k & 1 == 1, packed.any_hit(&p[k]), "any hit: packet {i} ray {k}");
            if let Some(c) = closure {
                assert_eq!(c[k], wide.closest_hit_triangles(tris, &p[k]), "closure packet {i} ray {k}");
            }
            hits += want.is_some() as usize;
        }
    }
    hits
}

/// Packets of 4, 8, 16 and 64 primary rays, as blocks and as rows (including packets
/// straddling the image centre, whose rays differ in direction signs), give exactly the
/// single-ray answers; so do shadow packets toward one light.
#[test]
fn packets_match_single_rays_on_primary_grids() {
    let tris = mesh_triangles(&icosphere(5));
    let bounds: Vec<Aabb> = tris.iter().map(prism_accel::wide::triangle_bounds).collect();
    let wide = WideBvh::build(&bounds);
    let packed = WideTriangleBvh::build(&tris);
    let wide8 = WideBvh8::build(&bounds);
    let packed8 = WideTriangleBvh8::build(&tris);
    let packed8_sse = packed8.clone().with_avx2(false);
    let mut hits = 0;
    for (eye, res, fov) in [
        (Vec3A::new(0.0, 0.0, 3.0), 128, 30.0),
        (Vec3A::new(1.3, 0.7, 1.9), 96, 60.0),
        (Vec3A::new(0.0, 0.0, 0.5), 64, 90.0),
    ] {
        let rays = camera_rays(eye, res, fov);
        hits += check_packets::<4, 4>(&packed, &wide, &tris, &packets(&rays, res, 2));
        hits += check_packets::<8, 4>(&packed, &wide, &tris, &packets(&rays, res, 4));
        hits += check_packets::<16, 4>(&packed, &wide, &tris, &packets(&rays, res, 4));
        hits += check_packets::<16, 4>(&packed, &wide, &tris, &packets(&rays, res, 0));
        hits += check_packets::<64, 4>(&packed, &wide, &tris, &packets(&rays, res, 8));
        check_packets::<16, 8>(&packed8, &wide8, &tris, &packets(&rays, res, 4));
        check_packets::<64, 8>(&packed8, &wide8, &tris, &packets(&rays, res, 8));
        check_packets::<8, 8>(&packed8_sse, &wide8, &tris, &packets(&rays, res, 4));
    }
    assert!(hits > 40_000, "{hits}");

    // Shadow rays from the visible points toward one light, cut before it.
    let light = Vec3A::new(2.0, 3.0, 4.0);
    let rays = camera_rays(Vec3A::new(0.5, 0.5, 3.0), 64, 40.0);
    let shadow: Vec<Ray> = rays
        .iter()
        .map(|r| {
            let p = packed.closest_hit(r).map_or(r.at(3.0), |(_, t)| r.at(t * 0.999));
            Ray::between(p, light)
        })
        .collect();
    let ps = packets::<16>(&shadow, 64, 4);
    let mut shadowed = 0;
    for p in &ps {
        let any = packed.any_hit_packet(p);
        let closest = packed.closest_hit_packet(p);
        for k in 0..16 {
            assert_eq!(any >> k & 1 == 1, packed.any_hit(&p[k]));
            assert_eq!(closest[k], packed.closest_hit(&p[k]));
            shadowed += (any >> k & 1) as usize;
        }
    }
    assert!(shadowed > 100 && shadowed < shadow.len(), "{shadowed}");
}

/// Axis-parallel packets (infinite inverse directions) from grid origins on box planes,
/// mixed-sign packets, and packets with degenerate rays.
#[test]
fn packets_with_axis_parallel_and_degenerate_rays() {
    // A grid of unit squares in three planes, so rays run along faces and through edges.
    let mut tris = Vec::new();
    for i in 0..12 {
        for j in 0..12 {
            let (x, y) = (i as f32 - 6.0, j as f32 - 6.0);
            for z in [-2.0f32, 0.0, 3.0] {
                tris.push(Triangle::new([x, y, z], [x + 1.0, y, z], [x + 1.0, y + 1.0, z]));
                tris.push(Triangle::new([z, x, y], [z, x + 1.0, y + 1.0], [z, x, y + 1.0]));
            }
        }
    }
    let bounds: Vec<Aabb> = tris.iter().map(prism_accel::wide::triangle_bounds).collect();
    let wide = WideBvh::build(&bounds);
    let packed = WideTriangleBvh::build(&tris);
    let mut s = prism_core::sampling::Sampler::new(12, 0, 0);
    let mut ps: Vec<[Ray; 8]> = Vec::new();
    for n in 0..3000 {
        let axis = n % 3;
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        let p: [Ray; 8] = std::array::from_fn(|k| {
            let mut o = Vec3A::new(
                (s.next_f32() * 24.0).floor() * 0.5 - 6.0,
                (s.next_f32() * 24.0).floor() * 0.5 - 6.0,
                (s.next_f32() * 24.0).floor() * 0.5 - 6.0,
            );
            o[axis] = -9.0 * sign;
            let mut d = Vec3A::ZERO;
            d[axis] = sign;
            match (n / 6) % 5 {
                // Mixed: some rays reversed or tilted within the packet.
                1 if k % 3 == 0 => d = -d,
                2 if k % 2 == 0 => d[(axis + 1) % 3] = 0.3 * sign,
                3 if k == 5 => d = Vec3A::splat(-0.0),
                4 => match k {
                    0 => o = Vec3A::NAN,
                    1 => d = Vec3A::new(f32::NAN, 1.0, 0.0),
                    2 => o = Vec3A::INFINITY,
                    _ => {}
                },
                _ => {}
            }
            let mut r =
                Ray { origin: o, dir: d.normalize_or_zero(), t_min: 0.0, t_max: f32::INFINITY, time: 0.0 };
            match k {
                6 => r.t_min = 20.0,
                7 => (r.t_min, r.t_max) = (5.0, 4.0),
                _ => {}
            }
            if (n / 6) % 5 == 3 && k == 5 {
                r.dir = Vec3A::splat(-0.0);
            }
            r
        });
        ps.push(p);
    }
    let hits = check_packets::<8, 4>(&packed, &wide, &tris, &ps);
    check_packets::<8, 8>(&WideTriangleBvh8::build(&tris), &WideBvh8::build(&bounds), &tris, &ps);
    assert!(hits > 5000, "{hits}");
    // The generic closure packets over `Primitives`.
    let prims = Tris::new(tris.clone());
    for p in ps.iter().step_by(7) {
        let got = wide.closest_hit_packet(&prims, p);
        for k in 0..8 {
            assert_eq!(got[k], SpatialIndex::closest_hit(&wide, &prims, &p[k]));
        }
    }
    // An empty tree.
    let none = WideTriangleBvh::build(&[]);
    assert_eq!(none.closest_hit_packet(&ps[0]), [None; 8]);
    assert_eq!(none.any_hit_packet(&ps[0]), 0);
    assert_eq!(WideBvh::build(&[]).closest_hit_packet(&prims, &ps[0]), [None; 8]);
}
