//! Clipping: triangles crossing the near plane (and the eye plane behind it), the far plane
//! and the guard band render as a ray caster sees them; triangles outside the view volume
//! draw nothing.

mod common;

use common::*;
use glam::{Affine3A, Vec2, Vec3};
use prism_core::CameraKind;
use prism_core::sampling::Sampler;
use prism_raster::{DebugView, RasterOptions, RasterScene, render};
use prism_scene::{Scene, Shape};

/// A room around the eye: floor, ceiling and walls are single big quads running behind the
/// camera, plus boxes, one of them straddling the eye plane beside the camera. No two
/// surfaces touch (coplanar contact would make the reference a coin toss).
fn room(cam: prism_core::Camera) -> Scene {
    let mut s = empty_scene(cam);
    let (x, y0, y1, z0, z1) = (4.0, -1.0, 2.5, -9.0, 6.0);
    add_quad(
        &mut s,
        "floor",
        [Vec3::new(-x, y0, z1), Vec3::new(x, y0, z1), Vec3::new(x, y0, z0), Vec3::new(-x, y0, z0)],
        0,
    );
    add_quad(
        &mut s,
        "ceiling",
        [Vec3::new(-x, y1, z0), Vec3::new(x, y1, z0), Vec3::new(x, y1, z1), Vec3::new(-x, y1, z1)],
        0,
    );
    add_quad(
        &mut s,
        "left",
        [Vec3::new(-x, y0, z1), Vec3::new(-x, y0, z0), Vec3::new(-x, y1, z0), Vec3::new(-x, y1, z1)],
        0,
    );
    add_quad(
        &mut s,
        "right",
        [Vec3::new(x, y0, z0), Vec3::new(x, y0, z1), Vec3::new(x, y1, z1), Vec3::new(x, y1, z0)],
        0,
    );
    add_quad(
        &mut s,
        "back",
        [Vec3::new(-x, y0, z0), Vec3::new(x, y0, z0), Vec3::new(x, y1, z0), Vec3::new(-x, y1, z0)],
        0,
    );
    let turn = |a: f32, t: Vec3| Affine3A::from_rotation_translation(glam::Quat::from_rotation_y(a), t);
    s.add_object(
        "box1",
        Shape::Box { min: Vec3::splat(-0.5), max: Vec3::splat(0.5) },
        0,
        turn(0.5, Vec3::new(-1.0, -0.45, -3.0)),
    );
    s.add_object(
        "box2",
        Shape::Box { min: Vec3::splat(-0.6), max: Vec3::splat(0.6) },
        0,
        turn(-0.3, Vec3::new(1.3, 0.0, -1.0)),
    );
    // Beside the eye, from behind it to in front of it.
    s.add_object(
        "beside",
        Shape::Box { min: Vec3::new(-0.4, -0.9, -1.5), max: Vec3::new(0.4, 0.3, 1.5) },
        0,
        turn(0.2, Vec3::new(-1.6, 0.0, 0.5)),
    );
    s
}

fn check_against_reference(scene: &Scene, opts: &RasterOptions, what: &str) -> prism_raster::RasterStats {
    let rs = RasterScene::new(scene);
    let cam = &scene.camera;
    let rc = raster_camera(&rs, cam, opts);
    let ids = raster_ids(&rs, cam, opts);
    let refs = reference(&rs, cam, &rc, 2e-3);
    let (bad, ambiguous) = compare_ids(&ids, &refs);
    let n = ids.len();
    let first: Vec<String> = (0..n)
        .filter(|&i| !refs[i].1 && ids[i] != refs[i].0)
        .take(5)
        .map(|i| {
            format!("({}, {}): {} vs {}", i % cam.width as usize, i / cam.width as usize, ids[i], refs[i].0)
        })
        .collect();
    assert!(
        bad == 0,
        "{what} (near {}, far {}): {bad} of {n} pixels differ from the ray-cast reference, e.g. {first:?}",
        rc.near,
        rc.far
    );
    assert!(ambiguous * 100 < n, "{what}: {ambiguous} ambiguous pixels");
    render(&rs, cam, opts).unwrap().stats
}

#[test]
fn triangles_crossing_the_near_plane_match_ray_casting() {
    let cam = pinhole(75.0, Vec3::new(0.0, 0.3, 0.5), Vec3::new(0.3, 0.0, -3.0), 120, 90);
    let scene = room(cam);
    // The fitted (tiny) near plane: the quads run behind the eye and must be cut there.
    let stats = check_against_reference(&scene, &RasterOptions::default(), "fitted near plane");
    assert!(stats.triangles_clipped >= 8, "the room's quads cross the near plane: {stats}");
    // A near plane far enough out to cut visible geometry away: the reference also ignores
    // hits closer than it, so the cut edge itself is compared. And a far plane inside the room.
    for (near, far) in [(1.5, None), (0.8, Some(6.0)), (0.05, Some(3.0))] {
        let opts = RasterOptions { near: Some(near), far, ..Default::default() };
        let stats = check_against_reference(&scene, &opts, &format!("near {near}, far {far:?}"));
        assert!(stats.triangles_clipped > 0);
    }
}

#[test]
fn orthographic_near_and_far_planes_clip_too() {
    let kind = CameraKind::Orthographic { size: 5.0 };
    let cam = prism_core::Camera::look_at(
        kind,
        Vec3::new(0.5, 0.5, 1.5),
        Vec3::new(0.0, 0.0, -3.0),
        Vec3::Y,
        100,
        80,
    )
    .unwrap();
    let scene = room(cam);
    for (near, far) in [(None, None), (Some(1.0), None), (Some(0.5), Some(4.0))] {
        let opts = RasterOptions { near, far, ..Default::default() };
        check_against_reference(&scene, &opts, &format!("ortho near {near:?} far {far:?}"));
    }
}

/// A triangle poking far past the guard band (a huge ground plane) is cut there, and what
/// is left still lands exactly on the image.
#[test]
fn huge_triangles_beyond_the_guard_band() {
    let cam = pinhole(60.0, Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 0.5, 0.0), 96, 64);
    let mut scene = empty_scene(cam);
    let e = 1.0e7;
    add_mesh(
        &mut scene,
        "ground",
        vec![Vec3::new(-e, 0.0, e), Vec3::new(e, 0.0, e), Vec3::new(0.0, 0.0, -e)],
        vec![[0, 1, 2]],
        0,
    );
    // A sliver reaching far to the left, clear of the ground.
    add_mesh(
        &mut scene,
        "wall",
        vec![Vec3::new(-1.0, 0.2, 0.0), Vec3::new(-1.0, 2.0, -0.5), Vec3::new(-e, 1.0, -1.0)],
        vec![[0, 1, 2]],
        0,
    );
    let opts = RasterOptions { near: Some(0.01), far: Some(1e4), ..Default::default() };
    let stats = check_against_reference(&scene, &opts, "guard band");
    assert!(stats.triangles_clipped >= 2, "{stats}");
}

/// Random triangles wholly outside the view volume: left of it, above it, behind the eye,
/// beyond the far plane, and wrapped around a corner (not outside any single plane).
#[test]
fn triangles_outside_the_frustum_draw_nothing() {
    let cam = pinhole(60.0, Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 64, 48);
    let mut scene = empty_scene(cam.clone());
    let mut s = Sampler::new(7, 0, 0);
    let t = (30f32.to_radians()).tan(); // half extent of the image plane at depth 1 (height)
    let (tx, ty) = (t * 64.0 / 48.0, t);
    let mut positions = Vec::new();
    for k in 0..400 {
        let d = 1.0 + 9.0 * s.next_f32(); // depth
        let r = |s: &mut Sampler| s.next_f32();
        let p = |x: f32, y: f32, d: f32| Vec3::new(x * d, y * d, -d);
        let tri = match k % 5 {
            0 => [0, 1, 2].map(|_| p(-tx - 0.01 - r(&mut s), 2.0 * r(&mut s) - 1.0, d + r(&mut s))),
            1 => [0, 1, 2].map(|_| p(2.0 * r(&mut s) - 1.0, ty + 0.01 + r(&mut s), d + r(&mut s))),
            2 => [0, 1, 2].map(|_| Vec3::new(2.0 * r(&mut s) - 1.0, 2.0 * r(&mut s) - 1.0, 0.01 + r(&mut s))),
            3 => {
                [0, 1, 2].map(|_| Vec3::new(2.0 * r(&mut s) - 1.0, 2.0 * r(&mut s) - 1.0, -120.0 - r(&mut s)))
            }
            // Around the top-left corner of the view at depth d: one vertex above the view,
            // one left of it, one beyond both; the edge between the first two passes outside
            // the corner.
            _ => {
                let a = 0.05 + 0.3 * r(&mut s);
                [p(-tx + a, ty + 2.0 * a, d), p(-tx - 2.0 * a, ty - a, d), p(-tx - 1.0, ty + 1.0, d)]
            }
        };
        positions.extend(tri);
    }
    let indices = (0..400).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
    add_mesh(&mut scene, "outside", positions, indices, 0);
    // A far plane at 100 (the scene's fitted one would include the far triangles).
    let opts = RasterOptions {
        debug: Some(DebugView::Coverage),
        near: Some(0.1),
        far: Some(100.0),
        ..Default::default()
    };
    let rs = RasterScene::new(&scene);
    let out = render(&rs, &cam, &opts).unwrap();
    assert!(out.image.pixels.iter().all(|p| p.x == 0.0), "a triangle outside the view drew a pixel");
    assert_eq!(out.stats.fragments, 0);
    assert_eq!(out.stats.triangles_in, 400);
    // All but the corner-wrapped ones are rejected before setup, by their outcodes.
    assert!(out.stats.triangles_culled >= 320, "{}", out.stats);
    // The corner-wrapped triangles are real: the ray caster confirms none is visible.
    let rc = raster_camera(&rs, &cam, &opts);
    for y in (0..48).step_by(3) {
        for x in (0..64).step_by(3) {
            assert_eq!(cast(&rs, &cam, &rc, Vec2::new(x as f32 + 0.5, y as f32 + 0.5)), 0);
        }
    }
}
