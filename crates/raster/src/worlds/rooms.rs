//! Six rooms in a 3 x 2 plan, joined by doors and an interior window, with a mirror: the
//! world of portal culling (Luebke and Georges 1995).
//!
//! ```text
//!  z=10 +-----------+-----------+-----------+
//!       |  room 3   |  room 4   |  room 5   |
//!       |          door       window        |
//!  z=5  +-----------+-----------+----door---+
//!       |  room 0   |  room 1   |  room 2   |
//!       |          door        door  mirror |
//!  z=0  +-----------+-----------+-----------+
//!      x=0         x=6         x=12        x=18
//! ```
//!
//! Rooms 0 and 3 share a closed wall, as do rooms 1 and 4: the only way from room 0 to room
//! 3 is all the way round. Walls are slabs 0.2 thick; each room owns the face of a slab on
//! its side, extended to the slab's middle at the corners so no seam can open there. The
//! reveals of a hole (the jambs) are one object listed in both rooms, and the floor and the
//! ceiling span the whole house, listed in every room. Portals are the holes' rectangles in
//! the middle plane of their slab.

use super::mesh::{MeshBuilder, sphere};
use super::{Cell, Mirror, Portal, World, look_path};
use glam::{Affine3A, Vec3};
use prism_core::{Aabb, Rgb};
use prism_scene::{Light, Material, RenderSettings, Scene, Shape};
use std::sync::Arc;

const ROOM_X: f32 = 6.0;
const ROOM_Z: f32 = 5.0;
const HEIGHT: f32 = 3.0;
/// Half the thickness of a wall.
const HALF: f32 = 0.1;

/// A hole through a slab: the slab is `x = at` (`along_x` false: the hole spans z) or
/// `z = at` (spans x); `lo..hi` along it, `y0..y1` up.
#[derive(Clone, Copy)]
struct Hole {
    along_x: bool,
    at: f32,
    lo: f32,
    hi: f32,
    y0: f32,
    y1: f32,
    rooms: [usize; 2],
}

const fn door(along_x: bool, at: f32, lo: f32, rooms: [usize; 2]) -> Hole {
    Hole { along_x, at, lo, hi: lo + 1.0, y0: 0.0, y1: 2.1, rooms }
}

const HOLES: [Hole; 5] = [
    door(false, 6.0, 2.0, [0, 1]),
    door(false, 12.0, 2.0, [1, 2]),
    door(true, 5.0, 14.5, [2, 5]),
    door(false, 6.0, 7.0, [3, 4]),
    Hole { along_x: false, at: 12.0, lo: 6.5, hi: 8.5, y0: 1.0, y1: 2.0, rooms: [4, 5] },
];

/// A wall face: the plane `x = at` (or `z = at`) facing `normal`, from `lo` to `hi` along it.
struct Face {
    along_x: bool,
    /// The slab's middle.
    slab: f32,
    /// Which side of the slab the face is on (-1 or 1).
    side: f32,
    lo: f32,
    hi: f32,
}

impl Face {
    fn plane(&self) -> f32 {
        self.slab + self.side * HALF
    }

    fn point(&self, u: f32, y: f32) -> Vec3 {
        if self.along_x { Vec3::new(u, y, self.plane()) } else { Vec3::new(self.plane(), y, u) }
    }

    fn normal(&self) -> Vec3 {
        if self.along_x { Vec3::new(0.0, 0.0, self.side) } else { Vec3::new(self.side, 0.0, 0.0) }
    }

    fn holes(&self) -> impl Iterator<Item = &'static Hole> + '_ {
        HOLES
            .iter()
            .filter(|h| h.along_x == self.along_x && h.at == self.slab && h.lo < self.hi && h.hi > self.lo)
    }

    /// The grid lines: every hole edge, so hole edges are cell edges.
    fn lines(&self) -> (Vec<f32>, Vec<f32>) {
        let mut us = vec![self.lo, self.hi];
        let mut ys = vec![0.0, HEIGHT];
        for h in self.holes() {
            us.extend([h.lo, h.hi]);
            ys.extend([h.y0, h.y1]);
        }
        let sort = |v: &mut Vec<f32>| {
            v.sort_by(f32::total_cmp);
            v.dedup();
        };
        sort(&mut us);
        sort(&mut ys);
        (us, ys)
    }

    fn mesh(&self, material: u32) -> prism_core::Mesh {
        let (us, ys) = self.lines();
        let mut b = MeshBuilder::new();
        let in_hole = |u: f32, y: f32| self.holes().any(|h| u > h.lo && u < h.hi && y > h.y0 && y < h.y1);
        b.grid(
            us.len(),
            ys.len(),
            |i, j| self.point(us[i], ys[j]),
            self.normal(),
            |i, j| (!in_hole(0.5 * (us[i] + us[i + 1]), 0.5 * (ys[j] + ys[j + 1]))).then_some(material),
        );
        b.finish()
    }
}

/// The four reveals (three for a door) of a hole, split where the slab's faces have grid
/// lines so their edges meet the faces' edges vertex for vertex.
fn jamb(h: &Hole, material: u32) -> prism_core::Mesh {
    let face = |side: f32| Face { along_x: h.along_x, slab: h.at, side, lo: h.lo - 1.0, hi: h.hi + 1.0 };
    let (near, far) = (face(-1.0), face(1.0));
    // Both faces of a slab between two aligned rooms have the same holes, so the same lines;
    // the grid of the face spanning a room's side is what the jamb must match.
    let (lo, hi) = if h.along_x {
        let i = (h.lo / ROOM_X).floor();
        (i * ROOM_X, (i + 1.0) * ROOM_X)
    } else {
        let j = (h.lo / ROOM_Z).floor();
        (j * ROOM_Z, (j + 1.0) * ROOM_Z)
    };
    let (us, ys) = Face { lo, hi, ..face(-1.0) }.lines();
    let us: Vec<f32> = us.into_iter().filter(|&u| u >= h.lo && u <= h.hi).collect();
    let ys: Vec<f32> = ys.into_iter().filter(|&y| y >= h.y0 && y <= h.y1).collect();
    let across = |f: &Face, u: f32, y: f32| f.point(u, y);
    let mut b = MeshBuilder::new();
    let along = if h.along_x { Vec3::X } else { Vec3::Z };
    for (u, facing) in [(h.lo, along), (h.hi, -along)] {
        for w in ys.windows(2) {
            let q = [
                across(&near, u, w[0]),
                across(&far, u, w[0]),
                across(&far, u, w[1]),
                across(&near, u, w[1]),
            ];
            b.quad(q, facing, material);
        }
    }
    let mut ends = vec![(h.y1, Vec3::NEG_Y)];
    if h.y0 > 0.0 {
        ends.push((h.y0, Vec3::Y));
    }
    for (y, facing) in ends {
        for w in us.windows(2) {
            let q = [
                across(&near, w[0], y),
                across(&far, w[0], y),
                across(&far, w[1], y),
                across(&near, w[1], y),
            ];
            b.quad(q, facing, material);
        }
    }
    b.finish()
}

pub fn rooms(frames: u32) -> World {
    let camera = super::pinhole(70.0, Vec3::new(1.5, 1.6, 2.5), Vec3::new(10.0, 1.5, 2.5));
    let mut scene = Scene {
        settings: RenderSettings { background: Rgb::ZERO, ambient: Rgb::splat(0.12), ..Default::default() },
        ..Scene::new("rooms", camera)
    };
    let wall_colours = [
        [0.8, 0.75, 0.6],
        [0.55, 0.7, 0.8],
        [0.75, 0.55, 0.55],
        [0.6, 0.75, 0.55],
        [0.7, 0.65, 0.8],
        [0.85, 0.8, 0.7],
    ];
    let walls: Vec<u32> = wall_colours
        .iter()
        .enumerate()
        .map(|(i, &c)| scene.add_material(Material::diffuse(&format!("wall {i}"), c.into())))
        .collect();
    let wood = scene.add_material(Material::diffuse("wood", Rgb::new(0.45, 0.3, 0.18)));
    let floor_m = scene.add_material(Material::diffuse("floor", Rgb::new(0.5, 0.45, 0.4)));
    let ceiling_m = scene.add_material(Material::diffuse("ceiling", Rgb::splat(0.9)));
    let jamb_m = scene.add_material(Material::diffuse("jamb", Rgb::splat(0.7)));
    let mirror_m =
        scene.add_material(Material { mirror: Rgb::ONE, ..Material::diffuse("mirror", Rgb::ZERO) });
    let ball_m: Vec<u32> = (0..6)
        .map(|i| {
            let h = std::f32::consts::TAU * i as f32 / 6.0;
            let c = Rgb::new(0.5 + 0.4 * h.cos(), 0.5 + 0.4 * (h + 2.1).cos(), 0.5 + 0.4 * (h + 4.2).cos());
            scene.add_material(Material {
                specular: Rgb::splat(0.4),
                shininess: 50.0,
                ..Material::diffuse(&format!("ball {i}"), c)
            })
        })
        .collect();

    let mut cells: Vec<Cell> = (0..6)
        .map(|r| {
            let (i, j) = ((r % 3) as f32, (r / 3) as f32);
            Cell {
                name: format!("room {r}"),
                bounds: Aabb::new(
                    Vec3::new(i * ROOM_X, 0.0, j * ROOM_Z),
                    Vec3::new((i + 1.0) * ROOM_X, HEIGHT, (j + 1.0) * ROOM_Z),
                ),
                objects: vec![],
            }
        })
        .collect();
    let mut add = |scene: &mut Scene,
                   cells: &mut Vec<Cell>,
                   name: &str,
                   mesh: prism_core::Mesh,
                   m: u32,
                   rooms: &[usize]| {
        let id = scene.objects.len() as u32;
        scene.add_object(name, Shape::Mesh(Arc::new(mesh)), m, Affine3A::IDENTITY);
        for &r in rooms {
            cells[r].objects.push(id);
        }
        id as usize
    };
    let all: Vec<usize> = (0..6).collect();
    let (w, d) = (3.0 * ROOM_X, 2.0 * ROOM_Z);
    let mut b = MeshBuilder::new();
    b.quad(
        [Vec3::ZERO, Vec3::new(w, 0.0, 0.0), Vec3::new(w, 0.0, d), Vec3::new(0.0, 0.0, d)],
        Vec3::Y,
        floor_m,
    );
    add(&mut scene, &mut cells, "floor", b.finish(), floor_m, &all);
    let mut b = MeshBuilder::new();
    let y = HEIGHT;
    b.quad(
        [Vec3::new(0.0, y, 0.0), Vec3::new(w, y, 0.0), Vec3::new(w, y, d), Vec3::new(0.0, y, d)],
        Vec3::NEG_Y,
        ceiling_m,
    );
    add(&mut scene, &mut cells, "ceiling", b.finish(), ceiling_m, &all);

    for r in 0..6 {
        let (i, j) = ((r % 3) as f32, (r / 3) as f32);
        let (x0, x1, z0, z1) = (i * ROOM_X, (i + 1.0) * ROOM_X, j * ROOM_Z, (j + 1.0) * ROOM_Z);
        let faces = [
            ("west", Face { along_x: false, slab: x0, side: 1.0, lo: z0, hi: z1 }),
            ("east", Face { along_x: false, slab: x1, side: -1.0, lo: z0, hi: z1 }),
            ("south", Face { along_x: true, slab: z0, side: 1.0, lo: x0, hi: x1 }),
            ("north", Face { along_x: true, slab: z1, side: -1.0, lo: x0, hi: x1 }),
        ];
        for (name, f) in &faces {
            add(&mut scene, &mut cells, &format!("room {r} {name} wall"), f.mesh(walls[r]), walls[r], &[r]);
        }
        furnish(&mut scene, &mut cells, &mut add, r, Vec3::new(x0, 0.0, z0), wood, ball_m[r]);
        scene.lights.push(Light::Point {
            position: Vec3::new(0.5 * (x0 + x1), HEIGHT - 0.3, 0.5 * (z0 + z1)),
            intensity: Rgb::splat(3.5),
        });
    }
    let mut portals = Vec::new();
    for (k, h) in HOLES.iter().enumerate() {
        add(&mut scene, &mut cells, &format!("jamb {k}"), jamb(h, jamb_m), jamb_m, &h.rooms);
        let p = |u: f32, y: f32| if h.along_x { Vec3::new(u, y, h.at) } else { Vec3::new(h.at, y, u) };
        portals.push(Portal {
            cells: h.rooms,
            polygon: vec![p(h.lo, h.y0), p(h.hi, h.y0), p(h.hi, h.y1), p(h.lo, h.y1)],
        });
    }
    // The mirror hangs 1 cm in front of room 2's east wall.
    let mx = 3.0 * ROOM_X - HALF - 0.01;
    let polygon =
        [Vec3::new(mx, 0.7, 1.5), Vec3::new(mx, 0.7, 3.5), Vec3::new(mx, 2.3, 3.5), Vec3::new(mx, 2.3, 1.5)];
    let mut b = MeshBuilder::new();
    b.quad(polygon, Vec3::NEG_X, mirror_m);
    let object = add(&mut scene, &mut cells, "mirror", b.finish(), mirror_m, &[2]);
    let mirrors = vec![Mirror { object, cell: 2, polygon, normal: Vec3::NEG_X }];

    let occluders = vec![None; scene.objects.len()];
    World { name: "rooms".into(), path: walk(frames), scene, cells, portals, mirrors, occluders }
}

/// A table with a ball on it, a cabinet, and a second ball on the floor, placed differently
/// in each room. Everything standing on the floor has no bottom face.
fn furnish(
    scene: &mut Scene,
    cells: &mut Vec<Cell>,
    add: &mut impl FnMut(&mut Scene, &mut Vec<Cell>, &str, prism_core::Mesh, u32, &[usize]) -> usize,
    r: usize,
    corner: Vec3,
    wood: u32,
    ball: u32,
) {
    let f = r as f32;
    let table = corner + Vec3::new(1.6 + 0.5 * (f * 1.7).sin().abs() * 2.0, 0.0, 1.4 + 0.4 * f % 1.5);
    let mut b = MeshBuilder::new();
    b.closed_box(table + Vec3::new(0.0, 0.72, 0.0), table + Vec3::new(1.6, 0.78, 0.9), wood);
    for (dx, dz) in [(0.05, 0.05), (1.45, 0.05), (0.05, 0.75), (1.45, 0.75)] {
        let leg = table + Vec3::new(dx, 0.0, dz);
        b.open_box(leg, leg + Vec3::new(0.1, 0.72, 0.1), wood);
    }
    add(scene, cells, &format!("room {r} table"), b.finish(), wood, &[r]);
    let on_table = table + Vec3::new(0.8, 0.78 + 0.25, 0.45);
    add(scene, cells, &format!("room {r} ball"), sphere(on_table, 0.25, 48, 24, ball), ball, &[r]);
    let mut b = MeshBuilder::new();
    let cab = corner + Vec3::new(0.2, 0.0, ROOM_Z - 0.2 - 0.6);
    b.open_box(cab, cab + Vec3::new(1.2, 1.1 + 0.15 * f, 0.5), wood);
    add(scene, cells, &format!("room {r} cabinet"), b.finish(), wood, &[r]);
    let rolled = corner + Vec3::new(ROOM_X - 0.8, 0.4, 1.0 + 0.5 * f % 3.0);
    add(scene, cells, &format!("room {r} floor ball"), sphere(rolled, 0.4, 64, 32, ball), ball, &[r]);
}

/// Room 0 to room 1 to room 2, a look in the mirror, north into room 5, and west through
/// the window into room 4. Key frames, eyes and targets interpolated between them.
fn walk(frames: u32) -> Vec<prism_core::Camera> {
    // Targets a little off the axes: a level camera looking straight down an axis sees the
    // boxes' edges exactly horizontal on the film, and an edge that then runs through a row
    // of pixel centres makes the z-buffer break depth ties between the faces meeting there.
    let keys: [(f32, Vec3, Vec3); 8] = [
        (0.0, Vec3::new(1.5, 1.6, 2.45), Vec3::new(10.0, 1.5, 2.8)),
        (10.0, Vec3::new(6.0, 1.6, 2.55), Vec3::new(14.0, 1.5, 2.2)),
        (20.0, Vec3::new(11.0, 1.6, 2.45), Vec3::new(18.0, 1.5, 2.75)),
        (26.0, Vec3::new(14.0, 1.6, 2.6), Vec3::new(18.0, 1.45, 2.35)),
        (32.0, Vec3::new(15.0, 1.6, 3.0), Vec3::new(15.4, 1.5, 10.0)),
        (42.0, Vec3::new(15.05, 1.6, 5.0), Vec3::new(14.8, 1.5, 12.0)),
        (50.0, Vec3::new(15.0, 1.6, 7.5), Vec3::new(6.0, 1.4, 7.9)),
        (59.0, Vec3::new(14.0, 1.6, 8.0), Vec3::new(4.0, 1.5, 7.2)),
    ];
    let views = (0..frames).map(|f| {
        let t = f as f32 * 59.0 / frames.max(2).saturating_sub(1) as f32;
        let k = keys.iter().rposition(|k| k.0 <= t).unwrap_or(0).min(keys.len() - 2);
        let (a, b) = (keys[k], keys[k + 1]);
        let s = ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
        (a.1.lerp(b.1, s), a.2.lerp(b.2, s))
    });
    look_path(70.0, views)
}
