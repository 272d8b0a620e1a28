//! Homogeneous clipping (Sutherland-Hodgman in clip space) with a guard band.
//!
//! Clipping happens before the divide by w, where the view volume is a box and a triangle
//! crossing the eye plane (w = 0) is still a triangle. Only the near and far planes must be
//! clipped against: sideways, the rasterizer can take triangles reaching well off the image
//! (its bounding box is clamped to the screen), so a triangle is cut at the sides only when
//! it pokes out of a much larger guard band, past which the fixed-point screen coordinates
//! would overflow. Triangles wholly outside one plane of the view volume are dropped.
//!
//! A vertex carries its barycentric coordinates in the original scene triangle, so clipping
//! interpolates four numbers of position and three of weights, never the attributes
//! themselves; the pixel stage interpolates the weights and fetches the attributes once.

use glam::{Vec3, Vec4};

/// A polygon vertex in clip space with its weights of the source triangle's corners.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClipVertex {
    pub pos: Vec4,
    pub bary: Vec3,
}

impl ClipVertex {
    #[inline]
    fn lerp(self, other: ClipVertex, t: f32) -> ClipVertex {
        ClipVertex {
            pos: self.pos + (other.pos - self.pos) * t,
            bary: self.bary + (other.bary - self.bary) * t,
        }
    }
}

/// A convex polygon's worth of vertices on the stack: each of the six planes a triangle can
/// be clipped against adds at most one vertex.
pub const MAX_VERTICES: usize = 3 + 6;

#[derive(Clone, Copy, Debug)]
pub struct ClipPolygon {
    pub v: [ClipVertex; MAX_VERTICES],
    pub n: usize,
}

impl Default for ClipPolygon {
    fn default() -> Self {
        ClipPolygon { v: [ClipVertex::default(); MAX_VERTICES], n: 0 }
    }
}

impl ClipPolygon {
    pub fn vertices(&self) -> &[ClipVertex] {
        &self.v[..self.n]
    }
}

/// Outcode bits: the planes a vertex is outside of.
pub const NEAR: u32 = 1 << 0;
pub const FAR: u32 = 1 << 1;
/// The view volume's sides, for trivial rejection only.
const SIDES: u32 = 0b1111 << 2;
/// The guard band's sides, clipped against.
const GUARD: u32 = 0b1111 << 6;
const CLIPPED: u32 = NEAR | FAR | GUARD;

/// What became of a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clipped {
    /// Wholly outside the view volume (or clipped down to nothing).
    Outside,
    /// Needs no clipping: draw it as it is.
    Inside,
    /// Cut; the pieces are in the polygon.
    Cut,
}

/// The clip volume: the view volume and the guard band, whose half-widths in normalised
/// device coordinates are `guard.0` and `guard.1` (at least 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clipper {
    pub guard: (f32, f32),
}

impl Clipper {
    /// Signed distance-like value of `p` to plane `i`: >= 0 is inside. Planes: near, far,
    /// left, right, bottom, top, then the guard band's left, right, bottom, top. Depth is
    /// reversed, so near is z <= w and far is z >= 0.
    #[inline]
    fn distance(&self, i: u32, p: Vec4) -> f32 {
        let (gx, gy) = self.guard;
        match i {
            0 => p.w - p.z,
            1 => p.z,
            2 => p.x + p.w,
            3 => p.w - p.x,
            4 => p.y + p.w,
            5 => p.w - p.y,
            6 => p.x + gx * p.w,
            7 => gx * p.w - p.x,
            8 => p.y + gy * p.w,
            _ => gy * p.w - p.y,
        }
    }

    /// The planes `p` is outside of (bit i: plane i of [`Clipper::distance`]), as
    /// straight-line compares.
    #[inline]
    pub fn outcode(&self, p: Vec4) -> u32 {
        let (gx, gy) = (self.guard.0 * p.w, self.guard.1 * p.w);
        (p.z > p.w) as u32
            | ((p.z < 0.0) as u32) << 1
            | ((p.x < -p.w) as u32) << 2
            | ((p.x > p.w) as u32) << 3
            | ((p.y < -p.w) as u32) << 4
            | ((p.y > p.w) as u32) << 5
            | ((p.x < -gx) as u32) << 6
            | ((p.x > gx) as u32) << 7
            | ((p.y < -gy) as u32) << 8
            | ((p.y > gy) as u32) << 9
    }

    /// Clip triangle `tri`; when it is [`Clipped::Cut`], `out` holds the convex remainder.
    pub fn clip(&self, tri: &[ClipVertex; 3], out: &mut ClipPolygon) -> Clipped {
        let (c0, c1, c2) = (self.outcode(tri[0].pos), self.outcode(tri[1].pos), self.outcode(tri[2].pos));
        if c0 & c1 & c2 & (CLIPPED | SIDES) != 0 {
            return Clipped::Outside;
        }
        let planes = (c0 | c1 | c2) & CLIPPED;
        if planes == 0 {
            return Clipped::Inside;
        }
        let mut scratch = ClipPolygon::default();
        out.v[..3].copy_from_slice(tri);
        out.n = 3;
        for i in 0..10 {
            if planes & (1 << i) == 0 {
                continue;
            }
            self.clip_plane(i, out, &mut scratch);
            std::mem::swap(out, &mut scratch);
            if out.n < 3 {
                return Clipped::Outside;
            }
        }
        Clipped::Cut
    }

    /// One Sutherland-Hodgman step. The crossing point of an edge is always interpolated
    /// from its inside end toward its outside end, so the two triangles sharing an edge cut
    /// it at bit-identical points and stay watertight.
    fn clip_plane(&self, plane: u32, src: &ClipPolygon, dst: &mut ClipPolygon) {
        dst.n = 0;
        let n = src.n;
        for k in 0..n {
            let (a, b) = (src.v[k], src.v[(k + 1) % n]);
            let (da, db) = (self.distance(plane, a.pos), self.distance(plane, b.pos));
            if da >= 0.0 {
                dst.v[dst.n] = a;
                dst.n += 1;
            }
            if (da >= 0.0) != (db >= 0.0) {
                let (p, q, dp, dq) = if da >= 0.0 { (a, b, da, db) } else { (b, a, db, da) };
                dst.v[dst.n] = p.lerp(q, dp / (dp - dq));
                dst.n += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32, z: f32, w: f32, k: usize) -> ClipVertex {
        let mut bary = Vec3::ZERO;
        bary[k] = 1.0;
        ClipVertex { pos: Vec4::new(x, y, z, w), bary }
    }

    const C: Clipper = Clipper { guard: (4.0, 4.0) };

    #[test]
    fn inside_outside_and_guard_band() {
        let mut out = ClipPolygon::default();
        let t = [v(0.0, 0.0, 0.5, 1.0, 0), v(0.5, 0.0, 0.5, 1.0, 1), v(0.0, 0.5, 0.5, 1.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Inside);
        // Off the image but inside the guard band: drawn as is (the rasterizer clamps).
        let t = [v(-2.0, 0.0, 0.5, 1.0, 0), v(3.0, 0.0, 0.5, 1.0, 1), v(0.0, 3.5, 0.5, 1.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Inside);
        // All left of the view volume: rejected even though the guard band holds it.
        let t = [v(-2.0, 0.0, 0.5, 1.0, 0), v(-3.0, 0.0, 0.5, 1.0, 1), v(-1.5, 0.5, 0.5, 1.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Outside);
        // Beyond the guard band on one side: cut there.
        let t = [v(-10.0, 0.0, 0.5, 1.0, 0), v(0.5, -0.5, 0.5, 1.0, 1), v(0.5, 0.5, 0.5, 1.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Cut);
        assert_eq!(out.n, 4);
        assert!(out.vertices().iter().all(|p| p.pos.x >= -4.0 - 1e-5));
        // Behind the eye (w < 0 fails the near plane z <= w when z >= 0).
        let t = [v(0.0, 0.0, 0.5, -1.0, 0), v(1.0, 0.0, 0.5, -1.0, 1), v(0.0, 1.0, 0.5, -2.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Outside);
    }

    #[test]
    fn outcodes_agree_with_the_plane_distances() {
        let mut s = prism_core::sampling::Sampler::new(3, 4, 5);
        for _ in 0..2000 {
            let p = Vec4::new(s.next_f32() - 0.5, s.next_f32() - 0.5, s.next_f32() - 0.5, s.next_f32() - 0.3)
                * 20.0;
            let want = (0..10).fold(0, |c, i| c | ((C.distance(i, p) < 0.0) as u32) << i);
            assert_eq!(C.outcode(p), want, "{p}");
        }
    }

    #[test]
    fn near_plane_cut_interpolates_weights_and_is_symmetric() {
        // Near plane z = w; vertex 0 in front (z < w), 1 and 2 beyond the near plane.
        let a = v(0.0, 0.0, 0.5, 1.0, 0);
        let b = v(0.0, 0.0, 1.5, 0.5, 1);
        let c = v(1.0, 0.0, 1.5, 0.5, 2);
        let mut out = ClipPolygon::default();
        assert_eq!(C.clip(&[a, b, c], &mut out), Clipped::Cut);
        assert_eq!(out.n, 3);
        for p in out.vertices() {
            assert!(p.pos.w - p.pos.z >= -1e-6);
            assert!((p.bary.element_sum() - 1.0).abs() < 1e-6);
        }
        // a-b crosses where w - z = 0.5 - 1.5 t ... = 0 at t = 1/3 (d_a = 0.5, d_b = -1).
        assert!((out.v[1].bary - Vec3::new(2.0 / 3.0, 1.0 / 3.0, 0.0)).length() < 1e-6);
        // The same edge in the other direction (another triangle sharing it) is cut at the
        // bit-identical point.
        let d = v(-1.0, 0.0, 0.5, 1.0, 2);
        let mut out2 = ClipPolygon::default();
        assert_eq!(C.clip(&[b, a, d], &mut out2), Clipped::Cut);
        let p1 = out.vertices().iter().find(|p| p.bary.z == 0.0 && p.bary.y > 0.0).unwrap().pos;
        let p2 =
            out2.vertices().iter().find(|p| p.bary.z == 0.0 && p.bary.x > 0.0 && p.bary.y > 0.0).unwrap().pos;
        assert_eq!(p1, p2);
        // Crossing both near and far: a quadrilateral strip, no vertex outside either.
        let t = [v(0.0, 0.0, 2.0, 1.0, 0), v(0.0, 0.5, -1.0, 1.0, 1), v(0.5, 0.0, -1.0, 1.0, 2)];
        assert_eq!(C.clip(&t, &mut out), Clipped::Cut);
        assert_eq!(out.n, 4);
        assert!(out.vertices().iter().all(|p| p.pos.z >= -1e-6 && p.pos.z <= p.pos.w + 1e-6));
    }
}
