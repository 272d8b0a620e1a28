//! The world a ray tracer sees: a scene flattened into intersectable primitives.
//!
//! Meshes are baked into world-space triangles (the common case stays transform-free);
//! analytic shapes keep their local frame and are hit by transforming the ray, so a rotated
//! box or a squashed sphere is exact. Closed sets are enums: no dynamic dispatch per ray.
//! Until the acceleration structures land, closest-hit is brute force over every primitive.

use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};
use prism_core::shape::{Cone, Cylinder, Disc, Plane, Polygon, Sphere, SurfaceHit, Triangle, WatertightRay};
use prism_core::{Aabb, Mesh, Ray, Rgb};
use prism_scene::{Material, Scene, Shape, Texture};
use std::sync::Arc;

/// An analytic shape in its local frame.
#[derive(Clone, Debug)]
pub enum Geometry {
    Sphere(Sphere),
    Plane(Plane),
    Polygon(Polygon),
    Box(Aabb),
    Disc(Disc),
    Cylinder(Cylinder),
    Cone(Cone),
}

impl Geometry {
    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        match self {
            Geometry::Sphere(s) => s.intersect(ray),
            Geometry::Plane(p) => p.intersect(ray),
            Geometry::Polygon(p) => p.intersect(ray),
            Geometry::Disc(d) => d.intersect(ray),
            Geometry::Cylinder(c) => c.intersect(ray),
            Geometry::Cone(c) => c.intersect(ray),
            Geometry::Box(b) => {
                let (t0, t1) = b.intersect(ray, ray.dir.recip())?;
                // From outside the entry; from inside the exit.
                let t = if t0 > ray.t_min || !b.contains(ray.origin) { t0 } else { t1 };
                if !ray.contains(t) {
                    return None;
                }
                let point = ray.at(t);
                let normal = b.normal_at(point);
                let e = b.extent().max(Vec3A::splat(f32::MIN_POSITIVE));
                let q = (point - b.min) / e;
                let uv = if normal.x != 0.0 {
                    Vec2::new(q.z, q.y)
                } else if normal.y != 0.0 {
                    Vec2::new(q.x, q.z)
                } else {
                    Vec2::new(q.x, q.y)
                };
                Some(SurfaceHit { t, point, normal, uv })
            }
        }
    }
}

/// An analytic object with its transform.
#[derive(Clone, Debug)]
pub struct Analytic {
    pub geometry: Geometry,
    pub to_world: Affine3A,
    pub to_local: Affine3A,
    /// Inverse transpose of the linear part, for normals.
    pub normal_matrix: Mat3A,
    pub identity: bool,
    pub material: u32,
}

/// A world-space triangle and where its attributes live.
#[derive(Clone, Copy, Debug)]
pub struct Tri {
    pub tri: Triangle,
    pub mesh: u32,
    pub index: u32,
    pub material: u32,
}

/// Where a ray met the world.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub point: Vec3A,
    /// Unit geometric normal (outward / by the vertex winding).
    pub ng: Vec3A,
    /// Unit shading normal (interpolated for meshes with normals), on the side of `ng`.
    pub ns: Vec3A,
    pub uv: Vec2,
    pub material: u32,
    /// Interpolated vertex colour (white when the mesh has none).
    pub color: Rgb,
}

pub struct World {
    pub analytic: Vec<Analytic>,
    pub triangles: Vec<Tri>,
    pub meshes: Vec<Arc<Mesh>>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub bounds: Aabb,
}

impl World {
    pub fn new(scene: &Scene) -> World {
        let mut w = World {
            analytic: vec![],
            triangles: vec![],
            meshes: vec![],
            materials: scene.materials.clone(),
            textures: scene.textures.clone(),
            bounds: Aabb::EMPTY,
        };
        for o in &scene.objects {
            let geometry = match &o.shape {
                Shape::Mesh(m) => {
                    let mut mesh = (**m).clone();
                    if o.transform != Affine3A::IDENTITY {
                        mesh.transform(&o.transform);
                    }
                    let id = w.meshes.len() as u32;
                    for i in 0..mesh.triangle_count() {
                        let material = mesh.material_ids.get(i).copied().unwrap_or(o.material);
                        let tri = Triangle::from_array(mesh.triangle(i));
                        w.bounds = w.bounds.union_point(tri.v[0]).union_point(tri.v[1]).union_point(tri.v[2]);
                        w.triangles.push(Tri { tri, mesh: id, index: i as u32, material });
                    }
                    w.meshes.push(Arc::new(mesh));
                    continue;
                }
                Shape::Sphere { center, radius } => Geometry::Sphere(Sphere::new(*center, *radius)),
                Shape::Plane { normal, d } => Geometry::Plane(Plane { normal: (*normal).into(), d: *d }),
                Shape::Polygon { vertices, test } => {
                    match Polygon::new(vertices.iter().map(|&v| v.into()).collect(), *test) {
                        Some(p) => Geometry::Polygon(p),
                        None => continue, // degenerate: nothing to hit (the scene loader reports these)
                    }
                }
                Shape::Box { min, max } => Geometry::Box(Aabb::new(*min, *max)),
                Shape::Disc { center, normal, radius } => {
                    Geometry::Disc(Disc::new(*center, *normal, *radius))
                }
                Shape::Cylinder(c) => Geometry::Cylinder(*c),
                Shape::Cone(c) => Geometry::Cone(*c),
            };
            if let Some(b) = local_bounds(&geometry) {
                w.bounds = w.bounds.union(b.transformed(&o.transform));
            }
            w.analytic.push(Analytic {
                geometry,
                to_world: o.transform,
                to_local: o.transform.inverse(),
                normal_matrix: o.transform.matrix3.inverse().transpose(),
                identity: o.transform == Affine3A::IDENTITY,
                material: o.material,
            });
        }
        w
    }

    pub fn primitive_count(&self) -> usize {
        self.analytic.len() + self.triangles.len()
    }

    /// The closest hit in the ray's interval.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut ray = *ray;
        let mut best: Option<(usize, bool, SurfaceHit)> = None; // (index, is_triangle, hit)
        let mut best_b = [0.0f32; 3];
        let wr = WatertightRay::new(&ray);
        let mut wr = wr;
        for (i, t) in self.triangles.iter().enumerate() {
            if let Some(h) = t.tri.intersect_watertight(&wr) {
                wr.t_max = h.t;
                ray.t_max = h.t;
                best_b = h.b;
                best = Some((
                    i,
                    true,
                    SurfaceHit { t: h.t, point: Vec3A::ZERO, normal: Vec3A::ZERO, uv: Vec2::ZERO },
                ));
            }
        }
        for (i, a) in self.analytic.iter().enumerate() {
            if let Some(h) = intersect_analytic(a, &ray) {
                ray.t_max = h.t;
                best = Some((i, false, h));
            }
        }
        let (i, is_tri, h) = best?;
        Some(if is_tri {
            self.triangle_hit(&self.triangles[i], &ray, h.t, best_b)
        } else {
            self.analytic_hit(i, h)
        })
    }

    /// Whether anything blocks the ray within its interval (a shadow feeler): stops at the
    /// first blocker.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let wr = WatertightRay::new(ray);
        self.triangles.iter().any(|t| t.tri.intersect_watertight(&wr).is_some())
            || self.analytic.iter().any(|a| intersect_analytic(a, ray).is_some())
    }

    fn triangle_hit(&self, t: &Tri, ray: &Ray, dist: f32, b: [f32; 3]) -> Hit {
        let mesh = &self.meshes[t.mesh as usize];
        let [i0, i1, i2] = mesh.indices[t.index as usize].map(|i| i as usize);
        let ng = t.tri.normal();
        let interp3 = |a: &[Vec3]| Vec3A::from(a[i0] * b[0] + a[i1] * b[1] + a[i2] * b[2]);
        let mut ns = if mesh.normals.is_empty() { ng } else { interp3(&mesh.normals).normalize_or(ng) };
        if ns.dot(ng) < 0.0 {
            ns = -ns;
        }
        let uv = if mesh.uvs.is_empty() {
            Vec2::new(b[1], b[2])
        } else {
            mesh.uvs[i0] * b[0] + mesh.uvs[i1] * b[1] + mesh.uvs[i2] * b[2]
        };
        let color = if mesh.colors.is_empty() { Rgb::ONE } else { Vec3::from(interp3(&mesh.colors)) };
        Hit { t: dist, point: ray.at(dist), ng, ns, uv, material: t.material, color }
    }

    fn analytic_hit(&self, i: usize, h: SurfaceHit) -> Hit {
        let a = &self.analytic[i];
        let (point, ng) = if a.identity {
            (h.point, h.normal)
        } else {
            (a.to_world.transform_point3a(h.point), (a.normal_matrix * h.normal).normalize())
        };
        Hit { t: h.t, point, ng, ns: ng, uv: h.uv, material: a.material, color: Rgb::ONE }
    }

    /// The diffuse reflectance at a hit: the material's constant times its texture and the
    /// vertex colour.
    pub fn diffuse(&self, hit: &Hit) -> Rgb {
        let m = &self.materials[hit.material as usize];
        let tex = m
            .diffuse
            .texture
            .and_then(|t| self.textures.get(t as usize))
            .map_or(Rgb::ONE, |t| t.eval(hit.uv));
        m.diffuse.value * tex * hit.color
    }
}

/// Intersect in the object's frame. The local direction is renormalised (shapes rely on unit
/// directions) and distances are scaled back, so non-uniform scales are exact.
#[inline]
fn intersect_analytic(a: &Analytic, ray: &Ray) -> Option<SurfaceHit> {
    if a.identity {
        return a.geometry.intersect(ray);
    }
    let d = a.to_local.transform_vector3a(ray.dir);
    let len = d.length();
    let local = Ray {
        origin: a.to_local.transform_point3a(ray.origin),
        dir: d / len,
        t_min: ray.t_min * len,
        t_max: ray.t_max * len,
        time: ray.time,
    };
    let mut h = a.geometry.intersect(&local)?;
    h.t /= len;
    Some(h)
}

fn local_bounds(g: &Geometry) -> Option<Aabb> {
    Some(match g {
        Geometry::Sphere(s) => Aabb::new(s.center - s.radius, s.center + s.radius),
        Geometry::Plane(_) => return None,
        Geometry::Polygon(p) => p.vertices.iter().fold(Aabb::EMPTY, |b, &v| b.union_point(v)),
        Geometry::Box(b) => *b,
        Geometry::Disc(d) => Aabb::new(d.center - d.radius, d.center + d.radius),
        Geometry::Cylinder(c) => {
            Aabb::new(Vec3A::new(-c.radius, c.y_min, -c.radius), Vec3A::new(c.radius, c.y_max, c.radius))
        }
        Geometry::Cone(c) => {
            Aabb::new(Vec3A::new(-c.radius, 0.0, -c.radius), Vec3A::new(c.radius, c.height, c.radius))
        }
    })
}
