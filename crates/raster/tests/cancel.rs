//! The cancellable entry points (for `prism view`): a flag never raised draws exactly what
//! the plain call draws, and a flag raised before the frame starts draws nothing, for the
//! z-buffer and for the BSP painter.

use prism_accel::SplitChoice;
use prism_raster::{BspPainter, RasterOptions, RasterScene, render, render_cancellable};
use std::sync::atomic::{AtomicBool, Ordering};

fn cornell() -> (RasterScene, prism_core::Camera) {
    let mut scene = prism_scene::builtin::builtin("cornell").expect("the Cornell box");
    (scene.camera.width, scene.camera.height) = (96, 96);
    let camera = scene.camera.clone();
    (RasterScene::new(&scene), camera)
}

#[test]
fn the_z_buffer_stops_when_raised_and_is_unchanged_when_not() {
    let (rs, camera) = cornell();
    let o = RasterOptions::default();
    let plain = render(&rs, &camera, &o).unwrap();
    let flag = AtomicBool::new(false);
    let lowered = render_cancellable(&rs, &camera, &o, &flag).unwrap();
    assert_eq!(plain.image.pixels, lowered.image.pixels);
    assert!(plain.stats.triangles_drawn > 0 && plain.stats.fragments > 0);
    flag.store(true, Ordering::Relaxed);
    let raised = render_cancellable(&rs, &camera, &o, &flag).unwrap();
    assert_eq!((raised.stats.triangles_drawn, raised.stats.fragments), (0, 0), "{:?}", raised.stats);
}

#[test]
fn the_bsp_painter_stops_when_raised_and_is_unchanged_when_not() {
    let (rs, camera) = cornell();
    let painter = BspPainter::new(&rs, SplitChoice::First);
    let o = RasterOptions::default();
    let plain = painter.render(&rs, &camera, &o).unwrap();
    let flag = AtomicBool::new(false);
    let lowered = painter.render_cancellable(&rs, &camera, &o, &flag).unwrap();
    assert_eq!(plain.image.pixels, lowered.image.pixels);
    assert!(plain.stats.triangles_drawn > 0 && plain.stats.fragments > 0);
    flag.store(true, Ordering::Relaxed);
    let raised = painter.render_cancellable(&rs, &camera, &o, &flag).unwrap();
    assert_eq!((raised.stats.triangles_drawn, raised.stats.fragments), (0, 0), "{:?}", raised.stats);
}
