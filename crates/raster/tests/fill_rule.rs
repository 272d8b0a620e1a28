//! The top-left fill rule: triangles sharing an edge cover every pixel centre along it
//! exactly once, counted by the coverage debug view (no depth test).

mod common;

use common::*;
use glam::Vec3;
use prism_core::mesh::icosphere;
use prism_core::sampling::Sampler;
use prism_raster::{DebugView, RasterOptions, RasterScene, Tessellation, render};
use prism_scene::Shape;

fn coverage(scene: &prism_scene::Scene) -> Vec<u32> {
    let rs = RasterScene::with_tessellation(scene, &Tessellation { segments: 97, ..Default::default() });
    let out = render(&rs, &scene.camera, &RasterOptions::with_debug(DebugView::Coverage)).unwrap();
    out.image.pixels.iter().map(|p| p.x as u32).collect()
}

/// Pixel centres in the film rectangle [x0, x1) x [y0, y1): what the top-left rule gives a
/// rectangle (its top and left edges are in, its bottom and right edges out).
fn rect_count(x0: f32, y0: f32, x1: f32, y1: f32, i: usize, j: usize) -> u32 {
    let (cx, cy) = (i as f32 + 0.5, j as f32 + 0.5);
    (cx >= x0 && cx < x1 && cy >= y0 && cy < y1) as u32
}

#[test]
fn two_triangles_sharing_a_diagonal_through_pixel_centres() {
    // Corners on pixel centres, so the shared diagonal and all four sides run through
    // centres: every tie is decided by the rule.
    let cam = pixel_ortho(32, 24);
    let mut s = empty_scene(cam.clone());
    let (x0, y0, x1, y1) = (3.5, 2.5, 27.5, 20.5);
    let q = [(x0, y1), (x1, y1), (x1, y0), (x0, y0)].map(|(x, y)| film_to_world(&cam, x, y, 0.0));
    add_quad(&mut s, "quad", q, 0);
    let c = coverage(&s);
    for j in 0..24 {
        for i in 0..32 {
            assert_eq!(c[j * 32 + i], rect_count(x0, y0, x1, y1, i, j), "pixel {i},{j}");
        }
    }
    // The other diagonal, and the same with the winding reversed: still once each.
    for quad in [[q[1], q[2], q[3], q[0]], [q[3], q[2], q[1], q[0]]] {
        let mut s = empty_scene(cam.clone());
        add_quad(&mut s, "quad", quad, 0);
        let c = coverage(&s);
        assert!((0..24 * 32).all(|k| c[k] == rect_count(x0, y0, x1, y1, k % 32, k / 32)));
    }
}

/// A grid of triangles with jittered interior vertices (some exactly on pixel centres or
/// pixel corners), both diagonals: inside the outer rectangle every pixel once, outside none.
#[test]
fn jittered_mesh_covers_every_pixel_once() {
    let (w, h) = (80u32, 60u32);
    let cam = pixel_ortho(w, h);
    for seed in 0..4u64 {
        let mut r = Sampler::new(seed, 1, 2);
        let (nx, ny) = (11, 8);
        let (x0, y0, x1, y1) = (4.3, 2.75, 73.6, 55.125);
        let mut positions = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                let mut fx = x0 + (x1 - x0) * i as f32 / nx as f32;
                let mut fy = y0 + (y1 - y0) * j as f32 / ny as f32;
                if i > 0 && i < nx && j > 0 && j < ny {
                    fx += (r.next_f32() - 0.5) * 4.0;
                    fy += (r.next_f32() - 0.5) * 4.0;
                    match (i + j) % 3 {
                        0 => (fx, fy) = (fx.floor() + 0.5, fy.floor() + 0.5), // a pixel centre
                        1 => (fx, fy) = (fx.floor(), fy.floor()),             // a pixel corner
                        _ => {}
                    }
                }
                positions.push(film_to_world(&cam, fx, fy, 0.0));
            }
        }
        let id = |i: u32, j: u32| j * (nx + 1) + i;
        let mut indices = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                if r.next_f32() < 0.5 {
                    indices.extend([[a, b, c], [a, c, d]]);
                } else {
                    indices.extend([[a, b, d], [b, c, d]]);
                }
            }
        }
        let mut s = empty_scene(cam.clone());
        add_mesh(&mut s, "grid", positions, indices, 0);
        let c = coverage(&s);
        for j in 0..h as usize {
            for i in 0..w as usize {
                assert_eq!(
                    c[j * w as usize + i],
                    rect_count(x0, y0, x1, y1, i, j),
                    "seed {seed} pixel {i},{j}"
                );
            }
        }
    }
}

/// Perspective, a closed sphere: every pixel is covered by the front and the back surface,
/// or by nothing, never by one or three (a crack or a double edge).
#[test]
fn closed_meshes_cover_pixels_exactly_twice() {
    for (k, eye) in
        [Vec3::new(0.3, 0.4, 3.0), Vec3::new(-2.0, 1.5, 1.2), Vec3::new(0.0, 0.0, 1.6)].iter().enumerate()
    {
        let cam = pinhole(55.0, *eye, Vec3::new(0.05, -0.02, 0.0), 90, 70);
        let mut s = empty_scene(cam);
        let mut ico = icosphere(3);
        ico.normals.clear();
        s.add_object("ico", Shape::Mesh(std::sync::Arc::new(ico)), 0, glam::Affine3A::IDENTITY);
        s.add_object(
            "uv",
            Shape::Sphere { center: Vec3::new(1.2, 0.3, -1.0), radius: 0.5 },
            0,
            glam::Affine3A::IDENTITY,
        );
        let c = coverage(&s);
        let twice = c.iter().filter(|&&n| n == 2).count();
        let bad: Vec<usize> = (0..c.len()).filter(|&i| c[i] != 0 && c[i] != 2 && c[i] != 4).collect();
        assert!(
            bad.is_empty(),
            "view {k}: {} pixels covered an odd number of times, e.g. {:?}",
            bad.len(),
            &bad[..bad.len().min(5)]
        );
        assert!(twice > c.len() / 10, "view {k}: the spheres are in view");
    }
}

/// A disc of many thin triangles around one centre vertex: the fan's shared edges all meet
/// there, and the rule must still give that point to exactly one triangle. With the centre
/// on a pixel centre (exact, in a one-unit-per-pixel parallel view) and in perspective.
#[test]
fn fans_around_a_vertex_cover_once() {
    let ortho = pixel_ortho(64, 64);
    let centre = film_to_world(&ortho, 32.5, 32.5, 0.0);
    let views = [
        (ortho, centre, Vec3::Z, 20.0),
        (
            pinhole(40.0, Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 64, 64),
            Vec3::ZERO,
            Vec3::new(0.2, 0.1, 1.0),
            1.2,
        ),
    ];
    for (k, (cam, c, n, r)) in views.into_iter().enumerate() {
        let mut s = empty_scene(cam);
        s.add_object("disc", Shape::Disc { center: c, normal: n, radius: r }, 0, glam::Affine3A::IDENTITY);
        let cov = coverage(&s);
        assert!(cov.iter().all(|&n| n <= 1), "view {k}: a pixel drawn twice");
        assert_eq!(cov[32 * 64 + 32], 1, "view {k}: the centre pixel");
        assert!(cov.iter().filter(|&&n| n == 1).count() > 1000);
    }
}
