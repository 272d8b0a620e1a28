//! The rasterizer's projection against the ray tracer's primary rays: a point projected to
//! film position f lies on the ray `generate_ray(f)`, and points along the ray through a pixel
//! centre project back to that centre. So rasterized silhouettes land where ray-traced ones do.

mod common;

use glam::{Affine3A, Quat, Vec2, Vec3, Vec3A};
use prism_core::{Aperture, Camera, CameraKind};
use prism_raster::{RasterCamera, RasterOptions, RasterScene, Tessellation};
use prism_scene::Shape;
use proptest::prelude::*;

fn camera(kind: u8, fov: f32, w: u32, h: u32, eye: Vec3, target: Vec3, roll: f32) -> Option<Camera> {
    let kind = match kind {
        0 => CameraKind::Pinhole { fov },
        1 => CameraKind::Orthographic { size: fov * 4.0 },
        _ => CameraKind::ThinLens { fov, lens_radius: 0.3, focus_distance: 4.0, aperture: Aperture::Disc },
    };
    let up = Quat::from_axis_angle((target - eye).try_normalize()?, roll) * Vec3::Y;
    Camera::look_at(kind, eye, target, up, w, h)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Random cameras and random points in view: the projection is the inverse of
    /// generate_ray (the lens centre's ray for a thin lens).
    #[test]
    fn projection_inverts_generate_ray(
        kind in 0u8..3, fov in 0.2f32..2.5, w in 1u32..900, h in 1u32..900,
        ex in -5f32..5.0, ey in -5f32..5.0, ez in -5f32..5.0,
        tx in -5f32..5.0, ty in -5f32..5.0, tz in -5f32..5.0, roll in -3f32..3.0,
        fx in 0f32..1.0, fy in 0f32..1.0, depth in 0.05f32..50.0,
    ) {
        let (eye, target) = (Vec3::new(ex, ey, ez), Vec3::new(tx, ty, tz));
        prop_assume!((target - eye).length() > 0.1);
        let Some(cam) = camera(kind, fov, w, h, eye, target, roll) else { return Ok(()) };
        let rc = RasterCamera::new(&cam, 0.01, 100.0).unwrap();
        // Film -> ray -> point at a depth -> film.
        let film = Vec2::new(fx * w as f32, fy * h as f32);
        let ray = cam.generate_ray(film, Vec2::splat(0.5), 0.0);
        let t = depth / ray.dir.dot(rc.forward());
        let p = ray.at(t);
        let q = rc.project(p.into()).unwrap();
        let tol = 1e-4 * (w.max(h) as f32) * (1.0 + depth * 0.01);
        prop_assert!((q.truncate() - film).length() < tol.max(2e-3), "{film} -> {q}");
        prop_assert!((rc.depth(p) - depth).abs() < 1e-3 * depth.max(1.0));
        // Point -> film -> the ray through that film point passes through the point.
        let p2 = Vec3A::new(tx, ty, tz) + (Vec3A::new(fx, fy, 0.3) - 0.5) * depth * 0.2;
        if let Some(f) = rc.project(p2.into()) {
            let r = cam.generate_ray(f.truncate(), Vec2::splat(0.5), 0.0);
            let along = (p2 - r.origin).dot(r.dir);
            let off = (p2 - r.at(along)).length();
            prop_assert!(off < 1e-4 * (1.0 + along.abs() + (p2 - r.origin).length()), "off the ray by {off}");
        }
    }
}

/// A sheared and scaled camera transform (as a scene file may give) still projects onto the
/// generated rays: the view matrix is the exact inverse, not an orthonormal assumption.
#[test]
fn non_orthonormal_camera_transforms_match_too() {
    let mut cam = common::pinhole(50.0, Vec3::new(1.0, 2.0, 6.0), Vec3::ZERO, 120, 80);
    cam.to_world *= Affine3A::from_cols_array(&[1.0, 0.2, 0.0, 0.0, 1.5, 0.0, 0.1, 0.0, -1.0, 0.0, 0.0, 0.0]);
    let rc = RasterCamera::new(&cam, 0.01, 100.0).unwrap();
    for (fx, fy) in [(0.5, 0.5), (60.0, 40.0), (119.5, 3.25), (10.0, 79.0)] {
        let r = cam.generate_ray(Vec2::new(fx, fy), Vec2::ZERO, 0.0);
        for t in [1.0f32, 5.0, 20.0] {
            let q = rc.project(r.at(t).into()).unwrap();
            assert!((q.truncate() - Vec2::new(fx, fy)).length() < 2e-3, "{fx},{fy} at {t}: {q}");
        }
    }
}

/// The silhouette of a rasterized mesh is where ray casting the same triangles finds it,
/// for each camera kind and a non-square image.
#[test]
fn rasterized_silhouettes_match_ray_cast_triangles() {
    for kind in [0u8, 1, 2] {
        let cam = camera(kind, 0.8, 97, 61, Vec3::new(0.5, 1.5, 5.0), Vec3::new(0.0, 0.2, 0.0), 0.3).unwrap();
        let mut scene = common::empty_scene(cam.clone());
        scene.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, 0, Affine3A::IDENTITY);
        scene.add_object(
            "box",
            Shape::Box { min: Vec3::new(-2.0, -1.5, -1.0), max: Vec3::new(-1.2, 0.5, 0.0) },
            0,
            Affine3A::from_rotation_y(0.4),
        );
        let tess = Tessellation { sphere_slices: 12, sphere_stacks: 6, ..Default::default() };
        let rs = RasterScene::with_tessellation(&scene, &tess);
        let opts = RasterOptions::default();
        let rc = common::raster_camera(&rs, &cam, &opts);
        let ids = common::raster_ids(&rs, &cam, &opts);
        let refs = common::reference(&rs, &cam, &rc, 2e-3);
        let (bad, ambiguous) = common::compare_ids(&ids, &refs);
        assert_eq!(bad, 0, "camera kind {kind}: {bad} pixels see another triangle than the ray");
        assert!(ambiguous < ids.len() / 50, "{ambiguous} ambiguous pixels");
        assert!(ids.iter().filter(|&&i| i != 0).count() > ids.len() / 10, "the objects are in view");
    }
}
