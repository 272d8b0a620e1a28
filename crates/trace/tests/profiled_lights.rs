//! pbrt-v4's `projection` and `goniometric` lights, read from pbrt files and rendered:
//! * against the light's definition, pixel by pixel: a light at the camera's own position
//!   facing a diffuse wall gives each pixel rho / pi I(w) cos^3 / d^2 for the pixel's
//!   direction w, so the picture must come back upright, unmirrored, at the right scale;
//! * the wavefront core against the scalar one;
//! * BDPT and photon mapping, which start paths at the light (drawing directions by the
//!   picture's power), against the path tracer, which only connects to it.

use glam::{Vec2, Vec3};
use prism_core::image_io::{WriteOptions, write_image};
use prism_core::{Filter, HdrImage, Rgb};
use prism_scene::pbrt::envmap::equal_area_sphere_to_square;
use std::path::Path;

mod common;
use common::{path_opts, render};

const W: usize = 24;
const H: usize = 18;
/// The camera's (and the projection's) field of view across the shorter side, degrees.
const FOV: f32 = 40.0;
/// The wall's distance along the view axis, and its reflectance.
const D: f32 = 3.0;
const RHO: f32 = 0.5;

/// A pbrt scene: the camera at the origin looking down +z, `light` (a `LightSource` line)
/// placed in the camera's frame, and a large diffuse wall at z = D.
fn scene_file(dir: &Path, light: &str, extra: &str, integrator: &str) -> std::path::PathBuf {
    let text = format!(
        "LookAt 0 0 0  0 0 1  0 1 0\n\
         Camera \"perspective\" \"float fov\" [{FOV}]\n\
         Film \"rgb\" \"integer xresolution\" [{W}] \"integer yresolution\" [{H}]\n\
         Integrator \"{integrator}\" \"integer maxdepth\" [5]\n\
         WorldBegin\n\
         AttributeBegin\n  CoordSysTransform \"camera\"\n  {light}\nAttributeEnd\n\
         Material \"diffuse\" \"rgb reflectance\" [{RHO} {RHO} {RHO}]\n\
         Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n\
           \"point3 P\" [-20 -20 {D}  20 -20 {D}  20 20 {D}  -20 20 {D}]\n\
         {extra}\n"
    );
    let path = dir.join("scene.pbrt");
    std::fs::write(&path, text).unwrap();
    path
}

/// The camera-space direction through raster point (x, y) (pixels, y down).
fn ray_dir(x: f32, y: f32) -> Vec3 {
    let t = (FOV.to_radians() * 0.5).tan();
    let aspect = W as f32 / H as f32;
    Vec3::new((2.0 * x / W as f32 - 1.0) * t * aspect, (1.0 - 2.0 * y / H as f32) * t, 1.0)
}

fn load(path: &Path, spp: u32) -> (prism_scene::Scene, prism_trace::RendererOptions) {
    let scene = prism_scene::pbrt::load_pbrt(path).unwrap();
    let opts = path_opts(spp, 3, Filter::Box, scene.settings.max_depth);
    (scene, opts)
}

#[test]
fn projection_light_throws_its_picture_upright_at_its_intensity() {
    let dir = prism_core::test_data::scratch_dir("profiled-projection");
    // The picture has the camera's resolution and field of view, so each pixel sees
    // exactly one texel (pbrt reads the nearest texel).
    let pic = HdrImage::from_fn(W, H, |x, y| {
        if (x * 7 + y * 3) % 5 == 0 {
            Rgb::ZERO
        } else {
            Rgb::new(x as f32 / W as f32, 0.3, y as f32 / H as f32 + 0.1)
        }
    });
    write_image(&dir.join("slide.pfm"), &pic, &WriteOptions::default()).unwrap();
    let light = format!(
        "LightSource \"projection\" \"string filename\" \"slide.pfm\" \"float fov\" [{FOV}] \"float scale\" [2]"
    );
    let (scene, opts) = load(&scene_file(&dir, &light, "", "path"), 16);
    let img = render(&scene, &opts);
    let mut worst = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            let w = ray_dir(x as f32 + 0.5, y as f32 + 0.5).normalize();
            let cos3 = w.z * w.z * w.z;
            let want = pic.get(x, y) * (2.0 * RHO / std::f32::consts::PI * cos3 / (D * D));
            let got = img.get(x, y);
            // cos^3 varies across a pixel by about 1%; its mean is the centre's to 0.1%.
            let err = ((got - want).abs() / (want + Rgb::splat(1e-3))).max_element();
            worst = worst.max(err);
        }
    }
    assert!(worst < 0.01, "worst pixel off by {worst}");
    // Power: `power` watts whatever the picture, here against pbrt's k_e for this one.
    let watts = format!(
        "LightSource \"projection\" \"string filename\" \"slide.pfm\" \"float fov\" [{FOV}] \"float power\" [10]"
    );
    let (scene, _) = load(&scene_file(&dir, &watts, "", "path"), 1);
    let prism_scene::Light::Profiled { intensity, profile, .. } = &scene.lights[0] else {
        panic!("a profiled light")
    };
    let phi = profile.power() * prism_core::color::luminance(*intensity);
    assert!((phi - 10.0).abs() < 1e-3, "power {phi}");
}

#[test]
fn goniometric_light_follows_its_equal_area_map() {
    let dir = prism_core::test_data::scratch_dir("profiled-goniometric");
    // Large texels (4 x 4 over the sphere), so that most pixels see one.
    let map = HdrImage::from_fn(4, 4, |x, y| Rgb::splat(1.0 + (x + 4 * y) as f32));
    write_image(&dir.join("gonio.pfm"), &map, &WriteOptions::default()).unwrap();
    let light = "LightSource \"goniometric\" \"string filename\" \"gonio.pfm\" \"rgb I\" [3 2 1]";
    let (scene, opts) = load(&scene_file(&dir, light, "", "path"), 16);
    let img = render(&scene, &opts);
    // pbrt's definition restated: the light frame is the camera's with y and z swapped,
    // and the intensity is I times the nearest texel of the equal-area square.
    let texel = |w: Vec3| {
        let uv: Vec2 = equal_area_sphere_to_square(Vec3::new(w.x, w.z, w.y).normalize());
        ((uv.x * 4.0) as usize).min(3) + 4 * ((uv.y * 4.0) as usize).min(3)
    };
    let (mut checked, mut worst) = (0, 0.0f32);
    for y in 0..H {
        for x in 0..W {
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .map(|(i, j)| texel(ray_dir(x as f32 + i, y as f32 + j)));
            if corners.iter().any(|&t| t != corners[0]) {
                continue;
            }
            let w = ray_dir(x as f32 + 0.5, y as f32 + 0.5).normalize();
            let v = 1.0 + corners[0] as f32;
            let want = Rgb::new(3.0, 2.0, 1.0) * (v * RHO / std::f32::consts::PI * w.z * w.z * w.z / (D * D));
            worst = worst.max(((img.get(x, y) - want).abs() / want).max_element());
            checked += 1;
        }
    }
    assert!(checked > W * H / 2, "only {checked} pixels inside one texel");
    assert!(worst < 0.01, "worst pixel off by {worst}");
}

#[test]
fn light_paths_from_profiled_lights_agree_with_the_path_tracer() {
    let dir = prism_core::test_data::scratch_dir("profiled-bdpt");
    let slide = HdrImage::from_fn(8, 6, |x, y| {
        if (x + y) % 3 == 0 { Rgb::ZERO } else { Rgb::new(1.0, 0.5 + 0.1 * y as f32, 0.2) }
    });
    write_image(&dir.join("slide.pfm"), &slide, &WriteOptions::default()).unwrap();
    let map = HdrImage::from_fn(8, 8, |x, y| Rgb::splat(if y < 4 { 0.2 } else { 1.0 + x as f32 }));
    write_image(&dir.join("gonio.pfm"), &map, &WriteOptions::default()).unwrap();
    // Both lights at once, off the camera, in a box of walls so that light bounces.
    let light =
        "LightSource \"projection\" \"string filename\" \"slide.pfm\" \"float fov\" [50] \"float scale\" [3]";
    let extra = "AttributeBegin\n Translate 0.5 0.6 1.5\n Rotate 30 1 0 0\n \
                 LightSource \"goniometric\" \"string filename\" \"gonio.pfm\" \"float scale\" [0.5]\nAttributeEnd\n\
                 Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point3 P\" [-2 -1 -1  -2 -1 4  2 -1 4  2 -1 -1]\n\
                 Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point3 P\" [-2 -1 -1  -2 2 -1  -2 2 4  -2 -1 4]\n";
    let mean = |method: prism_trace::Method, spp: u32| {
        let (scene, mut opts) = load(&scene_file(&dir, light, extra, "path"), spp);
        opts.method = method;
        opts.sppm.photons = 20_000;
        render(&scene, &opts)
    };
    let path = mean(prism_trace::Method::Path, 256);
    // The wavefront core lights its lanes through the same light code.
    let (scene, opts) = load(&scene_file(&dir, light, extra, "path"), 256);
    let fallback =
        prism_trace::Renderer::new(&scene, prism_trace::AccelKind::Bvh).wavefront_fallback(&opts.render);
    assert_eq!(fallback, None, "the wavefront core takes profiled lights");
    let wave = render(&scene, &prism_trace::RendererOptions { wavefront: true, ..opts });
    let worst =
        wave.pixels.iter().zip(&path.pixels).map(|(a, b)| (*a - *b).abs().max_element()).fold(0.0, f32::max);
    assert!(worst < 1e-4, "wavefront against scalar: {worst}");
    let bdpt = mean(prism_trace::Method::Bdpt, 64);
    let sppm = mean(prism_trace::Method::Sppm, 64);
    let (p, b, s) = (path.mean(), bdpt.mean(), sppm.mean());
    eprintln!("means: path {p}, bdpt {b}, sppm {s}");
    let rel = |a: Rgb| ((a - p).abs() / p).max_element();
    assert!(rel(b) < 0.02, "bdpt {b} against path {p}");
    // Photon mapping is biased by its radius, toward the mean of the picture's edges.
    assert!(rel(s) < 0.05, "sppm {s} against path {p}");
}
