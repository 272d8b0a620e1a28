//! Mitsuba 3's `bumpmap` and `normalmap` as Prism's Mitsuba reader maps them
//! ([`prism_scene::NormalMap`]): `tests/peers/mitsuba_bump.xml` (two diffuse rectangles under
//! a directional light, one bump mapped by a grey height map of ripples, one normal mapped
//! by an RGB map of a dome and ripples) against Mitsuba's render of the same file,
//! `tests/peers/mitsuba_bump_mitsuba.exr` (`bench/mitsuba_bump.py`). The maps shade each
//! rectangle between 0.24 and 0.76 (standard deviations 0.14 and 0.11), so a normal bent
//! the wrong way, a slope of the wrong size or a map read upside down shows in most pixels.
//! `tests/peers/pbrt_bump.pbrt` is the same scene for pbrt-v4 (`displacement` from a float
//! image texture, `normalmap`), held against the same image.

use prism_core::Filter;

mod common;
use common::{path_opts, render};

fn peers() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers")
}

#[test]
fn bump_and_normal_maps_match_mitsuba() {
    let scene = prism_scene::mitsuba_xml::load_mitsuba_xml(&peers().join("mitsuba_bump.xml")).unwrap();
    check("Mitsuba", &scene);
}

#[test]
fn pbrt_displacement_and_normalmap_match_mitsuba() {
    let scene = prism_scene::pbrt::load_pbrt(&peers().join("pbrt_bump.pbrt")).unwrap();
    check("pbrt", &scene);
}

fn check(format: &str, scene: &prism_scene::Scene) {
    let reference = prism_core::image_io::read_image(&peers().join("mitsuba_bump_mitsuba.exr")).unwrap();
    assert_eq!((scene.camera.width, scene.camera.height), (96, 48));
    let maps: Vec<_> = scene.materials.iter().filter_map(|m| m.normal_map).collect();
    assert_eq!(maps.len(), 2, "{maps:?}");
    let img = render(scene, &path_opts(256, 3, Filter::Box, scene.settings.max_depth));
    // Absolute errors over the bump-mapped (left) and normal-mapped (right) halves.
    let stats = |xs: std::ops::Range<usize>| {
        let mut e: Vec<f32> = (0..48)
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .map(|(x, y)| (img.get(x, y) - reference.get(x, y)).abs().max_element())
            .collect();
        e.sort_by(f32::total_cmp);
        (e[e.len() / 2], e[e.len() * 9 / 10], e[e.len() - 1])
    };
    let (bump, normal) = (stats(0..48), stats(48..96));
    eprintln!("{format} bump: median, p90, worst {bump:.4?}; normal map {normal:.4?}");
    for (what, (median, p90, worst)) in [("bump", bump), ("normal map", normal)] {
        assert!(median < 0.01 && p90 < 0.02 && worst < 0.06, "{format} {what}: {median} {p90} {worst}");
    }
}
