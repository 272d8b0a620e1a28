//! The world a ray tracer sees: a scene flattened into intersectable primitives.
//!
//! Meshes are baked into world-space triangles (the common case stays transform-free);
//! analytic shapes keep their local frame and are hit by transforming the ray, so a rotated
//! box or a squashed sphere is exact. Closed sets are enums: no dynamic dispatch per ray.
//! A BVH finds the candidates; brute force stays available as the reference.

use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};
use prism_accel::{Bvh, Grid, KdTree, Octree, Primitives, SpatialIndex};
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
    /// Displacement per unit time (motion blur).
    pub motion: Vec3A,
    /// Typical uv units per world unit on the surface (see `Hit::uv_scale`).
    pub uv_scale: f32,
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
    /// Texture-coordinate units per world unit at the hit, to turn a footprint in the world
    /// into one in uv for mip-mapping.
    pub uv_scale: f32,
    pub material: u32,
    /// Interpolated vertex colour (white when the mesh has none).
    pub color: Rgb,
    /// The time of the ray that found it (motion blur).
    pub time: f32,
    /// Whether `Emitters` can sample this surface when it emits (so MIS may weight it).
    pub samplable: bool,
}

/// How the world finds what a ray hits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AccelKind {
    /// A binned-SAH bounding volume hierarchy over every bounded primitive.
    #[default]
    Bvh,
    /// Test every primitive: the reference the structures are checked against.
    BruteForce,
    /// A uniform grid walked by 3D-DDA (section 11.1).
    Grid,
    /// An adaptive octree (section 11.2).
    Octree,
    /// An axis-aligned BSP tree with SAH splits (section 11.4).
    KdTree,
}

impl AccelKind {
    pub const ALL: [AccelKind; 5] =
        [AccelKind::Bvh, AccelKind::BruteForce, AccelKind::Grid, AccelKind::Octree, AccelKind::KdTree];
}

/// The structure behind a world, for the kinds other than the default BVH (which keeps its
/// own closure-based fast path).
enum OtherIndex {
    None,
    Grid(Grid),
    Octree(Octree),
    Kd(KdTree),
}

/// The world's bounded primitives as `prism_accel::Primitives`, for the generic structures.
struct WorldPrims<'a> {
    world: &'a World,
}

impl Primitives for WorldPrims<'_> {
    fn count(&self) -> usize {
        self.world.prim_bounds.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        self.world.prim_bounds[i as usize]
    }
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
        self.world.prim_t(i, ray, &WatertightRay::new(ray))
    }
}

pub struct World {
    pub analytic: Vec<Analytic>,
    pub triangles: Vec<Tri>,
    pub meshes: Vec<Arc<Mesh>>,
    /// Displacement per unit time of each mesh (motion blur), indexed like `meshes`.
    pub mesh_motion: Vec<Vec3A>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub bounds: Aabb,
    pub accel: AccelKind,
    /// Over primitive ids: `0..triangles.len()` are triangles, then `bounded` analytic shapes.
    bvh: Bvh,
    /// Analytic shapes with finite bounds (in the BVH) and without (planes: always tested).
    bounded: Vec<u32>,
    prim_bounds: Vec<Aabb>,
    other: OtherIndex,
    unbounded: Vec<u32>,
    /// Off unless a benchmark asks: time spent finding hits (`prism bench` reports the share
    /// of traversal against shading).
    pub clock: TraversalClock,
}

/// Accumulated nanoseconds inside `intersect` and `occluded`, when enabled.
#[derive(Debug, Default)]
pub struct TraversalClock {
    pub enabled: bool,
    nanos: std::sync::atomic::AtomicU64,
}

impl TraversalClock {
    #[inline]
    fn time<T>(&self, f: impl FnOnce() -> T) -> T {
        if !self.enabled {
            return f();
        }
        let t = std::time::Instant::now();
        let r = f();
        self.nanos.fetch_add(t.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
        r
    }

    /// Seconds measured so far (summed over threads).
    pub fn seconds(&self) -> f64 {
        self.nanos.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9
    }
}

impl World {
    pub fn new(scene: &Scene) -> World {
        World::with_accel(scene, AccelKind::Bvh)
    }

    pub fn with_accel(scene: &Scene, accel: AccelKind) -> World {
        let mut w = World {
            analytic: vec![],
            triangles: vec![],
            meshes: vec![],
            mesh_motion: vec![],
            materials: scene.materials.clone(),
            textures: scene.textures.clone(),
            bounds: Aabb::EMPTY,
            accel,
            bvh: Bvh::default(),
            bounded: vec![],
            prim_bounds: vec![],
            other: OtherIndex::None,
            unbounded: vec![],
            clock: TraversalClock::default(),
        };
        let (t0, t1) = scene.camera.shutter;
        // Bounds of something moving by `motion * t` over the shutter interval.
        let swept = |b: Aabb, motion: Vec3| {
            let m = Vec3A::from(motion);
            Aabb { min: b.min + m * t0, max: b.max + m * t0 }
                .union(Aabb { min: b.min + m * t1, max: b.max + m * t1 })
        };
        let mut prim_bounds = Vec::new();
        let mut analytic_bounds = Vec::new();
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
                        let b = swept(Aabb::new(tri.v[0], tri.v[1]).union_point(tri.v[2]), o.motion);
                        w.bounds = w.bounds.union(b);
                        prim_bounds.push(b);
                        w.triangles.push(Tri { tri, mesh: id, index: i as u32, material });
                    }
                    w.meshes.push(Arc::new(mesh));
                    w.mesh_motion.push(o.motion.into());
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
            let index = w.analytic.len() as u32;
            let uv_scale = uv_scale(&geometry) / o.transform.matrix3.determinant().abs().cbrt().max(1e-20);
            match local_bounds(&geometry) {
                Some(b) => {
                    let b = swept(b.transformed(&o.transform), o.motion);
                    w.bounds = w.bounds.union(b);
                    w.bounded.push(index);
                    analytic_bounds.push(b);
                }
                None => w.unbounded.push(index),
            }
            w.analytic.push(Analytic {
                geometry,
                to_world: o.transform,
                to_local: o.transform.inverse(),
                normal_matrix: o.transform.matrix3.inverse().transpose(),
                identity: o.transform == Affine3A::IDENTITY && o.motion == Vec3::ZERO,
                material: o.material,
                motion: o.motion.into(),
                uv_scale,
            });
        }
        prim_bounds.extend(analytic_bounds);
        if accel == AccelKind::Bvh {
            w.bvh = Bvh::build(&prim_bounds);
        }
        w.prim_bounds = prim_bounds;
        let other = {
            let prims = WorldPrims { world: &w };
            match accel {
                AccelKind::Grid => OtherIndex::Grid(Grid::build(&prims, Grid::DEFAULT_DENSITY)),
                AccelKind::Octree => OtherIndex::Octree(Octree::build(
                    &prims,
                    Octree::DEFAULT_MAX_PER_LEAF,
                    Octree::DEFAULT_MAX_DEPTH,
                )),
                AccelKind::KdTree => OtherIndex::Kd(KdTree::build(&prims)),
                AccelKind::Bvh | AccelKind::BruteForce => OtherIndex::None,
            }
        };
        w.other = other;
        w
    }

    pub fn primitive_count(&self) -> usize {
        self.analytic.len() + self.triangles.len()
    }

    /// The BVH, for statistics.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// Distance to primitive `p` (see `bvh`) along `ray`, if it is hit in the ray's interval.
    #[inline]
    fn prim_t(&self, p: u32, ray: &Ray, wr: &WatertightRay) -> Option<f32> {
        let nt = self.triangles.len() as u32;
        if p < nt {
            let t = &self.triangles[p as usize];
            let mut wr = *wr;
            wr.t_max = ray.t_max;
            let motion = self.mesh_motion[t.mesh as usize];
            if motion != Vec3A::ZERO {
                wr.origin = ray.origin - motion * ray.time;
            }
            t.tri.intersect_watertight(&wr).map(|h| h.t)
        } else {
            intersect_analytic(&self.analytic[self.bounded[(p - nt) as usize] as usize], ray).map(|h| h.t)
        }
    }

    /// The closest hit in the ray's interval.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.clock.time(|| self.intersect_untimed(ray))
    }

    fn intersect_untimed(&self, ray: &Ray) -> Option<Hit> {
        let mut ray = *ray;
        let nt = self.triangles.len() as u32;
        // Primitive id: triangles, then bounded analytic; unbounded ones as nt + bounded + k.
        let mut best: Option<u32> = None;
        for (k, &a) in self.unbounded.iter().enumerate() {
            if let Some(h) = intersect_analytic(&self.analytic[a as usize], &ray) {
                ray.t_max = h.t;
                best = Some(nt + self.bounded.len() as u32 + k as u32);
            }
        }
        let wr = WatertightRay::new(&ray);
        match self.accel {
            AccelKind::Bvh => {
                if let Some((p, t)) = self.bvh.closest_hit(&ray, |p, r| self.prim_t(p, r, &wr)) {
                    ray.t_max = t;
                    best = Some(p);
                }
            }
            AccelKind::BruteForce => {
                for p in 0..nt + self.bounded.len() as u32 {
                    if let Some(t) = self.prim_t(p, &ray, &wr) {
                        ray.t_max = t;
                        best = Some(p);
                    }
                }
            }
            _ => {
                let prims = WorldPrims { world: self };
                let hit = match &self.other {
                    OtherIndex::Grid(g) => g.closest_hit(&prims, &ray),
                    OtherIndex::Octree(o) => o.closest_hit(&prims, &ray),
                    OtherIndex::Kd(k) => SpatialIndex::closest_hit(k, &prims, &ray),
                    OtherIndex::None => None,
                };
                if let Some((p, t)) = hit {
                    ray.t_max = t;
                    best = Some(p);
                }
            }
        }
        self.finish_hit(best?, &ray)
    }

    /// Recompute the winning primitive's full hit record (the traversal only keeps `t`); the
    /// same arithmetic on the same ray gives the same `t`.
    fn finish_hit(&self, p: u32, ray: &Ray) -> Option<Hit> {
        let nt = self.triangles.len() as u32;
        let nb = self.bounded.len() as u32;
        if p < nt {
            let t = &self.triangles[p as usize];
            let motion = self.mesh_motion[t.mesh as usize];
            let shifted = Ray { origin: ray.origin - motion * ray.time, ..*ray };
            let h = t.tri.intersect(&shifted)?;
            let mut hit = self.triangle_hit(t, &shifted, h.t, h.b);
            hit.point += motion * ray.time;
            return Some(hit);
        }
        let a = if p < nt + nb {
            self.bounded[(p - nt) as usize]
        } else {
            self.unbounded[(p - nt - nb) as usize]
        };
        let h = intersect_analytic(&self.analytic[a as usize], ray)?;
        Some(self.analytic_hit(a as usize, h, ray))
    }

    /// Whether anything blocks the ray within its interval (a shadow feeler): stops at the
    /// first blocker.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.clock.time(|| self.occluded_untimed(ray))
    }

    fn occluded_untimed(&self, ray: &Ray) -> bool {
        if self.unbounded.iter().any(|&a| intersect_analytic(&self.analytic[a as usize], ray).is_some()) {
            return true;
        }
        let wr = WatertightRay::new(ray);
        match self.accel {
            AccelKind::Bvh => self.bvh.any_hit(ray, |p, r| self.prim_t(p, r, &wr).is_some()),
            AccelKind::BruteForce => (0..(self.triangles.len() + self.bounded.len()) as u32)
                .any(|p| self.prim_t(p, ray, &wr).is_some()),
            _ => {
                let prims = WorldPrims { world: self };
                match &self.other {
                    OtherIndex::Grid(g) => g.any_hit(&prims, ray),
                    OtherIndex::Octree(o) => o.any_hit(&prims, ray),
                    OtherIndex::Kd(k) => SpatialIndex::any_hit(k, &prims, ray),
                    OtherIndex::None => false,
                }
            }
        }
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
        let uv_scale = if mesh.uvs.is_empty() {
            1.0 / (2.0 * t.tri.area()).sqrt().max(1e-12)
        } else {
            let (a, b, c) = (mesh.uvs[i0], mesh.uvs[i1], mesh.uvs[i2]);
            ((b - a).perp_dot(c - a).abs() / (2.0 * t.tri.area()).max(1e-20)).sqrt()
        };
        Hit {
            t: dist,
            point: ray.at(dist),
            ng,
            ns,
            uv,
            uv_scale,
            material: t.material,
            color,
            time: ray.time,
            samplable: true,
        }
    }

    fn analytic_hit(&self, i: usize, h: SurfaceHit, ray: &Ray) -> Hit {
        let a = &self.analytic[i];
        let (point, ng) = if a.identity {
            (h.point, h.normal)
        } else {
            (a.to_world.transform_point3a(h.point), (a.normal_matrix * h.normal).normalize())
        };
        let point = point + a.motion * ray.time;
        let uv_scale = a.uv_scale;
        let samplable = matches!(a.geometry, Geometry::Polygon(_) | Geometry::Sphere(_) | Geometry::Disc(_));
        Hit {
            t: h.t,
            point,
            ng,
            ns: ng,
            uv: h.uv,
            uv_scale,
            material: a.material,
            color: Rgb::ONE,
            time: ray.time,
            samplable,
        }
    }

    /// The diffuse reflectance at a hit: the material's constant times its texture and the
    /// vertex colour. `footprint` is the width in world units that the lookup stands for (the
    /// ray cone's width at the hit): textures are filtered over it (mip-mapping).
    pub fn diffuse(&self, hit: &Hit, footprint: f32) -> Rgb {
        let m = &self.materials[hit.material as usize];
        let tex = m
            .diffuse
            .texture
            .and_then(|t| self.textures.get(t as usize))
            .map_or(Rgb::ONE, |t| t.eval_filtered(hit.uv, footprint * hit.uv_scale));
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
        origin: a.to_local.transform_point3a(ray.origin - a.motion * ray.time),
        dir: d / len,
        t_min: ray.t_min * len,
        t_max: ray.t_max * len,
        time: ray.time,
    };
    let mut h = a.geometry.intersect(&local)?;
    h.t /= len;
    Some(h)
}

/// Rough uv units per local unit of each shape's parameterisation (isotropic: the geometric
/// mean of the two directions).
fn uv_scale(g: &Geometry) -> f32 {
    use std::f32::consts::PI;
    match g {
        // Planes and polygons use world coordinates in their plane as uv.
        Geometry::Plane(_) | Geometry::Polygon(_) => 1.0,
        // u around (2 pi r), v pole to pole (pi r).
        Geometry::Sphere(s) => 1.0 / (PI * s.radius * std::f32::consts::SQRT_2),
        Geometry::Disc(d) => 1.0 / (d.radius * (2.0 * PI).sqrt()),
        Geometry::Cylinder(c) => 1.0 / (2.0 * PI * c.radius * (c.y_max - c.y_min)).sqrt(),
        Geometry::Cone(c) => 1.0 / (2.0 * PI * c.radius * c.height).sqrt(),
        Geometry::Box(b) => {
            let e = b.extent();
            1.0 / ((e.x * e.y * e.z).cbrt()).max(1e-20)
        }
    }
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
