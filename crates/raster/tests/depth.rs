//! The z-buffer: the nearest surface wins whatever the drawing order, interpenetrating
//! triangles swap along their line of intersection where the ray caster says, and depth
//! precision holds across a huge depth range (reversed depth).

mod common;

use common::*;
use glam::Vec3;
use prism_core::sampling::Sampler;
use prism_raster::{RasterOptions, RasterScene};

fn quad_at(z: f32, x: f32, y: f32, half: f32) -> [Vec3; 4] {
    [
        Vec3::new(x - half, y - half, z),
        Vec3::new(x + half, y - half, z),
        Vec3::new(x + half, y + half, z),
        Vec3::new(x - half, y + half, z),
    ]
}

#[test]
fn nearest_wins_in_any_drawing_order() {
    let cam = pinhole(50.0, Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, 64, 48);
    let quads = [quad_at(-1.0, 0.0, 0.0, 1.5), quad_at(0.0, 0.5, 0.3, 0.8), quad_at(1.0, -0.4, -0.2, 0.6)];
    let mut images = Vec::new();
    for order in [[0, 1, 2], [2, 1, 0], [1, 2, 0]] {
        let mut s = empty_scene(cam.clone());
        for &k in &order {
            add_quad(&mut s, &format!("q{k}"), quads[k], 0);
        }
        let rs = RasterScene::new(&s);
        let ids = raster_ids(&rs, &cam, &RasterOptions::default());
        // Map triangle ids back to quads: object o holds triangles 2o, 2o + 1.
        let quad_of = |id: u32| if id == 0 { usize::MAX } else { order[(id as usize - 1) / 2] };
        images.push(ids.iter().map(|&i| quad_of(i)).collect::<Vec<_>>());
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
    // The nearest quad (2, at z = 1) shows in the middle of its own extent.
    let centre = ((24 + 2) * 64 + 32 - 5) as usize;
    assert_eq!(images[0][centre], 2);
    assert!(images[0].contains(&0) && images[0].contains(&1));
}

/// Random interpenetrating triangles: each pixel sees what the ray caster sees.
#[test]
fn interpenetrating_triangles_match_ray_casting() {
    let cam = pinhole(45.0, Vec3::new(0.5, 0.8, 6.0), Vec3::ZERO, 96, 80);
    for seed in 0..3 {
        let mut s = empty_scene(cam.clone());
        let mut r = Sampler::new(seed, 9, 9);
        let mut positions = Vec::new();
        for _ in 0..60 {
            let c = Vec3::new(r.next_f32() - 0.5, r.next_f32() - 0.5, r.next_f32() - 0.5) * 3.0;
            for _ in 0..3 {
                positions
                    .push(c + Vec3::new(r.next_f32() - 0.5, r.next_f32() - 0.5, r.next_f32() - 0.5) * 2.5);
            }
        }
        let indices = (0..60).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        add_mesh(&mut s, "soup", positions, indices, 0);
        let rs = RasterScene::new(&s);
        let opts = RasterOptions::default();
        let rc = raster_camera(&rs, &cam, &opts);
        let ids = raster_ids(&rs, &cam, &opts);
        // Near the lines of intersection the two depths are within rounding: a slightly wider
        // ambiguity probe.
        let refs = reference(&rs, &cam, &rc, 5e-3);
        let (bad, ambiguous) = compare_ids(&ids, &refs);
        assert!(bad <= 2, "seed {seed}: {bad} pixels see the wrong triangle");
        assert!(ambiguous * 10 < ids.len(), "seed {seed}: {ambiguous} ambiguous");
    }
}

/// A near plane a millionth of the far one: small offsets between surfaces are still told
/// apart near and far (reversed depth keeps relative precision over the range).
#[test]
fn depth_precision_over_a_huge_range() {
    let cam = pinhole(30.0, Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, -1.0), 32, 32);
    for &d in &[0.01f32, 1.0, 100.0, 5000.0] {
        let mut s = empty_scene(cam.clone());
        // Behind first in submission: the farther quad is drawn last and must still lose.
        add_quad(&mut s, "near", quad_at(-d, 0.0, 0.0, d), 0);
        add_quad(&mut s, "far", quad_at(-d * (1.0 + 1e-4), 0.0, 0.0, 2.0 * d), 0);
        let rs = RasterScene::new(&s);
        let opts = RasterOptions { near: Some(0.005), far: Some(10_000.0), ..Default::default() };
        let ids = raster_ids(&rs, &cam, &opts);
        let centre = ids[16 * 32 + 16];
        assert!(centre == 1 || centre == 2, "depth {d}: the near quad must win, got {centre}");
        assert!(ids.iter().all(|&i| i != 0));
    }
}
