//! Shading: Gouraud and Phong on a tessellated sphere against the analytic sphere shaded
//! with the same model; flat shading constant per triangle; one-sided surfaces black from
//! behind; emission; the background and the environment map.

mod common;

use common::*;
use glam::{Affine3A, Vec2, Vec3, Vec3A};
use prism_core::shape::Sphere;
use prism_core::{HdrImage, Rgb};
use prism_raster::shade::lighting;
use prism_raster::{RasterLight, RasterOptions, RasterScene, Shading, Tessellation, render};
use prism_scene::{Light, Material, Shape};
use std::sync::Arc;

const BACKGROUND: Rgb = Rgb::new(-1.0, -1.0, -1.0);

/// A glossy sphere (weak diffuse, strong narrow highlight) under one point light, coarsely
/// tessellated so the shading modes differ.
fn glossy_sphere() -> (prism_scene::Scene, RasterScene) {
    let cam = pinhole(35.0, Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 120, 120);
    let mut s = empty_scene(cam);
    s.settings.background = BACKGROUND;
    s.materials[0] = Material {
        specular: Rgb::splat(1.0),
        shininess: 80.0,
        ..Material::diffuse("gloss", Rgb::splat(0.1))
    };
    s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, 0, Affine3A::IDENTITY);
    s.lights.push(Light::Point { position: Vec3::new(2.0, 2.5, 4.0), intensity: Rgb::splat(30.0) });
    let tess = Tessellation { sphere_slices: 14, sphere_stacks: 7, ..Default::default() };
    let rs = RasterScene::with_tessellation(&s, &tess);
    (s, rs)
}

#[test]
fn phong_is_sharper_and_closer_to_the_true_sphere_than_gouraud() {
    let (s, rs) = glossy_sphere();
    let cam = &s.camera;
    let phong = render(&rs, cam, &RasterOptions::with_shading(Shading::Phong)).unwrap().image;
    let gouraud = render(&rs, cam, &RasterOptions::with_shading(Shading::Gouraud)).unwrap().image;
    // Same silhouette: shading does not move geometry.
    let inside = |img: &HdrImage| img.pixels.iter().map(|p| p.x >= 0.0).collect::<Vec<_>>();
    assert_eq!(inside(&phong), inside(&gouraud));
    // The analytic sphere, shaded by the same model at the exact point and normal.
    let ball = Sphere::new(Vec3A::ZERO, 1.0);
    let lights = [RasterLight::Scene(s.lights[0].clone())];
    let m = &s.materials[0];
    let (mut err_p, mut err_g, mut n) = (0.0f64, 0.0f64, 0);
    let mut peak = (0f32, 0f32);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let i = (y * cam.width + x) as usize;
            let ray = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.0);
            let (Some(h), true) = (ball.intersect(&ray), phong.pixels[i].x >= 0.0) else { continue };
            let lit = lighting(&lights, Rgb::ZERO, m, h.point, h.normal, -ray.dir);
            let want = m.diffuse.value * lit.diffuse + lit.specular;
            err_p += (phong.pixels[i] - want).abs().element_sum() as f64;
            err_g += (gouraud.pixels[i] - want).abs().element_sum() as f64;
            n += 1;
            peak.0 = peak.0.max(want.x);
            peak.1 = peak.1.max(phong.pixels[i].x);
        }
    }
    assert!(n > 2000);
    let (err_p, err_g) = (err_p / n as f64, err_g / n as f64);
    assert!(err_p < 0.3 * err_g, "mean error: Phong {err_p}, Gouraud {err_g}");
    // Phong finds the highlight's peak (Gouraud only where a vertex happens to be).
    assert!((peak.1 - peak.0).abs() < 0.1 * peak.0, "peaks: true {}, Phong {}", peak.0, peak.1);
    // Sharper: the highlight (above half the true peak) covers about the true area with Phong,
    // and Gouraud smears what it has over whole triangles.
    let area = |img: &HdrImage| img.pixels.iter().filter(|p| p.x > 0.5 * peak.0).count();
    let truth = (0..cam.height * cam.width)
        .filter(|&i| {
            let ray = cam.generate_ray(
                Vec2::new((i % cam.width) as f32 + 0.5, (i / cam.width) as f32 + 0.5),
                Vec2::splat(0.5),
                0.0,
            );
            ball.intersect(&ray).is_some_and(|h| {
                let lit = lighting(&lights, Rgb::ZERO, m, h.point, h.normal, -ray.dir);
                (m.diffuse.value * lit.diffuse + lit.specular).x > 0.5 * peak.0
            })
        })
        .count();
    let (ap, ag) = (area(&phong), area(&gouraud));
    assert!(
        (ap as f32 - truth as f32).abs() < 0.25 * truth as f32,
        "highlight area: true {truth}, Phong {ap}"
    );
    eprintln!(
        "highlight area: true {truth}, Phong {ap}, Gouraud {ag}; mean error Phong {err_p}, Gouraud {err_g}"
    );
    assert!(ag > 2 * ap, "Gouraud's highlight ({ag} pixels) should be smeared wider than Phong's ({ap})");
}

#[test]
fn flat_shading_is_constant_per_triangle() {
    let (s, rs) = glossy_sphere();
    let flat = render(&rs, &s.camera, &RasterOptions::with_shading(Shading::Flat)).unwrap().image;
    let ids = raster_ids(&rs, &s.camera, &RasterOptions::default());
    let mut colour: std::collections::HashMap<u32, Rgb> = Default::default();
    for (&id, &p) in ids.iter().zip(&flat.pixels) {
        if id > 0 {
            let c = colour.entry(id).or_insert(p);
            assert!((*c - p).abs().max_element() < 1e-4, "triangle {id} is not flat");
        }
    }
    assert!(colour.len() > 40);
}

/// One-sided surfaces are black from behind (as the ray tracer draws them); two-sided ones
/// are lit on the side facing the light, with the normal turned toward the viewer. Emission
/// adds to the front side.
#[test]
fn sidedness_and_emission() {
    let cam = pixel_ortho(16, 16);
    let quad = |z: f32, flip: bool| {
        let mut q = [(-6.0, -6.0), (6.0, -6.0), (6.0, 6.0), (-6.0, 6.0)].map(|(x, y)| Vec3::new(x, y, z));
        if flip {
            q.reverse();
        }
        q
    };
    let centre = |s: &prism_scene::Scene| {
        let rs = RasterScene::new(s);
        render(&rs, &s.camera, &RasterOptions::default()).unwrap().image.get(8, 8)
    };
    for (two_sided, facing_camera, want) in [
        (false, true, Some(true)),
        (false, false, None), // its back: black
        (true, false, Some(true)),
    ] {
        let mut s = empty_scene(cam.clone());
        s.materials[0] = Material {
            two_sided,
            emission: Rgb::new(0.0, 0.0, 0.25),
            ..Material::diffuse("m", Rgb::splat(0.5))
        };
        // The light is on the camera's side.
        s.lights.push(Light::Directional {
            direction: Vec3::NEG_Z,
            irradiance: Rgb::splat(std::f32::consts::PI),
        });
        add_quad(&mut s, "q", quad(0.0, !facing_camera), 0);
        let c = centre(&s);
        match want {
            None => assert_eq!(c, Rgb::ZERO, "back of a one-sided surface"),
            Some(_) => {
                // E / pi * cos = 1 on the side facing the light, times kd 0.5; plus emission on
                // the front (a two-sided back face emits too, as the ray tracer's raycast).
                let expect = Rgb::new(0.5, 0.5, 0.75);
                assert!(
                    (c - expect).abs().max_element() < 1e-5,
                    "two-sided {two_sided}, front {facing_camera}: {c}"
                );
            }
        }
    }
}

#[test]
fn background_and_environment() {
    let cam = pinhole(60.0, Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 8, 8);
    let mut s = empty_scene(cam.clone());
    s.settings.background = Rgb::new(0.1, 0.2, 0.3);
    let rs = RasterScene::new(&s);
    let img = render(&rs, &cam, &RasterOptions::default()).unwrap().image;
    assert!(img.pixels.iter().all(|&p| p == Rgb::new(0.1, 0.2, 0.3)));
    // An environment whose columns differ: looking down -z is u = 0.5, the middle column.
    let env = HdrImage::from_fn(64, 32, |x, y| Rgb::new(x as f32, y as f32, 1.0));
    s.settings.environment = Some((Arc::new(env), 2.0));
    let rs = RasterScene::new(&s);
    let img = render(&rs, &cam, &RasterOptions::default()).unwrap().image;
    let c = img.get(4, 4);
    assert!((c.x - 64.0).abs() <= 2.0 && (c.y - 32.0).abs() <= 2.0 && c.z == 2.0, "{c}");
    assert!(img.get(0, 4).x < c.x && img.get(7, 4).x > c.x, "u grows to the right");
}

/// Spot and point lights light what the ray tracer's `Light::incident` says, through the
/// same model: a plane under a spot light is lit inside the cone only.
#[test]
fn spot_light_cone() {
    let cam = pinhole(90.0, Vec3::new(0.0, 5.0, 0.001), Vec3::ZERO, 64, 64);
    let mut s = empty_scene(cam.clone());
    s.add_object("ground", Shape::Plane { normal: Vec3::Y, d: 0.0 }, 0, Affine3A::IDENTITY);
    s.lights.push(Light::Spot {
        position: Vec3::new(0.0, 2.0, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Rgb::splat(10.0),
        inner: 0.3,
        outer: 0.4,
    });
    let rs = RasterScene::new(&s);
    let img = render(&rs, &cam, &RasterOptions::default()).unwrap().image;
    // Ground radius of the cone at y = 0: 2 tan(0.3) inside, 2 tan(0.4) outside; the camera
    // sees 5 units each way from the centre over 32 pixels.
    let px = |r: f32| (32.0 + r / 5.0 * 32.0) as usize;
    assert!(img.get(32, 32).x > 0.3);
    assert!(img.get(px(2.0 * 0.28f32.tan()), 32).x > 0.1);
    assert_eq!(img.get(px(2.0 * 0.45f32.tan()), 32), Rgb::ZERO);
}
