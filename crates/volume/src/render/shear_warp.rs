//! Shear-warp volume rendering (Lacroute and Levoy 1994; section 10.4.2 of the notes).
//!
//! The view is factored into a shear of object space and a 2D warp. The *principal axis*
//! `k` is the voxel axis most parallel to the view. Slices across `k` are translated (and,
//! for a perspective view, scaled) so that every viewing ray becomes perpendicular to them:
//! slice `k` maps voxel `(i, j)` to intermediate-image point `a_k + lambda_k (i, j)` on the
//! *base plane* (the front slice). With a parallel view `lambda_k = 1` and `a_k` is the
//! shear `-(d_i, d_j) / d_k (k - k_front)`; with a perspective view from eye `e`,
//! `lambda_k = (k_front - e_k) / (k - e_k)` and `a_k = (1 - lambda_k) (e_i, e_j)`.
//!
//! 1. *Composite*: the slices, front to back, are resampled bilinearly at the intermediate
//!    pixels they cover (values are interpolated, then classified) and composited into the
//!    intermediate image with the front-to-back "over". The distance between two slices
//!    along a ray is `1 / |d_k|` voxels, so opacities are corrected for that sheared step
//!    (per intermediate pixel with a perspective view, from a set of tables over the range
//!    of steps). The first and last slices count half (the trapezoid rule, so a constant
//!    slab gets its exact thickness). Rows of the intermediate image are independent and
//!    are composited in parallel. Opaque intermediate pixels are skipped (early ray
//!    termination); runs of pixels in transparent bricks of the min/max grid are skipped
//!    (empty-space skipping; this takes the place of the paper's run-length encoding of
//!    transparent voxels, which is not implemented).
//! 2. *Warp*: each final pixel's ray meets the base plane at an intermediate-image point;
//!    the premultiplied intermediate image is sampled there bilinearly. For a parallel view
//!    this is the paper's affine warp; for a perspective view a projective one.
//!
//! Slices are stored slowest along `k`: the volume is permuted once per principal axis (the
//! paper's three copies), built on first use in the [`PreparedVolume`].
//!
//! The eye must lie outside the volume's slab along the principal axis (true for any eye
//! outside the sphere around the volume box); otherwise the next most parallel axis whose
//! slab excludes the eye is used, and an eye inside the box gives an empty image.

use std::time::Instant;

use glam::{Vec2, Vec3, Vec3A, Vec4};
use prism_core::{Camera, CameraKind, Rgb};
use rayon::prelude::*;

use super::{
    PreparedVolume, RenderOutput, RenderStats, Stop, millis_since, pixel_ray, render_pixels, stopped,
    view_direction_voxel,
};
use crate::sample::Sample;
use crate::transfer::{Lut, TransferFunction};
use crate::volume::Volume;

/// Settings of [`render`].
#[derive(Clone, Debug)]
pub struct ShearWarpSettings {
    /// Skip intermediate pixels whose opacity reached this; `None` never skips.
    pub early_termination: Option<f32>,
    pub empty_space_skipping: bool,
    pub background: Rgb,
    /// Intermediate pixels per voxel along each axis (1 in the paper).
    pub intermediate_scale: f32,
    /// Opacity tables spanning the range of sheared steps of a perspective view.
    pub ratio_levels: usize,
}

impl Default for ShearWarpSettings {
    fn default() -> Self {
        ShearWarpSettings {
            early_termination: Some(0.99),
            empty_space_skipping: true,
            background: Rgb::ZERO,
            intermediate_scale: 1.0,
            ratio_levels: 16,
        }
    }
}

/// The factorisation of one view.
#[derive(Clone, Debug)]
pub struct Factorization {
    /// Voxel axes `[i, j, k]`: `k` is the principal axis.
    pub axes: [usize; 3],
    /// Front-to-back slice order along `k`.
    pub front_to_back: Vec<usize>,
    /// The front slice (the base plane).
    pub k_front: usize,
    /// Eye in permuted voxel coordinates (perspective), or `None` (parallel).
    pub eye: Option<Vec3>,
    /// The view direction in permuted voxel coordinates (parallel views).
    pub dir: Vec3,
    /// Intermediate-image point of voxel (0, 0) of the base plane.
    pub origin: Vec2,
    /// Intermediate image size.
    pub size: [usize; 2],
    /// Intermediate pixels per voxel.
    pub scale: f32,
}

impl Factorization {
    /// Offset and scale of slice `k`: voxel `(i, j)` lands on `a + lambda (i, j)`.
    #[inline]
    pub fn slice(&self, k: usize) -> (Vec2, f32) {
        let kf = self.k_front as f32;
        let k = k as f32;
        match self.eye {
            None => (-Vec2::new(self.dir.x, self.dir.y) / self.dir.z * (k - kf), 1.0),
            Some(e) => {
                let l = (kf - e.z) / (k - e.z);
                ((1.0 - l) * Vec2::new(e.x, e.y), l)
            }
        }
    }
}

fn permute3(v: Vec3, axes: [usize; 3]) -> Vec3 {
    Vec3::new(v[axes[0]], v[axes[1]], v[axes[2]])
}

/// Factors the view of `camera` for `pv`; `None` when the eye is inside the volume.
pub fn factorize(pv: &PreparedVolume, camera: &Camera, scale: f32) -> Option<Factorization> {
    let d = view_direction_voxel(pv, camera);
    let dims = pv.dims();
    let perspective = !matches!(camera.kind, CameraKind::Orthographic { .. });
    let eye_v = pv.to_voxel().transform_point3(Vec3::from(camera.position()));
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| d[b].abs().total_cmp(&d[a].abs()));
    let k = *order.iter().find(|&&a| {
        d[a].abs() > 1e-6 && (!perspective || eye_v[a] < 0.0 || eye_v[a] > (dims[a] - 1) as f32)
    })?;
    let axes = match k {
        0 => [1, 2, 0],
        1 => [0, 2, 1],
        _ => [0, 1, 2],
    };
    let nk = dims[k];
    let forward = if perspective { eye_v[k] < 0.0 } else { d[k] > 0.0 };
    let front_to_back: Vec<usize> = if forward { (0..nk).collect() } else { (0..nk).rev().collect() };
    let k_front = front_to_back[0];
    let mut f = Factorization {
        axes,
        front_to_back,
        k_front,
        eye: perspective.then(|| permute3(eye_v, axes)),
        dir: permute3(d, axes),
        origin: Vec2::ZERO,
        size: [0, 0],
        scale,
    };
    let (ni, nj) = (dims[axes[0]] as f32 - 1.0, dims[axes[1]] as f32 - 1.0);
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for kk in [0, nk - 1] {
        let (a, l) = f.slice(kk);
        lo = lo.min(a);
        hi = hi.max(a + l * Vec2::new(ni, nj));
    }
    f.origin = lo;
    let ext = (hi - lo) * scale;
    f.size = [ext.x.ceil() as usize + 2, ext.y.ceil() as usize + 2];
    Some(f)
}

/// Renders `pv` seen by `camera` by shear-warp.
pub fn render(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &ShearWarpSettings,
) -> RenderOutput {
    render_until(pv, tf, camera, s, None)
}

/// [`render`] that skips the intermediate image's rows and the warp's tiles not yet begun
/// once `stop` is raised (see [`super::cancel`]).
pub(crate) fn render_until(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &ShearWarpSettings,
    stop: Stop,
) -> RenderOutput {
    let start = Instant::now();
    let (w, h) = (camera.width as usize, camera.height as usize);
    let scale = s.intermediate_scale.max(0.05);
    let Some(fac) = factorize(pv, camera, scale) else {
        let stats = RenderStats { millis: millis_since(start), ..RenderStats::default() };
        return RenderOutput::new(w, h, vec![Vec4::ZERO; w * h], s.background, stats);
    };
    let (inter, mut stats) = dispatch!(pv.permuted(fac.axes[2]), v => composite(pv, v, tf, &fac, s, stop));
    // Warp: each final pixel's ray meets the base plane.
    let axes = fac.axes;
    let kf = fac.k_front as f32;
    let [iw, ih] = fac.size;
    let (rgba, _) = render_pixels(w, h, stop, |x, y, _| {
        let ray = pixel_ray(camera, x, y);
        let o = permute3(pv.to_voxel().transform_point3(Vec3::from(ray.origin)), axes);
        let d = permute3(pv.to_voxel().transform_vector3(Vec3::from(ray.dir)), axes);
        if d.z.abs() < 1e-12 {
            return Vec4::ZERO;
        }
        let t = (kf - o.z) / d.z;
        let uv = Vec2::new(o.x + t * d.x, o.y + t * d.y);
        let q = (uv - fac.origin) * fac.scale;
        bilinear(&inter, iw, ih, q)
    });
    stats.millis = millis_since(start);
    RenderOutput::new(w, h, rgba, s.background, stats)
}

/// Bilinear lookup of an image with samples at integer coordinates, zero outside.
fn bilinear(img: &[Vec4], w: usize, h: usize, q: Vec2) -> Vec4 {
    if !(q.x > -1.0 && q.y > -1.0 && q.x < w as f32 && q.y < h as f32) {
        return Vec4::ZERO;
    }
    let (fx, fy) = (q.x.floor(), q.y.floor());
    let (tx, ty) = (q.x - fx, q.y - fy);
    let (x0, y0) = (fx as isize, fy as isize);
    let at = |x: isize, y: isize| {
        if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
            Vec4::ZERO
        } else {
            img[y as usize * w + x as usize]
        }
    };
    let top = at(x0, y0).lerp(at(x0 + 1, y0), tx);
    let bot = at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), tx);
    top.lerp(bot, ty)
}

/// Step ratios (sheared step over the reference step) and the tables for them.
struct StepTables {
    luts: Vec<Lut>,
    half: Vec<Lut>,
    lo: f32,
    inv: f32,
}

impl StepTables {
    #[inline]
    fn level(&self, ratio: f32) -> usize {
        (((ratio - self.lo) * self.inv) as usize).min(self.luts.len() - 1)
    }
}

/// Composites the slices into the intermediate image (premultiplied RGBA, row-major).
fn composite<T: Sample>(
    pv: &PreparedVolume,
    v: &Volume<T>,
    tf: &TransferFunction,
    fac: &Factorization,
    s: &ShearWarpSettings,
    stop: Stop,
) -> (Vec<Vec4>, RenderStats) {
    let [ni, nj, _] = v.dims();
    let data = v.as_slice();
    let [iw, ih] = fac.size;
    let axes = fac.axes;
    // World length of a unit voxel-space vector of permuted axes.
    let m = pv.to_world().matrix3;
    let world_len = |dq: Vec3| {
        let mut dv = Vec3::ZERO;
        for (a, &ax) in axes.iter().enumerate() {
            dv[ax] = dq[a];
        }
        (m * Vec3A::from(dv)).length()
    };
    let reference = tf.reference_step * pv.voxel_length();
    // The ray direction (permuted voxel space) through intermediate pixel (x, y).
    let kf = fac.k_front as f32;
    let ray_dir = |x: f32, y: f32| -> Vec3 {
        match fac.eye {
            None => fac.dir,
            Some(e) => {
                let uv = fac.origin + Vec2::new(x, y) / fac.scale;
                Vec3::new(uv.x - e.x, uv.y - e.y, kf - e.z)
            }
        }
    };
    let ratio_of = |dq: Vec3| world_len(dq) / dq.z.abs().max(1e-12) / reference;
    let levels = if fac.eye.is_some() { s.ratio_levels.max(1) } else { 1 };
    let corners = [(0.0, 0.0), (iw as f32, 0.0), (0.0, ih as f32), (iw as f32, ih as f32)];
    let mut rlo = ratio_of(ray_dir(0.5 * iw as f32, 0.5 * ih as f32));
    let mut rhi = rlo;
    for (x, y) in corners {
        let r = ratio_of(ray_dir(x, y));
        rlo = rlo.min(r);
        rhi = rhi.max(r);
    }
    let span = (rhi - rlo).max(1e-6);
    let base = tf.lut(1.0);
    let mk = |l: usize, f: f32| base.with_ratio(f * (rlo + span * (l as f32 + 0.5) / levels as f32));
    let tables = StepTables {
        luts: (0..levels).map(|l| mk(l, 1.0)).collect(),
        half: (0..levels).map(|l| mk(l, 0.5)).collect(),
        lo: rlo,
        inv: levels as f32 / span,
    };
    let empty = s.empty_space_skipping.then(|| pv.bricks().transparent(&base));
    let bricks = pv.bricks();
    let bsize = bricks.size;
    let counts = bricks.counts_perm(axes);
    let thr = s.early_termination.unwrap_or(f32::INFINITY);
    let (si, sj) = (if ni > 1 { 1 } else { 0 }, if nj > 1 { ni } else { 0 });
    let (ci_top, cj_top) = (ni.saturating_sub(2), nj.saturating_sub(2));
    let first = fac.front_to_back[0];
    let last = *fac.front_to_back.last().unwrap();
    let slices: Vec<(usize, Vec2, f32)> = fac
        .front_to_back
        .iter()
        .map(|&k| {
            let (a, l) = fac.slice(k);
            (k, a, l)
        })
        .collect();

    let mut img = vec![Vec4::ZERO; iw * ih];
    let stats: RenderStats = img
        .par_chunks_mut(iw)
        .enumerate()
        .map(|(row, out)| {
            let mut st = RenderStats::default();
            if stopped(stop) {
                return st;
            }
            let vrow = fac.origin.y + row as f32 / fac.scale;
            // Table level per pixel of this row.
            let level: Vec<u8> =
                (0..iw).map(|x| tables.level(ratio_of(ray_dir(x as f32, row as f32))) as u8).collect();
            let mut opaque = vec![false; iw];
            let mut any = false;
            for &(k, a, lam) in &slices {
                let j = (vrow - a.y) / lam;
                if !(j >= 0.0 && j <= (nj - 1) as f32) {
                    continue;
                }
                let j0 = (j as usize).min(cj_top);
                let fj = j - j0 as f32;
                let luts = if k == first || k == last { &tables.half } else { &tables.luts };
                let slice_base = ni * nj * k;
                let bk = (k / bsize).min(counts[2] - 1);
                let bj = (j0 / bsize).min(counts[1] - 1);
                // Brick runs along i: brick bi holds the pixels whose i is in
                // [bi*B, (bi+1)*B), the last one also its end.
                let nbi = counts[0];
                let px = |i: usize| (a.x + lam * i as f32 - fac.origin.x) * fac.scale;
                for bi in 0..nbi {
                    let x0 = px(bi * bsize).ceil().max(0.0) as usize;
                    let x1 = if bi + 1 == nbi {
                        let e = px(ni - 1).floor();
                        if e < 0.0 {
                            continue;
                        }
                        (e as usize + 1).min(iw)
                    } else {
                        (px((bi + 1) * bsize).ceil().max(0.0) as usize).min(iw)
                    };
                    if x0 >= x1 {
                        continue;
                    }
                    if empty.as_ref().is_some_and(|e| e[bricks.index_perm(axes, [bi, bj, bk])]) {
                        st.skipped_empty += (x1 - x0) as u64;
                        continue;
                    }
                    for x in x0..x1 {
                        if opaque[x] {
                            st.skipped_early += 1;
                            continue;
                        }
                        let u = fac.origin.x + x as f32 / fac.scale;
                        let i = ((u - a.x) / lam).clamp(0.0, (ni - 1) as f32);
                        let i0 = (i as usize).min(ci_top);
                        let fi = i - i0 as f32;
                        let b = slice_base + i0 + ni * j0;
                        let at = |o: usize| data[b + o].to_f32();
                        let top = at(0) + fi * (at(si) - at(0));
                        let bot = at(sj) + fi * (at(sj + si) - at(sj));
                        let val = top + fj * (bot - top);
                        st.samples += 1;
                        let lut = &luts[level[x] as usize];
                        let e = lut.rgba[lut.index(val)];
                        if e.w <= 0.0 {
                            continue;
                        }
                        let acc = &mut out[x];
                        *acc += (1.0 - acc.w) * e;
                        any = true;
                        if acc.w >= thr {
                            opaque[x] = true;
                            st.terminated_early += 1;
                        }
                    }
                }
            }
            if any {
                st.rays += out.iter().filter(|p| p.w > 0.0).count() as u64;
            }
            st
        })
        .reduce(RenderStats::default, |mut a, b| {
            a.add(&b);
            a
        });
    (img, stats)
}

impl super::BrickGrid {
    /// Brick counts along permuted axes.
    #[inline]
    fn counts_perm(&self, axes: [usize; 3]) -> [usize; 3] {
        [self.counts[axes[0]], self.counts[axes[1]], self.counts[axes[2]]]
    }

    /// The index of the brick at permuted brick coordinates.
    #[inline]
    fn index_perm(&self, axes: [usize; 3], b: [usize; 3]) -> usize {
        let mut o = [0usize; 3];
        for a in 0..3 {
            o[axes[a]] = b[a];
        }
        self.index(o)
    }
}
