//! Perspective-correct interpolation: a textured quad at a grazing angle gets, at every pixel
//! centre, the uv of the point the pixel's ray hits (which screen-linear interpolation would
//! miss by far), checker colours to match, and texture footprints from the exact screen-space
//! derivatives of uv.

mod common;

use common::*;
use glam::{Affine3A, Vec2, Vec3};
use prism_core::{Camera, HdrImage, Mesh, Rgb};
use prism_raster::{DebugView, RasterOptions, RasterScene, render};
use prism_scene::{ColorSource, Material, Scene, Shape, Texture};
use std::sync::Arc;

const X0: f32 = -2.0;
const X1: f32 = 2.0;
const Z0: f32 = -30.0;
const Z1: f32 = 1.0;

/// uv of a point of the ground quad.
fn uv_at(p: Vec3) -> Vec2 {
    Vec2::new((p.x - X0) / (X1 - X0), (p.z - Z0) / (Z1 - Z0))
}

/// The ground quad y = 0, x in [X0, X1], z in [Z0, Z1], under a low camera, with a checker
/// (scale squares per uv unit) lit by ambient light only, so a pixel is its texture colour.
fn ground(scale: f32) -> Scene {
    let cam = pinhole(50.0, Vec3::new(0.3, 0.35, 2.0), Vec3::new(0.0, 0.0, -8.0), 120, 90);
    let mut s = empty_scene(cam);
    s.settings.ambient = Rgb::ONE;
    s.textures.push(Texture::Checker { a: Rgb::new(1.0, 0.0, 0.0), b: Rgb::new(0.0, 0.0, 1.0), scale });
    s.materials[0] =
        Material { diffuse: ColorSource { value: Rgb::ONE, texture: Some(0) }, ..Default::default() };
    let positions =
        vec![Vec3::new(X0, 0.0, Z1), Vec3::new(X1, 0.0, Z1), Vec3::new(X1, 0.0, Z0), Vec3::new(X0, 0.0, Z0)];
    let uvs = positions.iter().map(|&p| uv_at(p)).collect();
    let mesh = Mesh { positions, uvs, indices: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() };
    s.add_object("ground", Shape::Mesh(Arc::new(mesh)), 0, Affine3A::IDENTITY);
    s
}

/// Where the ray through film point `f` meets the ground, if inside the quad by `margin`.
fn hit(cam: &Camera, f: Vec2, margin: f32) -> Option<Vec3> {
    let r = cam.generate_ray(f, Vec2::splat(0.5), 0.0);
    if r.dir.y >= 0.0 {
        return None;
    }
    let p = Vec3::from(r.at(-r.origin.y / r.dir.y));
    (p.x > X0 + margin && p.x < X1 - margin && p.z > Z0 + margin && p.z < Z1 - margin).then_some(p)
}

#[test]
fn uv_at_pixel_centres_is_the_uv_of_the_ray_hit() {
    let scene = ground(8.0);
    let cam = &scene.camera;
    let rs = RasterScene::new(&scene);
    let uv = render(&rs, cam, &RasterOptions::with_debug(DebugView::Uv)).unwrap().image;
    let ids = raster_ids(&rs, cam, &RasterOptions::default());
    // What screen-linear interpolation would give, from the projected corners.
    let rc = raster_camera(&rs, cam, &RasterOptions::default());
    // The error allowed is relative to each pixel's footprint in uv (vertices are snapped to
    // 1/256 pixel, which far away at this angle is a visible fraction of a uv square).
    let (mut worst, mut worst_affine, mut n) = (0f32, 0f32, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let f = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let i = (y * cam.width + x) as usize;
            let (Some(p), Some(px), Some(py)) =
                (hit(cam, f, 0.05), hit(cam, f + Vec2::X * 1e-2, 0.0), hit(cam, f + Vec2::Y * 1e-2, 0.0))
            else {
                continue;
            };
            assert!(ids[i] > 0, "pixel {x},{y} should see the ground");
            let want = uv_at(p);
            let footprint = (uv_at(px) - want).length().max((uv_at(py) - want).length()) / 1e-2;
            let got = Vec2::new(uv.pixels[i].x, uv.pixels[i].y);
            worst = worst.max((got - want).length() / footprint);
            let t = (ids[i] - 1) as usize;
            let s = rs.positions(t).map(|c| rc.project(c.into()).map(|q| q.truncate()));
            if let [Some(a), Some(b), Some(c)] = s {
                let area = (b - a).perp_dot(c - a);
                let (l1, l2) = ((f - a).perp_dot(c - a) / area, (b - a).perp_dot(f - a) / area);
                let tri = rs.triangles[t].v.map(|v| rs.vertices[v as usize].uv);
                let affine = tri[0] * (1.0 - l1 - l2) + tri[1] * l1 + tri[2] * l2;
                worst_affine = worst_affine.max((affine - want).length());
            }
            n += 1;
        }
    }
    assert!(n > 3000, "{n} pixels on the quad");
    assert!(worst < 5e-3, "perspective-correct uv is off by up to {worst} pixel footprints");
    assert!(worst_affine > 0.05, "the view is not steep enough to tell ({worst_affine})");
}

#[test]
fn checker_matches_the_analytic_texture() {
    let scene = ground(8.0);
    let cam = &scene.camera;
    let rs = RasterScene::new(&scene);
    let Texture::Checker { scale, .. } = scene.textures[0] else { unreachable!() };
    // Point lookups: exactly the checker colour at the analytic uv (away from square edges).
    let opts = RasterOptions { filter_textures: false, emitters_as_lights: false, ..Default::default() };
    let img = render(&rs, cam, &opts).unwrap().image;
    let (mut compared, mut wrong) = (0, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let f = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let Some(p) = hit(cam, f, 0.05) else { continue };
            let uv = uv_at(p);
            let s = uv * scale;
            if (s - s.round()).abs().min_element() < 2e-3 {
                continue; // on a square edge
            }
            compared += 1;
            let got = img.pixels[(y * cam.width + x) as usize];
            wrong += ((got - scene.textures[0].eval(uv)).abs().max_element() > 1e-5) as usize;
        }
    }
    assert!(compared > 3000);
    assert_eq!(wrong, 0, "{wrong} of {compared} pixels show the wrong square");
    // Filtered: each pixel is the box-filtered checker over its footprint, which the analytic
    // uv derivatives (finite differences of the ray hits) give.
    let opts = RasterOptions { emitters_as_lights: false, ..Default::default() };
    let img = render(&rs, cam, &opts).unwrap().image;
    let (mut compared, mut off, mut grey) = (0, 0, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let f = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let d = 1e-2;
            let (Some(p), Some(px), Some(py)) =
                (hit(cam, f, 0.05), hit(cam, f + Vec2::X * d, 0.0), hit(cam, f + Vec2::Y * d, 0.0))
            else {
                continue;
            };
            let uv = uv_at(p);
            let footprint = ((uv_at(px) - uv).length().max((uv_at(py) - uv).length())) / d;
            let want = scene.textures[0].eval_filtered(uv, footprint);
            let got = img.pixels[(y * cam.width + x) as usize];
            compared += 1;
            off += ((got - want).abs().max_element() > 0.02) as usize;
            grey += ((got - Rgb::new(0.5, 0.0, 0.5)).abs().max_element() < 1e-3) as usize;
        }
    }
    assert!(off * 200 < compared, "{off} of {compared} filtered pixels are off");
    assert!(grey > 40, "far away the checker should filter to its mean ({grey} pixels)");
}

/// A 256 x 256 image on a square 64 pixels wide with uv 0..2: a footprint of 1/32 uv per
/// pixel, so trilinear lookups at level log2(256 / 32) = 3.
#[test]
fn image_textures_are_mip_mapped_by_the_pixel_footprint() {
    let img = HdrImage::from_fn(256, 256, |x, y| {
        let k = (x * 7 + y * 13 + x * y * 3) % 17;
        Rgb::new(k as f32 / 16.0, ((x + 2 * y) % 5) as f32 / 4.0, ((x * x + y) % 11) as f32 / 10.0)
    });
    let tex = Texture::image("pattern", img);
    let cam = pixel_ortho(96, 96);
    let mut s = empty_scene(cam.clone());
    s.settings.ambient = Rgb::ONE;
    s.textures.push(tex.clone());
    s.materials[0] =
        Material { diffuse: ColorSource { value: Rgb::ONE, texture: Some(0) }, ..Default::default() };
    let (x0, y0) = (16.0, 16.0);
    let positions = [(x0, y0 + 64.0), (x0 + 64.0, y0 + 64.0), (x0 + 64.0, y0), (x0, y0)]
        .map(|(x, y)| film_to_world(&cam, x, y, 0.0))
        .to_vec();
    let uvs = vec![Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(2.0, 2.0), Vec2::new(0.0, 2.0)];
    let mesh = Mesh { positions, uvs, indices: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() };
    s.add_object("square", Shape::Mesh(Arc::new(mesh)), 0, Affine3A::IDENTITY);
    let rs = RasterScene::new(&s);
    let out =
        render(&rs, &cam, &RasterOptions { emitters_as_lights: false, ..Default::default() }).unwrap().image;
    let Texture::Image { mips, .. } = &tex else { unreachable!() };
    for j in 0..64 {
        for i in 0..64 {
            let uv = Vec2::new((i as f32 + 0.5) / 32.0, 2.0 - (j as f32 + 0.5) / 32.0);
            let want = mips.lookup(uv, 1.0 / 32.0);
            let got = out.get(16 + i, 16 + j);
            assert!((got - want).abs().max_element() < 2e-4, "pixel {i},{j}: {got} vs {want}");
        }
    }
    // Level 3 is not level 0: the test tells footprints apart.
    let uv = Vec2::new(0.3, 0.7);
    assert!((mips.lookup(uv, 1.0 / 32.0) - tex.eval(uv)).abs().max_element() > 0.01);
}
