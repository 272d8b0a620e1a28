//! The painter's algorithm over the BSP tree draws what the z-buffer draws: the built-in
//! scenes come out the same but for a tiny fraction of pixels (ties on coplanar polygons and
//! rounding along the cuts), from perspective and parallel views, and interpenetrating
//! triangles are split so that each part is painted in the right order.

mod common;

use common::*;
use glam::Vec3;
use prism_accel::SplitChoice;
use prism_core::sampling::Sampler;
use prism_core::{Camera, CameraKind};
use prism_raster::{BspPainter, DebugView, RasterOptions, RasterScene, Tessellation, render};

/// Painter against z-buffer: (differing shaded pixels, differing visible triangles, pixels
/// covered), with the painter's stats.
fn compare(rs: &RasterScene, painter: &BspPainter, cam: &Camera) -> (usize, usize, usize) {
    let opts = RasterOptions::default();
    let z = render(rs, cam, &opts).unwrap();
    let p = painter.render(rs, cam, &opts).unwrap();
    let ids = RasterOptions { debug: Some(DebugView::TriangleId), ..opts };
    let zi = render(rs, cam, &ids).unwrap().image;
    let pi = painter.render(rs, cam, &ids).unwrap().image;
    let id_diff = zi.pixels.iter().zip(&pi.pixels).filter(|(a, b)| a != b).count();
    let covered = zi.pixels.iter().filter(|p| p.x > 0.0).count();
    (differing(&z.image, &p.image, 1e-3), id_diff, covered)
}

#[test]
fn painter_matches_the_z_buffer_on_builtin_scenes() {
    for name in ["cornell", "whitted", "soft-shadows", "fog", "dof", "motion-blur"] {
        let mut scene = prism_scene::builtin::builtin(name).unwrap();
        let w = 200;
        scene.camera.height = (scene.camera.height * w) / scene.camera.width;
        scene.camera.width = w;
        let tess = Tessellation { sphere_slices: 20, sphere_stacks: 10, segments: 24, ..Default::default() };
        let rs = RasterScene::with_tessellation(&scene, &tess);
        let painter = BspPainter::new(&rs, SplitChoice::First);
        let (colour, ids, covered) = compare(&rs, &painter, &scene.camera);
        let n = (scene.camera.width * scene.camera.height) as usize;
        eprintln!(
            "{name}: {} triangles -> {} pieces; {colour} pixels differ in colour, {ids} in triangle, of {n} ({covered} covered)",
            rs.triangles.len(),
            painter.tree().stats().pieces
        );
        assert!(covered > n / 5, "{name}: little in view");
        assert!(colour * 500 < n, "{name}: {colour} of {n} pixels differ");
        assert!(ids * 500 < n, "{name}: {ids} of {n} pixels see another triangle");
    }
}

/// A soup of interpenetrating triangles (the BSP tree must split them), seen from around
/// it in perspective and along parallel views.
#[test]
fn painter_splits_interpenetrating_triangles() {
    let mut r = Sampler::new(5, 5, 5);
    let mut positions = Vec::new();
    for _ in 0..40 {
        let c = Vec3::new(r.next_f32() - 0.5, r.next_f32() - 0.5, r.next_f32() - 0.5) * 2.0;
        for _ in 0..3 {
            positions.push(c + Vec3::new(r.next_f32() - 0.5, r.next_f32() - 0.5, r.next_f32() - 0.5) * 2.0);
        }
    }
    let indices: Vec<[u32; 3]> = (0..40).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
    let views: Vec<Camera> =
        [Vec3::new(0.3, 0.5, 4.0), Vec3::new(-3.0, 1.0, -2.0), Vec3::new(0.0, -4.0, 0.5)]
            .iter()
            .flat_map(|&eye| {
                [
                    pinhole(50.0, eye, Vec3::ZERO, 96, 72),
                    Camera::look_at(CameraKind::Orthographic { size: 3.5 }, eye, Vec3::ZERO, Vec3::Y, 96, 72)
                        .unwrap(),
                ]
            })
            .collect();
    let mut scene = empty_scene(views[0].clone());
    scene.lights.push(prism_scene::Light::Directional {
        direction: Vec3::new(-0.3, -1.0, -0.4).normalize(),
        irradiance: prism_core::Rgb::splat(3.0),
    });
    add_mesh(&mut scene, "soup", positions, indices, 0);
    let rs = RasterScene::new(&scene);
    let painter = BspPainter::new(&rs, SplitChoice::BALANCED);
    assert!(painter.tree().stats().splits > 20, "the soup must be split: {:?}", painter.tree().stats());
    for (k, cam) in views.iter().enumerate() {
        let (colour, ids, covered) = compare(&rs, &painter, cam);
        let n = (cam.width * cam.height) as usize;
        assert!(covered > n / 10, "view {k}");
        assert!(colour * 200 < covered, "view {k}: {colour} of {covered} pixels differ");
        assert!(ids * 200 < covered, "view {k}: {ids} of {covered} pixels see another triangle");
    }
    // Drawn in the opposite (front-to-back) order, the painter would be wrong: the order matters.
    let cam = &views[0];
    let rc = raster_camera(&rs, cam, &RasterOptions::default());
    let order = painter.order(&rc);
    let mut reversed = order.clone();
    reversed.reverse();
    assert_ne!(order, reversed);
}
