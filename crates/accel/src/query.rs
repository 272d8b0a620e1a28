//! One query API over every spatial index (section 11 of the notes).
//!
//! A structure only stores primitive *ids*; the [`Primitives`] it was built over answers the
//! exact questions (bounds, ray hit, overlap). Every index answers every [`SpatialIndex`]
//! query, and [`BruteForce`] answers them by testing everything: the reference the others
//! are checked against. Methods are generic, so the exact test inlines into each traversal.

use glam::Vec3A;
use prism_core::{Aabb, Ray};

/// The primitives an index is built over.
pub trait Primitives: Sync {
    fn count(&self) -> usize;
    /// A box containing primitive `i` (empty or non-finite boxes are skipped by builders).
    fn bounds(&self, i: u32) -> Aabb;
    /// Distance along `ray` to primitive `i`, if it is hit within `[t_min, t_max]`.
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32>;
    /// Whether primitive `i` meets `region`. The default tests its box (conservative).
    fn overlaps(&self, i: u32, region: &Region) -> bool {
        region.overlaps_box(&self.bounds(i))
    }
}

/// A convex view volume: points p with `n . p + d >= 0` for every plane (normals inward).
#[derive(Clone, Debug, PartialEq)]
pub struct Frustum {
    pub planes: [(Vec3A, f32); 6],
}

impl Frustum {
    /// The frustum of a pinhole camera at `eye` looking along `forward` (unit) with `up`
    /// (unit, orthogonal), vertical field of view `fov_y` (radians), `aspect` = width/height,
    /// between `near` and `far`.
    pub fn perspective(
        eye: Vec3A,
        forward: Vec3A,
        up: Vec3A,
        fov_y: f32,
        aspect: f32,
        near: f32,
        far: f32,
    ) -> Self {
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        let ty = (fov_y * 0.5).tan();
        let tx = ty * aspect;
        let plane = |n: Vec3A| (n.normalize(), -n.normalize().dot(eye));
        Frustum {
            planes: [
                (forward, -(forward.dot(eye) + near)),
                (-forward, forward.dot(eye) + far),
                plane(forward * tx + right), // left plane: inward normal points right-ish
                plane(forward * tx - right), // right plane
                plane(forward * ty + up),    // bottom plane
                plane(forward * ty - up),    // top plane
            ],
        }
    }

    /// Whether the box is at least partly inside (conservative: may say yes for a box just
    /// outside a corner, never no for a box inside).
    #[inline]
    pub fn overlaps_box(&self, b: &Aabb) -> bool {
        self.planes.iter().all(|&(n, d)| {
            // The box corner furthest along the normal.
            let p = Vec3A::select(n.cmpge(Vec3A::ZERO), b.max, b.min);
            n.dot(p) + d >= 0.0
        })
    }

    #[inline]
    pub fn contains(&self, p: Vec3A) -> bool {
        self.planes.iter().all(|&(n, d)| n.dot(p) + d >= 0.0)
    }
}

/// A region of space to find primitives in.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    Box(Aabb),
    Sphere { center: Vec3A, radius: f32 },
    Frustum(Frustum),
}

impl Region {
    /// Whether the region meets the box (exact for boxes and spheres, conservative for
    /// frusta).
    #[inline]
    pub fn overlaps_box(&self, b: &Aabb) -> bool {
        if b.is_empty() {
            return false;
        }
        match self {
            Region::Box(r) => r.min.cmple(b.max).all() && b.min.cmple(r.max).all(),
            Region::Sphere { center, radius } => {
                let q = center.clamp(b.min, b.max);
                (q - *center).length_squared() <= radius * radius
            }
            Region::Frustum(f) => f.overlaps_box(b),
        }
    }
}

/// Size and shape of a built index.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IndexStats {
    pub nodes: usize,
    pub leaves: usize,
    pub max_depth: u32,
    /// Memory of the structure itself (not the primitives).
    pub bytes: usize,
    /// Primitive references stored (more than the primitive count when they are duplicated
    /// into several cells).
    pub references: usize,
}

/// The queries every spatial index answers.
pub trait SpatialIndex {
    /// The nearest hit `(primitive, t)` within the ray's interval. Ties go to the lower id.
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)>;
    /// Whether anything is hit within the ray's interval (a shadow feeler): stops early.
    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool;
    /// Every hit within the interval, sorted by distance then id, each primitive once.
    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>);
    /// Every primitive that overlaps `region` (by `Primitives::overlaps`), sorted by id.
    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>);
    /// Every primitive, ordered by the distance from `eye` to the nearest point of its box
    /// (ties by id): front to back as seen from `eye`.
    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>);
    fn index_stats(&self) -> IndexStats;
}

/// Distance from `p` to the nearest point of box `b` (0 inside).
#[inline]
pub fn box_distance(b: &Aabb, p: Vec3A) -> f32 {
    (p.clamp(b.min, b.max) - p).length()
}

/// Sort hits by distance then id, and drop repeated ids (a primitive reached through
/// several cells).
pub fn sort_hits(out: &mut Vec<(u32, f32)>) {
    out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut seen = std::collections::HashSet::new();
    out.retain(|h| seen.insert(h.0));
}

/// Test every primitive: the reference answer for every query.
#[derive(Clone, Debug, Default)]
pub struct BruteForce;

/// Whether primitive `i` should be indexed at all (finite, non-empty box).
#[inline]
pub fn indexable(b: &Aabb) -> bool {
    !b.is_empty() && b.min.is_finite() && b.max.is_finite()
}

impl SpatialIndex for BruteForce {
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        let mut r = *ray;
        let mut best = None;
        for i in 0..prims.count() as u32 {
            if let Some(t) = prims.intersect(i, &r)
                && best.is_none_or(|(_, bt)| t < bt)
            {
                r.t_max = t;
                best = Some((i, t));
            }
        }
        best
    }

    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        (0..prims.count() as u32).any(|i| prims.intersect(i, ray).is_some())
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        out.clear();
        out.extend((0..prims.count() as u32).filter_map(|i| prims.intersect(i, ray).map(|t| (i, t))));
        sort_hits(out);
    }

    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            (0..prims.count() as u32).filter(|&i| indexable(&prims.bounds(i)) && prims.overlaps(i, region)),
        );
    }

    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>) {
        out.clear();
        let mut v: Vec<(f32, u32)> = (0..prims.count() as u32)
            .filter(|&i| indexable(&prims.bounds(i)))
            .map(|i| (box_distance(&prims.bounds(i), eye), i))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.extend(v.into_iter().map(|(_, i)| i));
    }

    fn index_stats(&self) -> IndexStats {
        IndexStats::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frustum_contains_what_the_camera_sees() {
        let f = Frustum::perspective(Vec3A::ZERO, Vec3A::NEG_Z, Vec3A::Y, 1.0, 1.5, 0.1, 100.0);
        assert!(f.contains(Vec3A::new(0.0, 0.0, -5.0)));
        assert!(!f.contains(Vec3A::new(0.0, 0.0, 5.0)));
        assert!(!f.contains(Vec3A::new(0.0, 0.0, -200.0)));
        assert!(!f.contains(Vec3A::new(0.0, 5.0, -5.0)), "above a 57-degree view");
        assert!(f.contains(Vec3A::new(3.5, 0.0, -5.0)), "wide aspect");
        assert!(!f.contains(Vec3A::new(5.0, 0.0, -5.0)));
        let b = Aabb::new(Vec3A::new(-1.0, 10.0, -6.0), Vec3A::new(1.0, 12.0, -4.0));
        assert!(!f.overlaps_box(&b));
        let b = Aabb::new(Vec3A::new(-100.0, -100.0, -6.0), Vec3A::new(100.0, 100.0, -4.0));
        assert!(f.overlaps_box(&b));
    }

    #[test]
    fn regions_overlap_boxes() {
        let b = Aabb::new(Vec3A::ZERO, Vec3A::ONE);
        assert!(Region::Sphere { center: Vec3A::new(2.0, 0.5, 0.5), radius: 1.01 }.overlaps_box(&b));
        assert!(!Region::Sphere { center: Vec3A::new(2.0, 2.0, 0.5), radius: 1.01 }.overlaps_box(&b));
        assert!(Region::Box(Aabb::new(Vec3A::splat(1.0), Vec3A::splat(2.0))).overlaps_box(&b));
        assert!(!Region::Box(Aabb::new(Vec3A::splat(1.1), Vec3A::splat(2.0))).overlaps_box(&b));
        assert_eq!(box_distance(&b, Vec3A::new(0.5, 0.5, 3.0)), 2.0);
    }
}
