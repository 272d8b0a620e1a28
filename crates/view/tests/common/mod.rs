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
pub mod cdp;
pub mod ws;
