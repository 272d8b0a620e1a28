//! The packet ray caster: the eight rays of a 4 x 2 pixel tile in the lanes of [`F8`],
//! marched together so that one instruction stream interpolates, classifies and composites
//! eight samples, and the long dependency chain of front-to-back compositing (each sample
//! waits for the opacity before it) runs eight rays deep instead of one.
//!
//! It computes what [`Ctx::composite`], [`Ctx::mip`] and [`Ctx::average`] compute, with the
//! same arithmetic per lane (sample positions from the entry point and a float counter,
//! the same clamps, lerps and table lookups), so its images equal the scalar ones; a test
//! holds them within 1/255. Differences of organisation:
//!
//! * **Lanes keep their own sample counter.** A lane that becomes opaque (composite), reaches
//!   the volume's maximum (MIP) or runs out of samples is masked off; the packet ends when
//!   no lane is left.
//! * **Empty-space skipping per lane, inside the packet:** each step looks up the brick of
//!   every lane's sample in the brick grid; a lane in a transparent brick (composite) or a
//!   brick whose maximum is no more than its running maximum (MIP) jumps its counter to the
//!   first sample past the brick, found by a slab test against the brick's box (widened
//!   to infinity on the volume's faces, where positions are clamped into the grid). The
//!   sample it stands on contributes nothing, so nothing changes but the work: lanes of
//!   one packet skip different spans, and none waits for the others to cross a brick.
//! * Shading runs per lane on the scalar shader (the same code, so the same numbers) where
//!   a sample is visible; the last, shortened sample of a ray is corrected per lane too.

// Lane loops index several per-lane arrays at once (a lane's ray, pixel and SoA values).
#![allow(clippy::needless_range_loop)]

use glam::{Vec3, Vec4};

use super::gathers::{Gathers, Portable};
use super::lanes::{F8, I8, M8, W};
use super::{Ctx, Isa, Positions};
use crate::render::grid::Cell;
use crate::render::{RenderStats, VoxelRay};
use crate::sample::Sample;
use crate::transfer::correct_opacity;

/// What is known of each lane's ray before marching.
struct Packet {
    entry: [F8; 3],
    /// Position change per sample.
    step: [F8; 3],
    /// The last (shortened) sample's position and its length over the step.
    last: [F8; 3],
    last_frac: F8,
    /// `n - 1`: the counter (`i + 0.5`) is below this for the regular samples.
    regular: F8,
    n: [usize; W],
    /// The ray as `o + d t` with its entry `t0` and last sample's `t`, for the modes that
    /// place samples as the scalar `Positions::pos` does (MIP, average).
    origin: [F8; 3],
    dir: [F8; 3],
    t0: F8,
    t_last: F8,
}

impl Packet {
    fn empty() -> Packet {
        Packet {
            entry: [F8::ZERO; 3],
            step: [F8::ZERO; 3],
            last: [F8::ZERO; 3],
            last_frac: F8::splat(1.0),
            regular: F8::ZERO,
            n: [0; W],
            origin: [F8::ZERO; 3],
            dir: [F8::ZERO; 3],
            t0: F8::ZERO,
            t_last: F8::ZERO,
        }
    }

    /// Puts ray `r` in lane `l`.
    #[inline]
    fn load(&mut self, l: usize, r: &VoxelRay, dt: f32) {
        let pos = Positions::new(r.t0, r.t1, dt);
        let (entry, step, last) = (r.at(r.t0), r.d * dt, r.at(pos.pos(pos.n - 1)));
        for a in 0..3 {
            self.entry[a].0[l] = entry[a];
            self.step[a].0[l] = step[a];
            self.last[a].0[l] = last[a];
            self.origin[a].0[l] = r.o[a];
            self.dir[a].0[l] = r.d[a];
        }
        self.t0.0[l] = r.t0;
        self.t_last.0[l] = pos.pos(pos.n - 1);
        self.last_frac.0[l] = pos.frac(pos.n - 1);
        self.regular.0[l] = (pos.n - 1) as f32;
        self.n[l] = pos.n;
    }

    /// Each lane's sample position for counter `fi`, and whether it is a regular sample.
    #[inline(always)]
    fn position(&self, fi: F8) -> ([F8; 3], M8) {
        let reg = fi.lt(self.regular);
        let (e, s, l) = (&self.entry, &self.step, &self.last);
        let p = [
            F8::select(reg, e[0] + s[0] * fi, l[0]),
            F8::select(reg, e[1] + s[1] * fi, l[1]),
            F8::select(reg, e[2] + s[2] * fi, l[2]),
        ];
        (p, reg)
    }
}

/// One axis of [`Grid::cell`](crate::render::grid::Grid::cell): the coordinate clamped to
/// `[0, top]`, its cell clamped to `cell_top`, and the weight of the upper corner.
#[inline(always)]
fn axis_cell(p: F8, top: f32, cell_top: usize) -> (I8, F8) {
    let x = p.max_num(F8::ZERO).min_num(F8::splat(top));
    // SAFETY: x is finite and within [0, n - 1] <= 2^24 (NaN gives the bound).
    let i = unsafe { x.trunc_i32() }.min(I8::splat(cell_top as i32));
    (i, x - i.to_f32())
}

#[inline(always)]
fn lerp(a: F8, b: F8, t: F8) -> F8 {
    a + (b - a) * t
}

/// The corners at `base + off` and their +x neighbours (`sx` is 1, or 0 on an axis of one
/// sample), interpolated along x. A plain function, not a closure: closures do not inherit
/// the AVX2 target feature, so the gathers inside one would not be inlined.
///
/// # Safety
/// `base + off + sx` within `data` for every lane.
#[inline(always)]
unsafe fn lerp_x<G: Gathers, T: Sample>(data: &[T], base: I8, off: i32, sx: i32, fx: F8) -> F8 {
    let (a, b) = if sx == 1 {
        // SAFETY: the caller's guarantee.
        unsafe { G::pairs(data, base + I8::splat(off)) }
    } else {
        let mut v = F8::ZERO;
        for l in 0..W {
            // SAFETY: the caller's guarantee.
            v.0[l] = unsafe { data.get_unchecked((base.0[l] + off) as usize).to_f32() };
        }
        (v, v)
    };
    lerp(a, b, fx)
}

impl Packet {
    /// Positions as `o + d (t0 + (i + 0.5) dt)`, as [`Positions::pos`] gives them.
    #[inline(always)]
    fn position_t(&self, fi: F8, dt: F8) -> ([F8; 3], M8) {
        let reg = fi.lt(self.regular);
        let t = F8::select(reg, self.t0 + fi * dt, self.t_last);
        let (o, d) = (&self.origin, &self.dir);
        ([o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t], reg)
    }
}

/// Eight cells: their lowest corners and the weights of the upper ones, as [`Grid::cell`]
/// computes them.
///
/// [`Grid::cell`]: crate::render::grid::Grid::cell
struct Cells {
    base: I8,
    index: [I8; 3],
    f: [F8; 3],
}

impl<T: Sample> Ctx<'_, T> {
    #[inline(always)]
    fn cells(&self, p: &[F8; 3]) -> Cells {
        let g = &self.grid;
        let ctop = g.cell_top();
        let (ix, fx) = axis_cell(p[0], g.top.x, ctop[0]);
        let (iy, fy) = axis_cell(p[1], g.top.y, ctop[1]);
        let (iz, fz) = axis_cell(p[2], g.top.z, ctop[2]);
        let (nx, ny) = (I8::splat(g.dims[0] as i32), I8::splat(g.dims[1] as i32));
        Cells { base: ix + nx * (iy + ny * iz), index: [ix, iy, iz], f: [fx, fy, fz] }
    }

    /// Trilinear interpolation in eight cells, in the order of [`Grid::value`].
    ///
    /// [`Grid::value`]: crate::render::grid::Grid::value
    #[inline(always)]
    fn values<G: Gathers>(&self, c: &Cells) -> F8 {
        let data = self.grid.data();
        let [sx, sy, sz] = self.grid.stride.map(|s| s as i32);
        // SAFETY (the corner loads): `cells` clamps each index to the largest cell (stride 0 on
        // axes of one sample), so base + any corner offset is at most len - 1 (see
        // `Grid::corners`), and `render_typed` only takes this path for grids of fewer than
        // 2^31 samples. With sx = 1 the +x neighbour of every corner read is a corner too.
        let [fx, fy, fz] = c.f;
        // SAFETY: as above.
        let (c00, c10, c01, c11) = unsafe {
            (
                lerp_x::<G, T>(data, c.base, 0, sx, fx),
                lerp_x::<G, T>(data, c.base, sy, sx, fx),
                lerp_x::<G, T>(data, c.base, sz, sx, fx),
                lerp_x::<G, T>(data, c.base, sz + sy, sx, fx),
            )
        };
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }

    /// Brick index of each cell.
    #[inline(always)]
    fn bricks_of(&self, c: &Cells) -> ([F8; 3], I8) {
        let b = self.bricks;
        let inv = F8::splat(1.0 / b.size as f32);
        // (i + 0.5) / size never rounds across a whole number, so this is i / size.
        let half = F8::splat(0.5);
        // SAFETY: cell indices are within [0, 2^24].
        let (bx, by, bz) = unsafe {
            (
                ((c.index[0].to_f32() + half) * inv).trunc_i32(),
                ((c.index[1].to_f32() + half) * inv).trunc_i32(),
                ((c.index[2].to_f32() + half) * inv).trunc_i32(),
            )
        };
        let (cx, cy) = (I8::splat(b.counts[0] as i32), I8::splat(b.counts[1] as i32));
        ([bx.to_f32(), by.to_f32(), bz.to_f32()], bx + cx * (by + cy * bz))
    }

    /// For lanes `m`, the counter of the first sample past brick `bk` (brick coordinates), at
    /// least one sample on; other lanes step by one.
    #[inline(always)]
    fn next_after_bricks(&self, pk: &Packet, fi: F8, bk: &[F8; 3], m: M8) -> F8 {
        let size = F8::splat(self.bricks.size as f32);
        let top = [self.grid.top.x, self.grid.top.y, self.grid.top.z];
        let (inf, zero) = (F8::splat(f32::INFINITY), F8::ZERO);
        let mut exit = inf;
        for a in 0..3 {
            let lo = bk[a] * size;
            let hi = lo + size;
            // Positions are clamped into the grid: a brick on a face reaches past it.
            let lo = F8::select(lo.gt(zero), lo, F8::splat(f32::NEG_INFINITY));
            let hi = F8::select(hi.lt(F8::splat(top[a])), hi, inf);
            let s = pk.step[a];
            let bound = F8::select(s.gt(zero), hi, lo);
            let t = (bound - pk.entry[a]) / s;
            exit = exit.min(F8::select(s.eq(zero), inf, t));
        }
        // Samples whose counter is below the exit (less a margin for rounding) are inside.
        // SAFETY: clamped to [-1, n - 1] (f32::max/min drop NaN).
        let k = unsafe { (exit - F8::splat(0.5 + 1e-3)).max(F8::splat(-1.0)).min(pk.regular).ceil_small() };
        let one = F8::splat(1.0);
        let next = fi + one;
        F8::select(m, next.max(k + F8::splat(0.5)), next)
    }

    /// Composites `rays` (post-classification, unshaded or shaded), each `(pixel, ray)`,
    /// into `out[pixel]`. The first eight rays fill the lanes; a lane whose ray is done
    /// takes the next one, so lanes stay busy until the last rays (a packet that waited for
    /// its longest ray would idle lanes at every silhouette and skipped brick).
    #[inline(always)]
    pub(super) fn composite_rays<G: Gathers>(
        &self,
        rays: &[(u32, VoxelRay)],
        out: &mut [Vec4],
        st: &mut RenderStats,
    ) {
        let mut pk = Packet::empty();
        let mut lane_ray: [Option<&VoxelRay>; W] = [None; W];
        let mut pixel = [0u32; W];
        let mut queue = rays.iter();
        let mut alive = M8::NONE;
        for l in 0..W {
            if let Some((px, r)) = queue.next() {
                pk.load(l, r, self.dt);
                (lane_ray[l], pixel[l], alive.0[l]) = (Some(r), *px, -1);
            }
        }
        let lut = self.lut;
        let (lo, scale, last) =
            (F8::splat(lut.lo), F8::splat(lut.scale()), F8::splat((lut.len() - 1) as f32));
        let (one, half, thr) = (F8::splat(1.0), F8::splat(0.5), F8::splat(self.thr));
        let mut fi = half;
        // Positions skipped per lane (exact in f32 below 2^24 per lane and tile).
        let mut skipped = F8::ZERO;
        let mut acc = [F8::ZERO; 4];
        while alive.any() {
            let (p, reg) = pk.position(fi);
            let c = self.cells(&p);
            let mut next = fi + one;
            if let Some(empty) = self.empty_lanes {
                let (bk, bi) = self.bricks_of(&c);
                // SAFETY: brick coordinates of clamped cells are within the grid's counts.
                let skip = M8(unsafe { G::i32s(empty, bi) }.0) & alive & reg;
                if skip.any() {
                    next = self.next_after_bricks(&pk, fi, &bk, skip);
                    skipped = skipped + F8::select(skip, next - fi - one, F8::ZERO);
                }
            }
            let v = self.values::<G>(&c);
            // SAFETY: clamped to the table (f32::max/min drop NaN).
            let idx = unsafe { ((v - lo) * scale + half).max_num(F8::ZERO).min_num(last).trunc_i32() };
            // SAFETY: idx is clamped to the table.
            let mut e = unsafe { G::rgba(&lut.rgba, idx) };
            let special = !reg & alive;
            if self.grads.is_some() || special.any() {
                for l in 0..W {
                    if !alive.test(l) || e[3].0[l] <= 0.0 {
                        continue;
                    }
                    let mut el = Vec4::new(e[0].0[l], e[1].0[l], e[2].0[l], e[3].0[l]);
                    if special.test(l) {
                        let frac = pk.last_frac.0[l];
                        if frac != 1.0 {
                            el *= correct_opacity(el.w, frac) / el.w;
                        }
                    }
                    if let Some(r) = lane_ray[l] {
                        if self.grads.is_some() {
                            let pl = Vec3::new(p[0].0[l], p[1].0[l], p[2].0[l]);
                            // SAFETY: the base comes from `cells`, which clamps as `Grid::cell`.
                            let cell = unsafe {
                                Cell::from_parts(
                                    c.base.lane(l),
                                    Vec3::new(c.f[0].0[l], c.f[1].0[l], c.f[2].0[l]),
                                )
                            };
                            el = self.shade(el, pl, cell, r);
                        }
                    }
                    for (ch, v) in e.iter_mut().enumerate() {
                        v.0[l] = el[ch];
                    }
                }
            }
            let t = one - acc[3];
            acc[0] = F8::select(alive, acc[0] + t * e[0], acc[0]);
            acc[1] = F8::select(alive, acc[1] + t * e[1], acc[1]);
            acc[2] = F8::select(alive, acc[2] + t * e[2], acc[2]);
            acc[3] = F8::select(alive, acc[3] + t * e[3], acc[3]);
            st.samples += alive.count() as u64;
            let opaque = acc[3].ge(thr) & alive;
            if opaque.any() {
                for l in 0..W {
                    if opaque.test(l) {
                        st.terminated_early += 1;
                        st.skipped_early += (pk.n[l] as f32 - fi.0[l] - 0.5) as u64;
                    }
                }
            }
            let done = alive & (opaque | !reg);
            alive = alive & !done;
            fi = next;
            if done.any() {
                for l in 0..W {
                    if !done.test(l) {
                        continue;
                    }
                    out[pixel[l] as usize] = Vec4::new(acc[0].0[l], acc[1].0[l], acc[2].0[l], acc[3].0[l]);
                    for a in &mut acc {
                        a.0[l] = 0.0;
                    }
                    fi.0[l] = 0.5;
                    if let Some((px, r)) = queue.next() {
                        pk.load(l, r, self.dt);
                        (lane_ray[l], pixel[l], alive.0[l]) = (Some(r), *px, -1);
                    }
                }
            }
        }
        st.skipped_empty += skipped.0.iter().map(|&k| k as u64).sum::<u64>();
    }
}

impl<T: Sample> Ctx<'_, T> {
    /// Maximum intensity (`mip`) or mean value along `rays` into `out`, as [`Ctx::mip`]
    /// and [`Ctx::average`]: MIP lanes skip bricks whose maximum is no more than their
    /// running maximum and stop at the volume's maximum; average lanes take every sample,
    /// summing in f64.
    #[inline(always)]
    pub(super) fn project_rays<G: Gathers>(
        &self,
        rays: &[(u32, VoxelRay)],
        out: &mut [Vec4],
        st: &mut RenderStats,
        mip: bool,
    ) {
        let mut pk = Packet::empty();
        let mut pixel = [0u32; W];
        let mut queue = rays.iter();
        let mut alive = M8::NONE;
        for l in 0..W {
            if let Some((px, r)) = queue.next() {
                pk.load(l, r, self.dt);
                (pixel[l], alive.0[l]) = (*px, -1);
            }
        }
        let (one, half, dt, vmax) =
            (F8::splat(1.0), F8::splat(0.5), F8::splat(self.dt), F8::splat(self.vmax));
        let skipping = mip && self.s.empty_space_skipping;
        let mut fi = half;
        let mut skipped = F8::ZERO;
        let mut m = F8::splat(f32::NEG_INFINITY);
        let (mut sum, mut len) = ([0.0f64; W], [0.0f64; W]);
        while alive.any() {
            let (p, reg) = pk.position_t(fi, dt);
            let c = self.cells(&p);
            let mut next = fi + one;
            let mut skip = M8::NONE;
            if skipping {
                let (bk, bi) = self.bricks_of(&c);
                let mut bmax = F8::ZERO;
                for l in 0..W {
                    // SAFETY: brick coordinates of clamped cells are within the grid's counts.
                    bmax.0[l] = unsafe { *self.bricks.max.get_unchecked(bi.lane(l)) };
                }
                // `bmax <= m`, NaN never skipping.
                skip = !m.lt(bmax) & bmax.eq(bmax) & alive & reg;
                if skip.any() {
                    next = self.next_after_bricks(&pk, fi, &bk, skip);
                    skipped = skipped + F8::select(skip, next - fi - one, F8::ZERO);
                }
            }
            let v = self.values::<G>(&c);
            let taken = alive & !skip;
            st.samples += taken.count() as u64;
            let done = if mip {
                let up = taken & v.gt(m);
                m = F8::select(up, v, m);
                let stop = up & v.ge(vmax);
                if stop.any() {
                    for l in 0..W {
                        if stop.test(l) {
                            st.terminated_early += 1;
                            st.skipped_early += (pk.n[l] as f32 - fi.0[l] - 0.5) as u64;
                        }
                    }
                }
                alive & (stop | !reg)
            } else {
                let w = F8::select(reg, one, pk.last_frac);
                for l in 0..W {
                    if alive.test(l) {
                        sum[l] += w.0[l] as f64 * v.0[l] as f64;
                        len[l] += w.0[l] as f64;
                    }
                }
                alive & !reg
            };
            alive = alive & !done;
            fi = next;
            if done.any() {
                for l in 0..W {
                    if !done.test(l) {
                        continue;
                    }
                    out[pixel[l] as usize] =
                        if mip { self.grey(m.0[l]) } else { self.grey((sum[l] / len[l].max(1e-12)) as f32) };
                    (fi.0[l], m.0[l], sum[l], len[l]) = (0.5, f32::NEG_INFINITY, 0.0, 0.0);
                    if let Some((px, r)) = queue.next() {
                        pk.load(l, r, self.dt);
                        (pixel[l], alive.0[l]) = (*px, -1);
                    }
                }
            }
        }
        st.skipped_empty += skipped.0.iter().map(|&k| k as u64).sum::<u64>();
    }
}

/// MIP (`mip`) or average of `rays` into `out` on the instructions `isa` names.
#[inline]
pub(super) fn project<T: Sample>(
    ctx: &Ctx<T>,
    rays: &[(u32, VoxelRay)],
    out: &mut [Vec4],
    st: &mut RenderStats,
    isa: Isa,
    mip: bool,
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Simd::isa` picks `Isa::Avx2` only when the CPU reports AVX2.
        Isa::Avx2 => unsafe { project_avx2(ctx, rays, out, st, mip) },
        _ => ctx.project_rays::<Portable>(rays, out, st, mip),
    }
}

/// [`project`]'s kernel compiled for AVX2.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn project_avx2<T: Sample>(
    ctx: &Ctx<T>,
    rays: &[(u32, VoxelRay)],
    out: &mut [Vec4],
    st: &mut RenderStats,
    mip: bool,
) {
    ctx.project_rays::<super::gathers::Avx2>(rays, out, st, mip)
}

/// Composites `rays` into `out` on the instructions `isa` names.
#[inline]
pub(super) fn composite<T: Sample>(
    ctx: &Ctx<T>,
    rays: &[(u32, VoxelRay)],
    out: &mut [Vec4],
    st: &mut RenderStats,
    isa: Isa,
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Simd::isa` picks `Isa::Avx2` only when the CPU reports AVX2.
        Isa::Avx2 => unsafe { composite_avx2(ctx, rays, out, st) },
        _ => ctx.composite_rays::<Portable>(rays, out, st),
    }
}

/// The same kernel compiled for AVX2: the lane loops become 256-bit instructions.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn composite_avx2<T: Sample>(
    ctx: &Ctx<T>,
    rays: &[(u32, VoxelRay)],
    out: &mut [Vec4],
    st: &mut RenderStats,
) {
    ctx.composite_rays::<super::gathers::Avx2>(rays, out, st)
}
