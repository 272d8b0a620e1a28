//! Area lights: every emissive surface of the world, sampled so shadow feelers can be aimed
//! at them (soft shadows come from many such samples). Spheres seen from outside are
//! sampled over the cone they subtend, and rectangles and triangles seen at a large solid
//! angle over that angle; other lights, rectangles and triangles that look small, and the
//! fan pieces of other polygons (a hit names the polygon, not the piece), by area.

use crate::world::{Geometry, Hit, HitPrim, World};
use glam::{Vec2, Vec3A};
use prism_core::Rgb;
use prism_core::color::luminance;
use prism_core::sampling::{
    SphericalRect, SphericalTri, concentric_disc, sphere_cone, sphere_cone_pdf, uniform_sphere,
    uniform_triangle,
};
use prism_core::shape::orthonormal_basis;

/// Rectangles and triangles whose solid angle, estimated as area x cosine / distance^2
/// from the centre, is at least this (steradians) are sampled by solid angle. Below it,
/// area sampling's density varies little over the light and the spherical polygon's long
/// chain of divisions and roots costs more than it saves. Measured at 64 spp on 2 threads
/// against 4096-spp references: a floor 0.25 under a 1.2 x 1 light, direct light only, has
/// 3.4x less error than by area at this bound (11x at 0.1, 16x at 0.05), the same light as a
/// two-triangle mesh 1.65x; on Mitsuba's Cornell box 0.05 took 16% longer for 3% less error,
/// and this bound gives 1% less error for 3% more time (medians of 8 alternating runs).
const SOLID_ANGLE_MIN: f32 = 0.2;

#[derive(Clone, Copy, Debug)]
enum Piece {
    /// `normal` is `e1.cross(e2).normalize()`, computed once. `solid`: whether it may be
    /// sampled by solid angle (not a fan piece of a polygon, whose hits name only the
    /// polygon, not the piece).
    Triangle {
        p0: Vec3A,
        e1: Vec3A,
        e2: Vec3A,
        normal: Vec3A,
        solid: bool,
    },
    /// `p0 + u e1 + v e2` for `u, v` in [0, 1]: a quad light sampled as one piece, so a
    /// stratified 2D sample stays stratified over the whole light (two fan triangles would
    /// spend a separate number on the choice between them).
    Parallelogram {
        p0: Vec3A,
        e1: Vec3A,
        e2: Vec3A,
        normal: Vec3A,
    },
    /// A parallelogram with square corners, `p0 + s lx x + t ly y` (unit `x`, `y`): sampled by
    /// solid angle from points that see it large.
    Rectangle {
        p0: Vec3A,
        x: Vec3A,
        lx: f32,
        y: Vec3A,
        ly: f32,
        normal: Vec3A,
    },
    Sphere {
        center: Vec3A,
        radius: f32,
    },
    Disc {
        center: Vec3A,
        normal: Vec3A,
        radius: f32,
    },
}

#[derive(Clone, Copy, Debug)]
struct Emitter {
    piece: Piece,
    area: f32,
    radiance: Rgb,
    two_sided: bool,
    /// Density per unit area of a point sampled on this emitter by area (its pick
    /// probability over its area), computed once.
    pdf_area: f32,
}

/// A light point drawn for a shading point, with what an estimator needs.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the shading point to the light point.
    pub wi: Vec3A,
    /// The light point moved off the light toward the shading point: where a shadow feeler
    /// ends.
    pub target: Vec3A,
    pub radiance: Rgb,
    /// Density of having drawn this direction, per unit solid angle at the shading point
    /// (the pick of the light included).
    pub pdf: f32,
    /// The light's unit normal at the point (for bidirectional methods' densities).
    pub normal: Vec3A,
    /// The density per unit area with which [`Emitters::sample_emission`] starts a light
    /// path at this point (the pick included): bidirectional methods weight by it.
    pub pdf_area: f32,
    /// Whether the light emits from both sides.
    pub two_sided: bool,
}

/// A point drawn on the lights to start a light path from (bidirectional methods).
#[derive(Clone, Copy, Debug)]
pub struct EmissionPoint {
    pub point: Vec3A,
    pub normal: Vec3A,
    pub radiance: Rgb,
    /// Density per unit area, the pick of the light included.
    pub pdf_area: f32,
    /// Whether both sides emit.
    pub two_sided: bool,
}

/// Whether a flat light of this area and normal, its centre at `d` from the shading point,
/// covers about [`SOLID_ANGLE_MIN`] or more: area |cos| / |d|^2 >= the bound, squared so
/// that no root or division joins the sample's chain of dependent operations. (A point at
/// the centre gives NaN, which samples by area.)
#[inline]
fn looks_large(area: f32, normal: Vec3A, d: Vec3A) -> bool {
    let (a, d2) = (area * normal.dot(d), d.length_squared());
    a * a >= SOLID_ANGLE_MIN * SOLID_ANGLE_MIN * d2 * d2 * d2
}

/// Move a light point off its surface to the side the shadow feeler arrives from.
#[inline]
fn offset_toward(point: Vec3A, normal: Vec3A, wi: Vec3A) -> Vec3A {
    prism_core::ray::offset_origin(point, if normal.dot(wi) < 0.0 { normal } else { -normal })
}

/// A quad whose opposite sides are equal (to a few ulps of its size) as one piece, with
/// its area; `None` for other polygons.
fn parallelogram(v: &[Vec3A]) -> Option<(Piece, f32)> {
    let [a, b, c, d] = v else { return None };
    let (e1, e2) = (*b - *a, *d - *a);
    let scale = e1.length().max(e2.length());
    let n = e1.cross(e2);
    let area = n.length();
    let flat = (*c - *a - e1 - e2).length() <= 1e-5 * scale;
    if !(flat && area > 0.0 && area.is_finite()) {
        return None;
    }
    let normal = n / area;
    let (lx, ly) = (e1.length(), e2.length());
    let square = e1.dot(e2).abs() <= 1e-5 * lx * ly;
    let piece = if square {
        Piece::Rectangle { p0: *a, x: e1 / lx, lx, y: e2 / ly, ly, normal }
    } else {
        Piece::Parallelogram { p0: *a, e1, e2, normal }
    };
    Some((piece, area))
}

impl Emitter {
    /// The spherical triangle of a triangle light seen from `p`, when `p` sees it large
    /// enough to sample it so (the same answer for `sample` and `pdf`).
    #[inline]
    fn spherical_tri(&self, p: Vec3A) -> Option<SphericalTri> {
        let Piece::Triangle { p0, e1, e2, normal, solid: true } = self.piece else { return None };
        let d = p0 + (e1 + e2) * (1.0 / 3.0) - p;
        looks_large(self.area, normal, d).then(|| SphericalTri::new(p, [p0, p0 + e1, p0 + e2], normal))?
    }

    /// The spherical rectangle of a rectangle light seen from `p`, when `p` sees it large
    /// enough to sample it so (the same answer for `sample` and `pdf`).
    #[inline]
    fn spherical_rect(&self, p: Vec3A) -> Option<SphericalRect> {
        let Piece::Rectangle { p0, x, lx, y, ly, normal } = self.piece else { return None };
        let d = p0 + x * (0.5 * lx) + y * (0.5 * ly) - p;
        looks_large(self.area, normal, d).then(|| SphericalRect::new(p, p0, x, lx, y, ly))?
    }
}

fn triangle_piece(p0: Vec3A, e1: Vec3A, e2: Vec3A, solid: bool) -> Piece {
    Piece::Triangle { p0, e1, e2, normal: e1.cross(e2).normalize(), solid }
}

/// All emissive surfaces, chosen in proportion to their power (area times luminance).
#[derive(Clone, Debug, Default)]
pub struct Emitters {
    list: Vec<Emitter>,
    cdf: Vec<f32>,
    total: f32,
    /// For each analytic primitive of the world, the emitter it is (its first piece), or
    /// `u32::MAX`: how the density of a light that a path hits is found.
    by_analytic: Vec<u32>,
    /// (mesh triangle, emitter) for every emissive triangle, by triangle.
    by_triangle: Vec<(u32, u32)>,
}

impl Emitters {
    pub fn new(world: &World) -> Self {
        let mut list = Vec::new();
        let mut by_analytic = vec![u32::MAX; world.analytic.len()];
        let mut by_triangle = Vec::new();
        let material = |m: u32| &world.materials[m as usize];
        let emitter = |piece: Piece, area: f32, m: &prism_scene::Material| Emitter {
            piece,
            area,
            radiance: m.emission,
            two_sided: m.two_sided,
            pdf_area: 0.0,
        };
        let usable = |area: f32| area > 0.0 && area.is_finite();
        for (i, t) in world.triangles.iter().enumerate() {
            let m = material(t.material);
            let area = t.tri.area();
            if m.is_emissive() && usable(area) {
                by_triangle.push((i as u32, list.len() as u32));
                let [a, b, c] = t.tri.v;
                list.push(emitter(triangle_piece(a, b - a, c - a, true), area, m));
            }
        }
        for (i, a) in world.analytic.iter().enumerate() {
            let m = material(a.material);
            if !m.is_emissive() {
                continue;
            }
            let first = list.len() as u32;
            let mut push = |piece: Piece, area: f32| {
                if usable(area) {
                    list.push(emitter(piece, area, m));
                }
            };
            let x = |p: Vec3A| a.to_world.transform_point3a(p);
            match &a.geometry {
                Geometry::Polygon(p) if p.vertices.len() >= 3 => {
                    let v: Vec<Vec3A> = p.vertices.iter().map(|&v| x(v)).collect();
                    if let Some((piece, area)) = parallelogram(&v) {
                        push(piece, area);
                    } else {
                        // Fan triangulation: exact for convex polygons.
                        for k in 1..v.len() - 1 {
                            let (e1, e2) = (v[k] - v[0], v[k + 1] - v[0]);
                            push(triangle_piece(v[0], e1, e2, v.len() == 3), 0.5 * e1.cross(e2).length());
                        }
                    }
                }
                Geometry::Sphere(s) => {
                    // Assumes a similarity transform (uniform scale), as sphere lights are.
                    let radius = s.radius * a.to_world.transform_vector3a(Vec3A::X).length();
                    let area = 4.0 * std::f32::consts::PI * radius * radius;
                    push(Piece::Sphere { center: x(s.center), radius }, area);
                }
                Geometry::Disc(d) => {
                    let radius = d.radius * a.to_world.transform_vector3a(Vec3A::X).length();
                    let normal = (a.normal_matrix * d.normal).normalize();
                    let area = std::f32::consts::PI * radius * radius;
                    push(Piece::Disc { center: x(d.center), normal, radius }, area);
                }
                // Other emissive shapes glow when seen but are not sampled as lights.
                _ => {}
            }
            if (list.len() as u32) > first {
                by_analytic[i] = first;
            }
        }
        let mut cdf = Vec::with_capacity(list.len());
        let mut total = 0.0;
        for e in &list {
            total += e.area * luminance(e.radiance).max(1e-6);
            cdf.push(total);
        }
        for (i, e) in list.iter_mut().enumerate() {
            let prev = if i == 0 { 0.0 } else { cdf[i - 1] };
            let p_pick = (cdf[i] - prev) / total;
            e.pdf_area = p_pick / e.area;
        }
        Emitters { list, cdf, total, by_analytic, by_triangle }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// The lights' power up to a constant: pi times the sum of area times luminance (the
    /// flux of one-sided Lambertian emitters).
    pub fn power(&self) -> f32 {
        std::f32::consts::PI * self.total
    }

    /// Pick an emitter (by `u_pick`) and a point on it (by `u`) for the shading point `p`.
    /// `None` when the point drawn does not light `p` (its emitting side faces away).
    #[inline(always)]
    pub fn sample(&self, p: Vec3A, u_pick: f32, u: Vec2) -> Option<LightSample> {
        if self.list.is_empty() {
            return None;
        }
        let target = u_pick * self.total;
        // The count of entries <= target is `partition_point` of the sorted cdf; for a few
        // lights, counted without branches (the pick is random to the branch predictor).
        let i = if self.cdf.len() <= 16 {
            self.cdf.iter().map(|&c| (c <= target) as usize).sum::<usize>()
        } else {
            self.cdf.partition_point(|&c| c <= target)
        }
        .min(self.list.len() - 1);
        let e = &self.list[i];
        // The point, the light's normal there, and the density per unit solid angle when the
        // point was drawn by solid angle (`None`: by area).
        let (point, normal, solid) = match e.piece {
            Piece::Triangle { p0, e1, e2, normal, .. } => {
                if !e.two_sided && normal.dot(p - p0) <= 0.0 {
                    return None;
                }
                match e.spherical_tri(p) {
                    Some(t) => (t.sample(u)?, normal, Some(1.0 / t.solid_angle())),
                    None => {
                        let b = uniform_triangle(u);
                        (p0 + e1 * b.x + e2 * b.y, normal, None)
                    }
                }
            }
            Piece::Parallelogram { p0, e1, e2, normal } => (p0 + e1 * u.x + e2 * u.y, normal, None),
            Piece::Rectangle { p0, x, lx, y, ly, normal } => {
                if !e.two_sided && normal.dot(p - p0) <= 0.0 {
                    return None;
                }
                match e.spherical_rect(p) {
                    Some(r) => (r.sample(u), normal, Some(1.0 / r.solid_angle())),
                    None => (p0 + x * (lx * u.x) + y * (ly * u.y), normal, None),
                }
            }
            Piece::Sphere { center, radius } => match sphere_cone(p, center, radius, u) {
                Some((point, normal, pdf)) => (point, normal, Some(pdf)),
                None => {
                    let n = uniform_sphere(u);
                    (center + n * radius, n, None)
                }
            },
            Piece::Disc { center, normal, radius } => {
                let (a, b) = orthonormal_basis(normal);
                let d = concentric_disc(u) * radius;
                (center + a * d.x + b * d.y, normal, None)
            }
        };
        let d = point - p;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return None;
        }
        let wi = d / r2.sqrt();
        let pdf = match solid {
            Some(pdf) => e.pdf_area * e.area * pdf,
            None => {
                // By area: the density per solid angle is pdf_area r^2 / cos at the light.
                let c = -normal.dot(wi);
                let cos_l = if e.two_sided { c.abs() } else { c };
                if cos_l <= 0.0 {
                    return None;
                }
                e.pdf_area * r2 / cos_l
            }
        };
        (pdf.is_finite() && pdf > 0.0).then(|| LightSample {
            wi,
            target: offset_toward(point, normal, wi),
            radiance: e.radiance,
            pdf,
            normal,
            pdf_area: e.pdf_area,
            two_sided: e.two_sided,
        })
    }

    /// The emitter `u_pick` chooses (in proportion to power, as [`Self::sample`] does).
    #[inline]
    fn pick(&self, u_pick: f32) -> usize {
        let target = u_pick * self.total;
        self.cdf.partition_point(|&c| c <= target).min(self.list.len() - 1)
    }

    /// A point drawn uniformly by area on an emitter picked in proportion to its power:
    /// where a light path starts. `None` without emitters.
    pub fn sample_emission(&self, u_pick: f32, u: Vec2) -> Option<EmissionPoint> {
        if self.list.is_empty() {
            return None;
        }
        let e = &self.list[self.pick(u_pick)];
        let (point, normal) = match e.piece {
            Piece::Triangle { p0, e1, e2, normal, .. } => {
                let b = uniform_triangle(u);
                (p0 + e1 * b.x + e2 * b.y, normal)
            }
            Piece::Parallelogram { p0, e1, e2, normal } => (p0 + e1 * u.x + e2 * u.y, normal),
            Piece::Rectangle { p0, x, lx, y, ly, normal } => (p0 + x * (lx * u.x) + y * (ly * u.y), normal),
            Piece::Sphere { center, radius } => {
                let n = uniform_sphere(u);
                (center + n * radius, n)
            }
            Piece::Disc { center, normal, radius } => {
                let (a, b) = orthonormal_basis(normal);
                let d = concentric_disc(u) * radius;
                (center + a * d.x + b * d.y, normal)
            }
        };
        Some(EmissionPoint {
            point,
            normal,
            radiance: e.radiance,
            pdf_area: e.pdf_area,
            two_sided: e.two_sided,
        })
    }

    /// The emitter a hit is on.
    #[inline]
    fn emitter_of(&self, hit: &Hit) -> Option<&Emitter> {
        let i = match hit.prim {
            HitPrim::Triangle(t) => {
                let k = self.by_triangle.binary_search_by_key(&t, |&(t, _)| t).ok()?;
                self.by_triangle[k].1
            }
            HitPrim::Analytic(a) => *self.by_analytic.get(a as usize)?,
        };
        self.list.get(i as usize)
    }

    /// The density per unit area with which [`Self::sample_emission`] draws the point of a
    /// hit, and whether the light emits from both sides; `None` if that surface is not
    /// sampled as a light.
    #[inline]
    pub fn emission_pdf(&self, hit: &Hit) -> Option<(f32, bool)> {
        self.emitter_of(hit).map(|e| (e.pdf_area, e.two_sided))
    }

    /// The density per solid angle at `p` with which [`Self::sample`] draws the point of a
    /// light that a ray from `p` hit, or `None` if that surface is not sampled as a light.
    #[inline]
    pub fn pdf(&self, p: Vec3A, hit: &Hit) -> Option<f32> {
        let e = self.emitter_of(hit)?;
        let pick = e.pdf_area * e.area;
        match e.piece {
            Piece::Sphere { center, radius } => {
                if let Some(pdf) = sphere_cone_pdf(p, center, radius) {
                    return Some(pick * pdf);
                }
            }
            Piece::Rectangle { .. } => {
                if let Some(r) = e.spherical_rect(p) {
                    return Some(pick / r.solid_angle());
                }
            }
            Piece::Triangle { .. } => {
                if let Some(t) = e.spherical_tri(p) {
                    return Some(pick / t.solid_angle());
                }
            }
            _ => {}
        }
        // Sampled by area (fan triangles of one polygon share its luminance, so any piece's
        // density per unit area is the hit's).
        let d = hit.point - p;
        let cos_l = hit.ng.dot(d).abs() / d.length();
        Some(e.pdf_area * d.length_squared() / cos_l.max(1e-12))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Affine3A, Vec3};
    use prism_core::camera::CameraKind;
    use prism_core::sampling::Sampler;
    use prism_core::shape::InsideTest;
    use prism_core::{Camera, Ray};
    use prism_scene::{Material, Scene, Shape};

    fn world_with(shapes: Vec<Shape>) -> World {
        let camera =
            Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::Z, Vec3::ZERO, Vec3::Y, 4, 4).unwrap();
        let mut s = Scene::new("light", camera);
        let m = s.add_material(Material {
            emission: Rgb::ONE,
            two_sided: false,
            ..Material::diffuse("l", Rgb::ZERO)
        });
        for (k, shape) in shapes.into_iter().enumerate() {
            s.add_object(&format!("l{k}"), shape, m, Affine3A::IDENTITY);
        }
        World::new(&s)
    }

    fn polygon(vertices: Vec<Vec3>) -> Shape {
        Shape::Polygon { vertices, test: InsideTest::default() }
    }

    /// A parallelogram light is one piece, sampled uniformly over its whole area, so a
    /// sample's two numbers map straight to the light's two axes; a trapezoid is fanned.
    #[test]
    fn quad_lights_are_sampled_as_one_piece() {
        let flat = |xy: [(f32, f32); 4]| xy.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect::<Vec<_>>();
        let quad = flat([(0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (1.0, 1.0)]);
        let e = Emitters::new(&world_with(vec![polygon(quad)]));
        assert_eq!(e.len(), 1);
        let p = Vec3A::new(1.0, 0.5, 2.0);
        let at = |u: Vec2| e.sample(p, 0.3, u).unwrap();
        assert!((at(Vec2::new(0.5, 0.5)).target - Vec3A::new(1.5, 0.5, 0.0)).length() < 1e-4);
        assert!((at(Vec2::new(0.25, 0.75)).target - Vec3A::new(1.25, 0.75, 0.0)).length() < 1e-4);
        // Area 2: half a unit of density per unit area, r^2 / cos per unit solid angle.
        let s = at(Vec2::new(0.1, 0.9));
        let d = Vec3A::new(0.2 + 0.9, 0.9, 0.0) - p;
        let want = 0.5 * d.length_squared() / (d.z.abs() / d.length());
        assert!((s.pdf - want).abs() < 1e-3 * want, "{} against {want}", s.pdf);
        let trapezoid = flat([(0.0, 0.0), (3.0, 0.0), (2.0, 1.0), (1.0, 1.0)]);
        let t = Emitters::new(&world_with(vec![polygon(trapezoid)]));
        assert_eq!(t.len(), 2);
        // Uniform by area either way: the mean of many points is the centroid.
        let mut sampler = Sampler::new(1, 0, 0);
        let n = 200_000;
        let mean =
            (0..n).map(|_| t.sample(p, sampler.next_f32(), sampler.next_2d()).unwrap().target).sum::<Vec3A>()
                / n as f32;
        // The trapezoid's centroid: x = 1.5, y = (b + 2a) h / (3 (a + b)) with a = 1, b = 3.
        assert!((mean - Vec3A::new(1.5, 5.0 / 12.0, 0.0)).length() < 5e-3, "{mean}");
    }

    /// One-sided lights: a rectangle, a sphere, a triangle, a pentagon (three fan pieces) and
    /// a two-triangle mesh, and shading points near them and far (so rectangles and
    /// triangles are sampled both by solid angle and by area), some behind a light:
    /// * `pdf` of the light that a ray toward each sample meets at the sample's point is the
    ///   density `sample` gave, which MIS needs to weight hits and light samples alike;
    /// * the mean of 1 / pdf over the samples that reach their light (a failed one counting
    ///   zero) is the solid angle of the lights' front sides that `p` sees, found by shooting
    ///   uniform directions.
    #[test]
    fn light_densities_match_what_rays_find() {
        let rect = polygon(vec![
            Vec3::new(-0.5, -0.3, 0.0),
            Vec3::new(0.5, -0.3, 0.0),
            Vec3::new(0.5, 0.3, 0.0),
            Vec3::new(-0.5, 0.3, 0.0),
        ]);
        let sphere = Shape::Sphere { center: Vec3::new(1.5, 0.0, 0.5), radius: 0.3 };
        let tri =
            polygon(vec![Vec3::new(-2.0, 0.0, 0.3), Vec3::new(-1.5, 0.0, 0.3), Vec3::new(-1.8, 0.6, 0.3)]);
        let mesh = prism_core::Mesh {
            positions: vec![
                Vec3::new(3.0, -0.3, 0.2),
                Vec3::new(3.6, -0.3, 0.2),
                Vec3::new(3.6, 0.4, 0.2),
                Vec3::new(3.0, 0.4, 0.2),
            ],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        };
        // A pentagon, sampled by area as three fan pieces even from up close.
        let pentagon = polygon(
            (0..5)
                .map(|k| {
                    let a = k as f32 * std::f32::consts::TAU / 5.0;
                    Vec3::new(0.3 * a.cos(), 1.5 + 0.3 * a.sin(), 0.1)
                })
                .collect(),
        );
        let world = world_with(vec![rect, sphere, tri, pentagon, Shape::Mesh(std::sync::Arc::new(mesh))]);
        let e = Emitters::new(&world);
        assert_eq!(e.len(), 8);
        assert!(matches!(e.list[5].piece, Piece::Triangle { solid: false, .. }));
        let (mut solid_rect, mut solid_mesh) = (0, 0);
        for p in [
            Vec3A::new(0.1, 0.05, 0.08),
            Vec3A::new(0.3, -0.2, 0.5),
            Vec3A::new(1.2, 0.4, 0.9),
            Vec3A::new(-0.2, 0.1, 4.0),
            Vec3A::new(3.3, 0.1, 0.35),
            Vec3A::new(-1.7, 0.2, 0.45),
            Vec3A::new(0.05, 1.45, 0.25),
        ] {
            let mut sampler = Sampler::new(9, 0, 0);
            let n = 200_000;
            let (mut sum, mut sum2, mut lost, mut wrong) = (0.0f64, 0.0f64, 0, 0);
            for _ in 0..n {
                let Some(ls) = e.sample(p, sampler.next_f32(), sampler.next_2d()) else { continue };
                // Another light may be in the way; a direction at a sphere's rim may graze
                // past it in f32.
                let hit = world.intersect(&Ray::new(p, ls.wi));
                let Some(hit) = hit.filter(|h| (h.point - ls.target).length() < 1e-3) else {
                    lost += 1;
                    continue;
                };
                sum += 1.0 / ls.pdf as f64;
                sum2 += (1.0 / ls.pdf as f64).powi(2);
                // (A sample on the edge two triangles share may find the other one.)
                let pdf = e.pdf(p, &hit).unwrap();
                if (pdf - ls.pdf).abs() > 2e-3 * ls.pdf {
                    wrong += 1;
                    assert!(wrong < 20, "{p}: pdf {pdf} of the hit, {} of the sample", ls.pdf);
                }
            }
            assert!(lost < n / 3, "{p}: {lost} samples did not reach their light");
            solid_rect += e.list[2].spherical_rect(p).is_some() as u32;
            solid_mesh += e.list[0].spherical_tri(p).is_some() as u32;
            // Uniform directions, counting those that meet a light's emitting side.
            let m = 400_000;
            let hits = (0..m)
                .filter(|_| {
                    let d = uniform_sphere(sampler.next_2d());
                    world.intersect(&Ray::new(p, d)).is_some_and(|h| h.ng.dot(d) < 0.0)
                })
                .count();
            let want = 4.0 * std::f64::consts::PI * hits as f64 / m as f64;
            let got = sum / n as f64;
            // The standard errors of both estimates.
            let shot_sigma = 4.0 * std::f64::consts::PI * (hits as f64).sqrt() / m as f64;
            let sampled_sigma = ((sum2 / n as f64 - got * got) / n as f64).max(0.0).sqrt();
            let sigma = shot_sigma.hypot(sampled_sigma);
            assert!(
                (got - want).abs() < 4.0 * sigma + 0.005 * want,
                "{p}: sampled {got}, shot {want} (sigma {sigma})"
            );
        }
        assert!((1..7).contains(&solid_rect), "{solid_rect} points sampled the rectangle by solid angle");
        assert!((1..7).contains(&solid_mesh), "{solid_mesh} points sampled the mesh by solid angle");
    }
}
