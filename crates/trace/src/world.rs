//! The world a ray tracer sees: a scene flattened into intersectable primitives.
//!
//! Meshes are baked into world-space triangles (the common case stays transform-free);
//! analytic shapes keep their local frame and are hit by transforming the ray, so a rotated
//! box or a squashed sphere is exact. Closed sets are enums: no dynamic dispatch per ray.
//! A BVH finds the candidates; brute force stays available as the reference.
//!
//! Convex planar polygons that neither move nor carry a transform (the quads of a Cornell
//! box, a checkerboard floor) are fanned into triangles, so every structure tests them with
//! the watertight triangle test; their hits still report the polygon's plane normal, its
//! material and its projected uv. With the default [`AccelKind::Bvh`] all static triangles
//! (mesh and polygon) go into an 8-wide BVH with packed triangles ([`WideTriangleBvh8`]),
//! and what remains (moving triangles, other bounded shapes) into a binary BVH.

use crate::bsdf::Bsdf;
use crate::material_bsdf::bsdf_for;
use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};
use prism_accel::{Bvh, Grid, KdTree, Octree, Primitives, SpatialIndex, WideTriangleBvh8};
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

/// What a mesh triangle's hits share, computed once.
#[derive(Clone, Copy, Debug)]
struct TriFrame {
    /// Unit geometric normal.
    ng: Vec3A,
    /// See `Hit::uv_scale`.
    uv_scale: f32,
    /// No vertex normals, uvs or colours, no motion, an untextured material: a hit needs
    /// no barycentric coordinates (its uv is never read), so none are computed.
    plain: bool,
    /// Its material bends the shading normal (a bump or normal map): kept here so that hits
    /// on other triangles do not read the material (the struct stays 32 bytes).
    mapped: bool,
}

/// One triangle of the fan of a polygon that is tested as triangles (see the module docs).
#[derive(Clone, Copy, Debug)]
struct PolyTri {
    tri: Triangle,
    /// The polygon, in `World::analytic`.
    analytic: u32,
    /// The coordinates the polygon projects to for its uv (those its normal does not
    /// dominate), as `Polygon` picks them.
    axes: (u8, u8),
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
    /// Texture coordinates (zero on mesh triangles that nothing textures, see `TriFrame`).
    pub uv: Vec2,
    /// Texture-coordinate units per world unit at the hit, to turn a footprint in the world
    /// into one in uv for mip-mapping.
    pub uv_scale: f32,
    pub material: u32,
    /// Interpolated vertex colour (white when the mesh has none).
    pub color: Rgb,
    /// The time of the ray that found it (motion blur).
    pub time: f32,
    /// The primitive hit: how `Emitters` finds the light a path met, to weight it by MIS.
    pub prim: HitPrim,
}

/// Which primitive a [`Hit`] is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HitPrim {
    /// A mesh triangle, by its index in `World::triangles`.
    Triangle(u32),
    /// An analytic primitive (polygons included), by its index in `World::analytic`.
    Analytic(u32),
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
    /// Per material, its BSDF (with Phong and with Blinn-Phong glossy lobes) when its
    /// reflectance is the same everywhere (no texture): built once, not at every hit.
    constant_bsdfs: Vec<Option<[Bsdf; 2]>>,
    pub bounds: Aabb,
    pub accel: AccelKind,
    /// Primitive ids: `0..triangles.len()` are mesh triangles, then the `poly_tris`, then
    /// the `bounded` analytic shapes.
    ///
    /// With [`AccelKind::Bvh`]: the static triangles (mesh triangles that do not move, and
    /// polygon triangles), whose ids in this tree are their primitive ids.
    wide: WideTriangleBvh8,
    /// With [`AccelKind::Bvh`]: a binary BVH over the other bounded primitives (moving
    /// triangles and analytic shapes); its id `i` is primitive `rest_ids[i]`.
    bvh: Bvh,
    rest_ids: Vec<u32>,
    /// Per mesh triangle, computed once.
    tri_frames: Vec<TriFrame>,
    /// Polygons tested as fans of triangles (their analytic entries are in neither list below).
    poly_tris: Vec<PolyTri>,
    /// Analytic shapes with finite bounds (in the BVH) and without (planes: always tested).
    bounded: Vec<u32>,
    prim_bounds: Vec<Aabb>,
    other: OtherIndex,
    unbounded: Vec<u32>,
    /// Off unless a benchmark asks: time spent finding hits (`prism bench` reports the share
    /// of traversal against shading).
    pub clock: TraversalClock,
    /// Whether any material is cut out by an alpha (see [`World::intersect`]).
    has_alpha: bool,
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
            constant_bsdfs: vec![],
            bounds: Aabb::EMPTY,
            accel,
            wide: WideTriangleBvh8::default(),
            bvh: Bvh::default(),
            rest_ids: vec![],
            tri_frames: vec![],
            poly_tris: vec![],
            bounded: vec![],
            prim_bounds: vec![],
            other: OtherIndex::None,
            unbounded: vec![],
            clock: TraversalClock::default(),
            has_alpha: false,
        };
        let (t0, t1) = scene.camera.shutter;
        // Bounds of something moving by `motion * t` over the shutter interval.
        let swept = |b: Aabb, motion: Vec3| {
            let m = Vec3A::from(motion);
            Aabb { min: b.min + m * t0, max: b.max + m * t0 }
                .union(Aabb { min: b.min + m * t1, max: b.max + m * t1 })
        };
        let mut prim_bounds = Vec::new();
        let mut poly_bounds = Vec::new();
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
            let identity = o.transform == Affine3A::IDENTITY && o.motion == Vec3::ZERO;
            let fan = match &geometry {
                Geometry::Polygon(p) if identity => polygon_fan(p),
                _ => None,
            };
            match local_bounds(&geometry) {
                Some(b) if fan.is_some() => {
                    w.bounds = w.bounds.union(b);
                    let (tris, axes) = fan.unwrap();
                    for tri in tris {
                        poly_bounds.push(Aabb::new(tri.v[0], tri.v[1]).union_point(tri.v[2]));
                        w.poly_tris.push(PolyTri { tri, analytic: index, axes });
                    }
                }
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
                identity,
                material: o.material,
                motion: o.motion.into(),
                uv_scale,
            });
        }
        prim_bounds.extend(poly_bounds);
        prim_bounds.extend(analytic_bounds);
        if accel == AccelKind::Bvh {
            // Static triangles by primitive id (moving ones as NaN: the wide tree leaves them
            // out); everything else in the binary tree.
            let nt = w.triangles.len();
            let mut tris: Vec<Triangle> = Vec::with_capacity(nt + w.poly_tris.len());
            for t in &w.triangles {
                if w.mesh_motion[t.mesh as usize] == Vec3A::ZERO {
                    tris.push(t.tri);
                } else {
                    tris.push(Triangle { v: [Vec3A::NAN; 3] });
                    w.rest_ids.push(tris.len() as u32 - 1);
                }
            }
            tris.extend(w.poly_tris.iter().map(|p| p.tri));
            w.rest_ids.extend(tris.len() as u32..prim_bounds.len() as u32);
            // Spatial splits: the same hits, and faster where long triangles overlap
            // (measured: path tracing inside Sponza 1.1x, for a build 1.3x as long on a fine
            // mesh); scenes of fewer than 64 triangles get the object-split tree.
            w.wide = WideTriangleBvh8::build_spatial(&tris);
            let rest_bounds: Vec<Aabb> = w.rest_ids.iter().map(|&p| prim_bounds[p as usize]).collect();
            w.bvh = Bvh::build(&rest_bounds);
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
        w.constant_bsdfs = w
            .materials
            .iter()
            .map(|m| {
                let textured = m.diffuse.texture.and_then(|t| w.textures.get(t as usize)).is_some();
                (!textured).then(|| [false, true].map(|blinn| bsdf_for(m, m.diffuse.value, blinn)))
            })
            .collect();
        w.tri_frames = w.triangles.iter().map(|t| w.triangle_frame(t)).collect();
        w.has_alpha = w.materials.iter().any(|m| m.alpha.is_some());
        w
    }

    pub fn primitive_count(&self) -> usize {
        self.analytic.len() + self.triangles.len()
    }

    /// The binary BVH over the primitives that are not static triangles, for statistics
    /// (with [`AccelKind::Bvh`]; empty otherwise).
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The 8-wide BVH over the static triangles, for statistics (with [`AccelKind::Bvh`]).
    pub fn wide_bvh(&self) -> &WideTriangleBvh8 {
        &self.wide
    }

    /// Number of primitives the structures index: triangles (including those that stand for
    /// polygons) and bounded analytic shapes.
    fn indexed_count(&self) -> u32 {
        (self.triangles.len() + self.poly_tris.len() + self.bounded.len()) as u32
    }

    /// Distance to primitive `p` (see `bvh`) along `ray`, if it is hit in the ray's interval.
    #[inline]
    fn prim_t(&self, p: u32, ray: &Ray, wr: &WatertightRay) -> Option<f32> {
        let nt = self.triangles.len() as u32;
        let np = self.poly_tris.len() as u32;
        if p < nt {
            let t = &self.triangles[p as usize];
            let mut wr = *wr;
            wr.t_max = ray.t_max;
            let motion = self.mesh_motion[t.mesh as usize];
            if motion != Vec3A::ZERO {
                wr.origin = ray.origin - motion * ray.time;
            }
            t.tri.intersect_watertight(&wr).map(|h| h.t)
        } else if p < nt + np {
            let mut wr = *wr;
            wr.t_max = ray.t_max;
            self.poly_tris[(p - nt) as usize].tri.intersect_watertight(&wr).map(|h| h.t)
        } else {
            intersect_analytic(&self.analytic[self.bounded[(p - nt - np) as usize] as usize], ray)
                .map(|h| h.t)
        }
    }

    /// The closest hit in the ray's interval. Surfaces cut out by an alpha
    /// ([`prism_scene::Alpha`]) are passed through where the ray misses them: the search goes
    /// on beyond the hit along the same ray.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.clock.time(|| if self.has_alpha { self.intersect_cut(ray) } else { self.intersect_untimed(ray) })
    }

    /// [`World::intersect`] in a world with cut-outs: up to 64 surfaces passed through (the
    /// 64th is taken as solid, so dense foliage does not leak light).
    fn intersect_cut(&self, ray: &Ray) -> Option<Hit> {
        let mut r = *ray;
        for k in 0..64 {
            let hit = self.intersect_untimed(&r)?;
            if k == 63 || self.solid_at(&hit, ray.dir) {
                return Some(hit);
            }
            // Strictly beyond this hit (distances stay those of the first ray).
            r.t_min = f32::from_bits(hit.t.max(r.t_min).to_bits() + 1);
            if r.t_min >= r.t_max {
                return None;
            }
        }
        None
    }

    /// Whether the ray along `dir` that found `hit` stops there: its material's alpha at the
    /// hit, 1 without one; a fractional alpha decides by a hash of the point and direction.
    fn solid_at(&self, hit: &Hit, dir: Vec3A) -> bool {
        let Some(a) = self.materials[hit.material as usize].alpha else { return true };
        let tex = a.texture.and_then(|t| self.textures.get(t as usize)).map_or(1.0, |t| t.eval(hit.uv).x);
        let alpha = a.value * tex;
        if alpha >= 1.0 {
            return true;
        }
        if alpha.is_nan() || alpha <= 0.0 {
            return false;
        }
        let bits = |v: Vec3A| {
            (v.x.to_bits() as u64) ^ ((v.y.to_bits() as u64) << 21) ^ ((v.z.to_bits() as u64) << 42)
        };
        let h =
            prism_core::sampling::mix64(bits(hit.point) ^ prism_core::sampling::mix64(bits(dir) ^ 0x9e37));
        ((h >> 40) as f32 / (1u64 << 24) as f32) < alpha
    }

    fn intersect_untimed(&self, ray: &Ray) -> Option<Hit> {
        let mut ray = *ray;
        let n = self.indexed_count();
        // Primitive id: indexed ones (see `wide`), then unbounded ones as n + k.
        let mut best: Option<u32> = None;
        for (k, &a) in self.unbounded.iter().enumerate() {
            if let Some(h) = intersect_analytic(&self.analytic[a as usize], &ray) {
                ray.t_max = h.t;
                best = Some(n + k as u32);
            }
        }
        match self.accel {
            AccelKind::Bvh => {
                if let Some((p, t)) = self.wide.closest_hit(&ray) {
                    ray.t_max = t;
                    best = Some(p);
                }
                if !self.rest_ids.is_empty() {
                    let wr = WatertightRay::new(&ray);
                    let hit =
                        self.bvh.closest_hit(&ray, |i, r| self.prim_t(self.rest_ids[i as usize], r, &wr));
                    // An exact tie stays with the static triangle (the lower id).
                    if let Some((i, t)) = hit
                        && (best.is_none() || t < ray.t_max)
                    {
                        ray.t_max = t;
                        best = Some(self.rest_ids[i as usize]);
                    }
                }
            }
            AccelKind::BruteForce => {
                let wr = WatertightRay::new(&ray);
                for p in 0..n {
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
        let np = self.poly_tris.len() as u32;
        let nb = self.bounded.len() as u32;
        if p < nt {
            let t = &self.triangles[p as usize];
            if self.tri_frames[p as usize].plain {
                // Nothing to interpolate: the traversal's distance is all the hit needs.
                return Some(self.triangle_hit(p as usize, ray, ray.t_max, [1.0, 0.0, 0.0]));
            }
            let motion = self.mesh_motion[t.mesh as usize];
            let shifted = Ray { origin: ray.origin - motion * ray.time, ..*ray };
            let h = t.tri.intersect(&shifted)?;
            let mut hit = self.triangle_hit(p as usize, &shifted, h.t, h.b);
            hit.point += motion * ray.time;
            return Some(hit);
        }
        if p < nt + np {
            // The traversal's distance is the watertight test's, which this ray (`t_max` at
            // the hit) reproduces; the record is the polygon's.
            return Some(self.poly_hit(&self.poly_tris[(p - nt) as usize], ray, ray.t_max));
        }
        let a = if p < nt + np + nb {
            self.bounded[(p - nt - np) as usize]
        } else {
            self.unbounded[(p - nt - np - nb) as usize]
        };
        // The traversal's distance came back from the object's frame (t / len), and the
        // local test's bound goes there again (t_max * len), which can round below the local
        // distance: without a few ulps of slack the hit just found would be lost (7% of the
        // rays at a rotated, scaled rectangle were).
        let slack = Ray { t_max: ray.t_max * (1.0 + 4.0 * f32::EPSILON), ..*ray };
        let h = intersect_analytic(&self.analytic[a as usize], &slack)?;
        Some(self.analytic_hit(a as usize, h, ray))
    }

    /// Whether anything blocks the ray within its interval (a shadow feeler): stops at the
    /// first blocker.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        // With cut-outs, a blocker the fast test finds is confirmed by walking the hits.
        self.clock
            .time(|| self.occluded_untimed(ray) && (!self.has_alpha || self.intersect_cut(ray).is_some()))
    }

    fn occluded_untimed(&self, ray: &Ray) -> bool {
        if self.unbounded.iter().any(|&a| intersect_analytic(&self.analytic[a as usize], ray).is_some()) {
            return true;
        }
        match self.accel {
            AccelKind::Bvh => {
                self.wide.any_hit(ray)
                    || (!self.rest_ids.is_empty() && {
                        let wr = WatertightRay::new(ray);
                        self.bvh.any_hit(ray, |i, r| self.prim_t(self.rest_ids[i as usize], r, &wr).is_some())
                    })
            }
            AccelKind::BruteForce => {
                let wr = WatertightRay::new(ray);
                (0..self.indexed_count()).any(|p| self.prim_t(p, ray, &wr).is_some())
            }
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

    /// What every hit on a mesh triangle shares (see `TriFrame`).
    fn triangle_frame(&self, t: &Tri) -> TriFrame {
        let mesh = &self.meshes[t.mesh as usize];
        let m = &self.materials[t.material as usize];
        let mapped = m.normal_map.is_some();
        let plain = mesh.normals.is_empty()
            && mesh.uvs.is_empty()
            && !mapped
            && m.alpha.is_none()
            && mesh.colors.is_empty()
            && self.mesh_motion[t.mesh as usize] == Vec3A::ZERO
            && self.constant_bsdfs.get(t.material as usize).is_some_and(Option::is_some);
        let [i0, i1, i2] = mesh.indices[t.index as usize].map(|i| i as usize);
        let uv_scale = if mesh.uvs.is_empty() {
            1.0 / (2.0 * t.tri.area()).sqrt().max(1e-12)
        } else {
            let (a, b, c) = (mesh.uvs[i0], mesh.uvs[i1], mesh.uvs[i2]);
            ((b - a).perp_dot(c - a).abs() / (2.0 * t.tri.area()).max(1e-20)).sqrt()
        };
        TriFrame { ng: t.tri.normal(), uv_scale, plain, mapped }
    }

    fn triangle_hit(&self, p: usize, ray: &Ray, dist: f32, b: [f32; 3]) -> Hit {
        let t = &self.triangles[p];
        let mesh = &self.meshes[t.mesh as usize];
        let [i0, i1, i2] = mesh.indices[t.index as usize].map(|i| i as usize);
        let TriFrame { ng, uv_scale, mapped, .. } = self.tri_frames[p];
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
        if mapped && let Some(map) = self.materials[t.material as usize].normal_map {
            // Without uvs a triangle's corners have (0, 0), (1, 0), (0, 1), as `uv` above.
            let uvs = if mesh.uvs.is_empty() {
                [Vec2::ZERO, Vec2::X, Vec2::Y]
            } else {
                [mesh.uvs[i0], mesh.uvs[i1], mesh.uvs[i2]]
            };
            if let Some((dpdu, dpdv)) = crate::normal_map::triangle_tangents(t.tri.v, uvs) {
                ns = crate::normal_map::bend(map, &self.textures, uv, ns, ng, dpdu, dpdv);
            }
        }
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
            prim: HitPrim::Triangle(p as u32),
        }
    }

    /// The hit record of a polygon met through one of its fan triangles at distance `t`: what
    /// `Polygon::intersect` and `analytic_hit` give for a static polygon, at that distance.
    fn poly_hit(&self, pt: &PolyTri, ray: &Ray, t: f32) -> Hit {
        let a = &self.analytic[pt.analytic as usize];
        let normal = match &a.geometry {
            Geometry::Polygon(p) => p.normal(),
            _ => pt.tri.normal(),
        };
        let point = ray.at(t);
        Hit {
            t,
            point,
            ng: normal,
            ns: normal,
            uv: Vec2::new(point[pt.axes.0 as usize], point[pt.axes.1 as usize]),
            uv_scale: a.uv_scale,
            material: a.material,
            color: Rgb::ONE,
            time: ray.time,
            prim: HitPrim::Analytic(pt.analytic),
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
            prim: HitPrim::Analytic(i as u32),
        }
    }

    /// The material that scatters at `hit` seen along `dir`: the hit's own, or for a pbrt
    /// `mix`, one of its two by a hash of the point and direction (nested mixes in turn), as
    /// pbrt-v4 chooses: deterministic, so images do not depend on threads.
    #[inline]
    pub fn resolve_mix(&self, material: u32, point: Vec3A, dir: Vec3A) -> u32 {
        let mut m = material;
        for _ in 0..8 {
            let Some(prism_scene::Bxdf::Mix { a, b, amount }) = self.materials[m as usize].bxdf else {
                break;
            };
            let bits = |v: Vec3A| {
                (v.x.to_bits() as u64) ^ ((v.y.to_bits() as u64) << 21) ^ ((v.z.to_bits() as u64) << 42)
            };
            let h =
                prism_core::sampling::mix64(bits(point) ^ prism_core::sampling::mix64(bits(dir) ^ m as u64));
            let u = (h >> 40) as f32 / (1u64 << 24) as f32;
            m = if u < amount { b } else { a };
        }
        m
    }

    /// The BSDF at `hit` when it does not depend on where the surface was hit (an
    /// untextured material, no vertex colour): `bsdf_for(material, diffuse(hit, _), blinn)`,
    /// built once per material.
    #[inline]
    pub fn constant_bsdf(&self, hit: &Hit, blinn: bool) -> Option<&Bsdf> {
        if hit.color != Rgb::ONE {
            return None;
        }
        self.constant_bsdfs.get(hit.material as usize)?.as_ref().map(|b| &b[blinn as usize])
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

/// A convex planar polygon as a fan of triangles `(v0, vk, vk+1)` (zero-area ones left out),
/// with the axes of its uv projection; `None` for a polygon that must keep its own test
/// (concave, or not flat to within a few ulps).
fn polygon_fan(p: &Polygon) -> Option<(Vec<Triangle>, (u8, u8))> {
    let v = &p.vertices;
    if !p.is_convex() {
        return None;
    }
    let scale = v.iter().fold(1.0f32, |m, v| m.max(v.abs().max_element()));
    if v.iter().any(|&x| p.plane().signed_distance(x).abs() > 4.0 * f32::EPSILON * scale) {
        return None;
    }
    let n = p.normal();
    // Turning once around (not a star, whose turns also all go one way).
    let m = v.len();
    let turning: f32 = (0..m)
        .map(|i| {
            let (e1, e2) = (v[(i + 1) % m] - v[i], v[(i + 2) % m] - v[(i + 1) % m]);
            n.dot(e1.cross(e2)).atan2(e1.dot(e2))
        })
        .sum();
    if (turning - std::f32::consts::TAU).abs() > 1e-3 {
        return None;
    }
    // `Polygon::new`'s choice: drop the normal's dominant axis.
    let axes = (p.axes().0 as u8, p.axes().1 as u8);
    let tris: Vec<Triangle> = (1..v.len() - 1)
        .map(|k| Triangle { v: [v[0], v[k], v[k + 1]] })
        .filter(|t| (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).dot(n) > 0.0)
        .collect();
    (!tris.is_empty()).then_some((tris, axes))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every ray aimed inside a rotated, non-uniformly scaled rectangle (tested in its own
    /// frame) hits it: the hit the traversal found is not lost when its record is rebuilt.
    #[test]
    fn transformed_polygons_keep_every_hit() {
        use prism_core::shape::InsideTest;
        use prism_scene::{Material, Object, Scene, Shape};
        let cam = prism_core::Camera::look_at(
            prism_core::CameraKind::Pinhole { fov: 1.0 },
            glam::Vec3::new(0.0, 2.2, 2.6),
            glam::Vec3::ZERO,
            glam::Vec3::Y,
            8,
            8,
        )
        .unwrap();
        let mut scene = Scene::new("floor", cam);
        let m = scene.add_material(Material::default());
        let square = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let vertices = square.iter().map(|p| glam::Vec3::new(p[0], p[1], 0.0)).collect();
        let transform = Affine3A::from_rotation_x(-std::f32::consts::FRAC_PI_2)
            * Affine3A::from_scale(glam::Vec3::new(3.0, 3.0, 1.0));
        let shape = Shape::Polygon { vertices, test: InsideTest::EdgeSide };
        scene.objects.push(Object {
            name: "floor".into(),
            shape,
            material: m,
            transform,
            motion: glam::Vec3::ZERO,
        });
        for accel in [AccelKind::Bvh, AccelKind::BruteForce] {
            let w = World::with_accel(&scene, accel);
            let mut misses = 0;
            for i in 0..4096 {
                let target =
                    Vec3A::new((i % 64) as f32 / 32.0 - 1.0, 0.0, (i / 64) as f32 / 32.0 - 1.0) * 2.5;
                let origin = Vec3A::new(0.0, 2.2, 2.6);
                let ray = Ray {
                    origin,
                    dir: (target - origin).normalize(),
                    t_min: 0.0,
                    t_max: f32::INFINITY,
                    time: 0.0,
                };
                misses += w.intersect(&ray).is_none() as u32;
            }
            assert_eq!(misses, 0, "{accel:?}");
        }
    }

    /// A convex quad is tested as two triangles; a concave polygon and a star keep the
    /// polygon's own test.
    #[test]
    fn which_polygons_become_triangles() {
        use prism_core::shape::InsideTest;
        let poly = |v: &[[f32; 2]]| {
            Polygon::new(v.iter().map(|p| Vec3A::new(p[0], p[1], -1.0)).collect(), InsideTest::Crossing)
                .unwrap()
        };
        let quad = polygon_fan(&poly(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])).unwrap();
        assert_eq!(quad.0.len(), 2);
        assert_eq!(quad.1, (0, 1));
        assert!(polygon_fan(&poly(&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]])).is_none());
        let star: Vec<[f32; 2]> = (0..5)
            .map(|k| {
                let a = std::f32::consts::TAU * (2 * k) as f32 / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(polygon_fan(&poly(&star)).is_none());
    }
}
