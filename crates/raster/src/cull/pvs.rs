//! Potentially visible sets (section 12.4): for each cell of the world, the objects that can
//! be seen from somewhere in it, found ahead of time; at run time the camera's cell is
//! looked up and everything else is dropped.
//!
//! The sets are *sampled*: rays from random points of the cell in random directions, each
//! stopped by the first blocker it meets (an object's occluder box, or the triangles of
//! objects without one), and every object whose bounding box the ray enters before that is
//! marked. An object seen only through gaps no ray happened to pass is missed; the tests
//! measure how often that changes a pixel on the camera paths. A set is computed the first
//! time its cell is needed (an offline step in a real engine; [`Pvs::precompute`] does it
//! for a whole camera path before timing).

use super::bvh::ObjectBvh;
use crate::scene::RasterScene;
use crate::worlds::World;
use glam::Vec3A;
use prism_accel::Bvh;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::Triangle;
use prism_core::{Aabb, Ray};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Rays per cell unless told otherwise.
pub const RAYS_PER_CELL: u32 = 65536;

/// What stops a PVS ray: boxes `0..boxes.len()`, then triangles.
struct Blockers {
    bvh: Bvh,
    boxes: Vec<Aabb>,
    triangles: Vec<Triangle>,
}

impl Blockers {
    fn new(world: &World, rs: &RasterScene) -> Blockers {
        let mut boxes = Vec::new();
        let mut triangles = Vec::new();
        for (o, obj) in rs.objects.iter().enumerate() {
            match world.occluders.get(o).copied().flatten() {
                Some(b) => boxes.push(b),
                None => {
                    triangles.extend(obj.triangles.clone().map(|t| Triangle { v: rs.positions(t as usize) }))
                }
            }
        }
        let bounds: Vec<Aabb> = boxes
            .iter()
            .copied()
            .chain(triangles.iter().map(|t| t.v.iter().fold(Aabb::EMPTY, |b, &p| b.union_point(p))))
            .collect();
        Blockers { bvh: Bvh::build(&bounds), boxes, triangles }
    }

    /// Distance to the first blocker along `ray` (infinite if none).
    fn first(&self, ray: &Ray) -> f32 {
        let inv = ray.dir.recip();
        let n = self.boxes.len() as u32;
        let hit = self.bvh.closest_hit(ray, |p, r| {
            if p < n {
                self.boxes[p as usize].intersect(r, inv).map(|(t, _)| t)
            } else {
                self.triangles[(p - n) as usize].intersect(r).map(|h| h.t)
            }
        });
        hit.map_or(f32::INFINITY, |(_, t)| t)
    }
}

/// The cells' sets, as bit sets over the scene's objects.
pub struct Pvs {
    pub rays_per_cell: u32,
    sets: Vec<Option<Vec<u64>>>,
    blockers: Option<Blockers>,
    /// Time spent building blockers and sets so far.
    pub build_time: Duration,
}

impl Pvs {
    pub fn new(cells: usize, rays_per_cell: u32) -> Pvs {
        Pvs { rays_per_cell, sets: vec![None; cells], blockers: None, build_time: Duration::ZERO }
    }

    pub fn is_built(&self, cell: usize) -> bool {
        self.sets.get(cell).is_some_and(|s| s.is_some())
    }

    /// The set of `cell` (built now if it was not).
    pub fn set(&mut self, cell: usize, world: &World, rs: &RasterScene, bvh: &ObjectBvh) -> &[u64] {
        if !self.is_built(cell) {
            let start = Instant::now();
            let blockers = self.blockers.get_or_insert_with(|| Blockers::new(world, rs));
            let set = sample(blockers, &world.cells[cell].bounds, cell, self.rays_per_cell, rs, bvh);
            self.sets[cell] = Some(set);
            self.build_time += start.elapsed();
        }
        self.sets[cell].as_deref().unwrap_or(&[])
    }

    /// Build the sets of every cell the cameras are in.
    pub fn precompute(
        &mut self,
        world: &World,
        rs: &RasterScene,
        bvh: &ObjectBvh,
        eyes: impl Iterator<Item = Vec3A>,
    ) {
        for e in eyes {
            for c in 0..world.cells.len() {
                if world.cells[c].bounds.contains(e) {
                    self.set(c, world, rs, bvh);
                }
            }
        }
    }
}

/// Cast the rays of one cell.
fn sample(b: &Blockers, cell: &Aabb, id: usize, rays: u32, rs: &RasterScene, bvh: &ObjectBvh) -> Vec<u64> {
    let words = rs.objects.len().div_ceil(64);
    let bounds: Vec<Aabb> = rs.objects.iter().map(|o| o.bounds).collect();
    (0..rays)
        .into_par_iter()
        .fold(
            || (vec![0u64; words], Vec::new()),
            |(mut set, mut stack), i| {
                let mut s = Sampler::new(0x5eed, id as u64, i as u64);
                let u = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32());
                let origin = cell.min + (cell.max - cell.min) * u;
                let ray = Ray::new(origin, uniform_sphere(s.next_2d()));
                let t = b.first(&ray);
                bvh.along_ray(&bounds, &ray, t, &mut stack, |o| set[o as usize / 64] |= 1 << (o % 64));
                (set, stack)
            },
        )
        .map(|(set, _)| set)
        .reduce(|| vec![0u64; words], |a, b| a.iter().zip(&b).map(|(x, y)| x | y).collect())
}

/// Whether object `o` is in `set`.
#[inline]
pub fn contains(set: &[u64], o: usize) -> bool {
    set.get(o / 64).is_some_and(|w| w & (1 << (o % 64)) != 0)
}
