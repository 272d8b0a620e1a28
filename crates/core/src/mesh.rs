//! The indexed triangle mesh every loader produces and every renderer consumes.

use crate::aabb::Aabb;
use crate::color::Rgb;
use crate::error::{CoreError, Result};
use glam::{Affine3A, Vec2, Vec3};

/// An indexed triangle mesh. Optional attributes are either empty or one per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (unit length), or empty for flat shading.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates, or empty.
    pub uvs: Vec<Vec2>,
    /// Per-vertex linear RGB colours, or empty.
    pub colors: Vec<Rgb>,
    /// Triangles as indices into the vertex arrays, counter-clockwise seen from the front.
    pub indices: Vec<[u32; 3]>,
    /// Per-triangle material slot (an index into the owner's material list), or empty.
    pub material_ids: Vec<u32>,
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// The three corner positions of triangle `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    pub fn bounds(&self) -> Aabb {
        self.positions.iter().fold(Aabb::EMPTY, |b, &p| b.union_point(p))
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.indices.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                0.5 * (b - a).cross(c - a).length() as f64
            })
            .sum()
    }

    /// Check the invariants every consumer relies on: finite coordinates, indices in range,
    /// attribute arrays empty or of vertex length. `what` names the source in the message.
    pub fn validate(&self, what: &str) -> Result<()> {
        let n = self.positions.len();
        let bad = |m: String| Err(CoreError::Invalid(format!("{what}: {m}")));
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return bad(format!("vertex {i} has a non-finite coordinate {:?}", self.positions[i]));
        }
        for (name, len) in
            [("normals", self.normals.len()), ("uvs", self.uvs.len()), ("colors", self.colors.len())]
        {
            if len != 0 && len != n {
                return bad(format!("{len} {name} for {n} vertices"));
            }
        }
        if let Some(i) = self.normals.iter().position(|p| !p.is_finite()) {
            return bad(format!("normal {i} is not finite"));
        }
        if let Some(i) = self.uvs.iter().position(|p| !p.is_finite()) {
            return bad(format!("uv {i} is not finite"));
        }
        for (t, tri) in self.indices.iter().enumerate() {
            if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
                return bad(format!("triangle {t} uses vertex {v}, but there are only {n} vertices"));
            }
        }
        if !self.material_ids.is_empty() && self.material_ids.len() != self.indices.len() {
            return bad(format!(
                "{} material ids for {} triangles",
                self.material_ids.len(),
                self.indices.len()
            ));
        }
        Ok(())
    }

    /// Replace the normals with area- and angle-weighted smooth vertex normals.
    ///
    /// Each triangle adds its unnormalised normal (length = twice its area) times the corner
    /// angle, so that a vertex's normal does not depend on how a flat region is triangulated.
    pub fn compute_smooth_normals(&mut self) {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.indices {
            let p = tri.map(|i| self.positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            if n.length_squared() == 0.0 {
                continue;
            }
            let n = n.normalize();
            for k in 0..3 {
                let e1 = p[(k + 1) % 3] - p[k];
                let e2 = p[(k + 2) % 3] - p[k];
                let angle = e1.angle_between(e2);
                if angle.is_finite() {
                    acc[tri[k] as usize] += n * angle;
                }
            }
        }
        self.normals = acc.into_iter().map(|n| n.try_normalize().unwrap_or(Vec3::Y)).collect();
    }

    /// Apply an affine transform to positions and (by the inverse transpose) normals.
    pub fn transform(&mut self, m: &Affine3A) {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        let nm = m.matrix3.inverse().transpose();
        for n in &mut self.normals {
            *n = Vec3::from(nm * glam::Vec3A::from(*n)).try_normalize().unwrap_or(*n);
        }
        if m.matrix3.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Append another mesh (its vertices and triangles), offsetting its indices and material
    /// ids. Attributes that only one side has are filled with defaults.
    pub fn append(&mut self, other: &Mesh, material_offset: u32) {
        let base = self.positions.len() as u32;
        let (had_n, had_uv, had_c) =
            (!self.normals.is_empty(), !self.uvs.is_empty(), !self.colors.is_empty());
        let nv_self = self.positions.len();
        fill(&mut self.normals, had_n || !other.normals.is_empty(), nv_self, Vec3::Y);
        fill(&mut self.uvs, had_uv || !other.uvs.is_empty(), nv_self, Vec2::ZERO);
        fill(&mut self.colors, had_c || !other.colors.is_empty(), nv_self, Rgb::ONE);
        self.positions.extend_from_slice(&other.positions);
        extend(&mut self.normals, &other.normals, other.positions.len(), Vec3::Y);
        extend(&mut self.uvs, &other.uvs, other.positions.len(), Vec2::ZERO);
        extend(&mut self.colors, &other.colors, other.positions.len(), Rgb::ONE);
        let nt_self = self.indices.len();
        // After an append every triangle has a material slot.
        self.material_ids.resize(nt_self, 0);
        if other.material_ids.is_empty() {
            self.material_ids.extend(std::iter::repeat_n(material_offset, other.indices.len()));
        } else {
            self.material_ids.extend(other.material_ids.iter().map(|m| m + material_offset));
        }
        self.indices.extend(other.indices.iter().map(|t| t.map(|i| i + base)));
    }
}

/// Edge-based topology of a triangle mesh: whether it is closed and manifold, and its Euler
/// characteristic and genus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topology {
    pub vertices: usize,
    pub edges: usize,
    pub faces: usize,
    /// Edges used by exactly one triangle (the mesh's border).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles, or twice in the same direction.
    pub bad_edges: usize,
    /// Connected components (by shared edges).
    pub components: usize,
    /// V - E + F over the vertices that triangles use.
    pub euler: i64,
}

impl Topology {
    /// Closed, consistently oriented 2-manifold: every edge used exactly twice, once each way.
    pub fn watertight(&self) -> bool {
        self.boundary_edges == 0 && self.bad_edges == 0
    }

    /// Total genus of a closed manifold: sum over components of (2 - chi_i) / 2.
    pub fn genus(&self) -> Option<i64> {
        self.watertight().then(|| (2 * self.components as i64 - self.euler) / 2)
    }
}

impl Mesh {
    pub fn topology(&self) -> Topology {
        use std::collections::HashMap;
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.indices.len() * 3);
        for t in &self.indices {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        let (mut edges, mut boundary, mut bad) = (0, 0, 0);
        for (&(a, b), &n) in &directed {
            let back = directed.get(&(b, a)).copied().unwrap_or(0);
            if a < b || back == 0 {
                edges += 1;
                match (n, back) {
                    (1, 1) => {}
                    (1, 0) | (0, 1) => boundary += 1,
                    _ => bad += 1,
                }
            }
        }
        // Components by union-find over vertices of shared triangles.
        let mut parent: Vec<u32> = (0..self.positions.len() as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        let mut used = vec![false; self.positions.len()];
        for t in &self.indices {
            for &v in t {
                used[v as usize] = true;
            }
            let a = find(&mut parent, t[0]);
            for &v in &t[1..] {
                let b = find(&mut parent, v);
                parent[b as usize] = a;
            }
        }
        let vertices = used.iter().filter(|&&u| u).count();
        let components = (0..self.positions.len() as u32)
            .filter(|&v| used[v as usize] && find(&mut parent, v) == v)
            .count();
        Topology {
            vertices,
            edges,
            faces: self.indices.len(),
            boundary_edges: boundary,
            bad_edges: bad,
            components,
            euler: vertices as i64 - edges as i64 + self.indices.len() as i64,
        }
    }
}

fn fill<T: Copy>(v: &mut Vec<T>, wanted: bool, n: usize, d: T) {
    if wanted && v.len() < n {
        v.resize(n, d);
    }
}

fn extend<T: Copy>(v: &mut Vec<T>, src: &[T], n: usize, d: T) {
    if v.is_empty() && src.is_empty() {
        return;
    }
    if src.is_empty() {
        v.extend(std::iter::repeat_n(d, n));
    } else {
        v.extend_from_slice(src);
    }
}

/// A closed unit icosphere (radius 1, centred at the origin) with `subdivisions` levels of
/// 4-to-1 splitting; shared vertices, so edges are exactly shared between triangles.
pub fn icosphere(subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| Vec3::from(p).normalize())
    .collect();
    let mut indices: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(indices.len() * 4);
        for [a, b, c] in indices {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        indices = next;
    }
    let normals = positions.clone();
    Mesh { positions, normals, indices, ..Default::default() }
}

/// The axis-aligned cube [-1, 1]^3 as 12 triangles with flat faces and outward normals
/// (24 vertices, so normals and uvs are per face), as Mitsuba's `cube` shape.
pub fn cube() -> Mesh {
    let mut m = Mesh::default();
    // (normal, u axis, v axis) per face; corners = n + s*u + t*v.
    let faces = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    for (n, u, v) in faces {
        let base = m.positions.len() as u32;
        for (s, t) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.positions.push(n + u * s + v * t);
            m.normals.push(n);
            m.uvs.push(Vec2::new((s + 1.0) * 0.5, (t + 1.0) * 0.5));
        }
        m.indices.push([base, base + 1, base + 2]);
        m.indices.push([base, base + 2, base + 3]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_is_closed_and_round() {
        let m = icosphere(3);
        assert_eq!(m.triangle_count(), 20 * 64);
        // Closed 2-manifold: every edge is used exactly twice, once in each direction.
        let mut edges = std::collections::HashMap::new();
        for t in &m.indices {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1));
        }
        // Euler characteristic of a sphere.
        let (v, e, f) = (m.vertex_count() as i64, edges.len() as i64 / 2, m.triangle_count() as i64);
        assert_eq!(v - e + f, 2);
        let area = m.area();
        assert!((area - 4.0 * std::f64::consts::PI).abs() < 0.05 * 4.0 * std::f64::consts::PI);
        assert!(m.validate("icosphere").is_ok());
    }

    #[test]
    fn topology_of_closed_and_open_meshes() {
        let t = icosphere(2).topology();
        assert!(t.watertight());
        assert_eq!((t.euler, t.components, t.genus()), (2, 1, Some(0)));
        let mut open = icosphere(1);
        open.indices.pop();
        let t = open.topology();
        assert_eq!(t.boundary_edges, 3);
        assert!(!t.watertight() && t.genus().is_none());
        // The cube has 24 split vertices (one per face corner): its faces are not joined.
        assert_eq!(cube().topology().components, 6);
    }

    #[test]
    fn cube_faces_point_out() {
        let m = cube();
        assert_eq!(m.triangle_count(), 12);
        assert!((m.area() - 24.0).abs() < 1e-5);
        for i in 0..12 {
            let [a, b, c] = m.triangle(i);
            let n = (b - a).cross(c - a);
            let centre = (a + b + c) / 3.0;
            assert!(n.dot(centre) > 0.0, "triangle {i} faces inward");
        }
    }

    #[test]
    fn validate_catches_bad_meshes() {
        let mut m = cube();
        m.indices.push([0, 1, 99]);
        assert!(m.validate("x").unwrap_err().to_string().contains("vertex 99"));
        let mut m = cube();
        m.positions[3].x = f32::NAN;
        assert!(m.validate("x").is_err());
        let mut m = cube();
        m.uvs.pop();
        assert!(m.validate("x").is_err());
    }

    #[test]
    fn smooth_normals_of_sphere_point_out() {
        let mut m = icosphere(2);
        m.normals.clear();
        m.compute_smooth_normals();
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(p.normalize().dot(*n) > 0.99);
        }
    }

    #[test]
    fn transform_and_append() {
        let mut a = cube();
        let mirror = Affine3A::from_scale(Vec3::new(-2.0, 1.0, 1.0));
        a.transform(&mirror);
        for i in 0..12 {
            let [p, q, r] = a.triangle(i);
            assert!((q - p).cross(r - p).dot((p + q + r) / 3.0) > 0.0, "mirroring must keep faces outward");
        }
        let mut b = Mesh::default();
        b.append(&a, 0);
        b.append(&cube(), 1);
        assert_eq!(b.triangle_count(), 24);
        assert_eq!(b.material_ids.len(), 24);
        assert_eq!(b.material_ids[23], 1);
        assert!(b.validate("b").is_ok());
    }
}
