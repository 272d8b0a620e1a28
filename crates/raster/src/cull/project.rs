//! Where a bounding box lands on the film: the rectangle around its projected corners and
//! its nearest depth. Detail culling measures the rectangle, the z-pyramid tests it, portal
//! culling intersects it with the portal's.

use crate::camera::RasterCamera;
use glam::Vec4;
use prism_core::Aabb;

/// A film rectangle in continuous pixels, `x0..x1` by `y0..y1` (empty when x0 > x1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f32,
    pub y0: f32,
    pub x1: f32,
    pub y1: f32,
}

impl Rect {
    pub const EMPTY: Rect =
        Rect { x0: f32::INFINITY, y0: f32::INFINITY, x1: f32::NEG_INFINITY, y1: f32::NEG_INFINITY };

    pub fn screen(rc: &RasterCamera) -> Rect {
        Rect { x0: 0.0, y0: 0.0, x1: rc.width as f32, y1: rc.height as f32 }
    }

    pub fn is_empty(&self) -> bool {
        !(self.x0 <= self.x1 && self.y0 <= self.y1)
    }

    pub fn intersect(&self, o: &Rect) -> Rect {
        Rect { x0: self.x0.max(o.x0), y0: self.y0.max(o.y0), x1: self.x1.min(o.x1), y1: self.y1.min(o.y1) }
    }

    /// Whether the closed rectangles share a point.
    pub fn overlaps(&self, o: &Rect) -> bool {
        !self.intersect(o).is_empty()
    }

    pub fn add(&mut self, x: f32, y: f32) {
        self.x0 = self.x0.min(x);
        self.y0 = self.y0.min(y);
        self.x1 = self.x1.max(x);
        self.y1 = self.y1.max(y);
    }

    /// The larger side in pixels.
    pub fn size(&self) -> f32 {
        (self.x1 - self.x0).max(self.y1 - self.y0)
    }
}

/// A box seen from a camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub rect: Rect,
    /// The largest reversed depth of its corners: no point of the box is nearer.
    pub z_near: f32,
}

/// The footprint of `b`, or `None` when part of it is at or in front of the near plane (its
/// projection is then unbounded: nothing can be concluded from it).
#[inline]
pub fn footprint(rc: &RasterCamera, b: &Aabb) -> Option<Footprint> {
    let m = rc.view_projection();
    let e = b.extent();
    let base = rc.to_clip(b.min);
    let (dx, dy, dz) = (m.x_axis * e.x, m.y_axis * e.y, m.z_axis * e.z);
    let (w, h) = (0.5 * rc.width as f32, 0.5 * rc.height as f32);
    let mut rect = Rect::EMPTY;
    let mut z_near = f32::NEG_INFINITY;
    for k in 0..8 {
        let mut c: Vec4 = base;
        if k & 1 != 0 {
            c += dx;
        }
        if k & 2 != 0 {
            c += dy;
        }
        if k & 4 != 0 {
            c += dz;
        }
        // Reversed depth: the near plane is z = w; nearer (or behind the eye) is z >= w.
        if !(c.z < c.w && c.w > 0.0) {
            return None;
        }
        let inv = 1.0 / c.w;
        rect.add((c.x * inv + 1.0) * w, (1.0 - c.y * inv) * h);
        z_near = z_near.max(c.z * inv);
    }
    Some(Footprint { rect, z_near })
}
