//! The same frame is the same image, bit for bit, on one thread or two, and with the same
//! counts; for every shading mode, the painter, and the debug views.

mod common;

use common::*;
use prism_accel::SplitChoice;
use prism_raster::{BspPainter, DebugView, RasterOptions, RasterOutput, RasterScene, Shading, render};

fn bits(o: &RasterOutput) -> Vec<[u32; 3]> {
    o.image.pixels.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect()
}

fn smaller(mut scene: prism_scene::Scene, width: u32) -> prism_scene::Scene {
    let h = (scene.camera.height as f32 * width as f32 / scene.camera.width as f32).round() as u32;
    scene.camera.width = width;
    scene.camera.height = h;
    scene
}

#[test]
fn images_do_not_depend_on_thread_count() {
    let mut spheres = prism_scene::builtin::spheres(300);
    spheres.camera.width = 200;
    spheres.camera.height = 150;
    for scene in [
        smaller(prism_scene::builtin::whitted(), 320),
        smaller(prism_scene::builtin::cornell(), 200),
        spheres,
    ] {
        let rs = RasterScene::new(&scene);
        for options in [
            RasterOptions::with_shading(Shading::Phong),
            RasterOptions::with_shading(Shading::Gouraud),
            RasterOptions { shading: Shading::Flat, tile_size: 16, ..Default::default() },
            RasterOptions::with_debug(DebugView::Coverage),
        ] {
            let one = with_threads(1, || render(&rs, &scene.camera, &options).unwrap());
            let two = with_threads(2, || render(&rs, &scene.camera, &options).unwrap());
            let again = with_threads(2, || render(&rs, &scene.camera, &options).unwrap());
            assert!(bits(&one) == bits(&two) && bits(&two) == bits(&again), "{}: {options:?}", scene.name);
            assert_eq!(one.stats.counts(), two.stats.counts());
            assert!(one.stats.pixels_shaded > 0 || options.debug.is_some());
        }
    }
}

#[test]
fn painter_does_not_depend_on_thread_count() {
    let scene = smaller(prism_scene::builtin::soft_shadows(), 200);
    let rs = RasterScene::new(&scene);
    let painter = BspPainter::new(&rs, SplitChoice::First);
    let options = RasterOptions::default();
    let one = with_threads(1, || painter.render(&rs, &scene.camera, &options).unwrap());
    let two = with_threads(2, || painter.render(&rs, &scene.camera, &options).unwrap());
    assert!(bits(&one) == bits(&two));
    assert_eq!(one.stats.counts(), two.stats.counts());
}
