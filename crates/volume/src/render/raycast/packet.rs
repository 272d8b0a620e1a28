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

use glam::{Vec3, Vec4};

use super::lanes::{F8, I8, M8, W, gather};
use super::{Ctx, Isa, Positions};
use crate::render::grid::Cell;
use crate::render::{RenderStats, VoxelRay};
use crate::sample::Sample;
use crate::transfer::correct_opacity;

/// What is known of each lane's ray before marching.
struct Packet {
    alive: M8,
    entry: [F8; 3],
    /// Position change per sample.
    step: [F8; 3],
    /// The last (shortened) sample's position and its length over the step.
    last: [F8; 3],
    last_frac: F8,
    /// `n - 1`: the counter (`i + 0.5`) is below this for the regular samples.
    regular: F8,
    n: [usize; W],
}

impl Packet {
    fn new(rays: &[Option<VoxelRay>; W], dt: f32) -> Packet {
        let mut p = Packet {
            alive: M8::NONE,
            entry: [F8::ZERO; 3],
            step: [F8::ZERO; 3],
            last: [F8::ZERO; 3],
            last_frac: F8::splat(1.0),
            regular: F8::ZERO,
            n: [0; W],
        };
        for (l, r) in rays.iter().enumerate() {
            let Some(r) = r else { continue };
            let pos = Positions::new(r.t0, r.t1, dt);
            let (entry, step, last) = (r.at(r.t0), r.d * dt, r.at(pos.pos(pos.n - 1)));
            for a in 0..3 {
                p.entry[a].0[l] = entry[a];
                p.step[a].0[l] = step[a];
                p.last[a].0[l] = last[a];
            }
            p.last_frac.0[l] = pos.frac(pos.n - 1);
            p.regular.0[l] = (pos.n - 1) as f32;
            p.n[l] = pos.n;
            p.alive.0[l] = -1;
        }
        p
    }

    /// Each lane's sample position for counter `fi`, and whether it is a regular sample.
    #[inline(always)]
    fn position(&self, fi: F8) -> ([F8; 3], M8) {
        let reg = fi.lt(self.regular);
        let p = [0, 1, 2].map(|a| F8::select(reg, self.entry[a] + self.step[a] * fi, self.last[a]));
        (p, reg)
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
        let top = [g.top.x, g.top.y, g.top.z];
        let ctop = g.cell_top();
        let mut index = [I8::splat(0); 3];
        let mut f = [F8::ZERO; 3];
        for a in 0..3 {
            let x = p[a].max(F8::ZERO).min(F8::splat(top[a]));
            // SAFETY: x is finite and within [0, n - 1] <= 2^24 (f32::max/min drop NaN).
            let i = unsafe { x.trunc_i32() }.min(I8::splat(ctop[a] as i32));
            f[a] = x - i.to_f32();
            index[a] = i;
        }
        let (nx, ny) = (I8::splat(g.dims[0] as i32), I8::splat(g.dims[1] as i32));
        Cells { base: index[0] + nx * (index[1] + ny * index[2]), index, f }
    }

    /// Trilinear interpolation in eight cells, in the order of [`Grid::value`].
    ///
    /// [`Grid::value`]: crate::render::grid::Grid::value
    #[inline(always)]
    fn values(&self, c: &Cells) -> F8 {
        let data = self.grid.data();
        let [sx, sy, sz] = self.grid.stride.map(|s| s as i32);
        let corner = |off: i32| {
            // SAFETY: `cells` clamps each index to the largest cell (stride 0 on axes of one
            // sample), so base + any corner offset is at most len - 1 (see `Grid::corners`),
            // and `render_typed` only takes this path for grids of fewer than 2^31 samples.
            let s = unsafe { gather(data, c.base + I8::splat(off)) };
            F8(s.map(|v| v.to_f32()))
        };
        let lerp = |a: F8, b: F8, t: F8| a + (b - a) * t;
        let [fx, fy, fz] = c.f;
        let c00 = lerp(corner(0), corner(sx), fx);
        let c10 = lerp(corner(sy), corner(sy + sx), fx);
        let c01 = lerp(corner(sz), corner(sz + sx), fx);
        let c11 = lerp(corner(sz + sy), corner(sz + sy + sx), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }

    /// Brick index of each cell.
    #[inline(always)]
    fn bricks_of(&self, c: &Cells) -> ([F8; 3], I8) {
        let b = self.bricks;
        let inv = F8::splat(1.0 / b.size as f32);
        // (i + 0.5) / size never rounds across a whole number, so this is i / size.
        // SAFETY: cell indices are within [0, 2^24].
        let bk = c.index.map(|i| unsafe { ((i.to_f32() + F8::splat(0.5)) * inv).trunc_i32() });
        let (cx, cy) = (I8::splat(b.counts[0] as i32), I8::splat(b.counts[1] as i32));
        (bk.map(I8::to_f32), bk[0] + cx * (bk[1] + cy * bk[2]))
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

    /// Composites eight rays (post-classification, unshaded or shaded).
    #[inline(always)]
    pub(super) fn composite_packet(&self, rays: &[Option<VoxelRay>; W], st: &mut RenderStats) -> [Vec4; W] {
        let pk = Packet::new(rays, self.dt);
        let lut = self.lut;
        let (lo, scale, last) =
            (F8::splat(lut.lo), F8::splat(lut.scale()), F8::splat((lut.len() - 1) as f32));
        let (one, half, thr) = (F8::splat(1.0), F8::splat(0.5), F8::splat(self.thr));
        let mut alive = pk.alive;
        let mut fi = half;
        let mut acc = [F8::ZERO; 4];
        while alive.any() {
            let (p, reg) = pk.position(fi);
            let c = self.cells(&p);
            let mut next = fi + one;
            if let Some(empty) = self.empty {
                let (bk, bi) = self.bricks_of(&c);
                // SAFETY: brick coordinates of clamped cells are within the grid's counts.
                let flags = unsafe { gather(empty, bi) };
                let skip = M8::from_fn(|l| flags[l]) & alive & reg;
                if skip.any() {
                    next = self.next_after_bricks(&pk, fi, &bk, skip);
                    for l in 0..W {
                        st.skipped_empty += (next.0[l] - fi.0[l] - 1.0) as u64 * skip.test(l) as u64;
                    }
                }
            }
            let v = self.values(&c);
            // SAFETY: clamped to the table (f32::max/min drop NaN).
            let idx = unsafe { ((v - lo) * scale + half).max(F8::ZERO).min(last).trunc_i32() };
            // SAFETY: idx is clamped to the table.
            let mut e = unsafe { gather(&lut.rgba, idx) };
            let special = !reg & alive;
            if self.grads.is_some() || special.any() {
                for l in 0..W {
                    if !alive.test(l) || e[l].w <= 0.0 {
                        continue;
                    }
                    if special.test(l) {
                        let frac = pk.last_frac.0[l];
                        if frac != 1.0 {
                            e[l] *= correct_opacity(e[l].w, frac) / e[l].w;
                        }
                    }
                    if let Some(r) = &rays[l] {
                        if self.grads.is_some() {
                            let pl = Vec3::new(p[0].0[l], p[1].0[l], p[2].0[l]);
                            // SAFETY: the base comes from `cells`, which clamps as `Grid::cell`.
                            let cell = unsafe {
                                Cell::from_parts(
                                    c.base.lane(l),
                                    Vec3::new(c.f[0].0[l], c.f[1].0[l], c.f[2].0[l]),
                                )
                            };
                            e[l] = self.shade(e[l], pl, cell, r);
                        }
                    }
                }
            }
            let t = one - acc[3];
            for (ch, a) in acc.iter_mut().enumerate() {
                let ec = F8(std::array::from_fn(|l| e[l][ch]));
                *a = F8::select(alive, *a + t * ec, *a);
            }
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
            alive = alive & !(opaque | !reg);
            fi = next;
        }
        std::array::from_fn(|l| Vec4::new(acc[0].0[l], acc[1].0[l], acc[2].0[l], acc[3].0[l]))
    }
}

/// Composites eight rays on the instructions `isa` names.
#[inline]
pub(super) fn composite<T: Sample>(
    ctx: &Ctx<T>,
    rays: &[Option<VoxelRay>; W],
    st: &mut RenderStats,
    isa: Isa,
) -> [Vec4; W] {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Simd::isa` picks `Isa::Avx2` only when the CPU reports AVX2.
        Isa::Avx2 => unsafe { composite_avx2(ctx, rays, st) },
        _ => ctx.composite_packet(rays, st),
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
    rays: &[Option<VoxelRay>; W],
    st: &mut RenderStats,
) -> [Vec4; W] {
    ctx.composite_packet(rays, st)
}
