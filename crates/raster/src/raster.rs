//! Scan conversion of one triangle inside one tile, and what a covered pixel does.
//!
//! The loop walks the rows of the triangle's bounding box clipped to the tile. On each row
//! the three integer edge functions, linear along the row, give the covered pixel centres
//! exactly as one span (a triangle is convex), solved by an integer division for each edge
//! that crosses the row; the span's pixels are then written with no test of their own.
//! What happens to a covered pixel is a type parameter, so the z-buffer, the painter's
//! algorithm and the coverage count each get their own specialised loop with no call per
//! pixel (the z-buffer's depth test is a branch-free select, which vectorises).

use crate::setup::RasterTri;
use crate::tiles::TileRect;

/// What a covered pixel centre does with its fragment.
pub trait Fragments {
    /// Pixel `i` of the tile (row-major) is covered by triangle `id` at reversed depth `z`.
    fn fragment(&mut self, i: usize, z: f32, id: u32);

    /// Pixels `base + dx` for `dx` in `lo..=hi` are covered by triangle `id` at reversed
    /// depths `zr + dx as f32 * zx`: the same as a [`Fragments::fragment`] for each of
    /// them in order, which is what it does unless a sink does better.
    #[inline(always)]
    fn span(&mut self, base: usize, lo: usize, hi: usize, zr: f32, zx: f32, id: u32) {
        for dx in lo..=hi {
            self.fragment(base + dx, zr + dx as f32 * zx, id);
        }
    }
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

    #[inline(always)]
    fn span(&mut self, base: usize, lo: usize, hi: usize, zr: f32, zx: f32, id: u32) {
        let depth = &mut self.depth[base + lo..=base + hi];
        let ids = &mut self.ids[base + lo..=base + hi];
        // `dx as f32` through i32 is the same value, and converts four at a time.
        for ((d, i), dx) in depth.iter_mut().zip(ids.iter_mut()).zip(lo as i32..) {
            let z = zr + dx as f32 * zx;
            let nearer = z > *d;
            *d = if nearer { z } else { *d };
            *i = if nearer { id } else { *i };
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

    #[inline(always)]
    fn span(&mut self, base: usize, lo: usize, hi: usize, _zr: f32, _zx: f32, id: u32) {
        self.ids[base + lo..=base + hi].fill(id);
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

/// Depth only (an occluder pass): keep the nearest depth.
struct DepthOnly<'a> {
    depth: &'a mut [f32],
}

impl Fragments for DepthOnly<'_> {
    #[inline(always)]
    fn fragment(&mut self, i: usize, z: f32, _id: u32) {
        if z > self.depth[i] {
            self.depth[i] = z;
        }
    }

    #[inline(always)]
    fn span(&mut self, base: usize, lo: usize, hi: usize, zr: f32, zx: f32, _id: u32) {
        for (d, dx) in self.depth[base + lo..=base + hi].iter_mut().zip(lo as i32..) {
            let z = zr + dx as f32 * zx;
            *d = if z > *d { z } else { *d };
        }
    }
}

/// The pixels `lo..=hi` (offsets from the row's first pixel, within `0..=last`) of a row
/// inside all three edges, whose functions are `row[k]` at offset 0 and grow by `step_x[k]`
/// per pixel; empty when `lo > hi`. Exact: pixel `d` is inside edge k iff
/// `row[k] + d step_x[k] >= 0`.
#[inline(always)]
fn row_span(row: &[i64; 3], step_x: &[i64; 3], last: i64) -> (i64, i64) {
    let (mut lo, mut hi) = (0i64, last);
    for k in 0..3 {
        let (e, a) = (row[k], step_x[k]);
        if a > 0 {
            // Inside from ceil(-e / a) on.
            if e < 0 {
                lo = lo.max((-e + a - 1) / a);
            }
        } else if e < 0 {
            // Outside at the first pixel and not getting closer.
            return (1, 0);
        } else if a < 0 && e + last * a < 0 {
            // Inside up to floor(e / -a), which is before the last pixel.
            hi = hi.min(e / -a);
        }
    }
    (lo, hi)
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
        let (lo, hi) = row_span(&row, &t.step_x, x1 - x0);
        if lo <= hi {
            // Depth at the row's first centre in f64, then one f32 multiply-add per pixel.
            let zr = (t.z[0] + t.z[1] * (x0 as f64 + 0.5) + t.z[2] * (y as f64 + 0.5)) as f32;
            let zx = t.z[1] as f32;
            let base = (y as usize - rect.y0 as usize) * stride + (x0 as usize - rect.x0 as usize);
            out.span(base, lo as usize, hi as usize, zr, zx, id);
            covered += (hi - lo + 1) as u64;
        }
        for (k, r) in row.iter_mut().enumerate() {
            *r += t.step_y[k];
        }
    }
    covered
}

/// Draw triangle `t`'s depth into the tile (an occluder pass): the same pixels and depths as
/// [`draw`] with a z-buffer, without triangle ids. Returns the pixels covered.
pub fn draw_depth(t: &RasterTri, rect: &TileRect, depth: &mut [f32]) -> u64 {
    draw(t, 0, rect, &mut DepthOnly { depth })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::{ScreenVertex, setup};
    use glam::Vec3;
    use prism_core::sampling::Sampler;

    /// The reference: test the three edge functions at every pixel centre of the box.
    fn draw_pixels<F: Fragments>(t: &RasterTri, id: u32, rect: &TileRect, out: &mut F) -> u64 {
        let x0 = (t.bbox[0].max(rect.x0 as i32)) as i64;
        let y0 = (t.bbox[1].max(rect.y0 as i32)) as i64;
        let x1 = (t.bbox[2].min(rect.x1 as i32 - 1)) as i64;
        let y1 = (t.bbox[3].min(rect.y1 as i32 - 1)) as i64;
        let mut covered = 0;
        for y in y0..=y1 {
            let zr = (t.z[0] + t.z[1] * (x0 as f64 + 0.5) + t.z[2] * (y as f64 + 0.5)) as f32;
            let zx = t.z[1] as f32;
            let base = (y as usize - rect.y0 as usize) * rect.width() + (x0 as usize - rect.x0 as usize);
            for x in x0..=x1 {
                if (0..3).all(|k| t.edge[k] + x * t.step_x[k] + y * t.step_y[k] >= 0) {
                    let dx = (x - x0) as usize;
                    out.fragment(base + dx, zr + dx as f32 * zx, id);
                    covered += 1;
                }
            }
        }
        covered
    }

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
            // Against the pixel-by-pixel walk over the bounding box.
            let mut c = vec![f32::NEG_INFINITY; rect.pixels()];
            let mut ids_c = vec![0u32; rect.pixels()];
            let m = draw_pixels(&t, 1, &rect, &mut ZBuffer { depth: &mut c, ids: &mut ids_c });
            assert_eq!(m, n, "triangle {k}");
            assert!(a.iter().zip(&c).all(|(p, q)| p.to_bits() == q.to_bits()), "triangle {k}");
            assert_eq!(ids, ids_c, "triangle {k}");
        }
    }
}
