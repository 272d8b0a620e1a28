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
                    // Fan triangulation: exact for the convex quads lights usually are.
                    let v: Vec<Vec3A> = p.vertices.iter().map(|&v| x(v)).collect();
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
