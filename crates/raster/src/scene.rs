//! The scene as a rasterizer wants it: one world-space triangle list, tessellated once.
//!
//! Every object becomes a contiguous range of triangles (so culling can accept or reject
//! whole objects by their bounds), each triangle carries its material, and each vertex its
//! normal, uv and colour. Vertices and triangles are plain `#[repr(C)]` arrays, ready to
//! be uploaded or walked linearly.

use crate::lights::Emitter;
use crate::tessellate::{self, Tessellation};
use glam::{Affine3A, Vec2, Vec3, Vec3A};
use prism_core::{Aabb, Camera, HdrImage, Mesh, Rgb};
use prism_scene::{Light, Material, Scene, Shape, Texture};
use std::ops::Range;
use std::sync::Arc;

/// A world-space vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Vertex {
    pub position: Vec3,
    /// Unit shading normal (the face normal when the source mesh had none).
    pub normal: Vec3,
    pub uv: Vec2,
    /// Linear RGB vertex colour, multiplying the diffuse reflectance (white if none).
    pub color: Rgb,
}

/// A triangle: three vertex indices, counter-clockwise seen from its front, and its material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
pub struct Triangle {
    pub v: [u32; 3],
    pub material: u32,
    /// [`Triangle::FLAT_NORMALS`], [`Triangle::BARYCENTRIC_UV`].
    pub flags: u32,
}

impl Triangle {
    /// The source mesh had no normals: shade with the face normal, as the ray tracer does.
    pub const FLAT_NORMALS: u32 = 1;
    /// The source mesh had no uvs: uv is the barycentric (b1, b2), as the ray tracer's.
    pub const BARYCENTRIC_UV: u32 = 2;
}

/// One scene object: its triangles and their bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct RasterObject {
    pub name: String,
    /// The shape it came from (`sphere`, `mesh`, ...).
    pub kind: &'static str,
    pub triangles: Range<u32>,
    /// Its vertices (no other object's triangles use them).
    pub vertices: Range<u32>,
    pub bounds: Aabb,
}

/// A scene tessellated for rasterization (see the module documentation).
#[derive(Clone, Debug)]
pub struct RasterScene {
    pub vertices: Vec<Vertex>,
    pub triangles: Vec<Triangle>,
    pub objects: Vec<RasterObject>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// The scene's point, spot and directional lights.
    pub lights: Vec<Light>,
    /// Emissive objects as point sources (see [`crate::lights`]).
    pub emitters: Vec<Emitter>,
    pub camera: Camera,
    pub background: Rgb,
    pub ambient: Rgb,
    pub environment: Option<(Arc<HdrImage>, f32)>,
    /// Bounds of every vertex.
    pub bounds: Aabb,
}

impl RasterScene {
    /// Tessellate with the default [`Tessellation`].
    pub fn new(scene: &Scene) -> RasterScene {
        RasterScene::with_tessellation(scene, &Tessellation::default())
    }

    /// Tessellate every object of `scene` into world space. Moving objects are placed where
    /// they are in the middle of the shutter interval. Degenerate shapes are left out; a
    /// material index out of range falls back to a default material.
    pub fn with_tessellation(scene: &Scene, t: &Tessellation) -> RasterScene {
        let mut materials = scene.materials.clone();
        let fallback = materials.len() as u32;
        let mut needs_fallback = false;
        let mid_time = 0.5 * (scene.camera.shutter.0 + scene.camera.shutter.1);
        let placed = |o: &prism_scene::Object| Affine3A::from_translation(o.motion * mid_time) * o.transform;

        // Planes are sized from everything else, so find that first.
        let mut others = Aabb::EMPTY.union_point(scene.camera.position());
        for o in &scene.objects {
            if !matches!(o.shape, Shape::Plane { .. }) {
                others = others.union(local_bounds(&o.shape).transformed(&placed(o)));
            }
        }
        let size = others.extent().length().max(1.0);
        let plane_extent = t.plane_extent.unwrap_or(1000.0 * size);

        let mut rs = RasterScene {
            vertices: Vec::new(),
            triangles: Vec::new(),
            objects: Vec::new(),
            materials: Vec::new(),
            textures: scene.textures.clone(),
            lights: scene.lights.clone(),
            emitters: Vec::new(),
            camera: scene.camera.clone(),
            background: scene.settings.background,
            ambient: scene.settings.ambient,
            environment: scene.settings.environment.clone(),
            bounds: Aabb::EMPTY,
        };
        for o in &scene.objects {
            let transform = placed(o);
            let local = match &o.shape {
                Shape::Mesh(m) => Some((**m).clone()),
                Shape::Sphere { center, radius } => {
                    Some(tessellate::sphere(*center, *radius, t.sphere_slices, t.sphere_stacks))
                }
                Shape::Box { min, max } => Some(tessellate::cuboid(*min, *max)),
                Shape::Disc { center, normal, radius } => {
                    Some(tessellate::disc(*center, *normal, *radius, t.segments))
                }
                Shape::Cylinder(c) => Some(tessellate::cylinder(c, t.segments, t.side_rows)),
                Shape::Cone(c) => Some(tessellate::cone(c, t.segments, t.side_rows)),
                Shape::Polygon { vertices, .. } => tessellate::polygon(vertices),
                Shape::Plane { normal, d } => {
                    let near = transform.inverse().transform_point3(others.center().into());
                    tessellate::plane(*normal, *d, near, plane_extent)
                }
            };
            let Some(mut mesh) = local else { continue };
            if mesh.validate("").is_err() {
                continue;
            }
            if transform != Affine3A::IDENTITY {
                mesh.transform(&transform);
            }
            let first_vertex = rs.vertices.len() as u32;
            let range = rs.append(&mesh, o.material, fallback, &mut needs_fallback);
            let vertices = first_vertex..rs.vertices.len() as u32;
            let bounds = rs.triangles[range.start as usize..range.end as usize]
                .iter()
                .flat_map(|t| t.v)
                .fold(Aabb::EMPTY, |b, v| b.union_point(rs.vertices[v as usize].position));
            rs.bounds = rs.bounds.union(bounds);
            rs.objects.push(RasterObject {
                name: o.name.clone(),
                kind: o.shape.kind(),
                triangles: range,
                vertices,
                bounds,
            });
        }
        materials.extend(needs_fallback.then(Material::default));
        rs.materials = materials;
        rs.emitters = rs.find_emitters();
        rs
    }

    /// Append a world-space mesh; returns its triangle range.
    fn append(&mut self, mesh: &Mesh, material: u32, fallback: u32, needs_fallback: &mut bool) -> Range<u32> {
        let base = self.vertices.len() as u32;
        let mut flags = 0;
        if mesh.normals.is_empty() {
            flags |= Triangle::FLAT_NORMALS;
        }
        if mesh.uvs.is_empty() {
            flags |= Triangle::BARYCENTRIC_UV;
        }
        for i in 0..mesh.positions.len() {
            self.vertices.push(Vertex {
                position: mesh.positions[i],
                normal: mesh.normals.get(i).and_then(|n| n.try_normalize()).unwrap_or(Vec3::Y),
                uv: mesh.uvs.get(i).copied().unwrap_or(Vec2::ZERO),
                color: mesh.colors.get(i).copied().unwrap_or(Rgb::ONE),
            });
        }
        let first = self.triangles.len() as u32;
        for (i, tri) in mesh.indices.iter().enumerate() {
            let mut m = mesh.material_ids.get(i).copied().unwrap_or(material);
            if m as usize >= fallback as usize {
                m = fallback;
                *needs_fallback = true;
            }
            self.triangles.push(Triangle { v: tri.map(|v| v + base), material: m, flags });
        }
        first..self.triangles.len() as u32
    }

    /// The corner positions of triangle `t`.
    #[inline]
    pub fn positions(&self, t: usize) -> [Vec3A; 3] {
        self.triangles[t].v.map(|v| Vec3A::from(self.vertices[v as usize].position))
    }

    /// Emissive triangles summed per object (see [`Emitter`]).
    fn find_emitters(&self) -> Vec<Emitter> {
        let mut out = Vec::new();
        for o in &self.objects {
            // (normal * area, area, area-weighted centroid sum, the first emissive material)
            let mut acc: Option<(Vec3A, f32, Vec3A, &Material)> = None;
            for t in o.triangles.clone() {
                let m = &self.materials[self.triangles[t as usize].material as usize];
                if !m.is_emissive() {
                    continue;
                }
                let [a, b, c] = self.positions(t as usize);
                let n2 = (b - a).cross(c - a);
                let area = 0.5 * n2.length();
                if area <= 0.0 || !area.is_finite() {
                    continue;
                }
                let e = acc.get_or_insert((Vec3A::ZERO, 0.0, Vec3A::ZERO, m));
                e.0 += n2 * 0.5;
                e.1 += area;
                e.2 += (a + b + c) * (area / 3.0);
            }
            if let Some((normal_area, area, centroid, m)) = acc {
                out.push(Emitter::new(centroid / area, normal_area, area, m.emission, m.two_sided));
            }
        }
        out
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}

/// A shape's local bounds (planes: none).
fn local_bounds(s: &Shape) -> Aabb {
    match s {
        Shape::Sphere { center, radius } => Aabb::new(*center - *radius, *center + *radius),
        Shape::Plane { .. } => Aabb::EMPTY,
        Shape::Polygon { vertices, .. } => vertices.iter().fold(Aabb::EMPTY, |b, &v| b.union_point(v)),
        Shape::Box { min, max } => Aabb::new(*min, *max),
        Shape::Disc { center, radius, .. } => Aabb::new(*center - *radius, *center + *radius),
        Shape::Cylinder(c) => {
            Aabb::new(Vec3::new(-c.radius, c.y_min, -c.radius), Vec3::new(c.radius, c.y_max, c.radius))
        }
        Shape::Cone(c) => {
            Aabb::new(Vec3::new(-c.radius, 0.0, -c.radius), Vec3::new(c.radius, c.height, c.radius))
        }
        Shape::Mesh(m) => m.bounds(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_tessellate_into_object_ranges() {
        for name in ["cornell", "whitted", "soft-shadows", "fog", "dof", "motion-blur"] {
            let scene = prism_scene::builtin::builtin(name).unwrap();
            let rs = RasterScene::new(&scene);
            assert_eq!(rs.objects.len(), scene.objects.len(), "{name}");
            let mut next = 0;
            for o in &rs.objects {
                assert_eq!(o.triangles.start, next, "{name}: ranges are contiguous");
                assert!(o.triangles.end > o.triangles.start, "{name}: {} is empty", o.name);
                next = o.triangles.end;
                for t in o.triangles.clone() {
                    for p in rs.positions(t as usize) {
                        assert!(o.bounds.contains(p));
                    }
                }
            }
            assert_eq!(next as usize, rs.triangles.len());
            assert!(rs.triangles.iter().all(|t| (t.material as usize) < rs.materials.len()));
            assert!(rs.vertices.iter().all(|v| (v.normal.length() - 1.0).abs() < 1e-4));
        }
    }

    #[test]
    fn cornell_light_becomes_one_downward_emitter() {
        let rs = RasterScene::new(&prism_scene::builtin::cornell());
        assert_eq!(rs.emitters.len(), 1);
        let e = rs.emitters[0];
        assert!((e.area - 0.46 * 0.38).abs() < 1e-4);
        assert!((e.normal_area.normalize() - Vec3A::NEG_Y).length() < 1e-4);
        assert!((e.position - Vec3A::new(0.0, 0.99, 0.01)).length() < 1e-4);
    }

    #[test]
    fn transforms_and_motion_place_objects() {
        let mut scene = prism_scene::builtin::motion_blur();
        let rs = RasterScene::new(&scene);
        // ball2 moves 1.5 per unit time, the shutter is (0, 1): at mid-shutter it has moved 0.75.
        let b = rs.objects.iter().find(|o| o.name == "ball2").unwrap().bounds;
        assert!((b.center().x - (-1.8 + 3.2 + 0.75)).abs() < 1e-3, "{:?}", b.center());
        // A mirrored box keeps its faces pointing out.
        scene.objects.clear();
        scene.add_object(
            "box",
            Shape::Box { min: Vec3::ZERO, max: Vec3::ONE },
            0,
            Affine3A::from_scale(Vec3::new(-2.0, 1.0, 1.0)),
        );
        let rs = RasterScene::new(&scene);
        let c = rs.objects[0].bounds.center();
        for t in 0..rs.triangles.len() {
            let [a, b, cc] = rs.positions(t);
            assert!((b - a).cross(cc - a).dot((a + b + cc) / 3.0 - c) > 0.0);
        }
    }
}
