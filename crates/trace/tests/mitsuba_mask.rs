//! Cut-outs ([`prism_scene::Alpha`]): Mitsuba 3's `mask` against Mitsuba's render of the
//! same file, and pbrt-v4's shape `alpha` against the image it must give.
//!
//! `tests/peers/mitsuba_mask.xml` is a diffuse square cut out by an opacity map (opaque
//! bars, holes, one hole half opaque) above a floor under a constant sky: the holes show the
//! floor, and the floor shows the square's shadow with light through its holes.
//! `tests/peers/mitsuba_mask_mitsuba.exr` is Mitsuba's `volpath` render
//! (`bench/mitsuba_mask.py`): its `path` integrator shadows the floor through a mask's holes
//! as if they were closed.

use prism_core::{Filter, Rgb};

mod common;
use common::{path_opts, render};

fn peers() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers")
}

#[test]
fn mask_matches_mitsuba() {
    let scene = prism_scene::mitsuba_xml::load_mitsuba_xml(&peers().join("mitsuba_mask.xml")).unwrap();
    let reference = prism_core::image_io::read_image(&peers().join("mitsuba_mask_mitsuba.exr")).unwrap();
    assert_eq!(scene.materials.iter().filter(|m| m.alpha.is_some()).count(), 1);
    let img = render(&scene, &path_opts(1024, 5, Filter::Box, scene.settings.max_depth));
    let mut e: Vec<f32> =
        img.pixels.iter().zip(&reference.pixels).map(|(a, b)| (*a - *b).abs().max_element()).collect();
    e.sort_by(f32::total_cmp);
    let (median, p90, worst) = (e[e.len() / 2], e[e.len() * 9 / 10], e[e.len() - 1]);
    let mean = ((img.mean() - reference.mean()).abs() / reference.mean()).max_element();
    eprintln!("mitsuba mask: mean {mean:.4}, median {median:.4}, p90 {p90:.4}, worst {worst:.4}");
    assert!(mean < 0.005 && median < 0.01 && p90 < 0.025 && worst < 0.08, "{mean} {median} {p90} {worst}");
}

/// A black square filling the view in front of a white sky, seen directly: where its alpha
/// is a, a pixel is 1 - a. A constant alpha of 0.25, and a checkerboard float texture
/// (opaque squares, holes) as `"texture alpha"`.
#[test]
fn pbrt_alpha_lets_light_through_in_proportion() {
    let scene_with = |alpha: &str| {
        format!(
            r#"LookAt 0 0 3  0 0 0  0 1 0
Camera "perspective" "float fov" [ 30 ]
Film "rgb" "integer xresolution" [ 16 ] "integer yresolution" [ 16 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Texture "checks" "float" "checkerboard" "float uscale" [ 2 ] "float vscale" [ 2 ] "float tex1" [ 1 ] "float tex2" [ 0 ]
Material "diffuse" "rgb reflectance" [ 0 0 0 ]
Shape "trianglemesh" {alpha} "integer indices" [ 0 1 2 0 2 3 ]
    "point3 P" [ -2 -2 0  2 -2 0  2 2 0  -2 2 0 ] "point2 uv" [ 0 0  1 0  1 1  0 1 ]
"#
        )
    };
    let dir = prism_core::test_data::scratch_dir("pbrt-alpha");
    let load = |name: &str, alpha: &str| {
        let f = dir.join(name);
        std::fs::write(&f, scene_with(alpha)).unwrap();
        prism_scene::pbrt::load_pbrt(&f).unwrap()
    };
    let quarter = load("quarter.pbrt", r#""float alpha" [ 0.25 ]"#);
    let img = render(&quarter, &path_opts(256, 1, Filter::Box, quarter.settings.max_depth));
    let m = img.mean();
    eprintln!("alpha 0.25: mean {m}");
    assert!((m - Rgb::splat(0.75)).abs().max_element() < 0.01, "{m}");
    // Half the square is cut away by the checkerboard: half the view sees the sky.
    let checks = load("checks.pbrt", r#""texture alpha" [ "checks" ]"#);
    let img = render(&checks, &path_opts(16, 1, Filter::Box, checks.settings.max_depth));
    let (sky, black) = img.pixels.iter().fold((0, 0), |(s, b), p| match p.x {
        x if x > 0.99 => (s + 1, b),
        x if x < 0.01 => (s, b + 1),
        _ => (s, b),
    });
    eprintln!("checkerboard alpha: {sky} sky pixels, {black} black");
    assert!(sky >= 100 && black >= 100, "sky {sky}, black {black} of 256");
    // Opaque (alpha 1) and fully cut away (alpha 0) shapes.
    let opaque = load("opaque.pbrt", r#""float alpha" [ 1 ]"#);
    assert!(opaque.materials.iter().all(|m| m.alpha.is_none()));
    let gone = load("gone.pbrt", r#""float alpha" [ 0 ]"#);
    assert!(gone.objects.is_empty());
}
