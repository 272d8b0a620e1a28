//! Scan conversion of one triangle inside one tile, and what a covered pixel does.
//!
//! The loop walks the triangle's bounding box clipped to the tile and tests the three integer
//! edge functions at each pixel centre, stepping them by adds (the sign bits of all three are
//! OR-ed: one compare per pixel). What happens to a covered pixel is a type parameter, so the
//! z-buffer, the painter's algorithm and the coverage count each get their own specialised
//! loop with no branch or call per pixel.

use crate::setup::RasterTri;
use crate::tiles::TileRect;

/// What a covered pixel centre does with its fragment.
pub trait Fragments {
    /// Pixel `i` of the tile (row-major) is covered by triangle `id` at reversed depth `z`.
    fn fragment(&mut self, i: usize, z: f32, id: u32);
}

/// The z-buffer: keep the nearest fragment (largest reversed depth); on an exact tie the
/// first drawn stays.
pub struct ZBuffer<'a> {
    pub depth: &'a mut [f32],
    pub ids: &'a mut [u32],
}

impl Fragments for ZBuffer<'_> {
    #[inline(always)]
    fn fragment(&mut self, i: usize, z: f32, id: u32) {
        if z > self.depth[i] {
            self.depth[i] = z;
            self.ids[i] = id;
        }
    }
}

/// The painter's algorithm: every fragment overwrites (triangles arrive back to front).
pub struct Painter<'a> {
    pub ids: &'a mut [u32],
}

impl Fragments for Painter<'_> {
    #[inline(always)]
    fn fragment(&mut self, i: usize, _z: f32, id: u32) {
        self.ids[i] = id;
    }
}

/// Count every fragment (debug view of the fill rule).
pub struct Coverage<'a> {
    pub counts: &'a mut [u32],
}

impl Fragments for Coverage<'_> {
    #[inline(always)]
    fn fragment(&mut self, i: usize, _z: f32, _id: u32) {
        self.counts[i] += 1;
    }
}

/// Draw triangle `id` into the tile; returns how many pixel centres it covers there.
#[inline]
pub fn draw<F: Fragments>(t: &RasterTri, id: u32, rect: &TileRect, out: &mut F) -> u64 {
    let x0 = (t.bbox[0].max(rect.x0 as i32)) as i64;
    let y0 = (t.bbox[1].max(rect.y0 as i32)) as i64;
    let x1 = (t.bbox[2].min(rect.x1 as i32 - 1)) as i64;
    let y1 = (t.bbox[3].min(rect.y1 as i32 - 1)) as i64;
    if x0 > x1 || y0 > y1 {
        return 0;
    }
    let stride = rect.width();
    let mut row = [0i64; 3];
    for (k, r) in row.iter_mut().enumerate() {
        *r = t.edge[k] + x0 * t.step_x[k] + y0 * t.step_y[k];
        // Edge functions are linear: outside one edge at all four corners of the rectangle,
        // the triangle covers none of it (a big slanted triangle misses most tiles its
        // bounding box touches).
        let (dx, dy) = ((x1 - x0) * t.step_x[k], (y1 - y0) * t.step_y[k]);
        if (*r).max(*r + dx).max(*r + dy).max(*r + dx + dy) < 0 {
            return 0;
        }
    }
    let mut covered = 0;
    for y in y0..=y1 {
        // Depth at the row's first centre in f64, then one f32 multiply-add per pixel.
        let zr = (t.z[0] + t.z[1] * (x0 as f64 + 0.5) + t.z[2] * (y as f64 + 0.5)) as f32;
        let zx = t.z[1] as f32;
        let base = (y as usize - rect.y0 as usize) * stride + (x0 as usize - rect.x0 as usize);
        let [mut e0, mut e1, mut e2] = row;
        for dx in 0..=(x1 - x0) as usize {
            if (e0 | e1 | e2) >= 0 {
                out.fragment(base + dx, zr + dx as f32 * zx, id);
                covered += 1;
            }
            e0 += t.step_x[0];
            e1 += t.step_x[1];
            e2 += t.step_x[2];
        }
        for (k, r) in row.iter_mut().enumerate() {
            *r += t.step_y[k];
        }
    }
    covered
}

/// Draw triangle `t`'s depth into the tile (an occluder pass): the same pixels and depths as
/// [`draw`] with a z-buffer, but each row's covered span is solved from the edge functions
/// instead of testing every pixel of the bounding box. Returns the pixels covered.
pub fn draw_depth(t: &RasterTri, rect: &TileRect, depth: &mut [f32]) -> u64 {
    let x0 = (t.bbox[0].max(rect.x0 as i32)) as i64;
    let y0 = (t.bbox[1].max(rect.y0 as i32)) as i64;
    let x1 = (t.bbox[2].min(rect.x1 as i32 - 1)) as i64;
    let y1 = (t.bbox[3].min(rect.y1 as i32 - 1)) as i64;
    if x0 > x1 || y0 > y1 {
        return 0;
    }
    let stride = rect.width();
    let mut row = [0i64; 3];
    for (k, r) in row.iter_mut().enumerate() {
        *r = t.edge[k] + x0 * t.step_x[k] + y0 * t.step_y[k];
    }
    let mut covered = 0;
    for y in y0..=y1 {
        // Pixel x0 + d is inside edge k when row[k] + d step_x[k] >= 0.
        let (mut lo, mut hi) = (0i64, x1 - x0);
        for (k, &e) in row.iter().enumerate() {
            let a = t.step_x[k];
            if a > 0 {
                if e < 0 {
                    lo = lo.max((-e + a - 1) / a);
                }
            } else if e < 0 {
                hi = -1;
            } else if a < 0 {
                hi = hi.min(e / -a);
            }
        }
        if lo <= hi {
            let zr = (t.z[0] + t.z[1] * (x0 as f64 + 0.5) + t.z[2] * (y as f64 + 0.5)) as f32;
            let zx = t.z[1] as f32;
            let base = (y as usize - rect.y0 as usize) * stride + (x0 as usize - rect.x0 as usize);
            for dx in lo as usize..=hi as usize {
                let z = zr + dx as f32 * zx;
                let d = &mut depth[base + dx];
                if z > *d {
                    *d = z;
                }
            }
            covered += (hi - lo + 1) as u64;
        }
        for (k, r) in row.iter_mut().enumerate() {
            *r += t.step_y[k];
        }
    }
    covered
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::{ScreenVertex, setup};
    use glam::Vec3;
    use prism_core::sampling::Sampler;

    #[test]
    fn depth_spans_match_the_pixel_loop() {
        let rect = TileRect { x0: 16, y0: 8, x1: 48, y1: 40 };
        for k in 0..500 {
            let mut s = Sampler::new(11, k, 0);
            let mut v = || ScreenVertex {
                x: ((s.next_f32() * 80.0 - 10.0) * 256.0) as i64,
                y: ((s.next_f32() * 60.0 - 10.0) * 256.0) as i64,
                z: s.next_f32(),
                q: 1.0,
                bary: Vec3::X,
            };
            let Some((t, _)) = setup([v(), v(), v()], 64, 48) else { continue };
            let mut a = vec![f32::NEG_INFINITY; rect.pixels()];
            let mut b = a.clone();
            let mut ids = vec![0u32; rect.pixels()];
            let n = draw(&t, 1, &rect, &mut ZBuffer { depth: &mut a, ids: &mut ids });
            assert_eq!(draw_depth(&t, &rect, &mut b), n, "triangle {k}");
            assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()), "triangle {k}");
        }
    }
}
