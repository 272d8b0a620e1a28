//! Triangle setup: snap to a fixed-point grid, build exact edge functions with the top-left
//! fill rule, and the planes that interpolate depth and the perspective-correct weights.
//!
//! Vertices are snapped to 1/256 pixel and edge functions evaluated in 64-bit integers, so
//! the inside test at a pixel centre is exact. Two triangles sharing an edge see it with
//! opposite inward normals; the top-left rule (a pixel centre exactly on an edge belongs to
//! the triangle for which the edge is a left edge, or a horizontal top edge) then gives every
//! such pixel to exactly one of them: no gaps, no double draws.
//!
//! Attributes are not affine in screen space under perspective, but a/w and 1/w are; the
//! planes interpolate 1/w and b1/w, b2/w (b: weights of the source triangle's corners) and
//! the pixel stage divides. Depth (z/w) is affine already. Planes are set up in f64 from the
//! snapped positions, so interpolation agrees with the coverage test to the last pixel.

use crate::camera::RasterCamera;
use crate::clip::ClipVertex;
use glam::Vec3;

/// Sub-pixel precision: 8 bits, 1/256 pixel.
pub const SUBPIXEL: i64 = 256;
/// How far off the image (in pixels) screen coordinates may reach; the clipper cuts at this
/// guard band. With 8 sub-pixel bits coordinates stay below 2^29 in magnitude, so edge
/// function products stay below 2^60.
pub const GUARD_PIXELS: f32 = (1u32 << 20) as f32;
const MAX_FIXED: f32 = (1u32 << 29) as f32;

/// A clipped vertex on the screen.
#[derive(Clone, Copy, Debug, Default)]
pub struct ScreenVertex {
    /// Film position in fixed point (1/256 pixel).
    pub x: i64,
    pub y: i64,
    /// Reversed depth z/w.
    pub z: f32,
    /// 1/w.
    pub q: f32,
    pub bary: Vec3,
}

impl ScreenVertex {
    /// The divide by w and the viewport transform; w > 0 is guaranteed by the near plane.
    #[inline]
    pub fn new(camera: &RasterCamera, v: &ClipVertex) -> ScreenVertex {
        let f = camera.clip_to_film(v.pos);
        // Round half away from zero by hand: `f32::round` is a library call on baseline x86-64.
        let snap = |c: f32| {
            let s = (c * SUBPIXEL as f32).clamp(-MAX_FIXED, MAX_FIXED);
            (s + 0.5f32.copysign(s)) as i64
        };
        ScreenVertex { x: snap(f.x), y: snap(f.y), z: f.z, q: 1.0 / v.pos.w, bary: v.bary }
    }
}

/// An affine function of continuous film coordinates: `c[0] + c[1] x + c[2] y`.
pub type Plane = [f64; 3];

#[inline]
pub fn eval(p: &Plane, x: f64, y: f64) -> f64 {
    p[0] + p[1] * x + p[2] * y
}

/// What the tile loops need: edge functions and depth (hot, kept apart from the shading
/// data).
#[derive(Clone, Copy, Debug)]
pub struct RasterTri {
    /// Edge function k (opposite corner k) at the centre of pixel (0, 0), fill-rule bias
    /// included, and its steps per pixel in x and y.
    pub edge: [i64; 3],
    pub step_x: [i64; 3],
    pub step_y: [i64; 3],
    /// Inclusive pixel bounds (x0, y0, x1, y1), clamped to the image.
    pub bbox: [i32; 4],
    /// Reversed depth.
    pub z: Plane,
}

/// The perspective-correct interpolation planes: 1/w, b1/w, b2/w.
#[derive(Clone, Copy, Debug)]
pub struct WeightPlanes {
    pub q: Plane,
    pub u: Plane,
    pub v: Plane,
}

impl WeightPlanes {
    /// The source triangle's weights (b0, b1, b2) at film point (x, y), and 1/w there.
    #[inline]
    pub fn weights(&self, x: f64, y: f64) -> ([f32; 3], f64) {
        let inv = 1.0 / eval(&self.q, x, y);
        let b1 = eval(&self.u, x, y) * inv;
        let b2 = eval(&self.v, x, y) * inv;
        ([(1.0 - b1 - b2) as f32, b1 as f32, b2 as f32], inv)
    }

    /// Derivatives of the weights b1, b2 along film x and y at a point with weights `b` and
    /// `inv` = 1/w (from [`WeightPlanes::weights`]): for texture footprints.
    #[inline]
    pub fn derivatives(&self, b: [f32; 3], inv: f64) -> ([f32; 2], [f32; 2]) {
        let d = |p: &Plane, b: f32, k: usize| ((p[k] - b as f64 * self.q[k]) * inv) as f32;
        ([d(&self.u, b[1], 1), d(&self.v, b[2], 1)], [d(&self.u, b[1], 2), d(&self.v, b[2], 2)])
    }
}

/// Floor of a / SUBPIXEL, and ceiling.
#[inline]
fn floor_div(a: i64) -> i64 {
    a.div_euclid(SUBPIXEL)
}

/// Twice the signed area of a convex screen polygon in fixed point (negative: clockwise
/// with y up, i.e. counter-clockwise on the film), for winding tests; i128 so that no
/// guard-band polygon overflows.
pub fn polygon_area2(v: &[ScreenVertex]) -> i128 {
    let mut a = 0i128;
    for k in 1..v.len().saturating_sub(1) {
        let (p, q, r) = (&v[0], &v[k], &v[k + 1]);
        a += ((q.x - p.x) as i128) * ((r.y - p.y) as i128) - ((q.y - p.y) as i128) * ((r.x - p.x) as i128);
    }
    a
}

/// Set up the screen triangle (a, b, c) for an image of `width` x `height`; `None` if it has
/// no area or covers no pixel centre's bounding box.
pub fn setup(mut v: [ScreenVertex; 3], width: u32, height: u32) -> Option<(RasterTri, WeightPlanes)> {
    let orient = |a: &ScreenVertex, b: &ScreenVertex, c: &ScreenVertex| {
        (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
    };
    let mut area2 = orient(&v[0], &v[1], &v[2]);
    if area2 == 0 {
        return None;
    }
    if area2 < 0 {
        v.swap(1, 2);
        area2 = -area2;
    }
    // Pixel i has its centre at 256 i + 128: covered range of centres in the bounding box.
    let half = SUBPIXEL / 2;
    let (xmin, xmax) = (v[0].x.min(v[1].x).min(v[2].x), v[0].x.max(v[1].x).max(v[2].x));
    let (ymin, ymax) = (v[0].y.min(v[1].y).min(v[2].y), v[0].y.max(v[1].y).max(v[2].y));
    let x0 = (-floor_div(-(xmin - half))).max(0);
    let y0 = (-floor_div(-(ymin - half))).max(0);
    let x1 = floor_div(xmax - half).min(width as i64 - 1);
    let y1 = floor_div(ymax - half).min(height as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let mut edge = [0i64; 3];
    let mut step_x = [0i64; 3];
    let mut step_y = [0i64; 3];
    for k in 0..3 {
        let (a, b) = (&v[(k + 1) % 3], &v[(k + 2) % 3]);
        // E(p) = (b - a) x (p - a): its gradient (ea, eb) points into the triangle.
        let (ea, eb) = (a.y - b.y, b.x - a.x);
        let top_left = ea > 0 || (ea == 0 && eb > 0);
        let bias = if top_left { 0 } else { -1 };
        edge[k] = ea * (half - a.x) + eb * (half - a.y) + bias;
        step_x[k] = ea * SUBPIXEL;
        step_y[k] = eb * SUBPIXEL;
    }
    // Planes through the snapped vertices, in continuous pixels.
    let s = SUBPIXEL as f64;
    let (xs, ys) = (v.map(|p| p.x as f64 / s), v.map(|p| p.y as f64 / s));
    let det = area2 as f64 / (s * s);
    let plane = |f: [f64; 3]| -> Plane {
        let (dx1, dy1, dx2, dy2) = (xs[1] - xs[0], ys[1] - ys[0], xs[2] - xs[0], ys[2] - ys[0]);
        let (df1, df2) = (f[1] - f[0], f[2] - f[0]);
        let fx = (df1 * dy2 - dy1 * df2) / det;
        let fy = (dx1 * df2 - df1 * dx2) / det;
        [f[0] - xs[0] * fx - ys[0] * fy, fx, fy]
    };
    let q = v.map(|p| p.q as f64);
    let raster = RasterTri {
        edge,
        step_x,
        step_y,
        bbox: [x0 as i32, y0 as i32, x1 as i32, y1 as i32],
        z: plane(v.map(|p| p.z as f64)),
    };
    let weights = WeightPlanes {
        q: plane(q),
        u: plane([0, 1, 2].map(|k| v[k].bary.y as f64 * q[k])),
        v: plane([0, 1, 2].map(|k| v[k].bary.z as f64 * q[k])),
    };
    Some((raster, weights))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sv(x: f32, y: f32, q: f32, k: usize) -> ScreenVertex {
        let mut bary = Vec3::ZERO;
        bary[k] = 1.0;
        let f = |c: f32| (c * 256.0).round() as i64;
        ScreenVertex { x: f(x), y: f(y), z: 0.5, q, bary }
    }

    fn covered(t: &RasterTri, i: i64, j: i64) -> bool {
        (0..3).all(|k| t.edge[k] + i * t.step_x[k] + j * t.step_y[k] >= 0)
    }

    #[test]
    fn top_left_rule_on_pixel_centres() {
        // Right triangle with its corners on pixel centres: (0.5, 0.5), (4.5, 0.5), (0.5, 4.5).
        // Top edge y = 0.5 and left edge x = 0.5 are in, the hypotenuse x + y = 5 is out.
        let (t, _) = setup([sv(0.5, 0.5, 1.0, 0), sv(4.5, 0.5, 1.0, 1), sv(0.5, 4.5, 1.0, 2)], 8, 8).unwrap();
        for j in 0..8 {
            for i in 0..8 {
                let want = i + j < 4;
                assert_eq!(covered(&t, i, j), want, "pixel {i},{j}");
            }
        }
        // Its mirror image across the hypotenuse: the hypotenuse is now a left/top edge in,
        // the bottom (y = 4.5) and right (x = 4.5) edges out. Together: each pixel once.
        let (u, _) = setup([sv(4.5, 0.5, 1.0, 0), sv(4.5, 4.5, 1.0, 1), sv(0.5, 4.5, 1.0, 2)], 8, 8).unwrap();
        for j in 0..8 {
            for i in 0..8 {
                let n = covered(&t, i, j) as u32 + covered(&u, i, j) as u32;
                assert_eq!(n, (i < 4 && j < 4) as u32, "pixel {i},{j}");
            }
        }
    }

    #[test]
    fn winding_does_not_matter_and_slivers_are_dropped() {
        let a = [sv(0.2, 0.3, 1.0, 0), sv(6.1, 1.7, 1.0, 1), sv(2.9, 5.5, 1.0, 2)];
        let b = [a[0], a[2], a[1]];
        let (ta, _) = setup(a, 8, 8).unwrap();
        let (tb, _) = setup(b, 8, 8).unwrap();
        for j in 0..8 {
            for i in 0..8 {
                assert_eq!(covered(&ta, i, j), covered(&tb, i, j));
            }
        }
        assert!(setup([sv(0.0, 0.0, 1.0, 0), sv(1.0, 1.0, 1.0, 1), sv(3.0, 3.0, 1.0, 2)], 8, 8).is_none());
        // Between pixel centres: no pixel to cover.
        assert!(setup([sv(0.6, 0.6, 1.0, 0), sv(1.4, 0.6, 1.0, 1), sv(0.6, 1.4, 1.0, 2)], 8, 8).is_none());
        // Off the image.
        assert!(setup([sv(-9.0, 0.0, 1.0, 0), sv(-1.0, 0.0, 1.0, 1), sv(-5.0, 4.0, 1.0, 2)], 8, 8).is_none());
    }

    #[test]
    fn weights_are_perspective_correct() {
        // Corner 1 twice as far as corner 0 (q halves): the screen midpoint of edge 0-1 is
        // a third of the way along it in the world.
        let v = [sv(0.0, 0.0, 1.0, 0), sv(8.0, 0.0, 0.5, 1), sv(0.0, 8.0, 1.0, 2)];
        let (_, w) = setup(v, 8, 8).unwrap();
        let (b, inv) = w.weights(4.0, 0.0);
        let (dx, _) = w.derivatives(b, inv);
        assert!((b[1] - 1.0 / 3.0).abs() < 1e-6 && b[2].abs() < 1e-6, "{b:?}");
        let (b2, _) = w.weights(4.001, 0.0);
        assert!(((b2[1] - b[1]) / 0.001 - dx[0]).abs() < 1e-3);
        assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }
}
