//! Analytic shapes as triangle meshes, in their local frame.
//!
//! A rasterizer only draws triangles, so every shape of section 7 is turned into a mesh once.
//! The meshes keep the ray tracer's texture parameterisation (the `uv` each shape's
//! `intersect` reports) and exact per-vertex normals, so textures line up and Gouraud/Phong
//! shading sees the true surface orientation. Triangles wind counter-clockwise seen from
//! outside (the outward normal is their right-hand-rule normal): the winding is what tells a
//! rasterizer the front of a one-sided surface.

use glam::{Vec2, Vec3, Vec3A};
use prism_core::Mesh;
use prism_core::shape::{Cone, Cylinder, orthonormal_basis};
use std::f32::consts::{PI, TAU};

/// How finely curved shapes are cut into triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tessellation {
    /// Sphere meridians (columns); the silhouette of a sphere of r pixels is off by at most
    /// r (1 - cos(pi / slices)).
    pub sphere_slices: u32,
    /// Sphere parallels (rows from pole to pole).
    pub sphere_stacks: u32,
    /// Segments around cylinders, cones and discs.
    pub segments: u32,
    /// Rows along the side of a cylinder or cone (more rows help Gouraud shading under point
    /// lights; the geometry is exact with one).
    pub side_rows: u32,
    /// Half the side of the square that stands for an infinite plane; `None`: 1000 times the
    /// size of the rest of the scene (and the camera position), so the horizon is within a
    /// fraction of a pixel of the ray tracer's.
    pub plane_extent: Option<f32>,
}

impl Default for Tessellation {
    fn default() -> Self {
        Tessellation { sphere_slices: 32, sphere_stacks: 16, segments: 48, side_rows: 4, plane_extent: None }
    }
}

/// Accumulates vertices and triangles, fixing each triangle's winding against a known
/// outward direction so that no shape has to get its index order right by hand.
#[derive(Default)]
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        self.mesh.positions.push(p);
        self.mesh.normals.push(n);
        self.mesh.uvs.push(uv);
        self.mesh.positions.len() as u32 - 1
    }

    /// Add triangle (a, b, c), wound so its normal points along `outward`; degenerate
    /// triangles (a pole's fan corner) are dropped.
    fn triangle(&mut self, a: u32, b: u32, c: u32, outward: Vec3) {
        let p = |i: u32| self.mesh.positions[i as usize];
        let n = (p(b) - p(a)).cross(p(c) - p(a));
        if n.length_squared() == 0.0 || !n.is_finite() {
            return;
        }
        self.mesh.indices.push(if n.dot(outward) >= 0.0 { [a, b, c] } else { [a, c, b] });
    }

    /// Add the quad a-b-c-d (in order around it) as two triangles.
    fn quad(&mut self, [a, b, c, d]: [u32; 4], outward: Vec3) {
        self.triangle(a, b, c, outward);
        self.triangle(a, c, d, outward);
    }

    fn finish(self) -> Mesh {
        self.mesh
    }
}

/// A UV sphere: `stacks` rows between the poles, `slices` columns, the seam column doubled
/// so u runs 0..1 without wrapping inside a triangle, and one pole vertex per column (each
/// with the u of its column's middle). Parameterised as [`sphere_uv`].
pub fn sphere(center: Vec3, radius: f32, slices: u32, stacks: u32) -> Mesh {
    let (slices, stacks) = (slices.max(3), stacks.max(2));
    let mut b = Builder::default();
    // Column j has u = j / slices; sphere_uv's u = 0.5 - phi / (2 pi) gives phi.
    let dir = |theta: f32, u: f32| {
        let phi = PI - TAU * u;
        Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    let mut rows: Vec<Vec<u32>> = Vec::with_capacity(stacks as usize + 1);
    for i in 0..=stacks {
        let theta = PI * i as f32 / stacks as f32;
        let v = 1.0 - i as f32 / stacks as f32;
        let row = if i == 0 || i == stacks {
            (0..slices)
                .map(|j| {
                    let u = (j as f32 + 0.5) / slices as f32;
                    let n = Vec3::new(0.0, theta.cos().signum(), 0.0);
                    b.vertex(center + n * radius, n, Vec2::new(u, v))
                })
                .collect()
        } else {
            (0..=slices)
                .map(|j| {
                    let u = j as f32 / slices as f32;
                    let n = dir(theta, u);
                    b.vertex(center + n * radius, n, Vec2::new(u, v))
                })
                .collect()
        };
        rows.push(row);
    }
    let out = |b: &Builder, ids: &[u32]| {
        ids.iter().map(|&i| b.mesh.positions[i as usize]).sum::<Vec3>() / ids.len() as f32 - center
    };
    for i in 0..stacks as usize {
        for j in 0..slices as usize {
            if i == 0 {
                let t = [rows[0][j], rows[1][j], rows[1][j + 1]];
                let o = out(&b, &t);
                b.triangle(t[0], t[1], t[2], o);
            } else if i + 1 == stacks as usize {
                let t = [rows[i][j], rows[i][j + 1], rows[i + 1][j]];
                let o = out(&b, &t);
                b.triangle(t[0], t[1], t[2], o);
            } else {
                let q = [rows[i][j], rows[i][j + 1], rows[i + 1][j + 1], rows[i + 1][j]];
                let o = out(&b, &q);
                b.quad(q, o);
            }
        }
    }
    b.finish()
}

/// An axis-aligned box with flat faces; uvs as the ray tracer's box: the hit point relative
/// to the box, (z, y) on the x faces, (x, z) on the y faces, (x, y) on the z faces.
pub fn cuboid(min: Vec3, max: Vec3) -> Mesh {
    let mut b = Builder::default();
    let ext = (max - min).max(Vec3::splat(f32::MIN_POSITIVE));
    for axis in 0..3 {
        for side in [0.0f32, 1.0] {
            let (s, t) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut normal = Vec3::ZERO;
            normal[axis] = if side == 0.0 { -1.0 } else { 1.0 };
            let ids: Vec<u32> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
                .iter()
                .map(|&(a, c)| {
                    let mut q = Vec3::ZERO;
                    q[axis] = side;
                    q[s] = a;
                    q[t] = c;
                    let uv = match axis {
                        0 => Vec2::new(q.z, q.y),
                        1 => Vec2::new(q.x, q.z),
                        _ => Vec2::new(q.x, q.y),
                    };
                    b.vertex(min + q * ext, normal, uv)
                })
                .collect();
            b.quad([ids[0], ids[1], ids[2], ids[3]], normal);
        }
    }
    b.finish()
}

/// A flat disc: a fan per segment (each with its own centre vertex, for the u of the
/// segment), uv = (angle / 2 pi, distance / radius) as the ray tracer's disc.
pub fn disc(center: Vec3, normal: Vec3, radius: f32, segments: u32) -> Mesh {
    let segments = segments.max(3);
    let n = normal.try_normalize().unwrap_or(Vec3::Y);
    let (u, v) = orthonormal_basis(n.into());
    let (u, v) = (Vec3::from(u), Vec3::from(v));
    let mut b = Builder::default();
    for j in 0..segments {
        let (a0, a1) = (TAU * j as f32 / segments as f32, TAU * (j + 1) as f32 / segments as f32);
        let rim = |a: f32| center + (u * a.cos() + v * a.sin()) * radius;
        let c = b.vertex(center, n, Vec2::new((j as f32 + 0.5) / segments as f32, 0.0));
        let p0 = b.vertex(rim(a0), n, Vec2::new(j as f32 / segments as f32, 1.0));
        let p1 = b.vertex(rim(a1), n, Vec2::new((j + 1) as f32 / segments as f32, 1.0));
        b.triangle(c, p0, p1, n);
    }
    b.finish()
}

/// A cap of radius `r` at height `y` for cylinders and cones, facing `ny` (+-1); uv is the
/// position across the cap, (x, z) / 2r + 1/2, linear, so a plain fan is exact.
fn cap(b: &mut Builder, r: f32, y: f32, ny: f32, segments: u32) {
    let n = Vec3::new(0.0, ny, 0.0);
    let uv = |x: f32, z: f32| Vec2::new(x, z) / (2.0 * r) + 0.5;
    let c = b.vertex(Vec3::new(0.0, y, 0.0), n, uv(0.0, 0.0));
    let rim: Vec<u32> = (0..segments)
        .map(|j| {
            let a = TAU * j as f32 / segments as f32;
            let (x, z) = (r * a.cos(), r * a.sin());
            b.vertex(Vec3::new(x, y, z), n, uv(x, z))
        })
        .collect();
    for j in 0..segments as usize {
        b.triangle(c, rim[j], rim[(j + 1) % rim.len()], n);
    }
}

/// The ray tracer's cylinder around the local y axis; u = angle / 2 pi from +x toward +z,
/// v up the side.
pub fn cylinder(c: &Cylinder, segments: u32, rows: u32) -> Mesh {
    let (segments, rows) = (segments.max(3), rows.max(1));
    let mut b = Builder::default();
    let grid: Vec<Vec<u32>> = (0..=rows)
        .map(|k| {
            let fv = k as f32 / rows as f32;
            let y = c.y_min + (c.y_max - c.y_min) * fv;
            (0..=segments)
                .map(|j| {
                    let fu = j as f32 / segments as f32;
                    let a = TAU * fu;
                    let n = Vec3::new(a.cos(), 0.0, a.sin());
                    b.vertex(Vec3::new(n.x * c.radius, y, n.z * c.radius), n, Vec2::new(fu, fv))
                })
                .collect()
        })
        .collect();
    for k in 0..rows as usize {
        for j in 0..segments as usize {
            let q = [grid[k][j], grid[k][j + 1], grid[k + 1][j + 1], grid[k + 1][j]];
            let mid = b.mesh.positions[q[0] as usize] + b.mesh.positions[q[2] as usize];
            b.quad(q, Vec3::new(mid.x, 0.0, mid.z));
        }
    }
    if c.capped {
        cap(&mut b, c.radius, c.y_min, -1.0, segments);
        cap(&mut b, c.radius, c.y_max, 1.0, segments);
    }
    b.finish()
}

/// The ray tracer's cone: base of `radius` at y = 0, apex at y = `height`. The normal is
/// constant along each line from base to apex, so the apex gets one vertex per segment with
/// the normal (and u) of the segment's middle.
pub fn cone(c: &Cone, segments: u32, rows: u32) -> Mesh {
    let (segments, rows) = (segments.max(3), rows.max(1));
    let (r, h) = (c.radius, c.height);
    let slope = r / h;
    let normal = |a: f32| Vec3::new(a.cos(), slope, a.sin()).normalize();
    let mut b = Builder::default();
    let grid: Vec<Vec<u32>> = (0..rows)
        .map(|k| {
            let fv = k as f32 / rows as f32;
            let (y, rr) = (h * fv, r * (1.0 - fv));
            (0..=segments)
                .map(|j| {
                    let fu = j as f32 / segments as f32;
                    let a = TAU * fu;
                    b.vertex(Vec3::new(rr * a.cos(), y, rr * a.sin()), normal(a), Vec2::new(fu, fv))
                })
                .collect()
        })
        .collect();
    let apex: Vec<u32> = (0..segments)
        .map(|j| {
            let fu = (j as f32 + 0.5) / segments as f32;
            b.vertex(Vec3::new(0.0, h, 0.0), normal(TAU * fu), Vec2::new(fu, 1.0))
        })
        .collect();
    for k in 0..rows as usize {
        for j in 0..segments as usize {
            let fu = (j as f32 + 0.5) / segments as f32;
            let out = normal(TAU * fu);
            if k + 1 < rows as usize {
                b.quad([grid[k][j], grid[k][j + 1], grid[k + 1][j + 1], grid[k + 1][j]], out);
            } else {
                b.triangle(grid[k][j], grid[k][j + 1], apex[j], out);
            }
        }
    }
    if c.capped {
        cap(&mut b, r, 0.0, -1.0, segments);
    }
    b.finish()
}

/// A planar polygon (convex or not, at least 3 vertices) triangulated by ear clipping, with
/// the polygon's right-hand-rule normal and the ray tracer's polygon uv: the position with
/// the normal's dominant axis dropped. `None` for a degenerate polygon.
pub fn polygon(vertices: &[Vec3]) -> Option<Mesh> {
    let poly =
        prism_core::shape::Polygon::new(vertices.iter().map(|&v| v.into()).collect(), Default::default())?;
    let n = Vec3::from(poly.normal());
    let axes = poly.axes();
    let mut b = Builder::default();
    for &p in vertices {
        b.vertex(p, n, Vec2::new(p[axes.0], p[axes.1]));
    }
    // Ear clipping in the plane, in a 2D frame whose orientation agrees with the normal.
    let (eu, ev) = orthonormal_basis(n.into());
    let flat: Vec<Vec2> =
        vertices.iter().map(|&p| Vec2::new(Vec3A::from(p).dot(eu), Vec3A::from(p).dot(ev))).collect();
    for [i, j, k] in ear_clip(&flat) {
        b.triangle(i, j, k, n);
    }
    Some(b.finish())
}

/// Triangulate a simple polygon (either winding) by ear clipping, O(n^2). A polygon that is
/// not simple (no ear found) falls back to a fan of what is left.
pub fn ear_clip(p: &[Vec2]) -> Vec<[u32; 3]> {
    let n = p.len();
    let mut out = Vec::with_capacity(n.saturating_sub(2));
    if n < 3 {
        return out;
    }
    let area2: f32 = (0..n).map(|i| p[i].perp_dot(p[(i + 1) % n])).sum();
    let mut idx: Vec<u32> = (0..n as u32).collect();
    if area2 < 0.0 {
        idx.reverse();
    }
    let cross = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp_dot(c - a);
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]);
            let (pa, pb, pc) = (p[a as usize], p[b as usize], p[c as usize]);
            if cross(pa, pb, pc) <= 0.0 {
                return false; // reflex or flat corner
            }
            // No other vertex inside (or on) the candidate ear.
            idx.iter().all(|&q| {
                if q == a || q == b || q == c {
                    return true;
                }
                let x = p[q as usize];
                !(cross(pa, pb, x) >= 0.0 && cross(pb, pc, x) >= 0.0 && cross(pc, pa, x) >= 0.0)
            })
        });
        let Some(i) = ear else { break };
        out.push([idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]]);
        idx.remove(i);
    }
    for k in 1..idx.len().saturating_sub(1) {
        out.push([idx[0], idx[k], idx[k + 1]]);
    }
    out
}

/// The square of half-side `extent` centred on the point of the plane `normal . p + d = 0`
/// nearest to `near`, standing for the infinite plane; uv as the ray tracer's plane (the
/// position in the plane's orthonormal basis).
pub fn plane(normal: Vec3, d: f32, near: Vec3, extent: f32) -> Option<Mesh> {
    let len = normal.length();
    if len == 0.0 || !len.is_finite() || !d.is_finite() {
        return None;
    }
    let (n, d) = (normal / len, d / len);
    let c = near - n * (n.dot(near) + d);
    let (u, v) = orthonormal_basis(n.into());
    let (u, v) = (Vec3::from(u), Vec3::from(v));
    let mut b = Builder::default();
    let ids: Vec<u32> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(s, t)| {
            let p = c + (u * s + v * t) * extent;
            b.vertex(p, n, Vec2::new(p.dot(u), p.dot(v)))
        })
        .collect();
    b.quad([ids[0], ids[1], ids[2], ids[3]], n);
    Some(b.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::shape::sphere_uv;

    /// Every triangle's winding normal agrees with its vertex normals.
    fn outward(m: &Mesh) {
        assert!(m.validate("t").is_ok());
        for (t, tri) in m.indices.iter().enumerate() {
            let [a, b, c] = m.triangle(t);
            let n = (b - a).cross(c - a);
            let vn: Vec3 = tri.iter().map(|&i| m.normals[i as usize]).sum();
            assert!(n.dot(vn) > 0.0, "triangle {t} winds against its normals");
        }
    }

    #[test]
    fn sphere_is_closed_round_and_parameterised_like_the_tracer() {
        let m = sphere(Vec3::new(1.0, 2.0, 3.0), 2.0, 24, 12);
        outward(&m);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(((*p - Vec3::new(1.0, 2.0, 3.0)).length() - 2.0).abs() < 1e-5);
            assert!((*p - Vec3::new(1.0, 2.0, 3.0) - *n * 2.0).length() < 1e-5);
        }
        // Away from the poles and the seam, uv is exactly sphere_uv of the normal.
        for (uv, n) in m.uvs.iter().zip(&m.normals) {
            let s = sphere_uv((*n).into());
            if n.y.abs() < 0.99 && uv.x > 1e-3 && uv.x < 1.0 - 1e-3 {
                assert!((s - *uv).length() < 1e-4, "{s} vs {uv}");
            }
        }
        let area = m.area() as f32;
        assert!((area - 16.0 * PI).abs() < 0.03 * 16.0 * PI);
        assert_eq!(m.triangle_count(), 2 * 24 * (12 - 1));
    }

    #[test]
    fn box_cylinder_cone_disc_face_out() {
        let b = cuboid(Vec3::new(-1.0, 0.0, -2.0), Vec3::new(1.0, 3.0, 2.0));
        outward(&b);
        assert_eq!(b.triangle_count(), 12);
        assert!((b.area() - 2.0 * (2.0 * 3.0 + 3.0 * 4.0 + 2.0 * 4.0)).abs() < 1e-4);
        for (i, tri) in b.indices.iter().enumerate() {
            let [p, q, r] = b.triangle(i);
            assert!((q - p).cross(r - p).dot((p + q + r) / 3.0 - Vec3::new(0.0, 1.5, 0.0)) > 0.0);
            assert!(tri.iter().all(|&k| b.uvs[k as usize].cmpge(Vec2::ZERO).all()));
        }
        let c = Cylinder { radius: 0.5, y_min: -1.0, y_max: 2.0, capped: true };
        let m = cylinder(&c, 32, 3);
        outward(&m);
        let want = TAU * 0.5 * 3.0 + 2.0 * PI * 0.25;
        assert!(((m.area() as f32) - want).abs() < 0.01 * want);
        let k = Cone { radius: 1.0, height: 2.0, capped: true };
        let m = cone(&k, 32, 2);
        outward(&m);
        let want = PI * 1.0 * 5f32.sqrt() + PI;
        assert!(((m.area() as f32) - want).abs() < 0.01 * want);
        let m = disc(Vec3::ONE, Vec3::new(0.0, 0.0, -2.0), 2.0, 40);
        outward(&m);
        assert!(((m.area() as f32) - 4.0 * PI).abs() < 0.01 * 4.0 * PI);
    }

    #[test]
    fn concave_polygon_is_ear_clipped() {
        // An L shape (area 0.64) in the xz plane, wound so its normal is +y.
        let l = [(0.0, 0.0), (0.0, 1.0), (0.4, 1.0), (0.4, 0.4), (1.0, 0.4), (1.0, 0.0)];
        let v: Vec<Vec3> = l.iter().map(|&(x, z)| Vec3::new(x, 0.0, z)).collect();
        let m = polygon(&v).unwrap();
        outward(&m);
        assert_eq!(m.triangle_count(), 4);
        assert!((m.area() - 0.64).abs() < 1e-5);
        assert!(m.normals.iter().all(|n| (*n - Vec3::Y).length() < 1e-6));
        // uv drops y, the dominant axis: (z, x).
        assert_eq!(m.uvs[1], Vec2::new(1.0, 0.0));
        assert!(polygon(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0]).is_none());
        // Both windings of a 2D polygon clip to the same area.
        let p: Vec<Vec2> = l.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let mut r = p.clone();
        r.reverse();
        for poly in [p, r] {
            let a: f32 = ear_clip(&poly)
                .iter()
                .map(|t| {
                    0.5 * (poly[t[1] as usize] - poly[t[0] as usize])
                        .perp_dot(poly[t[2] as usize] - poly[t[0] as usize])
                })
                .sum();
            assert!((a - 0.64).abs() < 1e-5, "{a}");
        }
    }

    #[test]
    fn plane_square_is_centred_near_the_reference() {
        let m = plane(Vec3::new(0.0, 2.0, 0.0), -2.0, Vec3::new(3.0, 7.0, -1.0), 10.0).unwrap();
        outward(&m);
        assert!(m.positions.iter().all(|p| (p.y - 1.0).abs() < 1e-6));
        let c = m.positions.iter().sum::<Vec3>() / 4.0;
        assert!((c - Vec3::new(3.0, 1.0, -1.0)).length() < 1e-4);
        assert!((m.area() - 400.0).abs() < 1e-2);
        assert!(plane(Vec3::ZERO, 1.0, Vec3::ZERO, 1.0).is_none());
    }
}
