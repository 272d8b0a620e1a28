//! The wide triangle BVH built with spatial splits against testing every triangle.

use prism_accel::{WideTriangleBvh, WideTriangleBvh8};
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Ray, Vec3A};

/// Long beams and slabs across the box (where spatial splits are taken) among small
/// triangles, with a few exact duplicates (ties go to the lower id).
fn scene() -> Vec<Triangle> {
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

/// The same closest hit (id and distance, bit for bit) and any-hit answer as brute force,
/// for the 8-wide tree (AVX2 where available, and without) and the 4-wide one, on rays
/// from inside and outside, of infinite and finite length.
#[test]
fn spatial_trees_answer_like_brute_force() {
    let tris = scene();
    let trees8 =
        [WideTriangleBvh8::build_spatial(&tris), WideTriangleBvh8::build_spatial(&tris).with_avx2(false)];
    let tree4 = WideTriangleBvh::build_spatial(&tris);
    // The duplicates cost memory: more than the object-split tree, within the budget.
    let plain = WideTriangleBvh8::build(&tris).bytes();
    assert!(trees8[0].bytes() > plain && trees8[0].bytes() < plain * 2, "{} {plain}", trees8[0].bytes());
    let mut s = Sampler::new(22, 0, 0);
    let mut hits = 0;
    for i in 0..20_000 {
        let o = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 14.0 - Vec3A::splat(2.0);
        let r = Ray::new(o, uniform_sphere(s.next_2d()));
        let r = if i % 3 == 0 { r.with_t_max(s.next_f32() * 4.0) } else { r };
        let want = brute(&tris, &r);
        hits += want.is_some() as usize;
        for t in &trees8 {
            assert_eq!(t.closest_hit(&r), want, "ray {i}: {r:?}");
            assert_eq!(t.any_hit(&r), want.is_some(), "any, ray {i}: {r:?}");
        }
        assert_eq!(tree4.closest_hit(&r), want, "4-wide, ray {i}: {r:?}");
        assert_eq!(tree4.any_hit(&r), want.is_some(), "4-wide any, ray {i}");
    }
    assert!(hits > 5000, "{hits}");
}
