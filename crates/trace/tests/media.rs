//! Participating media in the path tracer: free flights, media inside closed surfaces,
//! interfaces, against known answers and against each other.

use glam::{Affine3A, Vec3};
use prism_core::{Filter, HdrImage, Rgb};
use prism_scene::{ColorSource, Material, Medium, Shape};
use prism_trace::RendererOptions;

mod common;
use common::{empty, path_opts, render};

fn opts(spp: u32, seed: u64, max_depth: u32) -> RendererOptions {
    path_opts(spp, seed, Filter::Box, max_depth)
}

/// A clear boundary: glass of index `ior` (1: an interface light crosses unchanged).
fn clear(ior: f32) -> Material {
    Material { diffuse: ColorSource::constant(Rgb::ZERO), transparency: 1.0, ior, ..Default::default() }
}

fn medium_inside(material: u32, sigma_a: Rgb, sigma_s: Rgb, g: f32) -> Medium {
    Medium { min: Vec3::ZERO, max: Vec3::ZERO, inside: Some(material), sigma_a, sigma_s, g, density: None }
}

/// A ball of medium that absorbs nothing, in a uniform white environment, is invisible:
/// scattering only moves light around. Coefficients 8x apart across the channels exercise
/// the path-space MIS over colour channels; a glass boundary the tracking through
/// refraction and total internal reflection.
#[test]
fn scattering_ball_in_a_white_furnace_is_invisible() {
    // Block tolerances: over seeds 3-8 the worst block was off by 0.008-0.021 through the
    // interface and by 0.023-0.061 through glass (its noise has a long tail).
    for (name, ior, g, tol) in [("interface", 1.0, 0.6, 0.04), ("glass", 1.5, -0.3, 0.09)] {
        let mut s = empty(0.5, 12);
        let m = s.add_material(clear(ior));
        s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, m, Affine3A::IDENTITY);
        s.media.push(medium_inside(m, Rgb::ZERO, Rgb::new(0.5, 2.0, 4.0), g));
        let img = render(&s, &opts(1024, 3, 1000));
        let mean = img.mean();
        assert!((mean - Rgb::ONE).abs().max_element() < 0.015, "{name}: mean {mean}");
        // Blocks of 4x4 pixels too: no part of the ball shows.
        for b in 0..9 {
            let (bx, by) = (b % 3 * 4, b / 3 * 4);
            let block = (0..16).map(|k| img.pixels[(by + k / 4) * 12 + bx + k % 4]).sum::<Rgb>() / 16.0;
            assert!((block - Rgb::ONE).abs().max_element() < tol, "{name}: block {b}: {block}");
        }
    }
}

/// Through an absorbing ball behind an interface, a narrow view down the diameter sees
/// the background times exp(-sigma_a * 2).
#[test]
fn absorbing_ball_follows_beer_lambert() {
    let mut s = empty(0.01, 8);
    let m = s.add_material(clear(1.0));
    s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, m, Affine3A::IDENTITY);
    let sigma_a = Rgb::new(0.2, 0.6, 1.5);
    s.media.push(medium_inside(m, sigma_a, Rgb::ZERO, 0.0));
    let mean = render(&s, &opts(128, 4, 8)).mean();
    let want = (-sigma_a * 2.0).exp();
    assert!(((mean - want) / want).abs().max_element() < 0.03, "{mean} vs {want}");
}

/// Two absorbing balls, one inside the other, each the interior of its own interface.
fn nested_balls(s: &mut prism_scene::Scene, sigma_outer: Rgb, sigma_inner: Rgb) {
    for (name, radius, sigma) in [("outer", 1.0, sigma_outer), ("inner", 0.5, sigma_inner)] {
        let m = s.add_material(clear(1.0));
        s.add_object(name, Shape::Sphere { center: Vec3::ZERO, radius }, m, Affine3A::IDENTITY);
        s.media.push(medium_inside(m, sigma, Rgb::ZERO, 0.0));
    }
}

/// Nested media: leaving the inner ball puts a path back in the outer ball's medium, not
/// in vacuum. Down the diameter, the background comes through exp(-sigma_outer * 1 -
/// sigma_inner * 1) (1 of the 2 units in each); with one current medium it came through
/// exp(-sigma_outer * 0.5 - sigma_inner * 1), 1.2-2.7x as bright.
#[test]
fn nested_media_attenuate_in_turn() {
    let (outer, inner) = (Rgb::new(0.4, 0.8, 2.0), Rgb::new(0.3, 0.1, 0.6));
    let want = (-outer - inner).exp();
    let mut s = empty(0.01, 8);
    nested_balls(&mut s, outer, inner);
    let mean = render(&s, &opts(128, 4, 8)).mean();
    assert!(((mean - want) / want).abs().max_element() < 0.03, "camera rays: {mean} vs {want}");

    // Shadow feelers too: a floor lit by a point light beyond the balls, seen from the side
    // (the camera's rays miss the balls), against the same floor without media.
    let lit_floor = |media: bool| {
        let mut s = empty(0.01, 8);
        s.settings.background = Rgb::ZERO;
        s.camera = prism_core::Camera::look_at(
            prism_core::CameraKind::Pinhole { fov: 0.01 },
            Vec3::new(0.0, 0.0, 4.0),
            Vec3::new(0.0, -3.0, 0.0),
            Vec3::Y,
            8,
            8,
        )
        .unwrap();
        let floor = s.add_material(Material::diffuse("floor", Rgb::splat(0.8)));
        s.add_object("floor", Shape::Plane { normal: Vec3::Y, d: 3.0 }, floor, Affine3A::IDENTITY);
        s.lights.push(prism_scene::Light::Point {
            position: Vec3::new(0.0, 3.0, 0.0),
            intensity: Rgb::splat(50.0),
        });
        nested_balls(&mut s, if media { outer } else { Rgb::ZERO }, if media { inner } else { Rgb::ZERO });
        render(&s, &opts(16, 5, 2)).mean()
    };
    let (with, without) = (lit_floor(true), lit_floor(false));
    assert!(without.min_element() > 0.0, "the floor is dark: {without}");
    let ratio = with / without;
    assert!(((ratio - want) / want).abs().max_element() < 0.02, "shadow feelers: {ratio} vs {want}");
}

/// The same cube of fog given two ways, as a box of medium and as the inside of a closed
/// box surface of an interface material, lit by a point light and the white background,
/// renders the same image (two code paths: slab intervals against tracking by crossings).
#[test]
fn box_medium_and_the_same_cube_as_an_interior_agree() {
    let (sigma_a, sigma_s, g) = (Rgb::new(0.1, 0.2, 0.05), Rgb::new(0.8, 0.5, 1.2), 0.4);
    let light = prism_scene::Light::Point { position: Vec3::new(2.0, 2.5, 1.0), intensity: Rgb::splat(6.0) };
    let mut a = empty(0.7, 16);
    a.lights.push(light.clone());
    a.media.push(Medium {
        min: Vec3::splat(-1.0),
        max: Vec3::splat(1.0),
        inside: None,
        sigma_a,
        sigma_s,
        g,
        density: None,
    });
    let mut b = empty(0.7, 16);
    b.lights.push(light);
    let m = b.add_material(clear(1.0));
    b.add_object("cube", Shape::Box { min: Vec3::splat(-1.0), max: Vec3::splat(1.0) }, m, Affine3A::IDENTITY);
    b.media.push(medium_inside(m, sigma_a, sigma_s, g));
    let (ia, ib) = (render(&a, &opts(128, 5, 64)), render(&b, &opts(128, 6, 64)));
    let (ma, mb) = (ia.mean(), ib.mean());
    assert!(((ma - mb) / ma).abs().max_element() < 0.02, "box {ma} vs interior {mb}");
    // Blocks of 4x4 pixels agree too (the fog's shape, not only its total).
    for by in 0..4 {
        for bx in 0..4 {
            let block = |img: &HdrImage| {
                let mut s = Rgb::ZERO;
                for y in by * 4..by * 4 + 4 {
                    for x in bx * 4..bx * 4 + 4 {
                        s += img.pixels[y * 16 + x];
                    }
                }
                s / 16.0
            };
            let (pa, pb) = (block(&ia), block(&ib));
            assert!(((pa - pb) / pa).abs().max_element() < 0.08, "block {bx},{by}: {pa} vs {pb}");
        }
    }
}

/// Media do not change with the thread count either.
#[test]
fn media_renders_are_deterministic_across_threads() {
    let mut s = empty(0.6, 16);
    let m = s.add_material(clear(1.0));
    s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, m, Affine3A::IDENTITY);
    s.media.push(medium_inside(m, Rgb::splat(0.1), Rgb::new(1.0, 2.0, 0.5), 0.2));
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&s, &opts(8, 9, 32)))
    };
    assert_eq!(run(1).pixels, run(2).pixels);
}

/// A pbrt-v4 file's media reach the path tracer: a box of absorbing "ink" bounded by
/// `interface` faces (`MediumInterface "ink" ""`), holding an interface ball whose inside is
/// vacuum (`MediumInterface "" "ink"`). Straight down the middle a ray crosses 1 + 1 of ink
/// and 2 of vacuum, so the sky shows through at exp(-2 sigma_a): without the ball's vacuum it
/// would be exp(-4 sigma_a), and without the box's medium 1.
#[test]
fn pbrt_media_interfaces_carve_vacuum_out_of_a_medium() {
    // A cube of half-size 2, each face wound counter-clockwise seen from outside.
    let (mut p, mut idx) = (vec![], vec![]);
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let n = Vec3::from_array(std::array::from_fn(|i| if i == axis { sign } else { 0.0 }));
            let (u, v) = (
                Vec3::from_array(std::array::from_fn(|i| (i == (axis + 1) % 3) as u8 as f32)),
                Vec3::from_array(std::array::from_fn(|i| (i == (axis + 2) % 3) as u8 as f32)),
            );
            let (u, v) = if sign > 0.0 { (u, v) } else { (v, u) };
            let base = p.len() / 3;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                p.extend_from_slice(&(2.0 * (n + u * a + v * b)).to_array());
            }
            idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    let nums = |v: &[f32]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ");
    let ints = |v: &[usize]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ");
    let text = format!(
        "LookAt 0 0 6  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [1]\nFilm \"rgb\" \"integer xresolution\" [8] \"integer yresolution\" [8]\nWorldBegin\nLightSource \"infinite\" \"rgb L\" [1 1 1]\nMakeNamedMedium \"ink\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.1 0.2 0.4] \"rgb sigma_s\" [0 0 0] \"float scale\" [2]\nMaterial \"interface\"\nAttributeBegin\nMediumInterface \"ink\" \"\"\nShape \"trianglemesh\" \"point3 P\" [{}] \"integer indices\" [{}]\nAttributeEnd\nAttributeBegin\nMediumInterface \"\" \"ink\"\nShape \"sphere\" \"float radius\" [1]\nAttributeEnd\n",
        nums(&p),
        ints(&idx)
    );
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch/media");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("ink.pbrt");
    std::fs::write(&file, text).unwrap();
    let s = prism_scene::pbrt::load_pbrt(&file).unwrap();
    assert_eq!(s.media.len(), 2, "the box's ink and the ball's vacuum");
    // (Free flights end in absorption at random: 32k samples leave about 0.6% noise.)
    let mean = render(&s, &opts(512, 2, 16)).mean();
    let want = (-Rgb::new(0.2, 0.4, 0.8) * 2.0).exp();
    assert!(((mean - want) / want).abs().max_element() < 0.03, "{mean} vs {want}");
}
