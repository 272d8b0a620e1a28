//! A procedural city: buildings with recessed windows and rooftop boxes on a street grid,
//! and a walk down one street, where the buildings lining it hide almost everything else.
//!
//! Each building is one object (a closed mesh but for its bottom, which stands on the
//! ground) and comes with an occluder: a box inside it (behind the window recesses), which
//! the z-pyramid's occluder pass and the PVS ray casts use in its place.

use super::mesh::MeshBuilder;
use super::{Cell, World, look_path};
use glam::{Affine3A, Vec3};
use prism_core::sampling::Sampler;
use prism_core::{Aabb, Rgb};
use prism_scene::{Light, Material, RenderSettings, Scene, Shape};
use std::sync::Arc;

/// The city's size and walk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CityConfig {
    /// Blocks along each side; each block holds 2 x 2 buildings.
    pub blocks: u32,
    /// Frames of the street-level walk.
    pub frames: u32,
    pub seed: u64,
}

impl Default for CityConfig {
    /// 14 x 14 blocks: 784 buildings, about 1.2 million triangles.
    fn default() -> Self {
        CityConfig { blocks: 14, frames: 60, seed: 7 }
    }
}

/// Street width, lot width, gap between the lots of a block, block pitch (block + street).
const STREET: f32 = 14.0;
const LOT: f32 = 14.0;
const GAP: f32 = 2.0;
const PITCH: f32 = STREET + 2.0 * LOT + GAP;
const FLOOR: f32 = 3.2;
/// How deep windows are set into the facades.
const RECESS: f32 = 0.3;

struct Materials {
    facades: [u32; 5],
    glass: u32,
    roof: u32,
    plant: u32,
}

pub fn city(config: &CityConfig) -> World {
    let n = config.blocks.max(1);
    let extent = n as f32 * PITCH + STREET;
    let camera = super::pinhole(50.0, Vec3::new(0.0, 1.7, 0.0), Vec3::new(1.0, 1.7, 0.0));
    let mut scene = Scene {
        settings: RenderSettings {
            background: Rgb::new(0.55, 0.7, 0.95),
            ambient: Rgb::splat(0.2),
            ..Default::default()
        },
        lights: vec![Light::Directional {
            direction: Vec3::new(-0.35, -1.0, -0.55).normalize(),
            irradiance: Rgb::splat(2.2),
        }],
        ..Scene::new("city", camera)
    };
    let facade =
        |s: &mut Scene, name: &str, rgb: [f32; 3]| s.add_material(Material::diffuse(name, rgb.into()));
    let mats = Materials {
        facades: [
            facade(&mut scene, "concrete", [0.62, 0.6, 0.57]),
            facade(&mut scene, "brick", [0.55, 0.3, 0.22]),
            facade(&mut scene, "sandstone", [0.75, 0.66, 0.48]),
            facade(&mut scene, "slate", [0.35, 0.38, 0.42]),
            facade(&mut scene, "plaster", [0.85, 0.83, 0.78]),
        ],
        glass: scene.add_material(Material {
            specular: Rgb::splat(0.6),
            shininess: 80.0,
            ..Material::diffuse("glass", Rgb::new(0.08, 0.1, 0.14))
        }),
        roof: scene.add_material(Material::diffuse("roof", Rgb::splat(0.3))),
        plant: scene.add_material(Material::diffuse("plant", Rgb::splat(0.45))),
    };
    let asphalt = scene.add_material(Material::diffuse("asphalt", Rgb::splat(0.22)));

    let mut b = MeshBuilder::new();
    let margin = 200.0;
    b.quad(
        [
            Vec3::new(-margin, 0.0, -margin),
            Vec3::new(extent + margin, 0.0, -margin),
            Vec3::new(extent + margin, 0.0, extent + margin),
            Vec3::new(-margin, 0.0, extent + margin),
        ],
        Vec3::Y,
        asphalt,
    );
    scene.add_object("ground", Shape::Mesh(Arc::new(b.finish())), asphalt, Affine3A::IDENTITY);
    let mut occluders = vec![None];

    // Buildings are independent: build their meshes in parallel, add them in order.
    use rayon::prelude::*;
    let lots: Vec<(u32, u32)> = (0..(2 * n) * (2 * n)).map(|i| (i % (2 * n), i / (2 * n))).collect();
    let built: Vec<(Arc<prism_core::Mesh>, u32, Aabb)> = lots
        .par_iter()
        .map(|&(lx, lz)| {
            let mut r = Sampler::new(config.seed, (lz * 2 * n + lx) as u64, 0);
            let x0 = STREET + (lx / 2) as f32 * PITCH + (lx % 2) as f32 * (LOT + GAP);
            let z0 = STREET + (lz / 2) as f32 * PITCH + (lz % 2) as f32 * (LOT + GAP);
            let u = r.next_f32();
            let height = (10.0 + 42.0 * u * u).round();
            let min = Vec3::new(x0, 0.0, z0);
            let max = Vec3::new(x0 + LOT, height, z0 + LOT);
            let facade = mats.facades[(r.next_f32() * 5.0) as usize % 5];
            let mesh = building(min, max, facade, &mats, &mut r);
            let inset = RECESS + 0.05;
            let core = Aabb::new(min + Vec3::new(inset, 0.05, inset), max - Vec3::new(inset, 0.05, inset));
            (Arc::new(mesh), facade, core)
        })
        .collect();
    for ((mesh, facade, core), (lx, lz)) in built.into_iter().zip(&lots) {
        scene.add_object(&format!("building {lx},{lz}"), Shape::Mesh(mesh), facade, Affine3A::IDENTITY);
        occluders.push(Some(core));
    }

    World {
        name: "city".into(),
        cells: street_cells(n),
        portals: vec![],
        mirrors: vec![],
        occluders,
        path: street_walk(n, config.frames),
        scene,
    }
}

/// The walk: down the middle street at eye height, swaying a little (never looking exactly
/// along the street: see the rooms' walk for why).
fn street_walk(n: u32, frames: u32) -> Vec<prism_core::Camera> {
    let z = (n / 2) as f32 * PITCH + STREET * 0.5;
    let extent = n as f32 * PITCH + STREET;
    let (start, length) = (0.1 * extent, 0.45 * extent);
    let views = (0..frames).map(|f| {
        let t = f as f32 / frames.max(2).saturating_sub(1) as f32;
        let eye = Vec3::new(start + length * t, 1.7, z + 2.5 * (f as f32 * 0.13).sin());
        let yaw = 0.14 * (f as f32 * 0.21 + 0.4).sin();
        (eye, eye + Vec3::new(yaw.cos(), -0.01, yaw.sin()))
    });
    look_path(50.0, views)
}

/// PVS cells: the street grid cut at every block edge and half block (street segments and
/// crossings), from the ground to above eye height.
fn street_cells(n: u32) -> Vec<Cell> {
    let mut cuts = Vec::new();
    for k in 0..=n {
        let s = k as f32 * PITCH;
        cuts.push((s, true));
        if k < n {
            cuts.push((s + STREET, false));
            cuts.push((s + STREET + 0.5 * (PITCH - STREET), false));
        }
    }
    cuts.push((n as f32 * PITCH + STREET, false));
    // Interval i runs from cuts[i] to cuts[i + 1]; it is a street if it starts a street.
    let intervals: Vec<(f32, f32, bool)> = cuts.windows(2).map(|w| (w[0].0, w[1].0, w[0].1)).collect();
    let mut cells = Vec::new();
    for &(z0, z1, street_z) in &intervals {
        for &(x0, x1, street_x) in &intervals {
            if street_x || street_z {
                cells.push(Cell {
                    name: format!("street {x0},{z0}"),
                    bounds: Aabb::new(Vec3::new(x0, 0.0, z0), Vec3::new(x1, 4.0, z1)),
                    objects: vec![],
                });
            }
        }
    }
    cells
}

/// One building: four facades with recessed windows, a roof, and a few boxes on it.
fn building(min: Vec3, max: Vec3, facade: u32, m: &Materials, r: &mut Sampler) -> prism_core::Mesh {
    let mut b = MeshBuilder::new();
    let height = max.y - min.y;
    let floors = ((height - 0.4) / FLOOR).floor() as usize;
    let mut ys = vec![min.y];
    for f in 0..floors {
        ys.push(min.y + f as f32 * FLOOR + 0.9);
        ys.push(min.y + f as f32 * FLOOR + 2.5);
    }
    ys.push(max.y);
    let columns = |a: f32, b: f32, n: usize| {
        let mut v = vec![a];
        for k in 0..n {
            let c = a + (b - a) * (k as f32 + 0.5) / n as f32;
            v.push(c - 0.75);
            v.push(c + 0.75);
        }
        v.push(b);
        v
    };
    let windows = (((max.x - min.x) - 1.0) / 3.6).floor().max(1.0) as usize;
    let xs = columns(min.x, max.x, windows);
    let zs = columns(min.z, max.z, windows);
    // A window cell is (odd column, odd row).
    let window = |i: usize, j: usize| i % 2 == 1 && j % 2 == 1;
    let ns = ys.len();
    // (outward normal, along-facade axis coordinates, position of (u, y, inset)).
    type At<'a> = Box<dyn Fn(f32, f32, f32) -> Vec3 + 'a>;
    let facades: [(Vec3, &[f32], Vec3, At); 4] = [
        (Vec3::Z, &xs, Vec3::X, Box::new(|u, y, d| Vec3::new(u, y, max.z - d))),
        (Vec3::NEG_Z, &xs, Vec3::X, Box::new(|u, y, d| Vec3::new(u, y, min.z + d))),
        (Vec3::X, &zs, Vec3::Z, Box::new(|u, y, d| Vec3::new(max.x - d, y, u))),
        (Vec3::NEG_X, &zs, Vec3::Z, Box::new(|u, y, d| Vec3::new(min.x + d, y, u))),
    ];
    for (normal, us, along, at) in &facades {
        let p = |i: usize, j: usize| at(us[i], ys[j], 0.0);
        b.grid(us.len(), ns, p, *normal, |i, j| (!window(i, j)).then_some(facade));
        for j in 0..ns - 1 {
            for i in 0..us.len() - 1 {
                if !window(i, j) {
                    continue;
                }
                let (u0, u1, y0, y1) = (us[i], us[i + 1], ys[j], ys[j + 1]);
                let q = |u: f32, y: f32, d: f32| at(u, y, d);
                let d = RECESS;
                b.quad([q(u0, y0, d), q(u1, y0, d), q(u1, y1, d), q(u0, y1, d)], *normal, m.glass);
                b.quad([q(u0, y0, 0.0), q(u1, y0, 0.0), q(u1, y0, d), q(u0, y0, d)], Vec3::Y, facade);
                b.quad([q(u0, y1, 0.0), q(u1, y1, 0.0), q(u1, y1, d), q(u0, y1, d)], Vec3::NEG_Y, facade);
                b.quad([q(u0, y0, 0.0), q(u0, y1, 0.0), q(u0, y1, d), q(u0, y0, d)], *along, facade);
                b.quad([q(u1, y0, 0.0), q(u1, y1, 0.0), q(u1, y1, d), q(u1, y0, d)], -*along, facade);
            }
        }
    }
    // The roof shares the facades' top vertices: a grid of their columns.
    b.grid(xs.len(), zs.len(), |i, j| Vec3::new(xs[i], max.y, zs[j]), Vec3::Y, |_, _| Some(m.roof));
    for _ in 0..1 + (r.next_f32() * 2.5) as usize {
        let size = Vec3::new(1.5 + 3.0 * r.next_f32(), 1.0 + 2.5 * r.next_f32(), 1.5 + 3.0 * r.next_f32());
        let room = (max - min) - size - Vec3::splat(2.0);
        let at = Vec3::new(min.x + 1.0 + room.x * r.next_f32(), max.y, min.z + 1.0 + room.z * r.next_f32());
        b.open_box(at, at + size, m.plant);
    }
    b.finish()
}
