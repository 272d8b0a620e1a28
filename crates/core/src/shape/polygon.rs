//! Ray-polygon intersection (section 7.2): hit the polygon's plane, then decide whether the
//! point is inside its edges, by either of the notes' two methods.

use super::{SurfaceHit, plane::Plane};
use crate::ray::Ray;
use glam::{Vec2, Vec3A};

/// How a polygon decides whether a point of its plane is inside.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum InsideTest {
    /// The point is on the same side of every edge (Figure 6). Right for convex polygons
    /// only, whichever way they are wound; cheap and branch-light.
    EdgeSide,
    /// Count crossings of a half-line from the point with the edges (the Jordan curve
    /// theorem, Figure 7): odd is inside. Right for any simple polygon, convex or not.
    #[default]
    Crossing,
}

/// A planar polygon with any number of vertices (at least 3), convex or concave.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    plane: Plane,
    /// The vertices projected to 2D by dropping the normal's dominant axis.
    projected: Vec<Vec2>,
    axes: (usize, usize),
    pub vertices: Vec<Vec3A>,
    pub test: InsideTest,
}

impl Polygon {
    /// `None` if fewer than 3 vertices, a non-finite coordinate, or no area (collinear).
    /// The normal follows the right-hand rule of the vertex order (Newell's method, which is
    /// robust for non-convex and slightly non-planar input).
    pub fn new(vertices: Vec<Vec3A>, test: InsideTest) -> Option<Self> {
        if vertices.len() < 3 || vertices.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut n = Vec3A::ZERO;
        for (i, a) in vertices.iter().enumerate() {
            let b = vertices[(i + 1) % vertices.len()];
            n += Vec3A::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
        }
        let n = n.try_normalize()?;
        let centroid = vertices.iter().copied().sum::<Vec3A>() / vertices.len() as f32;
        let plane = Plane::from_point_normal(centroid, n);
        let a = n.abs();
        let axes = if a.x >= a.y && a.x >= a.z {
            (1, 2)
        } else if a.y >= a.z {
            (2, 0)
        } else {
            (0, 1)
        };
        let projected = vertices.iter().map(|v| Vec2::new(v[axes.0], v[axes.1])).collect();
        Some(Polygon { plane, projected, axes, vertices, test })
    }

    pub fn plane(&self) -> &Plane {
        &self.plane
    }

    pub fn normal(&self) -> Vec3A {
        self.plane.normal
    }

    /// The two coordinates kept when projecting to 2D (the normal's dominant one dropped):
    /// also the polygon's texture coordinates.
    pub fn axes(&self) -> (usize, usize) {
        self.axes
    }

    /// Whether the polygon is convex (all turns the same way).
    pub fn is_convex(&self) -> bool {
        let p = &self.projected;
        let n = p.len();
        let mut sign = 0.0f32;
        for i in 0..n {
            let c = (p[(i + 1) % n] - p[i]).perp_dot(p[(i + 2) % n] - p[(i + 1) % n]);
            if c != 0.0 {
                if sign != 0.0 && c.signum() != sign {
                    return false;
                }
                sign = c.signum();
            }
        }
        true
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let t = self.plane.intersect_t(ray)?;
        let point = ray.at(t);
        let q = Vec2::new(point[self.axes.0], point[self.axes.1]);
        let inside = match self.test {
            InsideTest::EdgeSide => inside_edge_side(&self.projected, q),
            InsideTest::Crossing => inside_crossing(&self.projected, q),
        };
        inside.then_some(SurfaceHit { t, point, normal: self.plane.normal, uv: q })
    }
}

/// Figure 6: inside iff the point lies to the same side of every directed edge. The side that
/// counts depends on the winding, so accept all-left or all-right. Points on an edge count as
/// inside. Correct only for convex polygons.
pub fn inside_edge_side(poly: &[Vec2], q: Vec2) -> bool {
    let n = poly.len();
    let (mut left, mut right) = (false, false);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let side = (b - a).perp_dot(q - a);
        left |= side > 0.0;
        right |= side < 0.0;
        if left && right {
            return false;
        }
    }
    true
}

/// Figure 7: cast a half-line from `q` toward +x and count the edges it crosses; odd means
/// inside. Each edge is taken as half-open in y (it owns its lower end, not its upper), so a
/// half-line through a vertex is counted once, not twice.
pub fn inside_crossing(poly: &[Vec2], q: Vec2) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > q.y) != (b.y > q.y) {
            let x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if q.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f32::consts::TAU;

    fn square(test: InsideTest) -> Polygon {
        let v = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        Polygon::new(v.iter().map(|&(x, y)| Vec3A::new(x, y, -3.0)).collect(), test).unwrap()
    }

    #[test]
    fn square_hit_and_miss_both_tests() {
        for test in [InsideTest::EdgeSide, InsideTest::Crossing] {
            let p = square(test);
            assert!((p.normal() - Vec3A::Z).length() < 1e-6);
            let h = p.intersect(&Ray::new(Vec3A::new(0.5, 0.5, 0.0), Vec3A::NEG_Z)).unwrap();
            assert!((h.t - 3.0).abs() < 1e-6);
            assert!(p.intersect(&Ray::new(Vec3A::new(1.5, 0.5, 0.0), Vec3A::NEG_Z)).is_none());
            assert!(p.intersect(&Ray::new(Vec3A::new(0.5, 0.5, -4.0), Vec3A::NEG_Z)).is_none());
        }
    }

    #[test]
    fn concave_l_shape() {
        // An L: the notch at (0.5, 0.5) is outside.
        let v = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.4), (0.4, 0.4), (0.4, 1.0), (0.0, 1.0)];
        let poly: Vec<Vec2> = v.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        assert!(inside_crossing(&poly, Vec2::new(0.2, 0.2)));
        assert!(inside_crossing(&poly, Vec2::new(0.2, 0.8)));
        assert!(inside_crossing(&poly, Vec2::new(0.8, 0.2)));
        assert!(!inside_crossing(&poly, Vec2::new(0.7, 0.7)));
        // The edge-side test is wrong here, as the notes' method assumes convexity.
        assert!(!inside_edge_side(&poly, Vec2::new(0.2, 0.8)));
        let p = Polygon::new(v.iter().map(|&(x, y)| Vec3A::new(x, 0.0, y)).collect(), InsideTest::Crossing)
            .unwrap();
        assert!(!p.is_convex());
        assert!(square(InsideTest::Crossing).is_convex());
    }

    #[test]
    fn degenerate_polygons_are_rejected() {
        assert!(Polygon::new(vec![Vec3A::ZERO, Vec3A::X], InsideTest::Crossing).is_none());
        assert!(Polygon::new(vec![Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0], InsideTest::Crossing).is_none());
        assert!(
            Polygon::new(vec![Vec3A::ZERO, Vec3A::X, Vec3A::splat(f32::NAN)], InsideTest::Crossing).is_none()
        );
    }

    /// A convex polygon: points at sorted random angles on an ellipse.
    fn convex_strategy() -> impl Strategy<Value = Vec<Vec2>> {
        (prop::collection::vec(0f32..1.0, 3..12), 0.5f32..3.0, 0.5f32..3.0, any::<bool>()).prop_map(
            |(mut t, a, b, cw)| {
                t.sort_by(|x, y| x.total_cmp(y));
                t.dedup_by(|x, y| (*x - *y).abs() < 1e-3);
                let mut v: Vec<Vec2> =
                    t.iter().map(|&s| Vec2::new(a * (s * TAU).cos(), b * (s * TAU).sin())).collect();
                if cw {
                    v.reverse();
                }
                v
            },
        )
    }

    /// Whether `q` is inside a star-shaped polygon around the origin, exactly: compare |q|
    /// with where the half-line from the origin through q leaves the polygon.
    fn star_inside(poly: &[Vec2], q: Vec2) -> Option<bool> {
        let n = poly.len();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            // Solve s * q = a + u (b - a), s > 0, u in [0, 1).
            let den = q.perp_dot(b - a);
            if den == 0.0 {
                continue;
            }
            let s = a.perp_dot(b - a) / den;
            let u = a.perp_dot(q) / den;
            if s > 0.0 && (0.0..1.0).contains(&u) {
                if (s - 1.0).abs() < 1e-3 {
                    return None; // too close to call
                }
                return Some(s > 1.0);
            }
        }
        None
    }

    proptest! {
        #[test]
        fn both_tests_agree_on_convex_polygons(poly in convex_strategy(), x in -3f32..3.0, y in -3f32..3.0) {
            prop_assume!(poly.len() >= 3);
            let q = Vec2::new(x, y);
            // Skip points within rounding distance of an edge.
            let near_edge = (0..poly.len()).any(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let t = ((q - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                (a + (b - a) * t - q).length() < 1e-4
            });
            prop_assume!(!near_edge);
            prop_assert_eq!(inside_edge_side(&poly, q), inside_crossing(&poly, q));
        }

        #[test]
        fn crossing_number_is_right_on_concave_star_polygons(
            radii in prop::collection::vec(0.2f32..2.0, 5..16), x in -2f32..2.0, y in -2f32..2.0,
        ) {
            let n = radii.len();
            let poly: Vec<Vec2> = radii.iter().enumerate()
                .map(|(i, r)| Vec2::from_angle(i as f32 * TAU / n as f32) * *r).collect();
            let q = Vec2::new(x, y);
            prop_assume!(q.length() > 1e-3);
            if let Some(truth) = star_inside(&poly, q) {
                prop_assert_eq!(inside_crossing(&poly, q), truth);
            }
        }
    }
}
