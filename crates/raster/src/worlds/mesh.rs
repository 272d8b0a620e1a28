//! Mesh building for the test worlds: welded vertices and grids without T-junctions.
//!
//! Culling is checked by comparing images pixel for pixel with and without it. A crack
//! between two triangles (a T-junction: an edge of one ending in the middle of another's)
//! lets a pixel centre see whatever lies behind the surface, and that may be a back face
//! or a hidden object that culling rightly drops: the images would differ for a reason that
//! is not culling's fault. So every surface here is built from grids whose neighbouring
//! cells share their corner vertices exactly, welded by their bit patterns.

use glam::{Vec2, Vec3};
use prism_core::Mesh;
use std::collections::HashMap;

/// Accumulates a mesh, welding equal positions and fixing each face's winding from an
/// outward direction (counter-clockwise seen from outside).
#[derive(Default)]
pub struct MeshBuilder {
    mesh: Mesh,
    weld: HashMap<[u32; 3], u32>,
}

impl MeshBuilder {
    pub fn new() -> Self {
        MeshBuilder::default()
    }

    pub fn vertex(&mut self, p: Vec3) -> u32 {
        let key = p.to_array().map(f32::to_bits);
        let next = self.mesh.positions.len() as u32;
        *self.weld.entry(key).or_insert_with(|| {
            self.mesh.positions.push(p);
            next
        })
    }

    /// Triangle (a, b, c) wound to face `outward`, with per-triangle material `m`.
    pub fn triangle(&mut self, p: [Vec3; 3], outward: Vec3, m: u32) {
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        if n.length_squared() == 0.0 {
            return;
        }
        let [a, b, c] = p.map(|q| self.vertex(q));
        self.mesh.indices.push(if n.dot(outward) >= 0.0 { [a, b, c] } else { [a, c, b] });
        self.mesh.material_ids.push(m);
    }

    /// Quad a-b-c-d (in order around it) facing `outward`.
    pub fn quad(&mut self, q: [Vec3; 4], outward: Vec3, m: u32) {
        self.triangle([q[0], q[1], q[2]], outward, m);
        self.triangle([q[0], q[2], q[3]], outward, m);
    }

    /// A box without its bottom face (it stands on something).
    pub fn open_box(&mut self, min: Vec3, max: Vec3, m: u32) {
        let c = (min + max) * 0.5;
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let (a, b) = (min, max);
        let faces = [
            [p(b.x, a.y, a.z), p(b.x, b.y, a.z), p(b.x, b.y, b.z), p(b.x, a.y, b.z)],
            [p(a.x, a.y, a.z), p(a.x, a.y, b.z), p(a.x, b.y, b.z), p(a.x, b.y, a.z)],
            [p(a.x, b.y, a.z), p(a.x, b.y, b.z), p(b.x, b.y, b.z), p(b.x, b.y, a.z)],
            [p(a.x, a.y, b.z), p(b.x, a.y, b.z), p(b.x, b.y, b.z), p(a.x, b.y, b.z)],
            [p(a.x, a.y, a.z), p(a.x, b.y, a.z), p(b.x, b.y, a.z), p(b.x, a.y, a.z)],
        ];
        for f in faces {
            let centre = (f[0] + f[2]) * 0.5;
            self.quad(f, centre - c, m);
        }
    }

    /// A closed box.
    pub fn closed_box(&mut self, min: Vec3, max: Vec3, m: u32) {
        self.open_box(min, max, m);
        let p = |x: f32, z: f32| Vec3::new(x, min.y, z);
        self.quad([p(min.x, min.z), p(max.x, min.z), p(max.x, max.z), p(min.x, max.z)], Vec3::NEG_Y, m);
    }

    /// A planar grid `at(i, j)` over `cols` x `rows` cell corners facing `outward`; cell
    /// (i, j) is drawn with `cell(i, j)`'s material, or left out (a hole) for `None`.
    pub fn grid(
        &mut self,
        cols: usize,
        rows: usize,
        at: impl Fn(usize, usize) -> Vec3,
        outward: Vec3,
        cell: impl Fn(usize, usize) -> Option<u32>,
    ) {
        for j in 0..rows - 1 {
            for i in 0..cols - 1 {
                if let Some(m) = cell(i, j) {
                    self.quad([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], outward, m);
                }
            }
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.mesh.indices.len()
    }

    pub fn finish(self) -> Mesh {
        self.mesh
    }
}

/// A closed UV sphere with smooth normals: one vertex per pole and longitudes that wrap by
/// index (no duplicated seam, so it is watertight).
pub fn sphere(center: Vec3, radius: f32, slices: u32, stacks: u32, material: u32) -> Mesh {
    let mut m = Mesh::default();
    let ring = |j: u32, i: u32| {
        let theta = std::f32::consts::PI * j as f32 / stacks as f32;
        let phi = std::f32::consts::TAU * (i % slices) as f32 / slices as f32;
        Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    let mut push = |n: Vec3, uv: Vec2| {
        m.positions.push(center + n * radius);
        m.normals.push(n);
        m.uvs.push(uv);
    };
    push(Vec3::Y, Vec2::new(0.5, 0.0));
    for j in 1..stacks {
        for i in 0..slices {
            push(ring(j, i), Vec2::new(i as f32 / slices as f32, j as f32 / stacks as f32));
        }
    }
    push(Vec3::NEG_Y, Vec2::new(0.5, 1.0));
    let south = m.positions.len() as u32 - 1;
    let at = |j: u32, i: u32| 1 + (j - 1) * slices + i % slices;
    for i in 0..slices {
        m.indices.push([0, at(1, i + 1), at(1, i)]);
        m.indices.push([south, at(stacks - 1, i), at(stacks - 1, i + 1)]);
        for j in 1..stacks - 1 {
            let (a, b, c, d) = (at(j, i), at(j, i + 1), at(j + 1, i + 1), at(j + 1, i));
            m.indices.push([a, b, c]);
            m.indices.push([a, c, d]);
        }
    }
    m.material_ids = vec![material; m.indices.len()];
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_and_boxes_are_closed_and_face_out() {
        let s = sphere(Vec3::new(1.0, 2.0, 3.0), 2.0, 24, 12, 0);
        assert!(s.topology().watertight());
        for i in 0..s.triangle_count() {
            let [a, b, c] = s.triangle(i);
            let n = (b - a).cross(c - a);
            assert!(n.dot((a + b + c) / 3.0 - Vec3::new(1.0, 2.0, 3.0)) > 0.0);
        }
        let mut b = MeshBuilder::new();
        b.closed_box(Vec3::ZERO, Vec3::ONE, 0);
        let m = b.finish();
        assert_eq!((m.triangle_count(), m.vertex_count()), (12, 8));
        assert!(m.topology().watertight());
    }
}
