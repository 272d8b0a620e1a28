//! Every object of a scene as world-space triangles: what the rasterizer and radiosity need
//! (they work on polygons, not on the ray tracer's analytic shapes).
//!
//! Texture coordinates follow the ray tracer where it has a convention (a polygon's
//! coordinates on its two dominant axes, the sphere's longitude-latitude), so a texture lands
//! in the same place however the object is drawn.

use std::f32::consts::{PI, TAU};

use glam::{Affine3A, Vec2, Vec3};
use prism_core::Mesh;
use prism_core::mesh::cube;
use prism_core::shape::sphere_uv;

use crate::scene::{Object, Shape};

/// How finely curved shapes are cut.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tessellation {
    /// Segments around a sphere, disc, cylinder or cone (a sphere has half as many rings).
    pub segments: u32,
    /// Half the side of the square that stands for an infinite plane, centred on the point of
    /// the plane nearest the origin.
    pub plane_extent: f32,
}

impl Default for Tessellation {
    fn default() -> Self {
        Tessellation { segments: 48, plane_extent: 100.0 }
    }
}

/// The object as a world-space mesh with normals and texture coordinates; every triangle
/// carries the object's material (meshes keep their own per-triangle materials). `None` for
/// degenerate input (a polygon with no area, a non-positive radius).
pub fn tessellate(object: &Object, t: &Tessellation) -> Option<Mesh> {
    let segments = t.segments.max(3);
    let mut mesh = match &object.shape {
        Shape::Mesh(m) => {
            let mut m = (**m).clone();
            if m.material_ids.len() != m.indices.len() {
                m.material_ids = vec![object.material; m.indices.len()];
            }
            m.transform(&object.transform);
            return Some(m);
        }
        Shape::Polygon { vertices, .. } => polygon(vertices)?,
        Shape::Box { min, max } => {
            let mut c = cube();
            let scale = (*max - *min) * 0.5;
            if scale.min_element() <= 0.0 || !scale.is_finite() {
                return None;
            }
            c.transform(&Affine3A::from_scale_rotation_translation(
                scale,
                glam::Quat::IDENTITY,
                (*min + *max) * 0.5,
            ));
            c
        }
        Shape::Sphere { center, radius } => sphere(*center, *radius, segments)?,
        Shape::Disc { center, normal, radius } => disc(*center, *normal, *radius, segments)?,
        Shape::Plane { normal, d } => plane(*normal, *d, t.plane_extent)?,
        Shape::Cylinder(c) => {
            let mut m = lathe(&[(c.radius, c.y_min), (c.radius, c.y_max)], segments, c.capped)?;
            if !c.capped {
                m.material_ids.clear();
            }
            m
        }
        Shape::Cone(c) => lathe(&[(c.radius, 0.0), (0.0, c.height)], segments, c.capped)?,
    };
    mesh.material_ids = vec![object.material; mesh.indices.len()];
    mesh.transform(&object.transform);
    Some(mesh)
}

/// Ear clipping in the plane of the polygon (fine for convex and concave simple polygons;
/// the vertex order gives the front side, as for the ray tracer's Newell normal).
fn polygon(vertices: &[Vec3]) -> Option<Mesh> {
    let poly =
        prism_core::shape::Polygon::new(vertices.iter().map(|&v| v.into()).collect(), Default::default())?;
    let n = Vec3::from(poly.normal());
    let axes = poly.axes();
    let uv: Vec<Vec2> = vertices.iter().map(|v| Vec2::new(v[axes.0], v[axes.1])).collect();
    // Orientation of the projection: ears must turn the same way as the whole polygon.
    let (u, v) = prism_core::shape::orthonormal_basis(n.into());
    let flat: Vec<Vec2> =
        vertices.iter().map(|&p| Vec2::new(Vec3::from(u).dot(p), Vec3::from(v).dot(p))).collect();
    let indices = ear_clip(&flat)?;
    Some(Mesh {
        positions: vertices.to_vec(),
        normals: vec![n; vertices.len()],
        uvs: uv,
        colors: Vec::new(),
        indices,
        material_ids: Vec::new(),
    })
}

/// Triangulates a simple polygon given counter-clockwise in 2D (O(n^2), polygons are small).
fn ear_clip(p: &[Vec2]) -> Option<Vec<[u32; 3]>> {
    let cross = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp_dot(c - a);
    let mut left: Vec<u32> = (0..p.len() as u32).collect();
    let mut out = Vec::with_capacity(p.len() - 2);
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
            let (pa, pb, pc) = (p[a as usize], p[b as usize], p[c as usize]);
            cross(pa, pb, pc) > 0.0
                && left.iter().all(|&k| {
                    k == a
                        || k == b
                        || k == c
                        || !(cross(pa, pb, p[k as usize]) >= 0.0
                            && cross(pb, pc, p[k as usize]) >= 0.0
                            && cross(pc, pa, p[k as usize]) >= 0.0)
                })
        });
        // A numerically awkward polygon with no clean ear: cut the most convex corner.
        let i = ear.unwrap_or_else(|| {
            (0..m)
                .max_by(|&i, &j| {
                    let c = |i: usize| {
                        cross(
                            p[left[(i + m - 1) % m] as usize],
                            p[left[i] as usize],
                            p[left[(i + 1) % m] as usize],
                        )
                    };
                    c(i).total_cmp(&c(j))
                })
                .unwrap_or(0)
        });
        out.push([left[(i + m - 1) % m], left[i], left[(i + 1) % m]]);
        left.remove(i);
    }
    out.push([left[0], left[1], left[2]]);
    (!out.is_empty()).then_some(out)
}

fn sphere(center: Vec3, radius: f32, segments: u32) -> Option<Mesh> {
    if !(radius > 0.0 && radius.is_finite() && center.is_finite()) {
        return None;
    }
    let rings = (segments / 2).max(2);
    let mut m = Mesh::default();
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32; // from the top
        for s in 0..=segments {
            let phi = TAU * s as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            m.positions.push(center + n * radius);
            m.normals.push(n);
            let mut uv = sphere_uv(n.into());
            // The seam: the last column wraps to u = 0 in sphere_uv; keep it continuous.
            if s == segments {
                uv.x = sphere_uv(Vec3::new(theta.sin(), theta.cos(), -1e-6).into()).x;
            }
            m.uvs.push(uv);
        }
    }
    let w = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (r * w + s, r * w + s + 1, (r + 1) * w + s + 1, (r + 1) * w + s);
            // Counter-clockwise seen from outside; skip the degenerate halves at the poles.
            if r != 0 {
                m.indices.push([a, b, d]);
            }
            if r != rings - 1 {
                m.indices.push([b, c, d]);
            }
        }
    }
    Some(m)
}

fn disc(center: Vec3, normal: Vec3, radius: f32, segments: u32) -> Option<Mesh> {
    let n = normal.try_normalize()?;
    if !(radius > 0.0 && radius.is_finite() && center.is_finite()) {
        return None;
    }
    let (u, v) = prism_core::shape::orthonormal_basis(n.into());
    let (u, v) = (Vec3::from(u), Vec3::from(v));
    let mut m = Mesh::default();
    m.positions.push(center);
    m.normals.push(n);
    m.uvs.push(Vec2::new(0.0, 0.0));
    for s in 0..segments {
        let phi = TAU * s as f32 / segments as f32;
        m.positions.push(center + (u * phi.cos() + v * phi.sin()) * radius);
        m.normals.push(n);
        m.uvs.push(Vec2::new(s as f32 / segments as f32, 1.0));
    }
    for s in 0..segments {
        m.indices.push([0, 1 + s, 1 + (s + 1) % segments]);
    }
    Some(m)
}

fn plane(normal: Vec3, d: f32, extent: f32) -> Option<Mesh> {
    let n = normal.try_normalize()?;
    if !d.is_finite() {
        return None;
    }
    let c = -n * d / normal.length();
    let (u, v) = prism_core::shape::orthonormal_basis(n.into());
    let (u, v) = (Vec3::from(u) * extent, Vec3::from(v) * extent);
    let positions = vec![c - u - v, c + u - v, c + u + v, c - u + v];
    let uvs = positions.iter().map(|p| Vec2::new(p.dot(u) / extent, p.dot(v) / extent)).collect();
    Some(Mesh {
        positions,
        normals: vec![n; 4],
        uvs,
        colors: Vec::new(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material_ids: Vec::new(),
    })
}

/// A surface of revolution about +y through the profile `(radius, y)` points, with flat caps
/// where the profile has a non-zero radius at its ends (if `capped`).
fn lathe(profile: &[(f32, f32)], segments: u32, capped: bool) -> Option<Mesh> {
    if profile.iter().any(|&(r, y)| !(r >= 0.0 && r.is_finite() && y.is_finite())) {
        return None;
    }
    let mut m = Mesh::default();
    let w = segments + 1;
    for (k, &(r, y)) in profile.iter().enumerate() {
        let slope = {
            let (a, b) = (profile[k.saturating_sub(1)], profile[(k + 1).min(profile.len() - 1)]);
            Vec2::new(b.1 - a.1, -(b.0 - a.0)).normalize_or_zero()
        };
        for s in 0..=segments {
            let phi = TAU * s as f32 / segments as f32;
            let (c, sn) = (phi.cos(), phi.sin());
            m.positions.push(Vec3::new(r * c, y, r * sn));
            m.normals.push(Vec3::new(slope.x * c, slope.y, slope.x * sn));
            m.uvs.push(Vec2::new(s as f32 / segments as f32, k as f32 / (profile.len() - 1) as f32));
        }
    }
    for k in 0..profile.len() as u32 - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (k * w + s, k * w + s + 1, (k + 1) * w + s + 1, (k + 1) * w + s);
            m.indices.push([a, d, b]);
            m.indices.push([b, d, c]);
        }
    }
    m.indices.retain(|t| {
        let p = t.map(|i| m.positions[i as usize]);
        (p[1] - p[0]).cross(p[2] - p[0]).length_squared() > 0.0
    });
    if capped {
        for ((r, y), down) in [(profile[0], true), (profile[profile.len() - 1], false)] {
            if r <= 0.0 {
                continue;
            }
            let n = if down { Vec3::NEG_Y } else { Vec3::Y };
            let centre = m.positions.len() as u32;
            m.positions.push(Vec3::new(0.0, y, 0.0));
            m.normals.push(n);
            m.uvs.push(Vec2::ZERO);
            for s in 0..segments {
                let phi = TAU * s as f32 / segments as f32;
                m.positions.push(Vec3::new(r * phi.cos(), y, r * phi.sin()));
                m.normals.push(n);
                m.uvs.push(Vec2::new(s as f32 / segments as f32, 1.0));
            }
            for s in 0..segments {
                let (a, b) = (centre + 1 + s, centre + 1 + (s + 1) % segments);
                m.indices.push(if down { [centre, a, b] } else { [centre, b, a] });
            }
        }
    }
    (!m.indices.is_empty()).then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::shape::{Cone, Cylinder};

    fn object(shape: Shape) -> Object {
        Object { name: "o".into(), shape, material: 3, transform: Affine3A::IDENTITY, motion: Vec3::ZERO }
    }

    fn area_and_volume(m: &Mesh) -> (f32, f32) {
        let mut area = 0.0;
        let mut vol = 0.0;
        for i in 0..m.triangle_count() {
            let [a, b, c] = m.triangle(i);
            area += (b - a).cross(c - a).length() * 0.5;
            vol += a.dot(b.cross(c)) / 6.0;
        }
        (area, vol)
    }

    #[test]
    fn closed_shapes_have_their_area_and_volume_and_face_outward() {
        let t = Tessellation { segments: 256, ..Default::default() };
        let s = tessellate(&object(Shape::Sphere { center: Vec3::ZERO, radius: 2.0 }), &t).unwrap();
        let (a, v) = area_and_volume(&s);
        assert!((a / (16.0 * PI) - 1.0).abs() < 1e-3, "sphere area {a}");
        assert!((v / (32.0 / 3.0 * PI) - 1.0).abs() < 1e-3, "sphere volume {v} (positive: outward)");
        assert!(s.material_ids.iter().all(|&m| m == 3));

        let cyl = Cylinder { radius: 1.0, y_min: -1.0, y_max: 2.0, capped: true };
        let c = tessellate(&object(Shape::Cylinder(cyl)), &t).unwrap();
        let (a, v) = area_and_volume(&c);
        assert!((a / (2.0 * PI * 3.0 + 2.0 * PI) - 1.0).abs() < 1e-3, "cylinder area {a}");
        assert!((v / (3.0 * PI) - 1.0).abs() < 1e-3, "cylinder volume {v}");

        let cone = Cone { radius: 1.0, height: 2.0, capped: true };
        let c = tessellate(&object(Shape::Cone(cone)), &t).unwrap();
        let (_, v) = area_and_volume(&c);
        assert!((v / (2.0 * PI / 3.0) - 1.0).abs() < 1e-3, "cone volume {v}");

        let b =
            tessellate(&object(Shape::Box { min: Vec3::ZERO, max: Vec3::new(1.0, 2.0, 3.0) }), &t).unwrap();
        let (a, v) = area_and_volume(&b);
        assert!((a - 22.0).abs() < 1e-4 && (v - 6.0).abs() < 1e-4, "box {a} {v}");
    }

    #[test]
    fn concave_polygon_keeps_its_area_and_winding() {
        // An L shape, counter-clockwise seen from +z.
        let l = [(0., 0.), (2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.)];
        let verts: Vec<Vec3> = l.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect();
        let m = tessellate(
            &object(Shape::Polygon { vertices: verts, test: Default::default() }),
            &Default::default(),
        )
        .unwrap();
        assert_eq!(m.triangle_count(), 4);
        let mut area = 0.0;
        for i in 0..4 {
            let [a, b, c] = m.triangle(i);
            let n = (b - a).cross(c - a);
            assert!(n.z > 0.0, "triangle {i} faces +z");
            area += n.length() * 0.5;
        }
        assert!((area - 3.0).abs() < 1e-5);
    }

    #[test]
    fn disc_and_plane_face_their_normal() {
        let t = Tessellation { segments: 512, plane_extent: 10.0 };
        let n = Vec3::new(1.0, 2.0, 2.0) / 3.0;
        let d = tessellate(&object(Shape::Disc { center: Vec3::ONE, normal: n, radius: 2.0 }), &t).unwrap();
        let p = tessellate(&object(Shape::Plane { normal: n, d: -3.0 }), &t).unwrap();
        for m in [&d, &p] {
            for i in 0..m.triangle_count() {
                let [a, b, c] = m.triangle(i);
                assert!((b - a).cross(c - a).normalize().dot(n) > 0.9999);
            }
        }
        let (a, _) = area_and_volume(&d);
        assert!((a / (4.0 * PI) - 1.0).abs() < 1e-3);
        // The plane n.p + d = 0 with d = -3: every vertex at distance 3 along n.
        assert!(p.positions.iter().all(|v| (v.dot(n) - 3.0).abs() < 1e-4));
        let (a, _) = area_and_volume(&p);
        assert!((a - 400.0).abs() < 1e-2);
    }

    #[test]
    fn degenerate_input_is_none() {
        let t = Tessellation::default();
        assert!(tessellate(&object(Shape::Sphere { center: Vec3::ZERO, radius: 0.0 }), &t).is_none());
        assert!(tessellate(&object(Shape::Sphere { center: Vec3::NAN, radius: 1.0 }), &t).is_none());
        let line = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert!(
            tessellate(&object(Shape::Polygon { vertices: line, test: Default::default() }), &t).is_none()
        );
    }
}
