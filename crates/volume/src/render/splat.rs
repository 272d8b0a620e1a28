//! Splatting (Westover 1990; section 10.4.1 of the notes): every voxel that the transfer
//! function does not make transparent is thrown onto the image like a snowball, back to
//! front, and composited with "over".
//!
//! The volume is reconstructed as a sum of Gaussian kernels, one per voxel, of standard
//! deviation `sigma` voxels (0.65 by default, truncated at `radius` = 2 voxels and
//! normalised so the kernels sum to about 1 everywhere). Integrating a 3D Gaussian along a
//! ray gives the 2D Gaussian of its projection, so each voxel's *footprint* on the image is
//! a 2D Gaussian whose covariance is the projection of the kernel's (an ellipse when the
//! spacing is not uniform): tabulated once per frame over the squared Mahalanobis distance
//! (the precomputed footprint table). A voxel of extinction `sigma_v` (from the transfer
//! function's opacity per reference step, `-ln(1 - alpha) / reference`) adds optical depth
//! `sigma_v * footprint(r)` to the pixel at offset `r`, which composites as opacity
//! `1 - exp(-sigma_v footprint(r))` with the voxel's colour.
//!
//! Order: slices across the principal axis (the voxel axis most parallel to the view), from
//! the back slice to the front one; within a slice in memory order. Voxels are classified
//! at the grid points (pre-classification), unlike the other methods, so sharp transfer
//! functions differ most here. With a perspective camera the footprint is scaled by depth
//! but not sheared by the obliquity of the ray (an approximation at the image corners).
//!
//! The image is split into bands of rows rendered in parallel; each band composites all
//! splats that touch it, in order. Voxels in transparent bricks are skipped without being
//! looked at.

use std::time::Instant;

use glam::{Mat3, Vec2, Vec3, Vec4};
use prism_core::{Camera, CameraKind, Rgb};
use rayon::prelude::*;

use super::{
    PreparedVolume, RenderOutput, RenderStats, Stop, millis_since, principal_axes, stopped,
    view_direction_voxel,
};
use crate::sample::Sample;
use crate::transfer::TransferFunction;
use crate::volume::Volume;

/// Settings of [`render`].
#[derive(Clone, Debug)]
pub struct SplatSettings {
    /// Standard deviation of the Gaussian kernel in voxels.
    pub sigma: f32,
    /// Kernel radius in voxels (the footprint is cut there).
    pub radius: f32,
    pub empty_space_skipping: bool,
    pub background: Rgb,
    /// Entries of the footprint table.
    pub table_size: usize,
}

impl Default for SplatSettings {
    fn default() -> Self {
        SplatSettings {
            sigma: 0.65,
            radius: 2.0,
            empty_space_skipping: true,
            background: Rgb::ZERO,
            table_size: 1024,
        }
    }
}

/// World points to film coordinates (pixels, y down) for a [`Camera`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Projector {
    inv: glam::Affine3A,
    /// Half extents of the image window at distance 1 (or of the orthographic window).
    half: Vec2,
    size: Vec2,
    ortho: bool,
}

impl Projector {
    pub fn new(camera: &Camera) -> Projector {
        let (w, h) = (camera.width.max(1) as f32, camera.height.max(1) as f32);
        let s = w.min(h);
        let (ortho, smaller) = match &camera.kind {
            CameraKind::Pinhole { fov } | CameraKind::ThinLens { fov, .. } => (false, (fov * 0.5).tan()),
            CameraKind::Orthographic { size } => (true, size * 0.5),
        };
        Projector {
            inv: camera.to_world.inverse(),
            half: Vec2::new(smaller * w / s, smaller * h / s),
            size: Vec2::new(w, h),
            ortho,
        }
    }

    /// Film position, and pixels per world unit across the view there; `None` behind the
    /// eye.
    #[inline]
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let c = self.inv.transform_point3(p);
        let (q, z) = if self.ortho {
            (Vec2::new(c.x, c.y), 1.0)
        } else {
            if c.z >= -1e-6 {
                return None;
            }
            (Vec2::new(c.x, c.y) / -c.z, -c.z)
        };
        let ndc = q / self.half;
        let film = Vec2::new((ndc.x + 1.0) * 0.5 * self.size.x, (1.0 - ndc.y) * 0.5 * self.size.y);
        Some((film, 0.5 * self.size.x / (self.half.x * z)))
    }

    /// Camera right and up axes in world space.
    pub fn axes(camera: &Camera) -> (Vec3, Vec3) {
        (
            Vec3::from(camera.to_world.matrix3.x_axis).normalize(),
            Vec3::from(camera.to_world.matrix3.y_axis).normalize(),
        )
    }
}

#[derive(Clone, Copy)]
struct Splat {
    pos: Vec2,
    scale: f32,
    lut: u32,
}

/// Renders `pv` seen by `camera` by splatting.
pub fn render(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SplatSettings,
) -> RenderOutput {
    render_until(pv, tf, camera, s, None)
}

/// [`render`] that throws no more slabs of slices once `stop` is raised (see
/// [`super::cancel`]).
pub(crate) fn render_until(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SplatSettings,
    stop: Stop,
) -> RenderOutput {
    let start = Instant::now();
    let (rgba, mut stats) = dispatch!(pv.volume(), v => splat_typed(pv, v, tf, camera, s, stop));
    stats.millis = millis_since(start);
    RenderOutput::new(camera.width as usize, camera.height as usize, rgba, s.background, stats)
}

const BAND: usize = 8;

fn splat_typed<T: Sample>(
    pv: &PreparedVolume,
    v: &Volume<T>,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SplatSettings,
    stop: Stop,
) -> (Vec<Vec4>, RenderStats) {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let dims = v.dims();
    let data = v.as_slice();
    let lut = tf.lut(1.0);
    let reference = tf.reference_step * pv.voxel_length();
    // Extinction (per world unit) and colour per table entry.
    let sigma_v: Vec<f32> = lut.tau.iter().map(|t| t.min(30.0) / reference).collect();
    let proj = Projector::new(camera);

    // The footprint: the kernel covariance (world) projected on the image plane.
    let m = Mat3::from(pv.to_world().matrix3);
    let ks = s.sigma.max(0.05);
    let cov3 = m * m.transpose() * (ks * ks);
    let (right, up) = Projector::axes(camera);
    let c2 = [right.dot(cov3 * right), right.dot(cov3 * up), up.dot(cov3 * up)];
    let det2 = (c2[0] * c2[2] - c2[1] * c2[1]).max(1e-30);
    let q = [c2[2] / det2, -c2[1] / det2, c2[0] / det2];
    let q_max = (s.radius / ks).powi(2);
    // A voxel's share of space (det M) over the projected Gaussian's normaliser; the table
    // holds the footprint (world units) at squared distance q, renormalised for the cut.
    let norm = m.determinant().abs() / (std::f32::consts::TAU * det2.sqrt()) / (1.0 - (-0.5 * q_max).exp());
    let n_tab = s.table_size.max(16);
    let table: Vec<f32> =
        (0..n_tab).map(|i| norm * (-0.5 * q_max * i as f32 / (n_tab - 1) as f32).exp()).collect();
    let tab_scale = (n_tab - 1) as f32 / q_max;
    // Half-extent of the footprint in world units along right and up.
    let half = Vec2::new((q_max * c2[0]).sqrt(), (q_max * c2[2]).sqrt());

    // Back-to-front slab order along the principal axis.
    let d = view_direction_voxel(pv, camera);
    let k = principal_axes(d)[2];
    let eye_v = pv.to_voxel().transform_point3(Vec3::from(camera.position()));
    let perspective = !matches!(camera.kind, CameraKind::Orthographic { .. });
    let forward = if perspective && (eye_v[k] < 0.0 || eye_v[k] > (dims[k] - 1) as f32) {
        eye_v[k] < 0.0
    } else {
        d[k] > 0.0
    };
    let back_to_front: Vec<usize> =
        if forward { (0..dims[k]).rev().collect() } else { (0..dims[k]).collect() };
    let bricks = pv.bricks();
    let empty = s.empty_space_skipping.then(|| bricks.transparent(&lut));
    let to_world = pv.to_world();
    let bands = h.div_ceil(BAND);

    let mut img = vec![Vec4::ZERO; w * h];
    let mut stats = RenderStats::default();
    // Slices in chunks: build the chunk's splats in parallel, then composite them band by band.
    for chunk in back_to_front.chunks(8) {
        if stopped(stop) {
            break;
        }
        let lists: Vec<(Vec<Vec<Splat>>, RenderStats)> = chunk
            .par_iter()
            .map(|&kk| {
                let mut st = RenderStats::default();
                let mut per_band: Vec<Vec<Splat>> = vec![Vec::new(); bands];
                let (oa, ob) = match k {
                    0 => (1, 2),
                    1 => (0, 2),
                    _ => (0, 1),
                };
                for b in 0..dims[ob] {
                    for a in 0..dims[oa] {
                        let mut p = [0usize; 3];
                        p[k] = kk;
                        p[oa] = a;
                        p[ob] = b;
                        if let Some(e) = &empty {
                            // A voxel is in every brick whose range holds it; if any of
                            // them is transparent, so is the voxel.
                            let bi = p.map(|c| c / bricks.size);
                            let bi = [0, 1, 2].map(|ax| bi[ax].min(bricks.counts[ax] - 1));
                            if e[bricks.index(bi)] {
                                st.skipped_empty += 1;
                                continue;
                            }
                        }
                        let val = data[p[0] + dims[0] * (p[1] + dims[1] * p[2])].to_f32();
                        let li = lut.index(val);
                        if lut.base[li][3] <= 0.0 {
                            st.skipped_empty += 1;
                            continue;
                        }
                        let wp = to_world.transform_point3(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
                        let Some((pos, scale)) = proj.project(wp) else {
                            continue;
                        };
                        let hy = half.y * scale;
                        let (y0, y1) = (pos.y - hy, pos.y + hy);
                        if y1 < 0.0 || y0 >= h as f32 {
                            continue;
                        }
                        let hx = half.x * scale;
                        if pos.x + hx < 0.0 || pos.x - hx >= w as f32 {
                            continue;
                        }
                        st.samples += 1;
                        let b0 = (y0.max(0.0) as usize / BAND).min(bands - 1);
                        let b1 = (y1.min(h as f32 - 1.0).max(0.0) as usize / BAND).min(bands - 1);
                        for list in &mut per_band[b0..=b1] {
                            list.push(Splat { pos, scale, lut: li as u32 });
                        }
                    }
                }
                (per_band, st)
            })
            .collect();
        for (_, st) in &lists {
            stats.add(st);
        }
        img.par_chunks_mut(BAND * w).enumerate().for_each(|(band, out)| {
            let y_base = band * BAND;
            let rows = out.len() / w;
            for (lists, _) in &lists {
                for sp in &lists[band] {
                    let e = &lut.base[sp.lut as usize];
                    let color = Vec3::new(e[0], e[1], e[2]);
                    let sv = sigma_v[sp.lut as usize];
                    let inv = 1.0 / sp.scale;
                    let (hx, hy) = (half.x * sp.scale, half.y * sp.scale);
                    let x0 = ((sp.pos.x - hx - 0.5).ceil().max(0.0)) as usize;
                    let x1 = ((sp.pos.x + hx - 0.5).floor().min(w as f32 - 1.0)) as isize;
                    let ya = ((sp.pos.y - hy - 0.5).ceil().max(y_base as f32)) as usize;
                    let yb = ((sp.pos.y + hy - 0.5).floor().min((y_base + rows) as f32 - 1.0)) as isize;
                    if x1 < x0 as isize || yb < ya as isize {
                        continue;
                    }
                    for y in ya..=yb as usize {
                        // World offsets along right and up (film y grows downward).
                        let ry = -((y as f32 + 0.5) - sp.pos.y) * inv;
                        let row = &mut out[(y - y_base) * w..][..w];
                        for (x, px) in row.iter_mut().enumerate().take(x1 as usize + 1).skip(x0) {
                            let rx = ((x as f32 + 0.5) - sp.pos.x) * inv;
                            let qq = q[0] * rx * rx + 2.0 * q[1] * rx * ry + q[2] * ry * ry;
                            if qq >= q_max {
                                continue;
                            }
                            let tau = sv * table[(qq * tab_scale) as usize];
                            let a = if tau < 0.05 {
                                tau * (1.0 - tau * (0.5 - tau * (1.0 / 6.0)))
                            } else {
                                1.0 - (-tau).exp()
                            };
                            *px = (color * a).extend(a) + (1.0 - a) * *px;
                        }
                    }
                }
            }
        });
    }
    stats.rays = img.iter().filter(|p| p.w > 0.0).count() as u64;
    (img, stats)
}
