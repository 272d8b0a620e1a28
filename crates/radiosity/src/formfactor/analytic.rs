//! Exact, unoccluded form factors by the contour integral (section 8.1, the Nusselt analogue in
//! closed form): the reference the hemicube and ray casting are measured against.
//!
//! The form factor from a differential area at `p` (unit normal `n`) to a polygon is the
//! fraction of the unit disc covered by the polygon projected onto the hemisphere and then
//! down onto the disc. Stokes' theorem turns that area into a sum over the polygon's edges:
//!
//! F = -1/(2π) Σ_k β_k n · Γ_k,
//!
//! with `r_k = v_k - p`, `β_k` the angle between `r_k` and `r_{k+1}` and `Γ_k` the unit normal
//! of the triangle (p, v_k, v_{k+1}), i.e. `r_k × r_{k+1}` normalised. The minus sign is for
//! sources wound counter-clockwise seen from their front (as `prism_core` meshes are): seen
//! from a receiver in front of them they turn clockwise about the receiver's normal.
//!
//! Conventions, shared with the hemicube and ray casting:
//! * a polygon's front is the side its counter-clockwise winding faces (right-hand rule);
//! * a source seen from behind does not emit: the form factor is 0;
//! * the part of a source behind the receiver's tangent plane contributes nothing, so the
//!   polygon is clipped against that plane before the contour sum (the formula alone would
//!   count it negatively).

use super::polygon::{centroid, d, gauss_legendre, vector_area2};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// The exact form factor from a differential area at `p` with normal `n` (need not be unit) to
/// the planar polygon `poly` (counter-clockwise from its front, any number of vertices, convex
/// or not), unoccluded. 0 when the polygon faces away from `p` or lies behind its tangent plane.
///
/// f64 throughout; allocation-free (the clipped contour is summed as it is produced).
pub fn point_to_polygon(p: Vec3, n: Vec3, poly: &[Vec3]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let (p, n) = (d(p), d(n).normalize_or_zero());
    // The source's back face does not emit.
    if vector_area2(poly).dot(p - centroid(poly)) <= 0.0 {
        return 0.0;
    }
    -contour_sum(p, n, poly) / (2.0 * PI)
}

/// Σ β_k n·Γ_k over the polygon clipped to the half-space `n · (x - p) >= 0`.
///
/// Sutherland-Hodgman against one plane, streamed: each output vertex closes an edge with the
/// previous one, so nothing is stored. The edges the clip adds lie in the tangent plane, where
/// `n · Γ = 0`: they need no special case.
#[inline]
fn contour_sum(p: DVec3, n: DVec3, poly: &[Vec3]) -> f64 {
    let m = poly.len();
    let mut sum = 0.0;
    let mut first: Option<DVec3> = None;
    let mut prev = DVec3::ZERO;
    let mut emit = |r: DVec3| {
        match first {
            None => first = Some(r),
            Some(_) => sum += edge_term(n, prev, r),
        }
        prev = r;
    };
    let mut a = d(poly[m - 1]) - p;
    let mut da = n.dot(a);
    for &v in poly {
        let b = d(v) - p;
        let db = n.dot(b);
        match (da >= 0.0, db >= 0.0) {
            (true, true) => emit(b),
            (true, false) => emit(a + (b - a) * (da / (da - db))),
            (false, true) => {
                emit(b + (a - b) * (db / (db - da)));
                emit(b);
            }
            (false, false) => {}
        }
        (a, da) = (b, db);
    }
    if let Some(f) = first {
        sum += edge_term(n, prev, f);
    }
    sum
}

/// β n·Γ for the edge from `a` to `b` (both relative to the receiver point).
#[inline]
fn edge_term(n: DVec3, a: DVec3, b: DVec3) -> f64 {
    let c = a.cross(b);
    let len = c.length();
    if len == 0.0 {
        // Collinear with p: the edge subtends no area (or passes through p, measure zero).
        return 0.0;
    }
    len.atan2(a.dot(b)) * n.dot(c) / len
}

/// The unoccluded polygon-to-polygon form factor F(recv → src): the area average over the
/// receiver of [`point_to_polygon`], by Gauss-Legendre quadrature with `points_per_side`
/// (clamped to 1..=64) points per parameter direction.
///
/// A quad receiver is integrated over its bilinear map; a triangle over the collapsed square
/// (Duffy's map, which keeps Gauss-Legendre's accuracy: the Jacobian is linear); larger
/// (convex) polygons over the fan of triangles from vertex 0. Both polygons are wound
/// counter-clockwise from their front. The integrand has a logarithmic singularity along an
/// edge the polygons share, so such pairs converge more slowly (32 points still give about 1e-6
/// relative for perpendicular rectangles).
pub fn polygon_to_polygon(recv: &[Vec3], src: &[Vec3], points_per_side: usize) -> f64 {
    if recv.len() < 3 || src.len() < 3 {
        return 0.0;
    }
    let n = vector_area2(recv).normalize_or_zero().as_vec3();
    let (x, w, q) = gauss_legendre(points_per_side);
    let (mut num, mut den) = (0.0f64, 0.0f64);
    let mut add = |pt: DVec3, jac: f64| {
        if jac > 0.0 {
            num += jac * point_to_polygon(pt.as_vec3(), n, src);
            den += jac;
        }
    };
    if recv.len() == 4 {
        let [a, b, c, e] = [recv[0], recv[1], recv[2], recv[3]].map(d);
        for i in 0..q {
            for j in 0..q {
                let (u, v) = (x[i], x[j]);
                let pt =
                    a * ((1.0 - u) * (1.0 - v)) + b * (u * (1.0 - v)) + c * (u * v) + e * ((1.0 - u) * v);
                let du = (b - a) * (1.0 - v) + (c - e) * v;
                let dv = (e - a) * (1.0 - u) + (c - b) * u;
                add(pt, w[i] * w[j] * du.cross(dv).length());
            }
        }
    } else {
        let a = d(recv[0]);
        for k in 1..recv.len() - 1 {
            let (b, c) = (d(recv[k]), d(recv[k + 1]));
            let area2 = (b - a).cross(c - a).length();
            for i in 0..q {
                for j in 0..q {
                    let (u, v) = (x[i], x[j]);
                    let pt = a + (b - a) * u + (c - b) * (u * v);
                    add(pt, w[i] * w[j] * area2 * u);
                }
            }
        }
    }
    if den > 0.0 { num / den } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular polygon of `k` sides, radius `r`, centre `c`, in the plane z = c.z, facing -z.
    fn disc_facing_down(c: Vec3, r: f32, k: usize) -> Vec<Vec3> {
        (0..k)
            .map(|i| {
                let a = -(i as f32) * std::f32::consts::TAU / k as f32;
                c + Vec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect()
    }

    #[test]
    fn point_to_square_overhead_matches_the_corner_formula() {
        // Four unit corner rectangles: F = 4 * F_corner(a = b = 1/2, c = 1).
        let corner = |a: f64, b: f64| {
            let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
            (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
        };
        let sq = [
            Vec3::new(-0.5, -0.5, 1.0),
            Vec3::new(-0.5, 0.5, 1.0),
            Vec3::new(0.5, 0.5, 1.0),
            Vec3::new(0.5, -0.5, 1.0),
        ];
        let f = point_to_polygon(Vec3::ZERO, Vec3::Z, &sq);
        assert!((f - 4.0 * corner(0.5, 0.5)).abs() < 1e-12, "{f}");
        // Any starting vertex gives the same answer, and a non-unit normal is normalised.
        let rot = [sq[2], sq[3], sq[0], sq[1]];
        assert!((point_to_polygon(Vec3::ZERO, Vec3::Z * 3.0, &rot) - f).abs() < 1e-12);
    }

    #[test]
    fn back_faces_and_sources_behind_give_zero() {
        let down = disc_facing_down(Vec3::Z, 1.0, 64);
        assert!(point_to_polygon(Vec3::ZERO, Vec3::Z, &down) > 0.4);
        let up: Vec<Vec3> = down.iter().rev().copied().collect();
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &up), 0.0, "back face");
        // Behind the receiver: facing it, but below its tangent plane.
        let below = disc_facing_down(Vec3::NEG_Z, 1.0, 64);
        let below: Vec<Vec3> = below.iter().rev().copied().collect();
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &below), 0.0);
        // Coplanar with the receiver.
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &disc_facing_down(Vec3::X * 3.0, 1.0, 8)), 0.0);
    }

    #[test]
    fn clipping_keeps_only_the_part_above_the_tangent_plane() {
        // A wall x = 1 facing -x, spanning z in [-1, 1]: only z in [0, 1] counts.
        let wall = |z0: f32, z1: f32| {
            [
                Vec3::new(1.0, -1.0, z0),
                Vec3::new(1.0, -1.0, z1),
                Vec3::new(1.0, 1.0, z1),
                Vec3::new(1.0, 1.0, z0),
            ]
        };
        let full = point_to_polygon(Vec3::ZERO, Vec3::Z, &wall(-1.0, 1.0));
        let upper = point_to_polygon(Vec3::ZERO, Vec3::Z, &wall(0.0, 1.0));
        assert!(upper > 0.05);
        assert!((full - upper).abs() < 1e-14, "{full} vs {upper}");
        // Splitting the upper part in two adds up.
        let parts = point_to_polygon(Vec3::ZERO, Vec3::Z, &wall(0.0, 0.3))
            + point_to_polygon(Vec3::ZERO, Vec3::Z, &wall(0.3, 1.0));
        assert!((parts - upper).abs() < 1e-14);
    }

    #[test]
    fn the_whole_hemisphere_is_one() {
        // A huge square far above covers almost all of the disc.
        let s = 1e4;
        let sq = [Vec3::new(-s, -s, 1.0), Vec3::new(-s, s, 1.0), Vec3::new(s, s, 1.0), Vec3::new(s, -s, 1.0)];
        let f = point_to_polygon(Vec3::ZERO, Vec3::Z, &sq);
        assert!((f - 1.0).abs() < 1e-6, "{f}");
    }

    #[test]
    fn polygon_to_polygon_of_a_triangle_pair_is_reciprocal() {
        let a = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let b = [Vec3::new(0.2, 0.1, 1.0), Vec3::new(0.1, 1.3, 1.2), Vec3::new(1.4, 0.3, 0.9)];
        let fab = polygon_to_polygon(&a, &b, 16);
        let fba = polygon_to_polygon(&b, &a, 16);
        let (aa, ab) = (super::super::polygon_area(&a), super::super::polygon_area(&b));
        assert!(fab > 0.05);
        assert!((aa * fab - ab * fba).abs() < 1e-9 * aa, "{} vs {}", aa * fab, ab * fba);
    }
}
