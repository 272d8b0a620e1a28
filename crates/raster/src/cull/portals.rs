//! Portal culling (Luebke and Georges 1995, Appendix A.11): from the camera's room, every
//! portal whose projection meets the current screen rectangle leads into the next room with
//! the rectangle narrowed to the portal's, and so on until the rectangle is empty. A room's
//! objects are drawn if their projected boxes meet a rectangle the room was reached with;
//! the z-buffer does the rest. Anything seen in a room from outside it is seen through a
//! portal, inside that portal's projection, so this only drops what cannot be seen.
//!
//! Mirrors are portals into a reflected copy of the world (see [`reflect`]): the mirror's
//! room is walked again from the reflected eye, starting with the mirror's rectangle.

use super::project::Rect;
use crate::camera::RasterCamera;
use crate::worlds::World;
use glam::{Affine3A, Mat3A, Vec3, Vec3A, Vec4};
use prism_core::Camera;

/// Deepest chain of portals followed.
const MAX_DEPTH: usize = 24;

/// The film rectangle of a convex polygon, cut by the near plane first (`None` if nothing
/// is left in front of it).
pub fn polygon_rect(rc: &RasterCamera, polygon: &[Vec3]) -> Option<Rect> {
    let mut clip = [Vec4::ZERO; 16];
    let mut n = 0;
    let k = polygon.len().min(15);
    for i in 0..k {
        let (a, b) = (rc.to_clip(polygon[i].into()), rc.to_clip(polygon[(i + 1) % k].into()));
        // Inside the near plane: z <= w (reversed depth).
        let (da, db) = (a.w - a.z, b.w - b.z);
        if da >= 0.0 {
            clip[n] = a;
            n += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            clip[n] = a + (b - a) * (da / (da - db));
            n += 1;
        }
    }
    if n < 3 {
        return None;
    }
    let (w, h) = (0.5 * rc.width as f32, 0.5 * rc.height as f32);
    let mut r = Rect::EMPTY;
    for c in &clip[..n] {
        if c.w <= 0.0 {
            return Some(Rect::screen(rc));
        }
        r.add((c.x / c.w + 1.0) * w, (1.0 - c.y / c.w) * h);
    }
    // A margin for rounding: a pixel centre on the edge must stay inside.
    Some(Rect { x0: r.x0 - 0.01, y0: r.y0 - 0.01, x1: r.x1 + 0.01, y1: r.y1 + 0.01 })
}

/// What the walk found: every (room, rectangle) it reached, and its work.
#[derive(Clone, Debug, Default)]
pub struct Walk {
    pub visits: Vec<(usize, Rect)>,
    pub portals_tested: u64,
}

/// Walk from `start` seen by `rc` through the rectangle `rect`. `adjacent[c]` lists the
/// portals of cell `c`.
pub fn walk(
    world: &World,
    adjacent: &[Vec<usize>],
    rc: &RasterCamera,
    start: usize,
    rect: Rect,
    out: &mut Walk,
) {
    out.visits.clear();
    out.portals_tested = 0;
    if !rect.is_empty() {
        out.visits.push((start, rect));
        step(world, adjacent, rc, start, rect, None, 0, out);
    }
}

#[allow(clippy::too_many_arguments)]
fn step(
    world: &World,
    adjacent: &[Vec<usize>],
    rc: &RasterCamera,
    cell: usize,
    rect: Rect,
    came_through: Option<usize>,
    depth: usize,
    out: &mut Walk,
) {
    if depth >= MAX_DEPTH {
        return;
    }
    let eye = rc.eye();
    for &p in &adjacent[cell] {
        if Some(p) == came_through {
            continue;
        }
        out.portals_tested += 1;
        let portal = &world.portals[p];
        let next = if portal.cells[0] == cell { portal.cells[1] } else { portal.cells[0] };
        let Some(seen) = through(rc, eye, &portal.polygon, world.cells[cell].bounds.center()) else {
            continue;
        };
        let narrowed = seen.intersect(&rect);
        if narrowed.is_empty() {
            continue;
        }
        out.visits.push((next, narrowed));
        step(world, adjacent, rc, next, narrowed, Some(p), depth + 1, out);
    }
}

/// The rectangle through which the eye, on the side of `from` (a point of the room it is
/// looking out of), sees through `polygon`; the whole screen when the eye is in the
/// portal's plane, inside it (standing in a doorway, everything beyond may be seen).
fn through(rc: &RasterCamera, eye: Vec3A, polygon: &[Vec3], from: Vec3A) -> Option<Rect> {
    let (a, b, c) = (Vec3A::from(polygon[0]), Vec3A::from(polygon[1]), Vec3A::from(polygon[2]));
    let n = (b - a).cross(c - a).normalize_or_zero();
    let d = -n.dot(a);
    let size = polygon.iter().fold(prism_core::Aabb::EMPTY, |bb, &p| bb.union_point(p)).extent().length();
    let eps = 1e-4 * size.max(1e-6);
    let dist = n.dot(eye) + d;
    if dist.abs() <= eps {
        let bb = polygon.iter().fold(prism_core::Aabb::EMPTY, |bb, &p| bb.union_point(p));
        let inside = (eye - n * dist).cmpge(bb.min - eps).all() && (eye - n * dist).cmple(bb.max + eps).all();
        return inside.then(|| Rect::screen(rc));
    }
    if dist * (n.dot(from) + d) <= 0.0 {
        return None;
    }
    polygon_rect(rc, polygon)
}

/// The reflection in the plane `n . p + d = 0` (unit `n`): `p - 2 (n . p + d) n`.
pub fn reflection(n: Vec3, d: f32) -> Affine3A {
    let n = Vec3A::from(n);
    let m = Mat3A::IDENTITY - 2.0 * Mat3A::from_cols(n * n.x, n * n.y, n * n.z);
    Affine3A { matrix3: m, translation: -2.0 * d * n }
}

/// The camera reflected in the plane: what it renders of the real world is what the
/// original camera sees of the world's mirror image (left-handed: its film is mirrored,
/// so front faces wind the other way on it).
pub fn reflect(camera: &Camera, n: Vec3, d: f32) -> Camera {
    Camera { to_world: reflection(n, d) * camera.to_world, ..camera.clone() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::CameraKind;

    #[test]
    fn reflection_fixes_the_plane_and_mirrors_the_eye() {
        let (n, d) = (Vec3::new(1.0, 2.0, -0.5).normalize(), 1.5);
        let r = reflection(n, d);
        let on_plane = Vec3::new(0.3, -0.2, 0.0) - n * (n.dot(Vec3::new(0.3, -0.2, 0.0)) + d);
        assert!((r.transform_point3(on_plane) - on_plane).length() < 1e-5);
        let p = Vec3::new(2.0, 1.0, 3.0);
        let q = r.transform_point3(p);
        assert!((n.dot(q) + d + (n.dot(p) + d)).abs() < 1e-5, "the other side, as far");
        assert!((r.transform_point3(q) - p).length() < 1e-5, "an involution");
        assert!(r.matrix3.determinant() < 0.0);
    }

    #[test]
    fn a_polygon_in_front_projects_and_one_behind_does_not() {
        let cam =
            Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 100, 100)
                .unwrap();
        let rc = RasterCamera::new(&cam, 0.1, 100.0).unwrap();
        let square = |z: f32| {
            vec![
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(-1.0, 1.0, z),
            ]
        };
        let r = polygon_rect(&rc, &square(-10.0)).unwrap();
        let c = 50.0 / (0.5f32).tan();
        assert!((r.x1 - r.x0 - 2.0 * c / 10.0).abs() < 0.1, "{r:?}");
        assert!((0.5 * (r.x0 + r.x1) - 50.0).abs() < 1e-3);
        assert!(polygon_rect(&rc, &square(10.0)).is_none());
        // Crossing the near plane: cut, and still bounded.
        let mut slanted = square(-10.0);
        slanted[0].z = 5.0;
        slanted[3].z = 5.0;
        assert!(polygon_rect(&rc, &slanted).is_some_and(|r| !r.is_empty()));
    }
}
