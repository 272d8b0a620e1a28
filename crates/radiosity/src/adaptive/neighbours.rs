//! Which elements touch along an edge, in the same plane: what gradient refinement compares.
//!
//! Unequal subdivision leaves T-junctions (one large element beside two or four small ones),
//! so neighbours are not found by matching whole edges but by collinear overlap: two edges
//! are neighbours if they lie on one line and share a stretch of positive length. Every such
//! pair has an endpoint of one lying on the other, so a spatial hash of edge endpoints finds
//! the candidates: each edge looks up the endpoints in the cells its box covers.

use glam::Vec3;
use prism_core::sampling::mix64;
use rayon::prelude::*;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::hierarchy::Discrete;
use crate::surface::Polygon;

/// Neighbour lists, one per element, each sorted by element index, with the length of edge
/// each neighbour shares.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Neighbours {
    start: Vec<u32>,
    list: Vec<u32>,
    shared: Vec<f32>,
}

/// Normals closer than this (cosine) count as the same plane's.
const SAME_PLANE_COS: f32 = 0.9995;

impl Neighbours {
    /// The neighbours of a discretisation's elements.
    pub fn of_discrete(d: &Discrete) -> Neighbours {
        Neighbours::new(&d.polygon, &d.normal)
    }

    /// Neighbours among `polygons`, whose normals are `normals`: polygons facing the same
    /// way that share part of an edge and lie on opposite sides of it.
    pub fn new(polygons: &[Polygon], normals: &[Vec3]) -> Neighbours {
        assert_eq!(polygons.len(), normals.len(), "one normal per polygon");
        let mut edges: Vec<(u32, Vec3, Vec3)> = Vec::with_capacity(polygons.len() * 4);
        for (e, p) in polygons.iter().enumerate() {
            let v = p.vertices();
            for k in 0..v.len() {
                let (a, b) = (v[k], v[(k + 1) % v.len()]);
                if a != b {
                    edges.push((e as u32, a, b));
                }
            }
        }
        let mut out = Neighbours { start: vec![0; polygons.len() + 1], ..Default::default() };
        if edges.is_empty() {
            return out;
        }
        let scale = edges.iter().map(|e| e.1.abs().max(e.2.abs()).max_element()).fold(0.0f32, f32::max);
        let abs_tol = 4e-6 * scale;
        let centres: Vec<Vec3> = polygons.iter().map(Polygon::centroid).collect();
        let grid = Grid::new(&edges, abs_tol);
        // Each edge looks for endpoints of other elements' edges lying on it; a pair is kept
        // once, as (lower, higher) element.
        let mut found: Vec<(u64, f32)> = edges
            .par_chunks(4096)
            .enumerate()
            .flat_map_iter(|(chunk, part)| {
                let mut pairs = Vec::new();
                for (k, &(ea, a0, a1)) in part.iter().enumerate() {
                    let i = chunk * 4096 + k;
                    let len = a0.distance(a1);
                    let (u, tol) = ((a1 - a0) / len, abs_tol + 1e-5 * len);
                    let na = normals[ea as usize];
                    let mut test = |id: u32| {
                        let j = (id / 2) as usize;
                        let (eb, b0, b1) = edges[j];
                        let q = if id % 2 == 0 { b0 } else { b1 };
                        if eb == ea
                            || j == i
                            || !on_segment(q, a0, u, len, tol)
                            || na.dot(normals[eb as usize]) <= SAME_PLANE_COS
                            || !opposite_sides(centres[ea as usize], centres[eb as usize], a0, a1, na)
                        {
                            return;
                        }
                        if let Some(shared) = overlap(a0, a1, b0, b1, abs_tol) {
                            let (e, f) = (ea.min(eb) as u64, ea.max(eb) as u64);
                            pairs.push(((e << 32) | f, shared));
                        }
                    };
                    // A long edge is walked in pieces about a cell long, so a diagonal one
                    // looks into the cells along it, not into every cell of its box.
                    let pieces = ((len / grid.cell).ceil() as usize).clamp(1, 1 << 20);
                    for piece in 0..pieces {
                        let p0 = a0.lerp(a1, piece as f32 / pieces as f32);
                        let p1 = a0.lerp(a1, (piece + 1) as f32 / pieces as f32);
                        grid.endpoints_in(p0.min(p1) - tol, p0.max(p1) + tol, &mut test);
                    }
                }
                pairs
            })
            .collect();
        found.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        found.dedup_by_key(|p| p.0);
        // Both directions, grouped by element.
        let mut both: Vec<(u64, f32)> = Vec::with_capacity(found.len() * 2);
        for &(k, len) in &found {
            both.push((k, len));
            both.push((k.rotate_left(32), len));
        }
        both.sort_unstable_by_key(|p| p.0);
        let mut counts = vec![0u32; polygons.len()];
        for &(k, _) in &both {
            counts[(k >> 32) as usize] += 1;
        }
        for (e, &c) in counts.iter().enumerate() {
            out.start[e + 1] = out.start[e] + c;
        }
        out.list = both.iter().map(|p| p.0 as u32).collect();
        out.shared = both.iter().map(|p| p.1).collect();
        out
    }

    /// The neighbours of element `e`, by increasing index.
    pub fn of(&self, e: usize) -> &[u32] {
        &self.list[self.start[e] as usize..self.start[e + 1] as usize]
    }

    /// How much edge `e` shares with each of [`Neighbours::of`]`(e)`.
    pub fn shared(&self, e: usize) -> &[f32] {
        &self.shared[self.start[e] as usize..self.start[e + 1] as usize]
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of neighbour pairs (each counted once).
    pub fn pairs(&self) -> usize {
        self.list.len() / 2
    }
}

/// Edge endpoints hashed into cubic cells about one typical edge long, so most edges look
/// into a few cells holding a few endpoints each.
struct Grid {
    cell: f32,
    /// (cell, endpoint) sorted by cell; endpoint `2i` / `2i + 1` is edge `i`'s first / second.
    points: Vec<(u64, u32)>,
    /// Where each occupied cell's run of `points` is.
    runs: HashMap<u64, (u32, u32), BuildHasherDefault<KeyHasher>>,
}

impl Grid {
    fn new(edges: &[(u32, Vec3, Vec3)], abs_tol: f32) -> Grid {
        let mut lengths: Vec<f32> = edges.iter().map(|e| e.1.distance(e.2)).collect();
        let mid = lengths.len() / 2;
        let median = *lengths.select_nth_unstable_by(mid, f32::total_cmp).1;
        let cell = median.max(abs_tol * 16.0).max(f32::MIN_POSITIVE);
        let mut grid = Grid { cell, points: Vec::with_capacity(edges.len() * 2), runs: HashMap::default() };
        for (i, e) in edges.iter().enumerate() {
            grid.points.push((pack(grid.key(e.1)), 2 * i as u32));
            grid.points.push((pack(grid.key(e.2)), 2 * i as u32 + 1));
        }
        grid.points.sort_unstable();
        let mut i = 0;
        while i < grid.points.len() {
            let k = grid.points[i].0;
            let j = i + grid.points[i..].partition_point(|p| p.0 == k);
            grid.runs.insert(k, (i as u32, j as u32));
            i = j;
        }
        grid
    }

    /// The cell of `p`. The grid is offset by an odd fraction of a cell so that geometry on
    /// round coordinates (walls at -1, elements at multiples of the size) is not on cell
    /// walls, where the tolerance would make every edge look into twice the cells each way.
    fn key(&self, p: Vec3) -> [i64; 3] {
        (p / self.cell + GRID_OFFSET).floor().to_array().map(|x| x.clamp(-CELL_RANGE, CELL_RANGE) as i64)
    }

    /// Calls `f` with every endpoint in the cells meeting the box `lo`..`hi`.
    fn endpoints_in(&self, lo: Vec3, hi: Vec3, f: &mut impl FnMut(u32)) {
        let (lo, hi) = (self.key(lo), self.key(hi));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    if let Some(&(r0, r1)) = self.runs.get(&pack([x, y, z])) {
                        for &(_, id) in &self.points[r0 as usize..r1 as usize] {
                            f(id);
                        }
                    }
                }
            }
        }
    }
}

/// A cell's coordinates in one `u64`, 21 bits each.
fn pack(k: [i64; 3]) -> u64 {
    k.iter().fold(0u64, |acc, &c| (acc << 21) | (c + CELL_RANGE as i64) as u64)
}

/// Whether `q` lies within `tol` of the segment from `a` along unit `u` for `len`.
#[inline]
fn on_segment(q: Vec3, a: Vec3, u: Vec3, len: f32, tol: f32) -> bool {
    let w = q - a;
    let s = w.dot(u);
    s >= -tol && s <= len + tol && w.length_squared() - s * s <= tol * tol
}

/// The length two segments share, if they lie on one line and share more than rounding.
fn overlap(a0: Vec3, a1: Vec3, b0: Vec3, b1: Vec3, abs_tol: f32) -> Option<f32> {
    let len = a0.distance(a1);
    let u = (a1 - a0) / len;
    let tol = abs_tol + 1e-5 * len.max(b0.distance(b1));
    let off = |p: Vec3| (p - a0 - u * (p - a0).dot(u)).length();
    if off(b0) > tol || off(b1) > tol {
        return None;
    }
    let (s0, s1) = ((b0 - a0).dot(u), (b1 - a0).dot(u));
    let shared = s0.max(s1).min(len) - s0.min(s1).max(0.0);
    (shared > tol).then_some(shared)
}

/// Whether two centroids lie on opposite sides of the line `a`-`b` in the plane of normal `n`.
fn opposite_sides(p: Vec3, q: Vec3, a: Vec3, b: Vec3, n: Vec3) -> bool {
    let side = n.cross(b - a);
    (p - a).dot(side) * (q - a).dot(side) < 0.0
}

/// Fraction of a cell the grid is shifted by (irrational-looking, so rarely met by chance).
const GRID_OFFSET: f32 = 0.381_966;

/// Cell coordinates are clamped to 21 bits each way so a cell packs into a `u64`; far-out
/// cells merge, which costs candidates, never correctness.
const CELL_RANGE: f32 = 1_048_575.0;

/// A hasher for packed cell keys: one strong mix instead of SipHash's rounds.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = mix64(self.0 ^ b as u64);
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = mix64(self.0 ^ x);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn square(x: f32, y: f32, s: f32) -> Polygon {
        let c = [
            Vec3::new(x, y, 0.0),
            Vec3::new(x + s, y, 0.0),
            Vec3::new(x + s, y + s, 0.0),
            Vec3::new(x, y + s, 0.0),
        ];
        Polygon { corners: c, uvs: [Vec2::ZERO; 4], count: 4 }
    }

    #[test]
    fn squares_in_a_row_touch_their_neighbours_only() {
        let p: Vec<Polygon> = (0..4).map(|i| square(i as f32, 0.0, 1.0)).collect();
        let n = Neighbours::new(&p, &[Vec3::Z; 4]);
        assert_eq!(n.of(0), &[1]);
        assert_eq!(n.of(1), &[0, 2]);
        assert_eq!(n.of(3), &[2]);
        assert_eq!(n.pairs(), 3);
        assert!(n.shared(1).iter().all(|&l| (l - 1.0).abs() < 1e-6));
    }

    #[test]
    fn a_long_diagonal_edge_finds_the_small_elements_along_it() {
        // An 8 x 8 square with eight unit squares along its top, all turned 30 degrees so
        // the edges are diagonal in the grid, and a crowd of tiny squares far away making
        // the grid's cells tiny.
        let turn = glam::Quat::from_rotation_z(std::f32::consts::FRAC_PI_6);
        let mut p = vec![square(0.0, 0.0, 8.0)];
        p.extend((0..8).map(|i| square(i as f32, 8.0, 1.0)));
        p.extend((0..400).map(|i| square(20.0 + (i % 20) as f32 * 0.05, (i / 20) as f32 * 0.05, 0.05)));
        for q in &mut p {
            q.corners = q.corners.map(|c| turn * c);
        }
        let n = Neighbours::new(&p, &vec![Vec3::Z; p.len()]);
        assert_eq!(n.of(0), &[1, 2, 3, 4, 5, 6, 7, 8]);
        assert!(n.shared(0).iter().all(|&l| (l - 1.0).abs() < 1e-4), "{:?}", n.shared(0));
        assert_eq!(n.of(1), &[0, 2]);
    }

    #[test]
    fn corners_and_opposite_faces_are_not_neighbours() {
        // Diagonal squares meet at a point only; a back-to-back copy faces the other way.
        let p = [square(0.0, 0.0, 1.0), square(1.0, 1.0, 1.0), square(1.0, 0.0, 1.0)];
        let n = Neighbours::new(&p, &[Vec3::Z, Vec3::Z, Vec3::NEG_Z]);
        assert_eq!(n.pairs(), 0);
    }
}
