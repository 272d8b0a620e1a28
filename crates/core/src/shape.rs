//! The analytic shapes of section 7 of the notes and their ray intersections.
//!
//! Every shape is defined in its own local frame (scenes place it with a transform) and
//! answers `intersect(&Ray) -> Option<SurfaceHit>` for the nearest hit in the ray's interval.
//! Normals are geometric, unit length and point *outward* (for planes, polygons and discs:
//! along the shape's own normal); the caller decides which side it was hit from.

mod cone;
mod cylinder;
mod disc;
mod plane;
mod polygon;
mod sphere;
mod triangle;

pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disc::Disc;
pub use plane::Plane;
pub use polygon::{InsideTest, Polygon};
pub use sphere::{Sphere, sphere_uv};
pub use triangle::{Triangle, TriangleHit, WatertightRay, watertight_shear};

use glam::{Vec2, Vec3A};

/// Where a ray met a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    pub t: f32,
    pub point: Vec3A,
    /// Unit geometric normal, outward.
    pub normal: Vec3A,
    /// Surface parameterisation, for textures.
    pub uv: Vec2,
}

/// Build an orthonormal basis around a unit vector `n` (Duff et al. 2017, branchless).
#[inline]
pub fn orthonormal_basis(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3A::new(b, sign + n.y * n.y * a, -n.y))
}

/// The smaller root of `t^2 + 2 b t + c = 0` in `[t_min, t_max]`, or the larger if the smaller
/// is out of range, given a non-negative reduced discriminant `disc = b^2 - c`.
///
/// Uses the cancellation-free form: q = -(b + sign(b) sqrt(disc)), roots q and c / q.
#[inline]
pub(crate) fn nearest_root(b: f32, c: f32, disc: f32, t_min: f32, t_max: f32) -> Option<f32> {
    let q = -(b + b.signum() * disc.sqrt());
    let (mut t0, mut t1) = if q != 0.0 { (q, c / q) } else { (0.0, 0.0) };
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 >= t_min && t0 <= t_max {
        Some(t0)
    } else if t1 >= t_min && t1 <= t_max {
        Some(t1)
    } else {
        None
    }
}

/// Real roots of `a t^2 + 2 b t + c = 0`, sorted, computed without cancellation; a
/// near-zero `a` falls back to the linear equation.
#[inline]
pub(crate) fn solve_quadratic(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    if a.abs() < 1e-12 {
        if b == 0.0 {
            return None;
        }
        let t = -c / (2.0 * b);
        return Some((t, t));
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let q = -(b + b.signum() * disc.sqrt());
    let (t0, t1) = if q != 0.0 { (q / a, c / q) } else { (0.0, 0.0) };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}
