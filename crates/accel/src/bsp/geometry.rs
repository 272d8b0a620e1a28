//! Planar convex polygons against planes: fitting, classifying and splitting (steps 3a-3d of
//! section 11.5 of the notes).

use glam::{Vec3, Vec3A};
use prism_core::shape::Plane;

/// Newell's normal: its length is twice the polygon's area, its direction follows the
/// right-hand rule of the vertex order. Robust for slightly non-planar input.
pub(crate) fn newell(v: &[Vec3]) -> Vec3A {
    let mut n = Vec3A::ZERO;
    for (i, &a) in v.iter().enumerate() {
        let (a, b) = (Vec3A::from(a), Vec3A::from(v[(i + 1) % v.len()]));
        n += Vec3A::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    n
}

/// The area of a planar polygon.
pub fn polygon_area(v: &[Vec3]) -> f32 {
    if v.len() < 3 {
        return 0.0;
    }
    // Relative to the first vertex, so far-off polygons keep their precision.
    let o = v[0];
    let shifted: Vec<Vec3> = v.iter().map(|&p| p - o).collect();
    newell(&shifted).length() * 0.5
}

/// The plane of a polygon (through its centroid, normal by the right-hand rule), or `None`
/// for fewer than 3 vertices, a non-finite coordinate or no area.
pub(crate) fn fit_plane(v: &[Vec3]) -> Option<Plane> {
    if v.len() < 3 || v.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let c = v.iter().copied().sum::<Vec3>() / v.len() as f32;
    let shifted: Vec<Vec3> = v.iter().map(|&p| p - c).collect();
    let n = newell(&shifted).try_normalize()?;
    Some(Plane::from_point_normal(Vec3A::from(c), n))
}

/// Where a polygon lies relative to a plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Wholly in front (on the normal's side), possibly touching the plane.
    Front,
    /// Wholly behind, possibly touching.
    Behind,
    /// Crossing the plane: to be split.
    Spanning,
    /// In the plane.
    Coplanar,
}

/// Classify by the vertices' signed distances: within `eps` of the plane counts as on it.
pub(crate) fn classify(v: &[Vec3], plane: &Plane, eps: f32) -> Side {
    let (mut front, mut back) = (false, false);
    for &p in v {
        let d = plane.signed_distance(Vec3A::from(p));
        front |= d > eps;
        back |= d < -eps;
    }
    match (front, back) {
        (true, false) => Side::Front,
        (false, true) => Side::Behind,
        (true, true) => Side::Spanning,
        (false, false) => Side::Coplanar,
    }
}

/// Split a convex polygon that spans the plane into its front and back pieces. Vertices
/// within `eps` of the plane go to both pieces; each edge crossing from one side to the
/// other is cut where it meets the plane, and the cut point goes to both.
pub fn split(v: &[Vec3], plane: &Plane, eps: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    let d: Vec<f32> = v.iter().map(|&p| plane.signed_distance(Vec3A::from(p))).collect();
    let (mut front, mut back) = (Vec::new(), Vec::new());
    for i in 0..v.len() {
        let j = (i + 1) % v.len();
        let (a, da, db) = (v[i], d[i], d[j]);
        if da > eps {
            front.push(a);
        } else if da < -eps {
            back.push(a);
        } else {
            front.push(a);
            back.push(a);
        }
        if (da > eps && db < -eps) || (da < -eps && db > eps) {
            let t = da / (da - db);
            let p = a + (v[j] - a) * t;
            front.push(p);
            back.push(p);
        }
    }
    (front, back)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<Vec3> {
        vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn plane_area_classify_split() {
        let s = square();
        let p = fit_plane(&s).unwrap();
        assert!((p.normal - Vec3A::Z).length() < 1e-6);
        assert_eq!(polygon_area(&s), 4.0);
        let cut = Plane::from_point_normal(Vec3A::new(0.5, 0.0, 0.0), Vec3A::X);
        assert_eq!(classify(&s, &cut, 1e-6), Side::Spanning);
        let (f, b) = split(&s, &cut, 1e-6);
        assert!((polygon_area(&f) - 1.0).abs() < 1e-6 && (polygon_area(&b) - 3.0).abs() < 1e-6);
        assert!(f.iter().all(|v| v.x >= 0.5) && b.iter().all(|v| v.x <= 0.5));
        // Through two vertices: on-plane vertices go to both halves.
        let diag = Plane::from_point_normal(Vec3A::ZERO, Vec3A::new(1.0, -1.0, 0.0).normalize());
        let (f, b) = split(&s, &diag, 1e-6);
        assert_eq!((f.len(), b.len()), (3, 3));
        assert_eq!(classify(&s, &p, 1e-6), Side::Coplanar);
        let off = Plane::from_point_normal(Vec3A::new(-1.0, 0.0, 0.0), Vec3A::X);
        assert_eq!(classify(&s, &off, 1e-6), Side::Front, "touching counts as in front");
        assert!(fit_plane(&s[..2]).is_none());
        assert!(fit_plane(&[Vec3::ZERO, Vec3::X, Vec3::X * 2.0]).is_none());
    }
}
