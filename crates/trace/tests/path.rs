//! The path tracer: the rendering equation's known answers, and Mitsuba 3's Cornell box.

use glam::{Affine3A, Vec3};
use prism_core::sampling::SamplerKind;
use prism_core::{Filter, HdrImage, Rgb};
use prism_scene::{Material, Scene, Shape};
use prism_trace::Method;

mod common;
use common::{blocks, empty, path_opts, relmse, render};

/// Mitsuba's converged Cornell box (`../shared/peers/refs/cornell_mitsuba_4096spp.exr`), or
/// `None` with the reason printed when it is missing.
fn mitsuba_reference() -> Option<HdrImage> {
    let path =
        prism_core::test_data::workspace_root().join("../shared/peers/refs/cornell_mitsuba_4096spp.exr");
    if !path.exists() {
        eprintln!("skipped: {} is missing", path.display());
        return None;
    }
    Some(prism_core::image_io::read_image(&path).unwrap())
}

/// Against `../shared/peers/refs/cornell_mitsuba_4096spp.exr`. Convergence study (release
/// build, seed 1, `prism render cornell --method path --spp N`, relMSE from image_diff.py):
/// 16 spp 0.0052, 64 spp 0.0013, 256 spp 0.00035; Mitsuba's own: 0.0053, 0.0013, 0.00035.
/// The threshold is Mitsuba's 16-spp error plus 30 %: a bias of a few percent fails it.
#[test]
fn cornell_matches_mitsuba_3() {
    let Some(reference) = mitsuba_reference() else { return };
    let scene = prism_scene::builtin::cornell();
    let img = render(&scene, &path_opts(16, 1, Filter::default(), 8));
    let e = relmse(&img, &reference);
    eprintln!("relMSE against Mitsuba at 16 spp: {e:.5}");
    assert!(e < 0.0053 * 1.3, "relMSE {e}");
    let (m, r) = (img.mean(), reference.mean());
    assert!(((m - r) / r).abs().max_element() < 0.01, "mean {m} vs Mitsuba {r}");
}

/// The samplers at equal count on the same scene (the notes' question of what stratifying
/// buys): at 16 spp against Mitsuba's converged image, stratified, Halton and Sobol samples
/// give a lower error than independent ones (measured: independent 0.0052, stratified
/// 0.0040, Halton 0.0042, Sobol 0.0036), with the same mean. (Halton with a
/// Cranley-Patterson rotation instead of Owen scrambling gave 0.0063: its first 16 points
/// in base 131 covered an eighth of the interval.)
#[test]
fn structured_samplers_lower_the_error_at_equal_count() {
    let Some(reference) = mitsuba_reference() else { return };
    let scene = prism_scene::builtin::cornell();
    let error = |kind: SamplerKind| {
        let mut o = path_opts(16, 1, Filter::default(), 8);
        o.render.sampler = kind;
        let img = render(&scene, &o);
        let (m, r) = (img.mean(), reference.mean());
        assert!(((m - r) / r).abs().max_element() < 0.01, "{kind:?}: mean {m} vs Mitsuba {r}");
        relmse(&img, &reference)
    };
    let ind = error(SamplerKind::Independent);
    let strat = error(SamplerKind::Stratified);
    let sobol = error(SamplerKind::Sobol);
    let halton = error(SamplerKind::Halton);
    eprintln!(
        "relMSE at 16 spp: independent {ind:.5}, stratified {strat:.5}, halton {halton:.5}, sobol {sobol:.5}"
    );
    assert!(
        strat < 0.85 * ind && sobol < 0.85 * ind && halton < 0.9 * ind,
        "independent {ind}, stratified {strat}, halton {halton}, sobol {sobol}"
    );
}

fn furnace(material: Material) -> Scene {
    let mut s = empty(0.5, 12);
    let m = s.add_material(material);
    s.add_object("ball", Shape::Sphere { center: Vec3::ZERO, radius: 1.0 }, m, Affine3A::IDENTITY);
    s
}

/// An object that loses no energy, inside a uniform white environment, is invisible: every
/// pixel is the environment's radiance.
#[test]
fn white_furnace() {
    let white = |m: Material| Material { diffuse: prism_scene::ColorSource::constant(Rgb::ZERO), ..m };
    let cases = [
        ("diffuse", Material::diffuse("d", Rgb::ONE)),
        ("mirror", white(Material { mirror: Rgb::ONE, ..Default::default() })),
        ("glass", white(Material { transparency: 1.0, ior: 1.5, ..Default::default() })),
        ("figure 3 mix", Material { mirror: Rgb::splat(0.3), ..Material::diffuse("m", Rgb::splat(0.7)) }),
        ("clamped mix", Material { mirror: Rgb::splat(0.8), ..Material::diffuse("m", Rgb::splat(0.8)) }),
    ];
    for (name, m) in cases {
        let img = render(&furnace(m), &path_opts(256, 2, Filter::Box, 200));
        let mean = img.mean();
        assert!((mean - Rgb::ONE).abs().max_element() < 0.01, "{name}: mean {mean}");
        for p in &img.pixels {
            assert!((*p - Rgb::ONE).abs().max_element() < 0.12, "{name}: pixel {p}");
        }
    }
}

#[test]
fn same_path_traced_image_with_1_2_and_4_threads() {
    let mut scene = prism_scene::builtin::cornell();
    scene.camera.width = 32;
    scene.camera.height = 32;
    let opts = path_opts(4, 5, Filter::default(), 8);
    let imgs: Vec<HdrImage> = [1, 2, 4]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| render(&scene, &opts))
        })
        .collect();
    assert_eq!(imgs[0], imgs[1]);
    assert_eq!(imgs[0], imgs[2]);
}

/// Depth 1 shows only the light; depth 2 adds direct light, which equals the raycast
/// renderer's area-light estimate in expectation.
#[test]
fn depth_limits_count_segments() {
    let mut scene = prism_scene::builtin::cornell();
    scene.camera.width = 32;
    scene.camera.height = 32;
    let one = render(&scene, &path_opts(4, 1, Filter::Box, 1));
    let lit = one.pixels.iter().filter(|p| p.max_element() > 0.0).count();
    assert!(lit > 0 && lit < 32 * 4, "only the light is visible at depth 1: {lit} pixels");
    let two = render(&scene, &path_opts(64, 1, Filter::Box, 2)).mean();
    let mut o = path_opts(64, 1, Filter::Box, 2);
    o.method = Method::Raycast;
    let raycast = render(&scene, &o).mean();
    assert!(
        ((two - raycast) / raycast).abs().max_element() < 0.03,
        "path depth 2 {two} vs raycast {raycast}"
    );
    let full = render(&scene, &path_opts(16, 1, Filter::Box, 8)).mean();
    assert!(full.x > 1.3 * two.x, "indirect light adds: {full} vs {two}");
}

/// The furnace again, lit by a (constant) environment map: importance-sampled environment
/// light plus BSDF sampling, weighted by MIS, must still give exactly the environment.
#[test]
fn white_furnace_under_an_environment_map() {
    let mut s = furnace(Material::diffuse("d", Rgb::ONE));
    let env = HdrImage::from_fn(16, 8, |_, _| Rgb::splat(0.5));
    s.settings.environment = Some((std::sync::Arc::new(env), 2.0));
    s.settings.background = Rgb::ZERO;
    let img = render(&s, &path_opts(256, 3, Filter::Box, 200));
    let mean = img.mean();
    assert!((mean - Rgb::ONE).abs().max_element() < 0.01, "mean {mean}");
    // A glossy conductor in a furnace loses a little energy but never gains any.
    let mut s = furnace(Material { metallic: 1.0, roughness: 0.4, ..Material::diffuse("m", Rgb::ONE) });
    s.settings.environment = Some((std::sync::Arc::new(HdrImage::from_fn(16, 8, |_, _| Rgb::ONE)), 1.0));
    let m = render(&s, &path_opts(64, 3, Filter::Box, 50)).mean();
    assert!(m.max_element() < 1.01 && m.min_element() > 0.85, "conductor furnace {m}");
}

/// A rough dielectric ball (frosted glass) in the white furnace: no gain, and only the loss
/// of single-scattering microfacets, which grows with roughness (every internal bounce loses
/// some, most from the denser side: measured 0.95 at roughness 0.3, 0.73 at 0.6; the energy
/// that scattering between microfacets would give back, Heitz et al. 2016); nearly smooth,
/// it is the smooth glass's exact 1.
#[test]
fn white_furnace_rough_dielectric() {
    let white = |m: Material| Material { diffuse: prism_scene::ColorSource::constant(Rgb::ZERO), ..m };
    for (r, floor) in [(0.03f32, 0.99f32), (0.3, 0.93), (0.6, 0.7)] {
        let m =
            white(Material { transparency: 1.0, ior: 1.5, transmission_roughness: r, ..Default::default() });
        let img = render(&furnace(m), &path_opts(256, 2, Filter::Box, 200));
        let mean = img.mean();
        eprintln!("rough glass furnace, roughness {r}: mean {mean}");
        assert!(mean.max_element() < 1.01 && mean.min_element() > floor, "roughness {r}: mean {mean}");
    }
}

/// Rough glass seen against a plain white background (found only by BSDF sampling) and
/// under a white environment map (sampled as a light too, and weighted by MIS) is the same:
/// light sampling must reach the far side of a diffusely transmitting surface, or the MIS
/// weights of transmitted samples fall short of one (the image came out 2.4% dark).
#[test]
fn rough_glass_is_the_same_with_and_without_light_sampling() {
    let white = |m: Material| Material { diffuse: prism_scene::ColorSource::constant(Rgb::ZERO), ..m };
    let m =
        white(Material { transparency: 1.0, ior: 1.5, transmission_roughness: 0.3, ..Default::default() });
    // The median pixel, not the mean: paths caught inside the glass make rare bright
    // samples that move the mean of 512 samples by up to 0.012 between seeds. The medians
    // differ by at most 0.0041 over seeds 10-17 (with light sampling cut off behind the
    // surface, by 0.018).
    let median = |img: &HdrImage| {
        let mut v: Vec<f32> = img.pixels.iter().map(|p| p.x).collect();
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let plain = median(&render(&furnace(m.clone()), &path_opts(512, 3, Filter::Box, 100)));
    let mut s = furnace(m);
    s.settings.environment = Some((std::sync::Arc::new(HdrImage::from_fn(16, 8, |_, _| Rgb::ONE)), 1.0));
    s.settings.background = Rgb::ZERO;
    let lit = median(&render(&s, &path_opts(512, 3, Filter::Box, 100)));
    assert!((plain - lit).abs() < 0.008, "background {plain} vs environment {lit}");
}

/// Bitterli's pbrt-v4 Cornell box, rendered by Prism, against its shipped Tungsten reference
/// (1024 x 1024 EXR), compared as 8 x 8 block means so the comparison is about light
/// transport, not pixel noise: every block within 6 %, the whole image within 2 %.
#[test]
fn bitterli_pbrt_cornell_box_matches_its_reference() {
    let (Some(scene_file), Some(reference)) = (
        prism_core::test_data::data_file("scenes/bitterli_cornell_box/pbrt-v4/scene-v4.pbrt"),
        prism_core::test_data::data_file("scenes/bitterli_cornell_box/reference/TungstenRender.exr"),
    ) else {
        return;
    };
    let mut scene = prism_scene::pbrt::load_pbrt(&scene_file).unwrap();
    scene.camera.width = 128;
    scene.camera.height = 128;
    let img = render(&scene, &path_opts(64, 1, Filter::Box, scene.settings.max_depth));
    let reference = prism_core::image_io::read_image(&reference).unwrap();
    let (a, b) = (blocks(&img, 8), blocks(&reference, 8));
    for (i, (p, q)) in a.iter().zip(&b).enumerate() {
        let rel = ((*p - *q).abs() / q.max(Rgb::splat(0.02))).max_element();
        assert!(rel < 0.06, "block {i}: {p} vs reference {q}");
    }
    let (m, r) = (img.mean(), reference.mean());
    assert!(((m - r) / r).abs().max_element() < 0.02, "mean {m} vs {r}");
}

/// Direct light on a diffuse floor from a rectangle light 0.25 above it and from a sphere
/// light close beside (one at a time, so the choice between them adds no noise), both out
/// of view, against the closed forms: the form factor from a point to a parallel
/// rectangle, and pi L sin^2(theta_max) cos(beta) for a sphere fully above the horizon.
/// Near the rectangle its light is sampled by solid angle, farther off by area, and the
/// sphere over its cone. The image and its half nearer the light agree within 0.6% and every
/// pixel within 12% (the worst seen is 7%, at grazing pixels sampled by area), so neither the
/// light samples' densities nor the MIS weights of BSDF samples that hit the lights can be
/// off (a density 3% high makes the near half 2-3% dark).
#[test]
fn direct_light_from_near_lights_matches_the_closed_forms() {
    let (rho, l_rect, l_sphere) = (0.5f32, 2.0f32, 3.0f32);
    let (h, rx, ry) = (0.25f32, [0.7f32, 1.7], [-0.5f32, 0.5]);
    let (center, radius) = (Vec3::new(-1.3, 0.0, 0.5), 0.3f32);
    let polygon = |v: [[f32; 3]; 4]| Shape::Polygon {
        vertices: v.iter().map(|&p| Vec3::from(p)).collect(),
        test: prism_core::shape::InsideTest::default(),
    };
    // The form factor from a point to the rectangle (0, a h) x (0, b h) above it.
    let corner = |a: f32, b: f32| {
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / std::f32::consts::TAU
    };
    for light in ["rectangle", "sphere"] {
        let mut s = empty(0.3, 24);
        s.settings.background = Rgb::ZERO;
        let floor = s.add_material(Material::diffuse("floor", Rgb::splat(rho)));
        let id = Affine3A::IDENTITY;
        let lamp = |l: f32| Material {
            emission: Rgb::splat(l),
            two_sided: false,
            ..Material::diffuse("lamp", Rgb::ZERO)
        };
        let ground = polygon([[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]]);
        s.add_object("floor", ground, floor, id);
        if light == "rectangle" {
            let m = s.add_material(lamp(l_rect));
            // Wound to face -z, down at the floor.
            let quad = polygon([[rx[0], ry[0], h], [rx[0], ry[1], h], [rx[1], ry[1], h], [rx[1], ry[0], h]]);
            s.add_object("rect", quad, m, id);
        } else {
            let m = s.add_material(lamp(l_sphere));
            s.add_object("sphere", Shape::Sphere { center, radius }, m, id);
        }
        let img = render(&s, &path_opts(2048, 4, Filter::Box, 2));
        let rays = s.camera.ray_generator();
        let mut worst = 0.0f32;
        // Sums of (got - want) and of want over the image and over its half nearer the light.
        let (mut all, mut near) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        for y in 0..img.height {
            for x in 0..img.width {
                let ray =
                    rays.generate(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5), glam::Vec2::ZERO, 0.0);
                let p = ray.at(-ray.origin.z / ray.dir.z);
                let want = if light == "rectangle" {
                    let f = |xe: f32, ye: f32| corner((xe - p.x) / h, (ye - p.y) / h);
                    rho * l_rect * (f(rx[1], ry[1]) - f(rx[0], ry[1]) - f(rx[1], ry[0]) + f(rx[0], ry[0]))
                } else {
                    let d = center - Vec3::from(p);
                    rho * l_sphere * radius * radius / d.length_squared() * (d.z / d.length())
                };
                let got = img.get(x, y).x;
                let err = (got - want).abs() / want;
                worst = worst.max(err);
                assert!(err < 0.12, "{light}: pixel ({x}, {y}) at {p}: {got} against {want}");
                let diff = (got - want) as f64;
                all = (all.0 + diff, all.1 + want as f64);
                if (p.x > 0.0) == (light == "rectangle") {
                    near = (near.0 + diff, near.1 + want as f64);
                }
            }
        }
        let (all, near) = (all.0 / all.1, near.0 / near.1);
        println!("{light}: worst pixel {worst}, image {all:+.5}, near half {near:+.5}");
        assert!(all.abs() < 0.006 && near.abs() < 0.006, "{light}: image {all:+.5}, near half {near:+.5}");
    }
}

/// pbrt-v4's `diffusetransmission` under a uniform sky: a quad facing the camera reflects
/// the sky in front of it by r and lets the sky behind through by t, so it shows r + t
/// (one scattering, nothing else in the scene). Light sampling has to look behind the
/// surface too, or the transmitted half would come from BSDF samples alone (unbiased but
/// noisy); the noise bound checks that it does.
#[test]
fn diffuse_transmission_shows_reflectance_plus_transmittance_under_a_uniform_sky() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch/path");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("leaf.pbrt");
    std::fs::write(
        &file,
        "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [10]\nFilm \"rgb\" \"integer xresolution\" [8] \"integer yresolution\" [8]\nWorldBegin\nLightSource \"infinite\" \"rgb L\" [1 1 1]\nMaterial \"diffusetransmission\" \"rgb reflectance\" [0.3 0.2 0.1] \"rgb transmittance\" [0.5 0.1 0.6]\nShape \"trianglemesh\" \"point3 P\" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] \"integer indices\" [0 1 2 0 2 3]\n",
    )
    .unwrap();
    let scene = prism_scene::pbrt::load_pbrt(&file).unwrap();
    let img = render(&scene, &path_opts(256, 3, Filter::Box, 4));
    let want = Rgb::new(0.8, 0.3, 0.7);
    let mean = img.mean();
    assert!((mean - want).abs().max_element() < 0.01, "{mean} vs {want}");
    let worst = img.pixels.iter().map(|p| (*p - want).abs().max_element()).fold(0.0f32, f32::max);
    assert!(worst < 0.08, "a pixel {worst} off: the light behind is not sampled?");
}

/// pbrt-v4's `mix`: a floor that is white with probability `amount` and black otherwise,
/// chosen per point, under a uniform sky looks `amount` grey (averaged over pixels); with
/// amount 0 and 1 it is each material alone.
#[test]
fn mix_materials_blend_by_amount_over_the_surface() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch/path");
    std::fs::create_dir_all(&dir).unwrap();
    for amount in [0.0f32, 0.3, 1.0] {
        let file = dir.join(format!("mix{amount}.pbrt"));
        std::fs::write(
            &file,
            format!(
                "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [10]\nFilm \"rgb\" \"integer xresolution\" [8] \"integer yresolution\" [8]\nWorldBegin\nLightSource \"infinite\" \"rgb L\" [1 1 1]\nMakeNamedMaterial \"black\" \"string type\" \"diffuse\" \"rgb reflectance\" [0 0 0]\nMakeNamedMaterial \"white\" \"string type\" \"diffuse\" \"rgb reflectance\" [1 1 1]\nMakeNamedMaterial \"m\" \"string type\" \"mix\" \"string materials\" [\"black\" \"white\"] \"float amount\" {amount}\nNamedMaterial \"m\"\nShape \"trianglemesh\" \"point3 P\" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] \"integer indices\" [0 1 2 0 2 3]\n"
            ),
        )
        .unwrap();
        let scene = prism_scene::pbrt::load_pbrt(&file).unwrap();
        let mean = render(&scene, &path_opts(256, 3, Filter::Box, 2)).mean();
        assert!((mean - Rgb::splat(amount)).abs().max_element() < 0.01, "amount {amount}: {mean}");
    }
}

/// pbrt-v4's `thindielectric`: a pane of index 1.5 seen straight on, a black wall behind it
/// and the sky behind the camera, shows its reflectance with the internal bounces summed,
/// R + T^2 R / (1 - R^2) = 0.0769 for R = 0.04 (a single surface would show 0.04).
#[test]
fn thin_dielectric_reflects_with_its_internal_bounces_summed() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/test-scratch/path");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pane.pbrt");
    std::fs::write(
        &file,
        "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [10]\nFilm \"rgb\" \"integer xresolution\" [8] \"integer yresolution\" [8]\nWorldBegin\nLightSource \"infinite\" \"rgb L\" [1 1 1]\nMaterial \"thindielectric\" \"float eta\" 1.5\nShape \"trianglemesh\" \"point3 P\" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] \"integer indices\" [0 1 2 0 2 3]\nMaterial \"diffuse\" \"rgb reflectance\" [0 0 0]\nShape \"trianglemesh\" \"point3 P\" [-9 -9 -1 9 -9 -1 9 9 -1 -9 9 -1] \"integer indices\" [0 1 2 0 2 3]\n",
    )
    .unwrap();
    let scene = prism_scene::pbrt::load_pbrt(&file).unwrap();
    let mean = render(&scene, &path_opts(256, 3, Filter::Box, 8)).mean();
    let (r, t) = (0.04f32, 0.96f32);
    let want = r + t * t * r / (1.0 - r * r);
    assert!((mean - Rgb::splat(want)).abs().max_element() < 0.008, "{mean} vs {want}");
}
