//! What the integration tests share: a small viewer on loopback.
#![allow(dead_code)]

use prism_raster::worlds::World;
use prism_view::protocol::Method;
use prism_view::{Options, Viewer};

/// A built-in scene or world as the viewer's world (as `prism view NAME` loads it).
pub fn world(name: &str) -> World {
    if let Some(w) = prism_raster::worlds::world(name) {
        return w;
    }
    let scene = prism_scene::builtin::builtin(name).expect("a built-in scene");
    World {
        name: scene.name.clone(),
        path: vec![scene.camera.clone()],
        cells: Vec::new(),
        portals: Vec::new(),
        mirrors: Vec::new(),
        occluders: vec![None; scene.objects.len()],
        scene,
    }
}

pub fn viewer(name: &str, method: Method, width: u32, height: u32, spp: u32) -> Viewer {
    let o = Options {
        method: Some(method),
        width: Some(width),
        height: Some(height),
        spp: Some(spp),
        ..Options::default()
    };
    prism_view::start(world(name), &o).expect("the viewer starts")
}

/// A 48³ ball whose value falls from 255 at the centre to 0 at its surface.
/// A viewer of [`ball`] at `width` x `height`, with `method` (the volume default without).
pub fn ball_viewer(width: u32, height: u32, method: Option<Method>) -> Viewer {
    let o = Options { width: Some(width), height: Some(height), method, ..Options::default() };
    prism_view::start(prism_view::Target::Volume(Box::new(ball())), &o).expect("the viewer starts")
}

pub fn ball() -> prism_view::volume::VolumeTarget {
    use prism_volume::transfer::{ControlPoint, TransferFunction};
    let n = 48usize;
    let c = (n as f32 - 1.0) / 2.0;
    let v = prism_volume::Volume::<u8>::from_fn([n, n, n], |x, y, z| {
        let r = ((x as f32 - c).powi(2) + (y as f32 - c).powi(2) + (z as f32 - c).powi(2)).sqrt();
        (255.0 * (1.0 - r / c).clamp(0.0, 1.0)) as u8
    });
    let transfer = TransferFunction::from_points(&[
        ControlPoint::new(0.0, [0.0, 0.0, 0.0], 0.0),
        ControlPoint::new(100.0, [1.0, 0.5, 0.1], 0.02),
        ControlPoint::new(150.0, [1.0, 1.0, 1.0], 0.6),
        ControlPoint::new(240.0, [1.0, 1.0, 1.0], 0.02),
    ])
    .expect("a transfer function");
    prism_view::volume::VolumeTarget {
        name: "ball".into(),
        volume: prism_volume::render::PreparedVolume::new(v),
        transfer,
    }
}

pub mod cdp;
pub mod ws;
