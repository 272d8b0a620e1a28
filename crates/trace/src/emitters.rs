//! Area lights: every emissive surface of the world, sampled by area so shadow feelers can be
//! aimed at them (soft shadows come from many such samples).

use crate::world::{Geometry, World};
use glam::{Vec2, Vec3A};
use prism_core::Rgb;
use prism_core::color::luminance;
use prism_core::sampling::{concentric_disc, uniform_sphere, uniform_triangle};
use prism_core::shape::orthonormal_basis;

#[derive(Clone, Copy, Debug)]
enum Piece {
    /// `normal` is `e1.cross(e2).normalize()`, computed once.
    Triangle {
        p0: Vec3A,
        e1: Vec3A,
        e2: Vec3A,
        normal: Vec3A,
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
    /// Density per unit area of a point sampled on this emitter (its pick probability over
    /// its area), computed once.
    pdf_area: f32,
}

/// A sampled point on a light.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub point: Vec3A,
    pub normal: Vec3A,
    pub radiance: Rgb,
    pub two_sided: bool,
    /// Probability density of having picked this point, per unit area.
    pub pdf_area: f32,
}

/// A light sample seen from a point.
#[derive(Clone, Copy, Debug)]
pub struct Incoming {
    /// Unit direction from the point to the light sample.
    pub wi: Vec3A,
    /// Squared distance to it.
    pub r2: f32,
    /// Cosine at the light (positive: the emitting side faces the point).
    pub cos_l: f32,
    /// The sample point moved off the light toward the point: where a shadow feeler ends.
    pub target: Vec3A,
}

impl LightSample {
    /// The geometry between `p` and this sample, or `None` when the light's emitting side
    /// does not face `p`.
    #[inline]
    pub fn toward(&self, p: Vec3A) -> Option<Incoming> {
        let d = self.point - p;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return None;
        }
        let wi = d / r2.sqrt();
        let c = -self.normal.dot(wi);
        let cos_l = if self.two_sided { c.abs() } else { c };
        if cos_l <= 0.0 {
            return None;
        }
        let target = crate::emitters::offset_toward(self.point, self.normal, wi);
        Some(Incoming { wi, r2, cos_l, target })
    }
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
    (flat && area > 0.0 && area.is_finite())
        .then(|| (Piece::Parallelogram { p0: *a, e1, e2, normal: n / area }, area))
}

fn triangle_piece(p0: Vec3A, e1: Vec3A, e2: Vec3A) -> Piece {
    Piece::Triangle { p0, e1, e2, normal: e1.cross(e2).normalize() }
}

/// All emissive surfaces, chosen in proportion to their power (area times luminance).
#[derive(Clone, Debug, Default)]
pub struct Emitters {
    list: Vec<Emitter>,
    cdf: Vec<f32>,
    total: f32,
}

impl Emitters {
    pub fn new(world: &World) -> Self {
        let mut list = Vec::new();
        let material = |m: u32| &world.materials[m as usize];
        let emitter = |piece: Piece, area: f32, m: &prism_scene::Material| Emitter {
            piece,
            area,
            radiance: m.emission,
            two_sided: m.two_sided,
            pdf_area: 0.0,
        };
        for t in &world.triangles {
            let m = material(t.material);
            if m.is_emissive() {
                let [a, b, c] = t.tri.v;
                list.push(emitter(triangle_piece(a, b - a, c - a), t.tri.area(), m));
            }
        }
        for a in &world.analytic {
            let m = material(a.material);
            if !m.is_emissive() {
                continue;
            }
            let push = |piece: Piece, area: f32, list: &mut Vec<Emitter>| list.push(emitter(piece, area, m));
            let x = |p: Vec3A| a.to_world.transform_point3a(p);
            match &a.geometry {
                Geometry::Polygon(p) => {
                    let v: Vec<Vec3A> = p.vertices.iter().map(|&v| x(v)).collect();
                    if let Some((piece, area)) = parallelogram(&v) {
                        push(piece, area, &mut list);
                        continue;
                    }
                    // Fan triangulation: exact for convex polygons.
                    for k in 1..v.len() - 1 {
                        let (e1, e2) = (v[k] - v[0], v[k + 1] - v[0]);
                        push(triangle_piece(v[0], e1, e2), 0.5 * e1.cross(e2).length(), &mut list);
                    }
                }
                Geometry::Sphere(s) => {
                    // Assumes a similarity transform (uniform scale), as sphere lights are.
                    let radius = s.radius * a.to_world.transform_vector3a(Vec3A::X).length();
                    let area = 4.0 * std::f32::consts::PI * radius * radius;
                    push(Piece::Sphere { center: x(s.center), radius }, area, &mut list);
                }
                Geometry::Disc(d) => {
                    let radius = d.radius * a.to_world.transform_vector3a(Vec3A::X).length();
                    let normal = (a.normal_matrix * d.normal).normalize();
                    let area = std::f32::consts::PI * radius * radius;
                    push(Piece::Disc { center: x(d.center), normal, radius }, area, &mut list);
                }
                // Other emissive shapes glow when seen but are not sampled as lights.
                _ => {}
            }
        }
        list.retain(|e| e.area > 0.0 && e.area.is_finite());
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
        Emitters { list, cdf, total }
    }

    /// Area density with which `sample` picks a point on an emitter of this radiance: the
    /// emitters are chosen in proportion to area times luminance, so the density per unit
    /// area depends only on the luminance. Zero when there are no emitters.
    #[inline]
    pub fn pdf_area(&self, radiance: Rgb) -> f32 {
        if self.total > 0.0 { luminance(radiance).max(1e-6) / self.total } else { 0.0 }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Pick an emitter (by `u_pick`) and a point on it (by `u`).
    #[inline]
    pub fn sample(&self, u_pick: f32, u: Vec2) -> Option<LightSample> {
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
        let (point, normal) = match e.piece {
            Piece::Triangle { p0, e1, e2, normal } => {
                let b = uniform_triangle(u);
                (p0 + e1 * b.x + e2 * b.y, normal)
            }
            Piece::Parallelogram { p0, e1, e2, normal } => (p0 + e1 * u.x + e2 * u.y, normal),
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
        Some(LightSample {
            point,
            normal,
            radiance: e.radiance,
            two_sided: e.two_sided,
            pdf_area: e.pdf_area,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Affine3A, Vec3};
    use prism_core::Camera;
    use prism_core::camera::CameraKind;
    use prism_core::shape::InsideTest;
    use prism_scene::{Material, Scene, Shape};

    fn with_light(vertices: Vec<Vec3>) -> Emitters {
        let camera =
            Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::Z, Vec3::ZERO, Vec3::Y, 4, 4).unwrap();
        let mut s = Scene::new("light", camera);
        let m = s.add_material(Material { emission: Rgb::ONE, ..Material::diffuse("l", Rgb::ZERO) });
        s.add_object("l", Shape::Polygon { vertices, test: InsideTest::default() }, m, Affine3A::IDENTITY);
        Emitters::new(&World::new(&s))
    }

    /// A parallelogram light is one piece, sampled uniformly over its whole area, so a
    /// sample's two numbers map straight to the light's two axes; a trapezoid is fanned.
    #[test]
    fn quad_lights_are_sampled_as_one_piece() {
        let flat = |xy: [(f32, f32); 4]| xy.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect::<Vec<_>>();
        let quad = flat([(0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (1.0, 1.0)]);
        let e = with_light(quad);
        assert_eq!(e.len(), 1);
        let at = |u: Vec2| e.sample(0.3, u).unwrap();
        assert!((at(Vec2::new(0.5, 0.5)).point - Vec3A::new(1.5, 0.5, 0.0)).length() < 1e-6);
        assert!((at(Vec2::new(0.25, 0.75)).point - Vec3A::new(1.25, 0.75, 0.0)).length() < 1e-6);
        let s = at(Vec2::new(0.1, 0.9));
        assert_eq!(s.normal, Vec3A::Z);
        assert!((s.pdf_area * 2.0 - 1.0).abs() < 1e-6, "area 2: {}", s.pdf_area);
        let trapezoid = flat([(0.0, 0.0), (3.0, 0.0), (2.0, 1.0), (1.0, 1.0)]);
        let t = with_light(trapezoid);
        assert_eq!(t.len(), 2);
        // Uniform by area either way: the mean of many points is the centroid.
        let mut sampler = prism_core::sampling::Sampler::new(1, 0, 0);
        let n = 200_000;
        let mean =
            (0..n).map(|_| t.sample(sampler.next_f32(), sampler.next_2d()).unwrap().point).sum::<Vec3A>()
                / n as f32;
        // The trapezoid's centroid: x = 1.5, y = (b + 2a) h / (3 (a + b)) with a = 1, b = 3.
        assert!((mean - Vec3A::new(1.5, 5.0 / 12.0, 0.0)).length() < 5e-3, "{mean}");
    }
}
