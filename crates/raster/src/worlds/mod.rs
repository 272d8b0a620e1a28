//! Built-in test worlds for culling (section 12): ordinary [`prism_scene::Scene`]s, so the
//! ray tracer renders them too, with a camera path and what the culling stages need to know
//! about them: cells (for potentially visible sets and portals), portals, mirrors and
//! occluder boxes.

pub mod city;
pub mod mesh;
pub mod model;
pub mod rooms;

pub use city::{CityConfig, city};
pub use model::{ModelConfig, model};
pub use rooms::rooms;

use glam::Vec3;
use prism_core::{Aabb, Camera, CameraKind};
use prism_scene::Scene;

/// Name and one-line description of every built-in world.
pub const WORLDS: &[(&str, &str)] = &[
    (
        "city",
        "784 buildings with recessed windows on a street grid (1.27M triangles), walked at street level",
    ),
    ("rooms", "six rooms joined by doors and a window, with a mirror, walked through (portal culling)"),
    ("model", "a torus knot tube and dense spheres (292k triangles, half facing away), orbited"),
];

/// A region of space: a PVS cell, and for portal culling a room with the objects in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub name: String,
    pub bounds: Aabb,
    /// Scene objects in the room (portal culling draws a room's list); empty for cells that
    /// only index potentially visible sets.
    pub objects: Vec<u32>,
}

/// An opening between two cells: a convex polygon in the plane that separates them.
#[derive(Clone, Debug, PartialEq)]
pub struct Portal {
    pub cells: [usize; 2],
    pub polygon: Vec<Vec3>,
}

/// A plane mirror: scene object `object`, a rectangle hanging in cell `cell`, facing
/// `normal` (into the cell).
#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    pub object: usize,
    pub cell: usize,
    pub polygon: [Vec3; 4],
    pub normal: Vec3,
}

impl Mirror {
    /// The mirror plane as (unit normal, d) with `n . p + d = 0`, the normal into the room.
    pub fn plane(&self) -> (Vec3, f32) {
        let n = self.normal.normalize();
        (n, -n.dot(self.polygon[0]))
    }
}

/// A scene with a camera path and its culling metadata.
#[derive(Clone, Debug)]
pub struct World {
    pub name: String,
    pub scene: Scene,
    /// The camera path, one camera per frame (deterministic).
    pub path: Vec<Camera>,
    pub cells: Vec<Cell>,
    pub portals: Vec<Portal>,
    pub mirrors: Vec<Mirror>,
    /// Per scene object, a box inside its solid (so anything behind the box is behind the
    /// object): drawn in its place by the occluder pass and blocking PVS rays.
    pub occluders: Vec<Option<Aabb>>,
}

impl World {
    /// The cell containing `p` (the first, where cells touch).
    pub fn cell_at(&self, p: Vec3) -> Option<usize> {
        self.cells.iter().position(|c| c.bounds.contains(p.into()))
    }

    /// The path at another image size (same field of view across the smaller side).
    pub fn path_at(&self, width: u32, height: u32) -> Vec<Camera> {
        self.path.iter().map(|c| Camera { width, height, ..c.clone() }).collect()
    }
}

/// A built-in world by name, at full size.
pub fn world(name: &str) -> Option<World> {
    match name {
        "city" => Some(city(&CityConfig::default())),
        "rooms" => Some(rooms(60)),
        "model" => Some(model(&ModelConfig::default())),
        _ => None,
    }
}

/// Default image size of the paths (the benchmark's).
pub const WIDTH: u32 = 1280;
pub const HEIGHT: u32 = 720;

fn pinhole(fov_deg: f32, eye: Vec3, target: Vec3) -> Camera {
    Camera::look_at(CameraKind::Pinhole { fov: fov_deg.to_radians() }, eye, target, Vec3::Y, WIDTH, HEIGHT)
        .expect("world cameras look somewhere")
}

/// Cameras looking from each eye at each target.
fn look_path(fov_deg: f32, views: impl Iterator<Item = (Vec3, Vec3)>) -> Vec<Camera> {
    views.map(|(eye, target)| pinhole(fov_deg, eye, target)).collect()
}
