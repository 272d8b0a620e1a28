//! Helpers shared by the integration tests: small scenes, a brute-force ray-cast reference
//! (every pixel's primary ray against every triangle), and image comparisons.

#![allow(dead_code)]

use glam::{Affine3A, Vec2, Vec3, Vec3A};
use prism_core::shape::Triangle;
use prism_core::{Camera, CameraKind, HdrImage, Mesh, Rgb};
use prism_raster::{DebugView, RasterCamera, RasterOptions, RasterScene, render};
use prism_scene::{Material, Scene, Shape};
use std::sync::Arc;

pub fn empty_scene(camera: Camera) -> Scene {
    Scene { materials: vec![Material::diffuse("grey", Rgb::splat(0.5))], ..Scene::new("test", camera) }
}

pub fn pinhole(fov_deg: f32, eye: Vec3, target: Vec3, w: u32, h: u32) -> Camera {
    Camera::look_at(CameraKind::Pinhole { fov: fov_deg.to_radians() }, eye, target, Vec3::Y, w, h).unwrap()
}

/// An orthographic camera at the origin looking down -z whose film maps world (x, y) to film
/// (x + w/2, h/2 - y): one world unit per pixel.
pub fn pixel_ortho(w: u32, h: u32) -> Camera {
    let kind = CameraKind::Orthographic { size: w.min(h) as f32 };
    Camera::look_at(kind, Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, w, h).unwrap()
}

/// World point of film position (fx, fy) at depth z for [`pixel_ortho`].
pub fn film_to_world(cam: &Camera, fx: f32, fy: f32, z: f32) -> Vec3 {
    Vec3::new(fx - cam.width as f32 / 2.0, cam.height as f32 / 2.0 - fy, z)
}

pub fn add_mesh(scene: &mut Scene, name: &str, positions: Vec<Vec3>, indices: Vec<[u32; 3]>, material: u32) {
    let mesh = Mesh { positions, indices, ..Default::default() };
    scene.add_object(name, Shape::Mesh(Arc::new(mesh)), material, Affine3A::IDENTITY);
}

/// A quad a-b-c-d (in order) as a two-triangle mesh.
pub fn add_quad(scene: &mut Scene, name: &str, q: [Vec3; 4], material: u32) {
    add_mesh(scene, name, q.to_vec(), vec![[0, 1, 2], [0, 2, 3]], material);
}

/// The per-pixel triangle ids (1 + index, 0 for none) of the rasterizer.
pub fn raster_ids(rs: &RasterScene, cam: &Camera, opts: &RasterOptions) -> Vec<u32> {
    let o = RasterOptions { debug: Some(DebugView::TriangleId), ..*opts };
    render(rs, cam, &o).unwrap().image.pixels.iter().map(|p| p.x as u32).collect()
}

/// The nearest triangle (1 + index, 0 for none) hit by the primary ray through film point
/// `film` whose view depth lies in [near, far].
pub fn cast(rs: &RasterScene, cam: &Camera, rc: &RasterCamera, film: Vec2) -> u32 {
    let ray = cam.generate_ray(film, Vec2::splat(0.5), 0.0);
    let mut best = (f32::INFINITY, 0);
    for t in 0..rs.triangles.len() {
        let tri = Triangle { v: rs.positions(t) };
        if let Some(h) = tri.intersect(&ray) {
            let d = rc.depth(ray.at(h.t));
            if d >= rc.near && d <= rc.far && h.t < best.0 {
                best = (h.t, t as u32 + 1);
            }
        }
    }
    best.1
}

/// The ray-cast reference at every pixel centre, and whether the pixel is ambiguous (the
/// answer changes within `eps` pixels of the centre: an edge runs through it).
pub fn reference(rs: &RasterScene, cam: &Camera, rc: &RasterCamera, eps: f32) -> Vec<(u32, bool)> {
    let mut out = Vec::with_capacity((cam.width * cam.height) as usize);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let id = cast(rs, cam, rc, c);
            let ambiguous = [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y, Vec2::ONE, -Vec2::ONE]
                .iter()
                .any(|&d| cast(rs, cam, rc, c + d * eps) != id);
            out.push((id, ambiguous));
        }
    }
    out
}

/// Compare raster ids with the reference: (mismatches at unambiguous pixels, ambiguous
/// pixels).
pub fn compare_ids(raster: &[u32], reference: &[(u32, bool)]) -> (usize, usize) {
    let mut bad = 0;
    let mut ambiguous = 0;
    for (&r, &(want, amb)) in raster.iter().zip(reference) {
        if amb {
            ambiguous += 1;
        } else if r != want {
            bad += 1;
        }
    }
    (bad, ambiguous)
}

/// The fitted raster camera the renderer uses for `opts`.
pub fn raster_camera(rs: &RasterScene, cam: &Camera, opts: &RasterOptions) -> RasterCamera {
    RasterCamera::fitted(cam, &rs.bounds, opts.near, opts.far).unwrap()
}

/// Run `f` on a pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(f)
}

/// Pixels whose colours differ by more than `tol` (relative to max(1, |value|)).
pub fn differing(a: &HdrImage, b: &HdrImage, tol: f32) -> usize {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| ((**p - **q).abs()).max_element() > tol * p.abs().max_element().max(1.0))
        .count()
}

pub fn close(a: Vec3A, b: Vec3A, tol: f32) -> bool {
    (a - b).length() <= tol
}
