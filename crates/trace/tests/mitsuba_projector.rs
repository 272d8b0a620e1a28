//! Mitsuba 3's `projector` as Prism's Mitsuba reader maps it: `tests/peers/mitsuba_projector.xml`
//! (an 8 x 4 sRGB picture of distinct colours thrown obliquely onto a grey wall, beside a
//! point light) against Mitsuba's render of the same file,
//! `tests/peers/mitsuba_projector_mitsuba.exr` (`bench/mitsuba_projector.py`: `scalar_rgb`,
//! 4096 spp, direct light only). A picture mirrored or upside down, the field of view taken
//! across the wrong side, a lookup off by half a texel, or a missing 1 / cos^3 or pi puts
//! other colours or other brightness under most of the picture's pixels.

use prism_core::Filter;

mod common;
use common::{path_opts, render};

#[test]
fn projected_picture_matches_mitsuba() {
    let peers = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers");
    let scene = prism_scene::mitsuba_xml::load_mitsuba_xml(&peers.join("mitsuba_projector.xml")).unwrap();
    let reference = prism_core::image_io::read_image(&peers.join("mitsuba_projector_mitsuba.exr")).unwrap();
    assert_eq!((scene.camera.width, scene.camera.height), (64, 48));
    let img = render(&scene, &path_opts(1024, 7, Filter::Box, scene.settings.max_depth));
    // Errors relative to the brightest reference pixel, over the pixels the picture lights
    // (brighter than the point light alone makes the wall).
    let peak = reference.pixels.iter().map(|c| c.max_element()).fold(0.0, f32::max);
    let mut e: Vec<f32> = (0..img.pixels.len())
        .filter(|&i| reference.pixels[i].max_element() > 0.1 * peak)
        .map(|i| (img.pixels[i] - reference.pixels[i]).abs().max_element() / peak)
        .collect();
    e.sort_by(f32::total_cmp);
    let (n, median, p90) = (e.len(), e[e.len() / 2], e[e.len() * 9 / 10]);
    let mean = ((img.mean() - reference.mean()) / reference.mean()).abs().max_element();
    eprintln!(
        "mitsuba projector: {n} lit pixels, median {median:.4}, p90 {p90:.4} of the peak; mean {mean:.4}"
    );
    assert!(n > 500, "the picture lights only {n} pixels");
    assert!(mean < 0.01, "mean {:?} vs Mitsuba {:?}", img.mean(), reference.mean());
    assert!(median < 0.006 && p90 < 0.02, "median {median}, p90 {p90}");
}
