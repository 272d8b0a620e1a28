//! Volume ray casting (section 10, Figures 20, 21, 26 to 28): a ray per pixel, clipped to
//! the volume box, sampled by trilinear interpolation every `step` voxel lengths.
//!
//! Samples sit at the midpoints of equal segments `step` long from where the ray enters the
//! box; the last segment is whatever is left before the exit, and its sample's opacity is
//! corrected for that shorter length, so a slab of constant density comes out exactly
//! `1 - exp(-sigma L)` whatever the step.
//!
//! Modes ([`Mode`]):
//! * **composite**: front-to-back "over" with premultiplied colours,
//!   `C += (1 - A) a c`, `A += (1 - A) a`, with early ray termination once `A` reaches the
//!   threshold (0.99 by default). Optional Blinn-Phong shading of gradient normals
//!   ([`Shading`]), pre-classification ([`Classify`]) and pre-integration
//!   ([`PreIntegrated`]).
//! * **MIP**: the largest value along the ray; **average**: the mean value along the ray.
//!   Both are shown as grey `v` with opacity `v`, `v` being the value scaled so that the
//!   transfer function's domain is 0 to 1 (so over black the image is `v`).
//! * **iso**: the first place where the ray crosses a value (either way), found between two
//!   samples and refined by bisection, shaded with the gradient normal, opaque.
//!
//! Empty-space skipping walks the [`BrickGrid`] along the ray (3D DDA) and
//! jumps over bricks whose value range maps to zero opacity (composite), that cannot hold
//! the iso value (iso), or whose maximum is no more than the maximum found so far (MIP).
//! Neither it nor early termination skips anything that could change the image by more than
//! the residual `(1 - threshold)` of the brightest colour behind an opaque ray.

use std::sync::Arc;
use std::time::Instant;

use glam::{Affine3A, Mat3A, Vec3, Vec3A, Vec4};
use prism_core::{Camera, Rgb};

mod gathers;
mod lanes;
mod packet;

use super::grid::{Cell, Grid};
use super::{
    BrickGrid, PACKET, PreparedVolume, RayGen, RenderOutput, RenderStats, Shading, Stop, TILE, VoxelRay,
    millis_since, render_pixels, render_tiles,
};
use crate::sample::Sample;
use crate::transfer::{Lut, PreIntegrated, TransferFunction, correct_opacity};
use crate::volume::Volume;

/// What a ray computes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Front-to-back compositing of classified samples.
    Composite,
    /// Maximum intensity projection.
    Mip,
    /// Mean value along the ray (an X-ray-like image).
    Average,
    /// The first crossing of `value`, shaded.
    Iso { value: f32 },
}

/// When samples are classified (turned into colour and opacity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Classify {
    /// Interpolate the value, then classify it (post-classification; the default).
    #[default]
    Post,
    /// Classify every voxel, then interpolate colour and opacity separately: colours of
    /// transparent voxels bleed into their neighbours (shown for comparison).
    PreStraight,
    /// Classify every voxel, then interpolate opacity-weighted (premultiplied) colours: no
    /// bleeding (Wittenbrink, Malzbender and Goss 1998).
    PrePremultiplied,
}

/// Which ray caster runs composite rendering (with post-classification and no
/// pre-integrated table), MIP and average; iso, pre-classification and pre-integration
/// always run the scalar one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Simd {
    /// Eight rays a packet in SIMD lanes: AVX2 where the CPU has it (detected when a render
    /// starts), else the baseline instructions (SSE2 on x86-64).
    #[default]
    Auto,
    /// One ray at a time: the reference the packets are tested against.
    Off,
    /// Packets on the baseline instructions, whatever the CPU has.
    Portable,
}

/// The instructions a render runs on, resolved from [`Simd`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Isa {
    Scalar,
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Simd {
    fn isa(self) -> Isa {
        match self {
            Simd::Off => Isa::Scalar,
            Simd::Portable => Isa::Portable,
            #[cfg(target_arch = "x86_64")]
            Simd::Auto if std::arch::is_x86_feature_detected!("avx2") => Isa::Avx2,
            Simd::Auto => Isa::Portable,
        }
    }
}

/// Settings of [`render`].
#[derive(Clone, Debug)]
pub struct RayCastSettings {
    pub mode: Mode,
    /// Distance between samples in voxel lengths (smallest spacing); 0.5 by default.
    pub step: f32,
    /// Stop a composite ray once its opacity reaches this; `None` never stops.
    pub early_termination: Option<f32>,
    pub empty_space_skipping: bool,
    /// Gradient shading (composite and iso); `None` is unshaded (iso then shows flat colour).
    pub shading: Option<Shading>,
    pub classify: Classify,
    /// Composite with a pre-integrated table (made for this `step`) instead of the
    /// per-sample lookup; post-classification only.
    pub preintegrated: Option<Arc<PreIntegrated>>,
    pub background: Rgb,
    /// Bisection steps refining an iso crossing.
    pub iso_refine: u32,
    /// Colour of the iso surface; `None` takes the transfer function's colour at the value.
    pub iso_color: Option<Rgb>,
    /// Packets of rays in SIMD lanes, or one ray at a time.
    pub simd: Simd,
}

impl Default for RayCastSettings {
    fn default() -> Self {
        RayCastSettings {
            mode: Mode::Composite,
            step: 0.5,
            early_termination: Some(0.99),
            empty_space_skipping: true,
            shading: None,
            classify: Classify::Post,
            preintegrated: None,
            background: Rgb::ZERO,
            iso_refine: 10,
            iso_color: None,
            simd: Simd::Auto,
        }
    }
}

impl RayCastSettings {
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }
    pub fn with_step(mut self, step: f32) -> Self {
        self.step = step;
        self
    }
    pub fn with_shading(mut self, shading: Shading) -> Self {
        self.shading = Some(shading);
        self
    }
    pub fn with_classify(mut self, classify: Classify) -> Self {
        self.classify = classify;
        self
    }
    pub fn with_early_termination(mut self, threshold: Option<f32>) -> Self {
        self.early_termination = threshold;
        self
    }
    pub fn with_empty_space_skipping(mut self, on: bool) -> Self {
        self.empty_space_skipping = on;
        self
    }
    pub fn with_background(mut self, bg: Rgb) -> Self {
        self.background = bg;
        self
    }
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.simd = simd;
        self
    }
}

/// Renders `pv` seen by `camera`. Panics when `settings.step` is not positive.
pub fn render(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    settings: &RayCastSettings,
) -> RenderOutput {
    render_until(pv, tf, camera, settings, None)
}

/// [`render`] that skips the tiles not yet begun once `stop` is raised (see
/// [`super::cancel`]).
pub(crate) fn render_until(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    settings: &RayCastSettings,
    stop: Stop,
) -> RenderOutput {
    assert!(settings.step > 0.0 && settings.step.is_finite(), "step must be positive, got {}", settings.step);
    let start = Instant::now();
    let lut = tf.lut(settings.step);
    let (rgba, mut stats) =
        dispatch!(pv.volume(), v => render_typed(pv, v, tf, &lut, camera, settings, stop));
    stats.millis = millis_since(start);
    RenderOutput::new(camera.width as usize, camera.height as usize, rgba, settings.background, stats)
}

fn render_typed<T: Sample>(
    pv: &PreparedVolume,
    v: &Volume<T>,
    tf: &TransferFunction,
    lut: &Lut,
    camera: &Camera,
    s: &RayCastSettings,
    stop: Stop,
) -> (Vec<Vec4>, RenderStats) {
    let grid = Grid::new(v);
    let shaded = s.shading.is_some() && matches!(s.mode, Mode::Composite | Mode::Iso { .. });
    let grads = shaded.then(|| pv.gradients());
    let pre_field: Option<Vec<Vec4>> = match (s.mode, s.classify) {
        (Mode::Composite, Classify::PreStraight | Classify::PrePremultiplied) => {
            let premult = s.classify == Classify::PrePremultiplied;
            Some(
                v.as_slice()
                    .iter()
                    .map(|x| {
                        let e = tf.eval(x.to_f32());
                        let k = if premult { e[3] } else { 1.0 };
                        Vec4::new(e[0] * k, e[1] * k, e[2] * k, e[3])
                    })
                    .collect(),
            )
        }
        _ => None,
    };
    let empty = (s.empty_space_skipping && s.mode == Mode::Composite).then(|| pv.bricks().transparent(lut));
    // The same flags as lanes (0 or -1) for the packets' 32-bit gathers.
    let empty_lanes: Option<Vec<i32>> = empty.as_ref().map(|e| e.iter().map(|&t| -(t as i32)).collect());
    let (lo, hi) = tf.domain();
    let iso_rgb = match s.mode {
        Mode::Iso { value } => s.iso_color.unwrap_or_else(|| Vec3::from(tf.color(value))),
        _ => Vec3::ONE,
    };
    let ctx = Ctx {
        grid,
        grads,
        lut,
        pre: pre_field.as_deref(),
        pre_premult: s.classify == Classify::PrePremultiplied,
        pi: if s.classify == Classify::Post { s.preintegrated.as_deref() } else { None },
        empty: empty.as_deref(),
        empty_lanes: empty_lanes.as_deref(),
        bricks: pv.bricks(),
        s,
        dt: s.step * pv.voxel_length(),
        ratio: s.step / tf.reference_step,
        normal_m: Mat3A::from(pv.normal_matrix),
        to_world: pv.to_world(),
        thr: s.early_termination.unwrap_or(f32::INFINITY),
        norm: (lo, 1.0 / if hi > lo { hi - lo } else { 1.0 }),
        vmax: pv.value_range().1,
        iso_rgb,
    };
    let rays = RayGen::new(camera, pv);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let isa = s.simd.isa();
    let packets = isa != Isa::Scalar
        && match s.mode {
            Mode::Composite => ctx.pi.is_none() && ctx.pre.is_none(),
            Mode::Mip | Mode::Average => true,
            Mode::Iso { .. } => false,
        }
        && v.as_slice().len() < i32::MAX as usize;
    if packets {
        return render_tiles(w, h, stop, |(x0, y0, x1, y1), px, st| {
            // The tile's rays in 4 x 2 packets, each with its pixel in the tile.
            let mut tile_rays = [None; TILE * TILE];
            let mut n = 0;
            for py in (y0..y1).step_by(PACKET.1) {
                for pxl in (x0..x1).step_by(PACKET.0) {
                    for l in 0..lanes::W {
                        let (x, y) = (pxl + l % PACKET.0, py + l / PACKET.0);
                        if x < x1 && y < y1 {
                            if let Some(r) = rays.ray(x, y) {
                                tile_rays[n] = Some(((y - y0) * (x1 - x0) + x - x0, r));
                                n += 1;
                            }
                        }
                    }
                }
            }
            let list: [(u32, VoxelRay); TILE * TILE] = std::array::from_fn(|i| match tile_rays[i] {
                Some((p, r)) => (p as u32, r),
                None => (0, VoxelRay::NONE),
            });
            st.rays += n as u64;
            match s.mode {
                Mode::Mip => packet::project(&ctx, &list[..n], px, st, isa, true),
                Mode::Average => packet::project(&ctx, &list[..n], px, st, isa, false),
                _ => packet::composite(&ctx, &list[..n], px, st, isa),
            }
        });
    }
    render_pixels(w, h, stop, |x, y, st| {
        let Some(r) = rays.ray(x, y) else {
            return Vec4::ZERO;
        };
        st.rays += 1;
        match s.mode {
            Mode::Composite => match ctx.pi {
                Some(pi) => ctx.composite_preintegrated(&r, pi, st),
                None => ctx.composite(&r, st),
            },
            Mode::Mip => ctx.mip(&r, st),
            Mode::Average => ctx.average(&r, st),
            Mode::Iso { value } => ctx.iso(&r, value, st),
        }
    })
}

/// The ceiling of a positive `x` below 2^32, without a libm call (no SSE4.1 `roundss` on the
/// baseline target).
#[inline(always)]
fn ceil_positive(x: f32) -> usize {
    let i = x as u32;
    (i + ((i as f32) < x) as u32) as usize
}

/// Sample positions along a clipped ray: midpoints of segments `dt` long, the last one
/// shortened to end at the exit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Positions {
    pub t0: f32,
    pub dt: f32,
    pub n: usize,
    pub last_len: f32,
}

impl Positions {
    pub fn new(t0: f32, t1: f32, dt: f32) -> Positions {
        let len = (t1 - t0).max(0.0);
        let x = len / dt - 1e-3;
        let n = if x > 1.0 { ceil_positive(x.min(1e9)) } else { 1 };
        Positions { t0, dt, n, last_len: (len - (n - 1) as f32 * dt).max(0.0) }
    }

    /// Position of sample `i`.
    #[inline(always)]
    pub fn pos(&self, i: usize) -> f32 {
        if i + 1 < self.n {
            self.t0 + (i as f32 + 0.5) * self.dt
        } else {
            self.t0 + (self.n - 1) as f32 * self.dt + 0.5 * self.last_len
        }
    }

    /// Length of sample `i`'s segment over `dt`.
    #[inline(always)]
    pub fn frac(&self, i: usize) -> f32 {
        if i + 1 < self.n { 1.0 } else { self.last_len / self.dt }
    }

    /// The first sample at or after `t`.
    #[inline]
    pub fn first_at_or_after(&self, t: f32) -> usize {
        let x = (t - self.t0) / self.dt - 0.5;
        // Also NaN.
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        if x > self.n as f32 - 2.0 {
            return self.first_near_end(t);
        }
        // The ceiling of x in (0, n - 2]: a regular sample, found without a libm call.
        ceil_positive(x)
    }

    /// [`first_at_or_after`](Self::first_at_or_after) around the last, shortened sample.
    fn first_near_end(&self, t: f32) -> usize {
        let mut i = self.n - 1;
        while i < self.n && self.pos(i) < t {
            i += 1;
        }
        while i > 0 && self.pos(i - 1) >= t {
            i -= 1;
        }
        i
    }
}

/// Walks the bricks a ray passes through (3D DDA) and calls `visit(first, end, brick)` with
/// the samples `first..end` inside each brick; stops when `visit` returns false.
pub(crate) fn brick_spans(
    bricks: &BrickGrid,
    r: &VoxelRay,
    pos: &Positions,
    mut visit: impl FnMut(usize, usize, usize) -> bool,
) {
    let n = pos.n;
    let size = bricks.size as f32;
    let mut b = bricks.brick_of(r.at(pos.pos(0)));
    let mut step = [0isize; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    for a in 0..3 {
        let d = r.d[a];
        if d > 1e-12 {
            step[a] = 1;
            t_max[a] = ((b[a] + 1) as f32 * size - r.o[a]) / d;
            t_delta[a] = size / d;
        } else if d < -1e-12 {
            step[a] = -1;
            t_max[a] = (b[a] as f32 * size - r.o[a]) / d;
            t_delta[a] = -size / d;
        }
    }
    let mut i = 0;
    loop {
        let t_exit = t_max[0].min(t_max[1]).min(t_max[2]);
        let j = if t_exit >= r.t1 { n } else { pos.first_at_or_after(t_exit).max(i) };
        if j > i {
            if !visit(i, j, bricks.index(b)) {
                return;
            }
            i = j;
        }
        if i >= n {
            return;
        }
        let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        let next = b[a] as isize + step[a];
        if next < 0 || next >= bricks.counts[a] as isize {
            break;
        }
        b[a] = next as usize;
        t_max[a] += t_delta[a];
    }
    // Rounding left samples past the last brick boundary: they are in the last brick.
    if i < n {
        visit(i, n, bricks.index(b));
    }
}

struct Ctx<'a, T> {
    grid: Grid<'a, T>,
    grads: Option<&'a [Vec3A]>,
    lut: &'a Lut,
    pre: Option<&'a [Vec4]>,
    pre_premult: bool,
    pi: Option<&'a PreIntegrated>,
    empty: Option<&'a [bool]>,
    empty_lanes: Option<&'a [i32]>,
    bricks: &'a BrickGrid,
    s: &'a RayCastSettings,
    /// World distance between samples.
    dt: f32,
    /// Step over the reference step.
    ratio: f32,
    normal_m: Mat3A,
    to_world: Affine3A,
    thr: f32,
    /// Value scaling of MIP and average: `(v - lo) * scale`.
    norm: (f32, f32),
    vmax: f32,
    iso_rgb: Vec3,
}

impl<T: Sample> Ctx<'_, T> {
    /// Shades a premultiplied sample `e` at voxel point `p` of cell `cell`.
    #[inline(always)]
    fn shade(&self, e: Vec4, p: Vec3, cell: Cell, r: &VoxelRay) -> Vec4 {
        match (self.s.shading.as_ref(), self.grads) {
            (Some(sh), Some(g)) => {
                let gw = self.normal_m * self.grid.vec3(g, cell);
                let at = || self.to_world.transform_point3a(p.into());
                sh.shade(Vec3A::from_vec4(e), e.w, gw, at, r.world_dir.into()).extend(e.w)
            }
            _ => e,
        }
    }

    /// Premultiplied colour and step-corrected opacity of the sample at voxel point `p`;
    /// `frac` is its segment length over the step. Zero when transparent.
    #[inline(always)]
    fn classified(&self, r: &VoxelRay, p: Vec3, frac: f32) -> Vec4 {
        let cell = self.grid.cell(p);
        let mut e = match self.pre {
            None => self.lut.rgba[self.lut.index(self.grid.value(cell))],
            Some(field) => {
                let q = self.grid.vec4(field, cell);
                if q.w <= 0.0 {
                    return Vec4::ZERO;
                }
                let a = correct_opacity(q.w, self.ratio);
                let k = if self.pre_premult { a / q.w } else { a };
                (q.truncate() * k).extend(a)
            }
        };
        // Transparent entries are all zero (premultiplied), so unshaded samples need no test
        // (a data-dependent branch here mispredicts in noisy air).
        if frac != 1.0 && e.w > 0.0 {
            e *= correct_opacity(e.w, frac) / e.w;
        }
        if self.grads.is_some() && e.w > 0.0 { self.shade(e, p, cell, r) } else { e }
    }

    /// Composites samples `a..b` onto `acc`. Returns the new colour, the samples taken and
    /// whether the ray became opaque. Positions come from the entry point and a float
    /// counter (exact), not by accumulation; only the last sample of the ray is special.
    #[inline(always)]
    fn composite_run(
        &self,
        r: &VoxelRay,
        pos: &Positions,
        a: usize,
        b: usize,
        mut acc: Vec4,
    ) -> (Vec4, usize, bool) {
        let entry = r.at(r.t0);
        let step = r.d * self.dt;
        let regular = b.min(pos.n - 1);
        let thr = self.thr;
        let mut fi = a as u32 as f32 + 0.5;
        let mut i = a;
        while i < regular {
            let e = self.classified(r, entry + step * fi, 1.0);
            fi += 1.0;
            acc += (1.0 - acc.w) * e;
            if acc.w >= thr {
                return (acc, i + 1 - a, true);
            }
            i += 1;
        }
        if i < regular {
            let e = self.classified(r, entry + step * fi, 1.0);
            acc += (1.0 - acc.w) * e;
            if acc.w >= thr {
                return (acc, i + 1 - a, true);
            }
        }
        if b == pos.n && regular < b {
            let i = pos.n - 1;
            let e = self.classified(r, r.at(pos.pos(i)), pos.frac(i));
            acc += (1.0 - acc.w) * e;
            if acc.w >= thr {
                return (acc, b - a, true);
            }
        }
        (acc, b - a, false)
    }

    fn composite(&self, r: &VoxelRay, st: &mut RenderStats) -> Vec4 {
        let pos = Positions::new(r.t0, r.t1, self.dt);
        let n = pos.n;
        let mut acc = Vec4::ZERO;
        let mut taken = 0usize;
        let mut stopped = false;
        match self.empty {
            Some(empty) => brick_spans(self.bricks, r, &pos, |a, b, brick| {
                if empty[brick] {
                    st.skipped_empty += (b - a) as u64;
                    return true;
                }
                let (c, k, opaque) = self.composite_run(r, &pos, a, b, acc);
                acc = c;
                taken += k;
                if opaque {
                    st.skipped_early += (n - a - k) as u64;
                    stopped = true;
                }
                !opaque
            }),
            None => {
                let (c, k, opaque) = self.composite_run(r, &pos, 0, n, acc);
                acc = c;
                taken = k;
                if opaque {
                    st.skipped_early += (n - k) as u64;
                    stopped = true;
                }
            }
        }
        st.samples += taken as u64;
        st.terminated_early += stopped as u64;
        acc
    }

    fn composite_preintegrated(&self, r: &VoxelRay, pi: &PreIntegrated, st: &mut RenderStats) -> Vec4 {
        let pos = Positions::new(r.t0, r.t1, self.dt);
        let n = pos.n;
        // Segment j runs from edge(j) to edge(j + 1); its midpoint is pos.pos(j).
        let edge = |j: usize| if j >= n { r.t1 } else { r.t0 + j as f32 * self.dt };
        let mut acc = Vec4::ZERO;
        let mut front: Option<f32> = None;
        let run =
            |a: usize, b: usize, acc: &mut Vec4, front: &mut Option<f32>, st: &mut RenderStats| -> bool {
                for j in a..b {
                    let vf = match *front {
                        Some(v) => v,
                        None => {
                            st.samples += 1;
                            self.grid.sample(r.at(edge(j)))
                        }
                    };
                    let (ta, tb) = (edge(j), edge(j + 1));
                    let pb = r.at(tb);
                    let cb = self.grid.cell(pb);
                    let vb = self.grid.value(cb);
                    st.samples += 1;
                    *front = Some(vb);
                    let mut e = pi.lookup(vf, vb);
                    if e.w <= 0.0 {
                        continue;
                    }
                    let frac = (tb - ta) / self.dt;
                    if (frac - 1.0).abs() > 1e-4 {
                        e *= correct_opacity(e.w, frac) / e.w;
                    }
                    let e = self.shade(e, pb, cb, r);
                    *acc += (1.0 - acc.w) * e;
                    if acc.w >= self.thr {
                        st.skipped_early += (n - j - 1) as u64;
                        st.terminated_early += 1;
                        return false;
                    }
                }
                true
            };
        match self.empty {
            Some(empty) => brick_spans(self.bricks, r, &pos, |a, b, brick| {
                if empty[brick] && b - a >= 3 {
                    // Segments a+1..b-1 lie wholly inside the transparent brick.
                    if !run(a, a + 1, &mut acc, &mut front, st) {
                        return false;
                    }
                    st.skipped_empty += (b - a - 2) as u64;
                    front = None;
                    run(b - 1, b, &mut acc, &mut front, st)
                } else {
                    run(a, b, &mut acc, &mut front, st)
                }
            }),
            None => {
                run(0, n, &mut acc, &mut front, st);
            }
        }
        acc
    }

    #[inline]
    fn grey(&self, v: f32) -> Vec4 {
        let g = ((v - self.norm.0) * self.norm.1).clamp(0.0, 1.0);
        Vec4::splat(g)
    }

    fn mip(&self, r: &VoxelRay, st: &mut RenderStats) -> Vec4 {
        let pos = Positions::new(r.t0, r.t1, self.dt);
        let n = pos.n;
        let mut m = f32::NEG_INFINITY;
        let vmax = self.vmax;
        let run = |a: usize, b: usize, m: &mut f32, st: &mut RenderStats| -> bool {
            for i in a..b {
                let v = self.grid.sample(r.at(pos.pos(i)));
                if v > *m {
                    *m = v;
                    if v >= vmax {
                        st.samples += (i + 1 - a) as u64;
                        st.skipped_early += (n - i - 1) as u64;
                        st.terminated_early += 1;
                        return false;
                    }
                }
            }
            st.samples += (b - a) as u64;
            true
        };
        if self.s.empty_space_skipping {
            brick_spans(self.bricks, r, &pos, |a, b, brick| {
                if self.bricks.max[brick] <= m {
                    st.skipped_empty += (b - a) as u64;
                    true
                } else {
                    run(a, b, &mut m, st)
                }
            });
        } else {
            run(0, n, &mut m, st);
        }
        self.grey(m)
    }

    fn average(&self, r: &VoxelRay, st: &mut RenderStats) -> Vec4 {
        let pos = Positions::new(r.t0, r.t1, self.dt);
        let mut sum = 0.0f64;
        let mut len = 0.0f64;
        for i in 0..pos.n {
            let w = pos.frac(i) as f64;
            sum += w * self.grid.sample(r.at(pos.pos(i))) as f64;
            len += w;
        }
        st.samples += pos.n as u64;
        self.grey((sum / len.max(1e-12)) as f32)
    }

    fn iso(&self, r: &VoxelRay, iso: f32, st: &mut RenderStats) -> Vec4 {
        let pos = Positions::new(r.t0, r.t1, self.dt);
        // The previous sample: position and whether it is below the iso value.
        let mut prev: Option<(f32, bool)> = None;
        let mut hit: Option<f32> = None;
        let run = |a: usize,
                   b: usize,
                   prev: &mut Option<(f32, bool)>,
                   hit: &mut Option<f32>,
                   st: &mut RenderStats| {
            for i in a..b {
                let t = pos.pos(i);
                let below = self.grid.sample(r.at(t)) < iso;
                st.samples += 1;
                match *prev {
                    Some((tp, bp)) if bp != below => {
                        *hit = Some(self.bisect(r, tp, t, bp, iso, st));
                        st.skipped_early += (pos.n - i - 1) as u64;
                        return false;
                    }
                    _ => {}
                }
                *prev = Some((t, below));
            }
            true
        };
        if self.s.empty_space_skipping {
            brick_spans(self.bricks, r, &pos, |a, b, brick| {
                let (lo, hi) = (self.bricks.min[brick], self.bricks.max[brick]);
                let side = if hi < iso {
                    Some(true)
                } else if lo >= iso {
                    Some(false)
                } else {
                    None
                };
                match side {
                    Some(below) if prev.is_none_or(|p| p.1 == below) => {
                        st.skipped_empty += (b - a) as u64;
                        prev = Some((pos.pos(b - 1), below));
                        true
                    }
                    _ => run(a, b, &mut prev, &mut hit, st),
                }
            });
        } else {
            run(0, pos.n, &mut prev, &mut hit, st);
        }
        let Some(t) = hit else {
            return Vec4::ZERO;
        };
        let p = r.at(t);
        let cell = self.grid.cell(p);
        self.shade(self.iso_rgb.extend(1.0), p, cell, r)
    }

    /// The crossing between `ta` (on side `below_a`) and `tb` (on the other side).
    fn bisect(
        &self,
        r: &VoxelRay,
        mut ta: f32,
        mut tb: f32,
        below_a: bool,
        iso: f32,
        st: &mut RenderStats,
    ) -> f32 {
        for _ in 0..self.s.iso_refine {
            let tm = 0.5 * (ta + tb);
            st.samples += 1;
            if (self.grid.sample(r.at(tm)) < iso) == below_a {
                ta = tm;
            } else {
                tb = tm;
            }
        }
        0.5 * (ta + tb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_cover_the_segment() {
        let p = Positions::new(1.0, 3.7, 0.5);
        assert_eq!(p.n, 6);
        assert!((p.last_len - 0.2).abs() < 1e-5);
        let total: f32 = (0..p.n).map(|i| p.frac(i) * p.dt).sum();
        assert!((total - 2.7).abs() < 1e-5);
        assert_eq!(p.first_at_or_after(1.0), 0);
        assert_eq!(p.first_at_or_after(1.26), 1);
        assert_eq!(p.first_at_or_after(10.0), 6);
        assert!((p.pos(5) - 3.6).abs() < 1e-5);
    }
}
