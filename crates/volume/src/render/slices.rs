//! Proxy geometry (section 10.4, Figures 37 and 38; 10.4.3): the volume drawn as a stack of
//! textured slice polygons blended back to front, as a GPU draws a 3D texture.
//!
//! * **Axis-aligned** ([`SliceOrientation::Axis`]): rectangles across the voxel axis most
//!   parallel to the view (the stack switches when another axis becomes more parallel, the
//!   "popping" of the notes). The first and last slices lie on the volume's faces and count
//!   half (so a constant slab gets its exact thickness).
//! * **View-aligned** ([`SliceOrientation::View`]): planes perpendicular to the camera's
//!   view axis, each cut with the volume box into a convex polygon of 3 to 6 corners
//!   ([`slice_polygon`], Figure 38); slice `m` stands for the slab of thickness `spacing`
//!   around it.
//!
//! The slice count follows the data's Nyquist rate: `slices_per_voxel` (2) per voxel length
//! along the stack, unless `count` is given. Every polygon is projected and scan-converted;
//! each covered pixel samples the volume trilinearly where its ray meets the slice
//! (post-classification) and blends with `C = a c + (1 - a) C`. The opacity is corrected for
//! the distance between slices along that pixel's ray (`spacing / cos`), which a perspective
//! view changes across the image: pixels pick from a set of tables over that range. Bands of
//! image rows are rendered in parallel. Samples in transparent bricks are skipped.

use std::time::Instant;

use glam::{Vec2, Vec3, Vec4};
use prism_core::{Camera, Rgb};
use rayon::prelude::*;

use super::grid::Grid;
use super::splat::Projector;
use super::{
    PreparedVolume, RenderOutput, RenderStats, Stop, millis_since, pixel_ray, principal_axes, stopped,
    view_direction_voxel,
};
use crate::sample::Sample;
use crate::transfer::{Lut, TransferFunction};
use crate::volume::Volume;

/// How the slices are oriented.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SliceOrientation {
    /// Across the voxel axis most parallel to the view.
    Axis,
    /// Perpendicular to the view axis.
    #[default]
    View,
}

/// Settings of [`render`].
#[derive(Clone, Debug)]
pub struct SliceSettings {
    pub orientation: SliceOrientation,
    /// Slices per voxel length along the stack (2: the Nyquist rate of the data).
    pub slices_per_voxel: f32,
    /// A fixed number of slices instead.
    pub count: Option<usize>,
    pub empty_space_skipping: bool,
    pub background: Rgb,
    /// Opacity tables spanning the per-pixel slice distances.
    pub ratio_levels: usize,
}

impl Default for SliceSettings {
    fn default() -> Self {
        SliceSettings {
            orientation: SliceOrientation::View,
            slices_per_voxel: 2.0,
            count: None,
            empty_space_skipping: true,
            background: Rgb::ZERO,
            ratio_levels: 16,
        }
    }
}

impl SliceSettings {
    pub fn with_orientation(mut self, o: SliceOrientation) -> Self {
        self.orientation = o;
        self
    }
    pub fn with_count(mut self, n: usize) -> Self {
        self.count = Some(n);
        self
    }
}

/// The polygon where the plane `normal . p = offset` cuts the box `[0, top]` (voxel
/// coordinates): its corners in order around the polygon (empty when they miss).
pub fn slice_polygon(top: Vec3, normal: Vec3, offset: f32) -> Vec<Vec3> {
    let corner = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { 0.0 } else { top.x },
            if i & 2 == 0 { 0.0 } else { top.y },
            if i & 4 == 0 { 0.0 } else { top.z },
        )
    };
    let mut pts: Vec<Vec3> = Vec::with_capacity(6);
    for a in 0..8usize {
        for bit in [1usize, 2, 4] {
            if a & bit != 0 {
                continue;
            }
            let (p, q) = (corner(a), corner(a | bit));
            let (da, db) = (normal.dot(p) - offset, normal.dot(q) - offset);
            if (da < 0.0) != (db < 0.0) || da == 0.0 {
                let t = if da == db { 0.0 } else { da / (da - db) };
                let x = p + (q - p) * t;
                if !pts.iter().any(|y| (*y - x).length_squared() < 1e-10) {
                    pts.push(x);
                }
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    let c = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
    let n = normal.normalize();
    let u = n.any_orthonormal_vector();
    let v = n.cross(u);
    pts.sort_by(|a, b| {
        let (pa, pb) = (*a - c, *b - c);
        pa.dot(v).atan2(pa.dot(u)).total_cmp(&pb.dot(v).atan2(pb.dot(u)))
    });
    pts
}

/// One plane of a stack, in voxel coordinates: `normal . p = offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlicePlane {
    pub normal: Vec3,
    pub offset: f32,
    /// An end slice of an axis-aligned stack, counted half.
    pub half: bool,
}

/// The slices of one view, back to front.
#[derive(Clone, Debug)]
pub struct SliceStack {
    pub orientation: SliceOrientation,
    /// The voxel axis the slices cross (axis-aligned stacks).
    pub axis: Option<usize>,
    /// World distance between neighbouring planes along their normal.
    pub spacing: f32,
    /// The planes, back to front.
    pub planes: Vec<SlicePlane>,
    /// Spacing in voxel units along `axis` (axis-aligned) or the world view axis (view).
    delta: f32,
    view_axis: Vec3,
}

impl SliceStack {
    /// The stack [`render`] draws for this view.
    pub fn new(pv: &PreparedVolume, camera: &Camera, s: &SliceSettings) -> SliceStack {
        let [nx, ny, nz] = pv.dims();
        let top = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        let to_world = pv.to_world();
        let vlen = pv.voxel_length();
        let forward_w = -Vec3::from(camera.to_world.matrix3.z_axis).normalize();
        let mut planes = Vec::new();
        match s.orientation {
            SliceOrientation::Axis => {
                let d = view_direction_voxel(pv, camera);
                let k = principal_axes(d)[2];
                let len_k = top[k];
                // The world length of one voxel along k sets the Nyquist count.
                let axis_len = Vec3::from(to_world.matrix3.col(k)).length();
                let n = s
                    .count
                    .unwrap_or_else(|| (s.slices_per_voxel * len_k * axis_len / vlen).round() as usize + 1)
                    .max(2);
                let delta = len_k / (n - 1) as f32;
                let mut normal = Vec3::ZERO;
                normal[k] = 1.0;
                let eye_v = pv.to_voxel().transform_point3(Vec3::from(camera.position()));
                let forward = if matches!(camera.kind, prism_core::CameraKind::Orthographic { .. })
                    || (eye_v[k] >= 0.0 && eye_v[k] <= top[k])
                {
                    d[k] > 0.0
                } else {
                    eye_v[k] < 0.0
                };
                for m in 0..n {
                    let mm = if forward { n - 1 - m } else { m };
                    planes.push(SlicePlane {
                        normal,
                        offset: mm as f32 * delta,
                        half: mm == 0 || mm == n - 1,
                    });
                }
                SliceStack {
                    orientation: s.orientation,
                    axis: Some(k),
                    spacing: delta * axis_len,
                    planes,
                    delta,
                    view_axis: forward_w,
                }
            }
            SliceOrientation::View => {
                // Planes perpendicular to the view axis: n_v . p = c in voxel space is
                // forward_w . x = c + forward_w . origin in world space.
                let m3 = glam::Mat3::from(to_world.matrix3);
                let n_v = m3.transpose() * forward_w;
                let (mut c_lo, mut c_hi) = (f32::INFINITY, f32::NEG_INFINITY);
                for i in 0..8 {
                    let p = Vec3::new(
                        if i & 1 == 0 { 0.0 } else { top.x },
                        if i & 2 == 0 { 0.0 } else { top.y },
                        if i & 4 == 0 { 0.0 } else { top.z },
                    );
                    let c = n_v.dot(p);
                    c_lo = c_lo.min(c);
                    c_hi = c_hi.max(c);
                }
                let depth = c_hi - c_lo;
                let n = s.count.unwrap_or_else(|| (s.slices_per_voxel * depth / vlen).ceil() as usize).max(1);
                let delta = depth / n as f32;
                for m in (0..n).rev() {
                    planes.push(SlicePlane {
                        normal: n_v,
                        offset: c_lo + (m as f32 + 0.5) * delta,
                        half: false,
                    });
                }
                SliceStack {
                    orientation: s.orientation,
                    axis: None,
                    spacing: delta,
                    planes,
                    delta,
                    view_axis: forward_w,
                }
            }
        }
    }

    pub fn len(&self) -> usize {
        self.planes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.planes.is_empty()
    }

    /// Each slice's polygon (the plane cut with the volume box) in world coordinates, back
    /// to front (Figure 38).
    pub fn polygons(&self, pv: &PreparedVolume) -> Vec<Vec<Vec3>> {
        let [nx, ny, nz] = pv.dims();
        let top = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        self.planes
            .iter()
            .map(|p| {
                slice_polygon(top, p.normal, p.offset)
                    .iter()
                    .map(|&q| pv.to_world().transform_point3(q))
                    .collect()
            })
            .collect()
    }

    /// World distance between neighbouring planes along a ray of voxel-space direction `dv`
    /// (per world unit); `m` maps voxel to world vectors.
    fn ray_spacing(&self, dv: Vec3, m: glam::Mat3) -> f32 {
        match self.axis {
            Some(k) => self.delta / dv[k].abs().max(1e-12),
            None => self.delta / (m * dv).dot(self.view_axis).abs().max(1e-12),
        }
    }
}

/// One slice: its plane in voxel space and its polygon on the screen.
struct Slice {
    normal: Vec3,
    offset: f32,
    screen: Vec<Vec2>,
    /// True for the half-weight end slices of an axis-aligned stack.
    half: bool,
}

/// Renders `pv` seen by `camera` with slice polygons blended back to front.
pub fn render(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SliceSettings,
) -> RenderOutput {
    render_until(pv, tf, camera, s, None)
}

/// [`render`] that skips the bands of rows not yet begun once `stop` is raised (see
/// [`super::cancel`]).
pub(crate) fn render_until(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SliceSettings,
    stop: Stop,
) -> RenderOutput {
    let start = Instant::now();
    let (rgba, mut stats) = dispatch!(pv.volume(), v => slices_typed(pv, v, tf, camera, s, stop));
    stats.millis = millis_since(start);
    RenderOutput::new(camera.width as usize, camera.height as usize, rgba, s.background, stats)
}

const BAND: usize = 8;

fn slices_typed<T: Sample>(
    pv: &PreparedVolume,
    v: &Volume<T>,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SliceSettings,
    stop: Stop,
) -> (Vec<Vec4>, RenderStats) {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let dims = v.dims();
    let top = Vec3::new((dims[0] - 1) as f32, (dims[1] - 1) as f32, (dims[2] - 1) as f32);
    let to_world = pv.to_world();
    let to_voxel = pv.to_voxel();
    let vlen = pv.voxel_length();
    let proj = Projector::new(camera);

    let stack = SliceStack::new(pv, camera, s);
    let planes = &stack.planes;
    let m3 = glam::Mat3::from(to_world.matrix3);
    let spacing_world = |d: Vec3| stack.ray_spacing(d, m3);
    let slices: Vec<Slice> = planes
        .iter()
        .filter_map(|&SlicePlane { normal, offset, half }| {
            let poly = slice_polygon(top, normal, offset);
            if poly.is_empty() {
                return None;
            }
            let screen: Option<Vec<Vec2>> =
                poly.iter().map(|p| proj.project(to_world.transform_point3(*p)).map(|x| x.0)).collect();
            Some(Slice { normal, offset, screen: screen?, half })
        })
        .collect();

    // Per pixel: the voxel-space ray and its table level.
    let reference = tf.reference_step * vlen;
    let rays: Vec<(Vec3, Vec3, f32)> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let r = pixel_ray(camera, i % w, i / w);
            let o = to_voxel.transform_point3(Vec3::from(r.origin));
            let d = to_voxel.transform_vector3(Vec3::from(r.dir));
            (o, d, spacing_world(d) / reference)
        })
        .collect();
    let (mut rlo, mut rhi) = (f32::INFINITY, f32::NEG_INFINITY);
    for r in &rays {
        rlo = rlo.min(r.2);
        rhi = rhi.max(r.2);
    }
    let levels = s.ratio_levels.max(1);
    let span = (rhi - rlo).max(1e-6);
    let base = tf.lut(1.0);
    let mk = |l: usize, f: f32| base.with_ratio(f * (rlo + span * (l as f32 + 0.5) / levels as f32));
    let luts: Vec<Lut> = (0..levels).map(|l| mk(l, 1.0)).collect();
    let halves: Vec<Lut> = (0..levels).map(|l| mk(l, 0.5)).collect();
    let level_of = |r: f32| (((r - rlo) / span * levels as f32) as usize).min(levels - 1);
    let empty = s.empty_space_skipping.then(|| pv.bricks().transparent(&base));
    let bricks = pv.bricks();
    let grid = Grid::new(v);

    let mut img = vec![Vec4::ZERO; w * h];
    let stats = img
        .par_chunks_mut(BAND * w)
        .enumerate()
        .map(|(band, out)| {
            let mut st = RenderStats::default();
            if stopped(stop) {
                return st;
            }
            let y_base = band * BAND;
            let rows = out.len() / w;
            let level: Vec<u8> = (0..rows * w).map(|i| level_of(rays[y_base * w + i].2) as u8).collect();
            for sl in &slices {
                let tables = if sl.half { &halves } else { &luts };
                for r in 0..rows {
                    let yc = (y_base + r) as f32 + 0.5;
                    let Some((xa, xb)) = span_at(&sl.screen, yc) else {
                        continue;
                    };
                    let x0 = (xa - 0.5).ceil().max(0.0) as usize;
                    let x1 = ((xb - 0.5).ceil().min(w as f32)).max(0.0) as usize;
                    for x in x0..x1 {
                        let i = r * w + x;
                        let (o, d, _) = rays[(y_base + r) * w + x];
                        let den = sl.normal.dot(d);
                        if den.abs() < 1e-12 {
                            continue;
                        }
                        let p = o + d * ((sl.offset - sl.normal.dot(o)) / den);
                        if empty.as_ref().is_some_and(|e| e[bricks.index(bricks.brick_of(p))]) {
                            st.skipped_empty += 1;
                            continue;
                        }
                        st.samples += 1;
                        let val = grid.sample(p);
                        let lut = &tables[level[i] as usize];
                        let e = lut.rgba[lut.index(val)];
                        if e.w <= 0.0 {
                            continue;
                        }
                        let px = &mut out[i];
                        *px = e + (1.0 - e.w) * *px;
                    }
                }
            }
            st
        })
        .reduce(RenderStats::default, |mut a, b| {
            a.add(&b);
            a
        });
    let mut stats = stats;
    stats.rays = img.iter().filter(|p| p.w > 0.0).count() as u64;
    (img, stats)
}

/// The x range of a convex screen polygon at height `y`.
fn span_at(poly: &[Vec2], y: f32) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y <= y) != (b.y <= y) {
            let x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_box_polygons() {
        let top = Vec3::splat(1.0);
        // Perpendicular to the diagonal through the centre: a regular hexagon.
        let hex = slice_polygon(top, Vec3::ONE, 1.5);
        assert_eq!(hex.len(), 6);
        // Near a corner: a triangle.
        assert_eq!(slice_polygon(top, Vec3::ONE, 0.2).len(), 3);
        // Axis-aligned: a square, through a face too.
        assert_eq!(slice_polygon(top, Vec3::Z, 0.5).len(), 4);
        assert_eq!(slice_polygon(top, Vec3::Z, 0.0).len(), 4);
        assert!(slice_polygon(top, Vec3::Z, 2.0).is_empty());
        // Corners are in order: consecutive edges turn the same way.
        let n = hex.len();
        for i in 0..n {
            let (a, b, c) = (hex[i], hex[(i + 1) % n], hex[(i + 2) % n]);
            assert!((b - a).cross(c - b).dot(Vec3::ONE).abs() > 1e-6);
            assert!(
                (b - a).cross(c - b).dot(Vec3::ONE).signum()
                    == (hex[1] - hex[0]).cross(hex[2] - hex[1]).dot(Vec3::ONE).signum()
            );
        }
    }
}
