//! A high-polygon model: a (2, 3) torus knot tube cut into pieces, ringed by dense spheres,
//! on a floor. Closed smooth surfaces seen from outside: about half of every triangle faces
//! away, which is what backface culling is for.

use super::mesh::{MeshBuilder, sphere};
use super::{World, look_path};
use glam::{Affine3A, Vec3};
use prism_core::{Mesh, Rgb};
use prism_scene::{Light, Material, RenderSettings, Scene, Shape};
use std::f32::consts::TAU;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelConfig {
    /// Rings along the knot and vertices around each.
    pub segments: u32,
    pub sides: u32,
    /// Objects the knot is cut into (so there is something for object culling to do).
    pub pieces: u32,
    pub spheres: u32,
    /// Sphere meridians (parallels: half as many).
    pub sphere_slices: u32,
    pub frames: u32,
}

impl Default for ModelConfig {
    /// About 197k triangles of knot and 95k of spheres.
    fn default() -> Self {
        ModelConfig { segments: 1536, sides: 64, pieces: 48, spheres: 24, sphere_slices: 64, frames: 60 }
    }
}

/// The knot's centre line: on a torus of radii 4 and 1.6, twice round the axis and three
/// times round the tube; and that torus's normal, which is perpendicular to the line's
/// tangent (the line lies on the torus) and periodic, so the tube closes without a twist.
fn knot(t: f32) -> (Vec3, Vec3, Vec3) {
    let (phi, theta) = (2.0 * t, 3.0 * t);
    let (r_major, r_minor) = (4.0, 1.6);
    let p = Vec3::new(
        (r_major + r_minor * theta.cos()) * phi.cos(),
        r_minor * theta.sin(),
        (r_major + r_minor * theta.cos()) * phi.sin(),
    );
    let normal = Vec3::new(theta.cos() * phi.cos(), theta.sin(), theta.cos() * phi.sin());
    let dp = Vec3::new(
        -3.0 * r_minor * theta.sin() * phi.cos() - 2.0 * (r_major + r_minor * theta.cos()) * phi.sin(),
        3.0 * r_minor * theta.cos(),
        -3.0 * r_minor * theta.sin() * phi.sin() + 2.0 * (r_major + r_minor * theta.cos()) * phi.cos(),
    );
    (p, normal, dp.normalize())
}

/// Rings `first..=last` of the tube (indices wrap, so the last piece meets the first ring
/// bit for bit), with smooth normals.
fn tube_piece(c: &ModelConfig, first: u32, last: u32, material: u32) -> Mesh {
    let radius = 0.75;
    let mut m = Mesh::default();
    let ring = |i: u32| {
        let t = TAU * (i % c.segments) as f32 / c.segments as f32;
        let (p, n, tangent) = knot(t);
        let b = tangent.cross(n);
        (0..c.sides).map(move |j| {
            let a = TAU * j as f32 / c.sides as f32;
            let dir = n * a.cos() + b * a.sin();
            (p + dir * radius, dir)
        })
    };
    for i in first..=last {
        for (p, n) in ring(i) {
            m.positions.push(p);
            m.normals.push(n);
        }
    }
    let s = c.sides;
    let at = |i: u32, j: u32| (i - first) * s + j % s;
    for i in first..last {
        for j in 0..s {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            // Wind counter-clockwise seen from outside: check against the outward normal.
            let (p0, p1, p2) =
                (m.positions[q[0] as usize], m.positions[q[1] as usize], m.positions[q[2] as usize]);
            let out = m.normals[q[0] as usize];
            if (p1 - p0).cross(p2 - p0).dot(out) >= 0.0 {
                m.indices.extend([[q[0], q[1], q[2]], [q[0], q[2], q[3]]]);
            } else {
                m.indices.extend([[q[0], q[2], q[1]], [q[0], q[3], q[2]]]);
            }
        }
    }
    m.material_ids = vec![material; m.indices.len()];
    m
}

pub fn model(c: &ModelConfig) -> World {
    let camera = super::pinhole(45.0, Vec3::new(0.0, 5.0, 18.0), Vec3::ZERO);
    let mut scene = Scene {
        settings: RenderSettings {
            background: Rgb::new(0.1, 0.1, 0.12),
            ambient: Rgb::splat(0.1),
            ..Default::default()
        },
        lights: vec![
            Light::Directional {
                direction: Vec3::new(-0.5, -1.0, -0.3).normalize(),
                irradiance: Rgb::splat(2.5),
            },
            Light::Point { position: Vec3::new(6.0, 8.0, 10.0), intensity: Rgb::splat(60.0) },
        ],
        ..Scene::new("model", camera)
    };
    let gold = scene.add_material(Material {
        specular: Rgb::splat(0.5),
        shininess: 60.0,
        ..Material::diffuse("gold", Rgb::new(0.8, 0.6, 0.2))
    });
    let floor_m = scene.add_material(Material::diffuse("floor", Rgb::splat(0.4)));
    let mut b = MeshBuilder::new();
    let (e, y) = (40.0, -3.0);
    b.quad(
        [Vec3::new(-e, y, -e), Vec3::new(e, y, -e), Vec3::new(e, y, e), Vec3::new(-e, y, e)],
        Vec3::Y,
        floor_m,
    );
    scene.add_object("floor", Shape::Mesh(Arc::new(b.finish())), floor_m, Affine3A::IDENTITY);
    let pieces = c.pieces.clamp(1, c.segments);
    for k in 0..pieces {
        let (first, last) = (k * c.segments / pieces, (k + 1) * c.segments / pieces);
        let mesh = tube_piece(c, first, last, gold);
        scene.add_object(&format!("knot {k}"), Shape::Mesh(Arc::new(mesh)), gold, Affine3A::IDENTITY);
    }
    for k in 0..c.spheres {
        let a = TAU * k as f32 / c.spheres.max(1) as f32;
        let radius = 0.8 + 0.4 * (k % 3) as f32;
        let ring = 10.0 + 2.0 * (k % 2) as f32;
        let centre = Vec3::new(ring * a.cos(), y + radius, ring * a.sin());
        let colour = Rgb::new(0.5 + 0.4 * a.cos(), 0.5 + 0.4 * (a + 2.1).cos(), 0.5 + 0.4 * (a + 4.2).cos());
        let m = scene.add_material(Material {
            specular: Rgb::splat(0.3),
            shininess: 40.0,
            ..Material::diffuse(&format!("sphere {k}"), colour)
        });
        let mesh = sphere(centre, radius, c.sphere_slices, c.sphere_slices / 2, m);
        scene.add_object(&format!("sphere {k}"), Shape::Mesh(Arc::new(mesh)), m, Affine3A::IDENTITY);
    }
    let occluders = vec![None; scene.objects.len()];
    World {
        name: "model".into(),
        path: orbit(c.frames),
        scene,
        cells: vec![],
        portals: vec![],
        mirrors: vec![],
        occluders,
    }
}

/// Once round, swinging in close (where pieces leave the view) and out again.
fn orbit(frames: u32) -> Vec<prism_core::Camera> {
    let views = (0..frames).map(|f| {
        let a = TAU * f as f32 / frames.max(1) as f32;
        let r = 15.0 - 7.0 * (2.0 * a).sin().max(0.0);
        let eye = Vec3::new(r * a.cos(), 2.0 + 4.0 * (a * 1.5).cos().abs(), r * a.sin());
        (eye, Vec3::new(0.0, -0.5, 0.0))
    });
    look_path(45.0, views)
}
