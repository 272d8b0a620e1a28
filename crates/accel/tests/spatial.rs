//! The wide triangle BVH built with spatial splits against testing every triangle.

#[path = "common/check_all.rs"]
mod check_all;

use check_all::{rays, soup_scene};
use prism_accel::{WideTriangleBvh, WideTriangleBvh8, WideTriangleBvhN};
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Ray, Vec3A};

/// Long beams and slabs across the box (where spatial splits are taken) among small
/// triangles, with a few exact duplicates (ties go to the lower id).
fn beams() -> Vec<Triangle> {
    let mut s = Sampler::new(21, 0, 0);
    let mut v = || Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0;
    let mut tris = Vec::new();
    for i in 0..400 {
        let (a, mut b) = (v(), v());
        let axis = i % 3;
        (b[axis], b[(axis + 1) % 3]) = (if a[axis] < 5.0 { 10.0 } else { 0.0 }, a[(axis + 1) % 3]);
        tris.push(Triangle { v: [a, b, a + (v() - Vec3A::splat(5.0)) * 0.1] });
    }
    for _ in 0..4000 {
        let a = v();
        tris.push(Triangle {
            v: [a, a + (v() - Vec3A::splat(5.0)) * 0.05, a + (v() - Vec3A::splat(5.0)) * 0.05],
        });
    }
    let copies: Vec<Triangle> = tris[..50].to_vec();
    tris.extend(copies);
    tris
}

fn brute(tris: &[Triangle], r: &Ray) -> Option<(u32, f32)> {
    let wr = WatertightRay::new(r);
    tris.iter()
        .enumerate()
        .filter_map(|(i, t)| t.intersect_watertight(&wr).map(|h| (i as u32, h.t)))
        .fold(None, |b: Option<(u32, f32)>, h| if b.is_some_and(|b| b.1 <= h.1) { b } else { Some(h) })
}

/// References in the tree's leaves (a spatial-split tree names some triangles twice).
fn references<const W: usize>(t: &WideTriangleBvhN<W>) -> usize {
    let s = t.stats();
    (s.leaves as f64 * s.mean_leaf_size as f64).round() as usize
}

/// Every ray's closest hit (id and distance, bit for bit) and any-hit answer as brute
/// force gives them, for the 8-wide tree (AVX2 where available, and without) and the 4-wide
/// one; and packets of 8 rays as single rays.
fn check(tris: &[Triangle], rays: &[Ray]) -> usize {
    let trees8 =
        [WideTriangleBvh8::build_spatial(tris), WideTriangleBvh8::build_spatial(tris).with_avx2(false)];
    let tree4 = WideTriangleBvh::build_spatial(tris);
    let mut hits = 0;
    for (i, r) in rays.iter().enumerate() {
        let want = brute(tris, r);
        hits += want.is_some() as usize;
        for t in &trees8 {
            assert_eq!(t.closest_hit(r), want, "ray {i}: {r:?}");
            assert_eq!(t.any_hit(r), want.is_some(), "any, ray {i}: {r:?}");
        }
        assert_eq!(tree4.closest_hit(r), want, "4-wide, ray {i}: {r:?}");
        assert_eq!(tree4.any_hit(r), want.is_some(), "4-wide any, ray {i}");
    }
    for (i, c) in rays.chunks_exact(8).enumerate() {
        let p: &[Ray; 8] = c.try_into().expect("8 rays");
        let (got, any) = (trees8[0].closest_hit_packet(p), trees8[0].any_hit_packet(p));
        for k in 0..8 {
            assert_eq!(got[k], trees8[0].closest_hit(&p[k]), "packet {i} ray {k}");
            assert_eq!(any >> k & 1 == 1, trees8[0].any_hit(&p[k]), "packet {i} any {k}");
        }
    }
    hits
}

/// On beams (where references are duplicated) from rays inside and outside, of infinite
/// and finite length; and on the soup of the other structures' tests (zero-area triangles,
/// stacked copies in axis planes, duplicates) with its axis-parallel rays from grid origins.
#[test]
fn spatial_trees_answer_like_brute_force() {
    let tris = beams();
    let tree = WideTriangleBvh8::build_spatial(&tris);
    assert!(references(&tree) > tris.len() + 200, "{} references", references(&tree));
    let mut s = Sampler::new(22, 0, 0);
    let rs: Vec<Ray> = (0..20_000)
        .map(|i| {
            let o = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 14.0 - Vec3A::splat(2.0);
            let r = Ray::new(o, uniform_sphere(s.next_2d()));
            if i % 3 == 0 { r.with_t_max(s.next_f32() * 4.0) } else { r }
        })
        .collect();
    let hits = check(&tris, &rs);
    assert!(hits > 5000, "{hits}");
    let soup = soup_scene(3, 6000).tris;
    assert!(references(&WideTriangleBvh8::build_spatial(&soup)) > soup.len());
    let hits = check(&soup, &rays(4, 20_000));
    assert!(hits > 5000, "{hits}");
}
