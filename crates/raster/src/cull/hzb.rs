//! Greene's hierarchical z-buffer (1993, Appendix A.12): a pyramid over the z-buffer of an
//! occluder pass, each texel holding the farthest depth of the pixels below it.
//!
//! Depth is reversed (larger is nearer, `-inf` where nothing was drawn), so "farthest" is
//! the minimum. A box whose nearest point is farther than a texel's farthest depth is hidden
//! at every pixel of the texel; a box hidden at every texel its film rectangle touches is
//! hidden. The test starts at the level where the rectangle touches at most 2 x 2 texels
//! and refines a texel that does not hide the box through its children, so one nearer pixel
//! costs only its own branch. The occluder pass draws the real z-buffer's own rules (same
//! camera, same pixel centres), and occluders always lie inside objects that are drawn, so
//! the test is conservative; a relative margin covers depth rounding.

use super::project::Footprint;
use rayon::prelude::*;

/// How much farther than the occluders (relative, in reversed depth) a box must be.
const DEPTH_MARGIN: f32 = 1e-3;
/// Texels one test may read before it gives up (and says "visible").
const BUDGET: u32 = 96;

#[derive(Clone, Debug, Default)]
pub struct ZPyramid {
    /// Level k: (width, height, offset into `data`; level 0 is `base`).
    levels: Vec<(u32, u32, usize)>,
    base: Vec<f32>,
    data: Vec<f32>,
}

impl ZPyramid {
    /// Rebuild from a `width` x `height` z-buffer (taken as level 0), reusing the storage
    /// of the coarser levels; hands back the previous level 0 for reuse.
    pub fn build(&mut self, depth: Vec<f32>, width: u32, height: u32) -> Vec<f32> {
        assert_eq!(depth.len(), width as usize * height as usize);
        let old = std::mem::replace(&mut self.base, depth);
        self.levels.clear();
        // Every texel of the coarser levels is written below: size the storage (kept from
        // the last build when the frame size is the same) without clearing it.
        let (mut w, mut h) = (width, height);
        let mut total = 0;
        while w > 1 || h > 1 {
            (w, h) = (w.div_ceil(2), h.div_ceil(2));
            total += w as usize * h as usize;
        }
        self.data.resize(total, 0.0);
        let (mut w, mut h) = (width, height);
        let mut next = 0;
        self.levels.push((w, h, 0));
        while w > 1 || h > 1 {
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let (done, rest) = self.data.split_at_mut(next);
            let coarse = &mut rest[..nw as usize * nh as usize];
            let fine =
                if self.levels.len() == 1 { &self.base[..] } else { &done[self.levels.last().unwrap().2..] };
            reduce(fine, w as usize, h as usize, coarse);
            self.levels.push((nw, nh, next));
            next += nw as usize * nh as usize;
            (w, h) = (nw, nh);
        }
        old
    }

    #[inline]
    fn texel(&self, level: usize, x: u32, y: u32) -> f32 {
        let (w, _, at) = self.levels[level];
        let i = at + (y * w + x) as usize;
        if level == 0 { self.base[i] } else { self.data[i] }
    }

    /// Whether the box of footprint `fp` is hidden behind the occluders; counts the texels
    /// read into `reads`.
    pub fn occluded(&self, fp: &Footprint, reads: &mut u64) -> bool {
        self.start(fp).is_some_and(|p| self.test(&p, true, reads))
    }

    /// The cheap test for many small footprints (each triangle's): only the (at most 2 x 2)
    /// texels of the first level, no refinement. Hidden here is hidden for [`occluded`].
    ///
    /// [`occluded`]: ZPyramid::occluded
    pub fn occluded_coarse(&self, fp: &Footprint, reads: &mut u64) -> bool {
        self.start(fp).is_some_and(|p| self.test(&p, false, reads))
    }

    /// Where a footprint's test starts (see [`Probe`]); `None` when off the image (the
    /// frustum's business, not occlusion) or with no pyramid.
    #[inline]
    fn start(&self, fp: &Footprint) -> Option<Probe> {
        let &(width, height, _) = self.levels.first()?;
        let m = 0.01;
        let x0 = (fp.rect.x0 - m - 0.5).ceil().max(0.0);
        let y0 = (fp.rect.y0 - m - 0.5).ceil().max(0.0);
        let x1 = (fp.rect.x1 + m - 0.5).floor().min(width as f32 - 1.0);
        let y1 = (fp.rect.y1 + m - 0.5).floor().min(height as f32 - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            return None;
        }
        let (x0, y0, x1, y1) = (x0 as u32, y0 as u32, x1 as u32, y1 as u32);
        let z = fp.z_near + DEPTH_MARGIN * fp.z_near.abs();
        let mut level = 0;
        while level + 1 < self.levels.len()
            && ((x1 >> level) - (x0 >> level) > 1 || (y1 >> level) - (y0 >> level) > 1)
        {
            level += 1;
        }
        Some(Probe { x0, y0, x1, y1, z, level })
    }

    /// The test from the probe's level down: a texel that does not hide the box is refined
    /// through its children (when `refine`; otherwise the box counts as visible), within
    /// [`BUDGET`] reads.
    fn test(&self, p: &Probe, refine: bool, reads: &mut u64) -> bool {
        let Probe { x0, y0, x1, y1, z, level } = *p;
        let mut budget = BUDGET;
        let mut stack: [(u8, u32, u32); 64] = [(0, 0, 0); 64];
        let mut sp = 0;
        for ty in y0 >> level..=y1 >> level {
            for tx in x0 >> level..=x1 >> level {
                stack[sp] = (level as u8, tx, ty);
                sp += 1;
            }
        }
        while sp > 0 {
            sp -= 1;
            let (l, tx, ty) = stack[sp];
            if budget == 0 {
                return false;
            }
            budget -= 1;
            *reads += 1;
            // Farther than every occluder at this texel (never true of a NaN depth).
            if z < self.texel(l as usize, tx, ty) {
                continue;
            }
            if !refine || l == 0 || sp + 4 > stack.len() {
                return false;
            }
            // Refine: the children of this texel that the rectangle touches.
            let l = l - 1;
            let (cx0, cy0) = ((x0 >> l).max(2 * tx), (y0 >> l).max(2 * ty));
            let (cx1, cy1) = ((x1 >> l).min(2 * tx + 1), (y1 >> l).min(2 * ty + 1));
            for cy in cy0..=cy1 {
                for cx in cx0..=cx1 {
                    stack[sp] = (l, cx, cy);
                    sp += 1;
                }
            }
        }
        true
    }
}

/// Where a footprint's test starts: the pixel centres `x0..=x1` by `y0..=y1` it may cover,
/// the depth to beat (margin included), and the level where they touch at most 2 x 2
/// texels.
#[derive(Clone, Copy, Debug)]
struct Probe {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    z: f32,
    level: usize,
}

/// One level up: each texel of `coarse` (`w` and `h` halved, rounded up) the minimum of the
/// 2 x 2 texels of `fine` below it (`w` x `h`; an odd last column or row counts twice), in
/// the order `(a.min(b)).min(c).min(d)` for a = (2x, 2y), b = (2x + 1, 2y), c = (2x, 2y + 1),
/// d = (2x + 1, 2y + 1).
fn reduce(fine: &[f32], w: usize, h: usize, coarse: &mut [f32]) {
    let nw = w.div_ceil(2);
    // Bands of rows in parallel for the big levels.
    const BAND: usize = 1 << 15;
    if coarse.len() > BAND {
        let rows = (BAND / nw).max(1);
        coarse.par_chunks_mut(rows * nw).enumerate().for_each(|(k, band)| {
            let y0 = k * rows;
            let (a, b) = (2 * y0 * w, ((2 * (y0 + rows)).min(h)) * w);
            reduce_rows(&fine[a..b], w, h - 2 * y0, band);
        });
    } else {
        reduce_rows(fine, w, h, coarse);
    }
}

/// [`reduce`] of the rows of `fine` from its first (an even row of the level).
fn reduce_rows(fine: &[f32], w: usize, h: usize, coarse: &mut [f32]) {
    let nw = w.div_ceil(2);
    for (y, out) in coarse.chunks_exact_mut(nw).enumerate() {
        let r0 = &fine[2 * y * w..][..w];
        let r1 = if 2 * y + 1 < h { &fine[(2 * y + 1) * w..][..w] } else { r0 };
        let pairs = w / 2;
        for ((o, a), b) in out[..pairs].iter_mut().zip(r0.chunks_exact(2)).zip(r1.chunks_exact(2)) {
            *o = a[0].min(a[1]).min(b[0]).min(b[1]);
        }
        if w % 2 == 1 {
            let (a, b) = (r0[w - 1], r1[w - 1]);
            out[nw - 1] = a.min(a).min(b).min(b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cull::project::Rect;

    #[test]
    fn pyramid_keeps_the_farthest_depth_and_refines() {
        // 5 x 3 z-buffer: everything at depth 0.5 but one near-background pixel at (4, 2).
        let mut d = vec![0.5f32; 15];
        d[2 * 5 + 4] = f32::NEG_INFINITY;
        let mut p = ZPyramid::default();
        p.build(d, 5, 3);
        assert_eq!(p.levels.len(), 4);
        assert_eq!(p.texel(3, 0, 0), f32::NEG_INFINITY);
        assert_eq!(p.texel(1, 0, 0), 0.5);
        let fp = |x0: f32, x1: f32, z: f32| Footprint { rect: Rect { x0, y0: 0.0, x1, y1: 3.0 }, z_near: z };
        let mut reads = 0;
        assert!(p.occluded(&fp(0.0, 3.9, 0.3), &mut reads));
        // The top two rows: the level-2 texel holds the hole, its level-1 child does not.
        let top = Footprint { rect: Rect { x0: 0.0, y0: 0.0, x1: 4.9, y1: 2.0 }, z_near: 0.3 };
        let before = reads;
        assert!(p.occluded(&top, &mut reads));
        assert_eq!(reads - before, 3);
        // Over the hole, or nearer than the occluders: visible.
        assert!(!p.occluded(&fp(0.0, 5.0, 0.3), &mut reads));
        assert!(!p.occluded(&fp(0.0, 2.0, 0.6), &mut reads));
        // Off the image: left to frustum culling.
        assert!(!p.occluded(&fp(6.0, 9.0, 0.1), &mut reads));
        assert!(reads > 0);
        // The coarse test reads one level only: it hides what that level hides...
        let before = reads;
        assert!(p.occluded_coarse(&fp(0.0, 3.9, 0.3), &mut reads));
        assert!(!p.occluded_coarse(&fp(0.0, 5.0, 0.3), &mut reads));
        assert!(!p.occluded_coarse(&fp(0.0, 2.0, 0.6), &mut reads));
        // ...and gives up where refining would find the box hidden.
        assert!(!p.occluded_coarse(&top, &mut reads));
        assert!(reads > before);
        // A NaN depth is never hidden.
        assert!(!p.occluded_coarse(&fp(0.0, 3.9, f32::NAN), &mut reads));
        assert!(!p.occluded(&fp(0.0, 3.9, f32::NAN), &mut reads));
    }
}
