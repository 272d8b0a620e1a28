//! Mitsuba 3's `bitmap` and `checkerboard` textures as Prism's Mitsuba reader maps them:
//! `tests/peers/mitsuba_textures.xml` (a 4 x 2 sRGB PNG of eight distinct colours and a
//! checkerboard with `to_uv` scale 2, each on a `rectangle`, under a white constant sky, so
//! that each pixel shows its albedo) against Mitsuba's render of the same file,
//! `tests/peers/mitsuba_textures_mitsuba.exr` (`scalar_rgb`, `mi.render(scene, spp=256)`).
//! A texture upside down or mirrored, or the checker's colours swapped, puts whole texels
//! of another colour under most pixels.

use prism_core::Filter;

mod common;
use common::{path_opts, render};

#[test]
fn textured_rectangles_match_mitsuba() {
    let peers = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers");
    let scene = prism_scene::mitsuba_xml::load_mitsuba_xml(&peers.join("mitsuba_textures.xml")).unwrap();
    let reference = prism_core::image_io::read_image(&peers.join("mitsuba_textures_mitsuba.exr")).unwrap();
    assert_eq!((scene.camera.width, scene.camera.height), (32, 16));
    let img = render(&scene, &path_opts(256, 7, Filter::Box, scene.settings.max_depth));
    // Absolute errors (albedos in [0, 1]) over the bitmap (left) and checker (right) halves.
    let stats = |xs: std::ops::Range<usize>| {
        let mut e: Vec<f32> = (0..16)
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .map(|(x, y)| (img.get(x, y) - reference.get(x, y)).abs().max_element())
            .collect();
        e.sort_by(f32::total_cmp);
        (e[e.len() / 2], e[e.len() * 9 / 10], e[e.len() - 1])
    };
    let (bitmap, checker) = (stats(0..16), stats(16..32));
    let mean_err = (img.mean() - reference.mean()).abs().max_element();
    eprintln!(
        "mitsuba textures: mean {mean_err:.4}; bitmap median, p90, worst {bitmap:.4?}; checker {checker:.4?}"
    );
    assert!(mean_err < 0.01, "mean {:?} vs Mitsuba {:?}", img.mean(), reference.mean());
    assert!(bitmap.0 < 0.015 && bitmap.1 < 0.04 && bitmap.2 < 0.1, "bitmap: {bitmap:?}");
    // Prism filters the checker over each pixel's footprint where Mitsuba point-samples it:
    // pixels on a checker edge differ by up to 0.2, the others agree.
    assert!(checker.0 < 0.05 && checker.2 < 0.25, "checker: {checker:?}");
}
