//! Mitsuba 3's `envmap` emitter as Prism's Mitsuba reader turns it into Prism's environment:
//! the background of `tests/peers/mitsuba_envmap.xml` (a 32 x 16 lat-long map of a distinct
//! colour per direction, turned by a `to_world` of two rotations, `scale` 1.5, seen by a
//! 120-degree camera at 64 x 32) against Mitsuba's own render of the same file,
//! `tests/peers/mitsuba_envmap_mitsuba.exr` (`scalar_rgb`, `mi.render(scene, spp=64)`). A
//! wrong longitude origin, a mirrored map or a transform applied the wrong way round moves
//! the colours by whole blocks of the map, far outside the tolerance; so does a half-texel
//! slip (taking Mitsuba's rows for texels rather than samples at the poles and between them
//! put 10% of the pixels 12% off). Measured: mean 0.00%, pixels median 0.15%, 90% within
//! 0.6%, worst 2.7% (at the edges of the map's bright blocks, where the resampling blurs).

use prism_core::{Filter, Rgb};

mod common;
use common::{path_opts, render};

#[test]
fn envmap_background_matches_mitsuba() {
    let peers = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers");
    let scene = prism_scene::mitsuba_xml::load_mitsuba_xml(&peers.join("mitsuba_envmap.xml")).unwrap();
    let reference = prism_core::image_io::read_image(&peers.join("mitsuba_envmap_mitsuba.exr")).unwrap();
    assert_eq!((scene.camera.width, scene.camera.height), (64, 32));
    assert!(scene.settings.environment.is_some());
    let img = render(&scene, &path_opts(64, 3, Filter::Box, scene.settings.max_depth));
    let mut errs: Vec<f32> = (0..32)
        .flat_map(|y| (0..64).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (p, q) = (img.get(x, y), reference.get(x, y));
            ((p - q).abs() / q.max(Rgb::splat(0.05))).max_element()
        })
        .collect();
    errs.sort_by(f32::total_cmp);
    let (m, r) = (img.mean(), reference.mean());
    let mean_err = ((m - r).abs() / r).max_element();
    let (median, p90, worst) = (errs[errs.len() / 2], errs[errs.len() * 9 / 10], errs[errs.len() - 1]);
    eprintln!(
        "mitsuba envmap: mean {mean_err:.4}, pixels: median {median:.4}, p90 {p90:.4}, worst {worst:.4}"
    );
    assert!(mean_err < 0.003, "mean {m} vs Mitsuba {r}");
    assert!(
        median < 0.005 && p90 < 0.015 && worst < 0.06,
        "pixels: median {median}, p90 {p90}, worst {worst}"
    );
}
