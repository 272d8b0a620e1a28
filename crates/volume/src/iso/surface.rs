//! Isosurface extraction: topologically consistent marching cubes run in three lock-free
//! parallel passes over the rows of the volume, flying-edges style (see the
//! [module documentation](super)).

use glam::{Mat3, Vec3, Vec3A};
use prism_core::{Mesh, Rgb};
use rayon::prelude::*;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, Ordering};

use super::cube::{corner_coords, edge_corners};
use super::signs::sign_bits;
use super::tables::{Entry, NOT_PLAIN, STEP_ODD, Tables, tables};
use crate::error::{Result, VolumeError};
use crate::sample::Sample;
use crate::volume::{AnyVolume, Volume};

/// Per-vertex colour from a second field: `map(field at the vertex)`. The field must have the
/// same dimensions as the volume; it is sampled in voxel coordinates (linearly along the
/// crossed edge, trilinearly at interior vertices).
#[derive(Clone, Copy)]
pub struct ColorBy<'a> {
    pub field: &'a AnyVolume,
    pub map: &'a (dyn Fn(f32) -> Rgb + Sync),
}

impl std::fmt::Debug for ColorBy<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColorBy").field("field", self.field).finish_non_exhaustive()
    }
}

/// Options of [`extract`].
#[derive(Clone, Copy, Debug)]
pub struct IsoOptions<'a> {
    /// Vertex normals from the volume's gradient (central differences at the two samples of
    /// the crossed edge, interpolated to the vertex), pointing towards lower values.
    pub normals: bool,
    /// Per-vertex colours from a second field.
    pub color: Option<ColorBy<'a>>,
}

impl Default for IsoOptions<'_> {
    fn default() -> Self {
        IsoOptions { normals: true, color: None }
    }
}

/// Counts from one extraction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IsoStats {
    pub triangles: usize,
    pub vertices: usize,
    /// Vertices inside cubes (not on edges): centres of long loops.
    pub interior_vertices: usize,
    /// Cubes the surface passes through.
    pub active_cubes: u64,
    /// Active cubes with at least one ambiguous face.
    pub ambiguous_cubes: u64,
    /// Active cubes that needed the interior test.
    pub interior_tests: u64,
    /// Tubes joining two loops through a cube's interior.
    pub tunnels: u64,
}

impl IsoStats {
    fn add(mut self, o: IsoStats) -> IsoStats {
        self.triangles += o.triangles;
        self.vertices += o.vertices;
        self.interior_vertices += o.interior_vertices;
        self.active_cubes += o.active_cubes;
        self.ambiguous_cubes += o.ambiguous_cubes;
        self.interior_tests += o.interior_tests;
        self.tunnels += o.tunnels;
        self
    }
}

/// An extracted isosurface and its counts.
#[derive(Clone, Debug, Default)]
pub struct IsoSurface {
    pub mesh: Mesh,
    pub stats: IsoStats,
}

/// The isosurface of `vol` at `level` in world space, with normals: shorthand for
/// [`extract`] with default options. Panics if the surface has more than 2^32 vertices.
pub fn isosurface<T: Sample>(vol: &Volume<T>, level: f32) -> Mesh {
    extract(vol, &[level], &IsoOptions::default()).expect("default options cannot fail").mesh
}

/// [`extract`] on a volume of any sample type.
pub fn extract_any(vol: &AnyVolume, levels: &[f32], opts: &IsoOptions) -> Result<IsoSurface> {
    Ok(extract_any_until(vol, levels, opts, None)?.unwrap_or_default())
}

/// [`extract_until`] on a volume of any sample type.
pub fn extract_any_until(
    vol: &AnyVolume,
    levels: &[f32],
    opts: &IsoOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Option<IsoSurface>> {
    match vol {
        AnyVolume::U8(v) => extract_until(v, levels, opts, cancel),
        AnyVolume::U16(v) => extract_until(v, levels, opts, cancel),
        AnyVolume::I16(v) => extract_until(v, levels, opts, cancel),
        AnyVolume::F32(v) => extract_until(v, levels, opts, cancel),
    }
}

/// The isosurfaces of `vol` at each of `levels`, as one indexed mesh in world space.
///
/// Vertices are shared between cubes (one per crossed edge), so the mesh is watertight
/// wherever the surface does not leave the volume. Samples at or above a level are inside;
/// triangles are counter-clockwise seen from outside (lower values) and normals point there.
/// With more than one level, `material_ids` holds each triangle's level index. Samples that
/// are NaN count as below every level.
pub fn extract<T: Sample>(vol: &Volume<T>, levels: &[f32], opts: &IsoOptions) -> Result<IsoSurface> {
    // (Without a flag nothing stops it: the surface is always there.)
    Ok(extract_until(vol, levels, opts, None)?.unwrap_or_default())
}

/// [`extract`] that an interactive viewer can abandon (a new level is wanted): `cancel`,
/// once raised, skips the z-planes of rows each pass has not begun and returns `Ok(None)`,
/// since a partial surface is of no use. A flag that stays lowered (or none) gives exactly
/// [`extract`]'s surface.
pub fn extract_until<T: Sample>(
    vol: &Volume<T>,
    levels: &[f32],
    opts: &IsoOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Option<IsoSurface>> {
    if let Some(c) = &opts.color
        && c.field.dims() != vol.dims()
    {
        return Err(VolumeError::Invalid(format!(
            "colour field is {:?} but the volume is {:?}",
            c.field.dims(),
            vol.dims()
        )));
    }
    let mut out = IsoSurface::default();
    for (li, &level) in levels.iter().enumerate() {
        let Some(part) = extract_level(vol, level, opts, cancel)? else { return Ok(None) };
        let base = out.mesh.positions.len();
        if base + part.mesh.positions.len() > u32::MAX as usize {
            return Err(VolumeError::Invalid("isosurface has more than 2^32 vertices".into()));
        }
        let m = &mut out.mesh;
        if base == 0 {
            m.positions = part.mesh.positions;
            m.normals = part.mesh.normals;
            m.colors = part.mesh.colors;
            m.indices = part.mesh.indices;
        } else {
            m.positions.extend_from_slice(&part.mesh.positions);
            m.normals.extend_from_slice(&part.mesh.normals);
            m.colors.extend_from_slice(&part.mesh.colors);
            m.indices.extend(part.mesh.indices.iter().map(|t| t.map(|i| i + base as u32)));
        }
        if levels.len() > 1 {
            m.material_ids.resize(m.indices.len(), li as u32);
        }
        out.stats = out.stats.add(part.stats);
    }
    Ok(Some(out))
}

/// Counts for one row of samples (and the row of cubes that starts there).
#[derive(Clone, Copy, Debug, Default)]
struct RowCounts {
    /// Crossed x-, y- and z-edges starting in the row (vertices it owns).
    vx: u32,
    vy: u32,
    vz: u32,
    /// Interior vertices of the cube row.
    vc: u32,
    tris: u32,
    /// The row's first vertex and first triangle, counted from the start of its z-plane.
    v0: u32,
    t0: u32,
}

impl RowCounts {
    fn vertices(&self) -> u32 {
        self.vx + self.vy + self.vz + self.vc
    }
}

/// The voxel-to-world transform of positions and of gradients.
struct Xform {
    origin: Vec3,
    m: Mat3,
    /// Inverse transpose of `m`, for gradients.
    g: Mat3,
    flip: bool,
}

struct Ctx<'v, T: Sample> {
    s: &'v [T],
    nx: usize,
    ny: usize,
    nz: usize,
    level: f32,
    /// u64 words per row of sign bits (one padding word at the end).
    w: usize,
    bits: Vec<u64>,
    /// Valid cube (and x-edge) bits per word: x < nx - 1.
    xmask: Vec<u64>,
    t: &'static Tables,
    xf: Xform,
}

/// Word `i` of a row shifted down by one bit (bit `x` = row bit `x + 1`).
#[inline(always)]
fn shifted(r: &[u64], i: usize) -> u64 {
    (r[i] >> 1) | (r[i + 1] << 63)
}

impl<T: Sample> Ctx<'_, T> {
    #[inline(always)]
    fn row(&self, y: usize, z: usize) -> &[u64] {
        &self.bits[(y + self.ny * z) * self.w..][..self.w]
    }

    /// Corner values minus the level.
    #[inline]
    fn corner_values(&self, x: usize, y: usize, z: usize) -> [f64; 8] {
        let base = x + self.nx * (y + self.ny * z);
        let (sy, sz) = (self.nx, self.nx * self.ny);
        let l = self.level as f64;
        std::array::from_fn(|c| {
            let off = (c & 1) + ((c >> 1) & 1) * sy + ((c >> 2) & 1) * sz;
            self.s[base + off].to_f32() as f64 - l
        })
    }

    /// The resolved triangulation of the cube at `(x, y, z)` with sign mask `mask`.
    #[inline(always)]
    fn entry(&self, mask: usize, x: usize, y: usize, z: usize, st: &mut IsoStats) -> Entry {
        let mi = &self.t.masks[mask];
        if mi.simple {
            return mi.direct;
        }
        self.resolve(mask, x, y, z, st)
    }

    #[inline(never)]
    fn resolve(&self, mask: usize, x: usize, y: usize, z: usize, st: &mut IsoStats) -> Entry {
        let d = self.corner_values(x, y, z);
        let ci = self.t.config_index(mask as u8, &d);
        let c = &self.t.configs[ci];
        if self.t.masks[mask].amb != 0 {
            st.ambiguous_cubes += 1;
        }
        if !c.tests.is_empty() {
            st.interior_tests += 1;
        }
        c.outcomes[self.t.outcome(c, &d)]
    }

    /// Calls `f(x, mask)` for each cube of the cube row `(y, z)` that the surface crosses,
    /// in increasing x.
    #[inline(always)]
    fn for_active(&self, y: usize, z: usize, mut f: impl FnMut(usize, usize)) {
        let rows = [self.row(y, z), self.row(y + 1, z), self.row(y, z + 1), self.row(y + 1, z + 1)];
        for i in 0..self.w - 1 {
            // Corner bits of the 64 cubes of the word: bit b of lo[k] (hi[k]) is corner 2k
            // (2k + 1) of the cube at x = 64 i + b.
            let lo = rows.map(|r| r[i]);
            let hi = rows.map(|r| shifted(r, i));
            let any = lo[0] | lo[1] | lo[2] | lo[3] | hi[0] | hi[1] | hi[2] | hi[3];
            let all = lo[0] & lo[1] & lo[2] & lo[3] & hi[0] & hi[1] & hi[2] & hi[3];
            let mut act = any & !all & self.xmask[i];
            while act != 0 {
                let b = act.trailing_zeros();
                act &= act - 1;
                // Corners 2k and 2k + 1 are bits b and b + 1 of row k, in the same word but
                // for the last bit.
                let pair = |k: usize| {
                    if b < 63 { (lo[k] >> b) & 3 } else { (lo[k] >> 63) | (hi[k] >> 63) << 1 }
                };
                let mask = pair(0) | pair(1) << 2 | pair(2) << 4 | pair(3) << 6;
                f(i * 64 + b as usize, mask as usize);
            }
        }
    }

    /// Pass 2 for sample row `(y, z)`.
    fn count_row(&self, y: usize, z: usize, st: &mut IsoStats) -> RowCounts {
        let r = self.row(y, z);
        let mut c = RowCounts::default();
        for i in 0..self.w - 1 {
            c.vx += ((r[i] ^ shifted(r, i)) & self.xmask[i]).count_ones();
        }
        if y + 1 < self.ny {
            let q = self.row(y + 1, z);
            c.vy = (0..self.w - 1).map(|i| (r[i] ^ q[i]).count_ones()).sum();
        }
        if z + 1 < self.nz {
            let q = self.row(y, z + 1);
            c.vz = (0..self.w - 1).map(|i| (r[i] ^ q[i]).count_ones()).sum();
        }
        if y + 1 < self.ny && z + 1 < self.nz {
            let (mut tris, mut centers) = (0u32, 0u32);
            let steps = &self.t.steps[0];
            self.for_active(y, z, |x, mask| {
                st.active_cubes += 1;
                let n = steps[mask].len;
                if n != NOT_PLAIN {
                    tris += n as u32;
                } else {
                    let e = self.entry(mask, x, y, z, st);
                    tris += e.tri_len as u32;
                    centers += e.n_centers as u32;
                    st.tunnels += e.tunnels as u64;
                }
            });
            c.tris = tris;
            c.vc = centers;
        }
        c
    }

    #[inline(always)]
    fn value(&self, i: usize) -> f32 {
        self.s[i].to_f32()
    }

    /// Central-difference gradient at a sample (one-sided at the borders).
    #[inline(always)]
    fn grad(&self, x: usize, y: usize, z: usize) -> Vec3 {
        let i = x + self.nx * (y + self.ny * z);
        let (sy, sz) = (self.nx, self.nx * self.ny);
        let d = |p: usize, n: usize, stride: usize| -> f32 {
            if n == 1 {
                0.0
            } else if p == 0 {
                self.value(i + stride) - self.value(i)
            } else if p == n - 1 {
                self.value(i) - self.value(i - stride)
            } else {
                0.5 * (self.value(i + stride) - self.value(i - stride))
            }
        };
        Vec3::new(d(x, self.nx, 1), d(y, self.ny, sy), d(z, self.nz, sz))
    }

    fn normal_from(&self, g: Vec3) -> Vec3 {
        (-(self.xf.g * g)).try_normalize().unwrap_or(Vec3::Z)
    }
}

/// Output for one plane of rows: the plane's part of each output array, not yet written.
/// Each row writes exactly its own range of it (checked), so that the rows of all planes
/// write every element once.
struct PlaneOut<'a> {
    pos: &'a mut [MaybeUninit<Vec3>],
    nrm: &'a mut [MaybeUninit<Vec3>],
    col: &'a mut [MaybeUninit<Rgb>],
    tri: &'a mut [MaybeUninit<[u32; 3]>],
}

fn split_planes<'a, U>(mut v: &'a mut [U], sizes: &[usize]) -> Vec<&'a mut [U]> {
    let mut out = Vec::with_capacity(sizes.len());
    for &n in sizes {
        let n = if v.is_empty() { 0 } else { n };
        let (a, b) = v.split_at_mut(n);
        out.push(a);
        v = b;
    }
    out
}

/// One level's surface (`None`: `cancel` was raised and planes were skipped). A skipped
/// plane leaves its part of a pass's output unwritten, so each pass checks `skipped` before
/// its output's length is set, and returns without it.
fn extract_level<T: Sample>(
    vol: &Volume<T>,
    level: f32,
    opts: &IsoOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Option<IsoSurface>> {
    let [nx, ny, nz] = vol.dims();
    if nx < 2 || ny < 2 || nz < 2 || level.is_nan() {
        return Ok(Some(IsoSurface::default()));
    }
    let skipped = AtomicBool::new(false);
    // Whether to skip a plane: the flag was raised (remembered, so that a flag lowered
    // meanwhile cannot make a pass with skipped planes look complete).
    let skip = || {
        let raised = crate::render::stopped(cancel);
        if raised {
            skipped.store(true, Ordering::Relaxed);
        }
        raised
    };
    let s = vol.as_slice();
    let m = vol.direction * Mat3::from_diagonal(vol.spacing);
    let xf = Xform { origin: vol.origin, m, g: m.inverse().transpose(), flip: m.determinant() < 0.0 };
    let w = nx.div_ceil(64) + 1;
    let rows = ny * nz;

    // Pass 1: sign bits of every sample, a row at a time (every word written, the padding
    // words 0).
    let mut bits: Vec<u64> = Vec::with_capacity(rows * w);
    bits.spare_capacity_mut()[..rows * w].par_chunks_mut(w * ny).enumerate().for_each(|(z, plane)| {
        if !skip() {
            sign_bits(&s[z * nx * ny..][..nx * ny], nx, level, plane, w);
        }
    });
    if skipped.load(Ordering::Relaxed) {
        return Ok(None);
    }
    // SAFETY: the planes' chunks cover the first `rows * w` words, and `sign_bits` writes
    // every word of each plane.
    unsafe { bits.set_len(rows * w) };
    let xmask: Vec<u64> = (0..w)
        .map(|i| {
            let lo = i * 64;
            let valid = (nx - 1).saturating_sub(lo).min(64);
            if valid == 64 { u64::MAX } else { (1u64 << valid) - 1 }
        })
        .collect();
    let ctx = Ctx { s, nx, ny, nz, level, w, bits, xmask, t: tables(), xf };

    // Pass 2: per row, the vertices it owns and the triangles of its cube row, and where
    // they start within the row's z-plane. Every row is written.
    let mut counts: Vec<RowCounts> = Vec::with_capacity(rows);
    let plane_totals: Vec<(IsoStats, usize, usize)> = counts.spare_capacity_mut()[..rows]
        .par_chunks_mut(ny)
        .enumerate()
        .map(|(z, plane)| {
            let mut st = IsoStats::default();
            let (mut v, mut t) = (0usize, 0usize);
            if skip() {
                return (st, v, t);
            }
            for (y, c) in plane.iter_mut().enumerate() {
                let mut rc = ctx.count_row(y, z, &mut st);
                // Plane totals above 2^32 - 1 are refused below, before these are used.
                (rc.v0, rc.t0) = (v as u32, t as u32);
                v += rc.vertices() as usize;
                t += rc.tris as usize;
                st.interior_vertices += rc.vc as usize;
                c.write(rc);
            }
            (st, v, t)
        })
        .collect();
    if skipped.load(Ordering::Relaxed) {
        return Ok(None);
    }
    // SAFETY: the loop above wrote each of the first `rows` elements (the chunks of `ny`
    // cover them, and each chunk's loop writes all of its elements; none was skipped).
    unsafe { counts.set_len(rows) };

    // Prefix sums over the planes: where each plane's vertices and triangles go.
    let mut stats = IsoStats::default();
    let mut vbase = Vec::with_capacity(nz + 1);
    let mut tbase = Vec::with_capacity(nz + 1);
    let (mut v, mut t) = (0usize, 0usize);
    for &(st, pv, pt) in &plane_totals {
        stats = stats.add(st);
        vbase.push(v);
        tbase.push(t);
        if pt > u32::MAX as usize {
            return Err(VolumeError::Invalid(format!("a z-plane of the isosurface has {pt} triangles")));
        }
        v += pv;
        t += pt;
    }
    vbase.push(v);
    tbase.push(t);
    if v > u32::MAX as usize {
        return Err(VolumeError::Invalid(format!("isosurface has {v} vertices, more than 2^32")));
    }
    stats.vertices = v;
    stats.triangles = t;

    // Pass 3: every row writes its own vertices and triangles. The arrays are not zeroed
    // first: the rows write every element (their ranges tile each plane's, checked as they
    // go), so memory is touched once, by the thread that fills it.
    let mut positions: Vec<Vec3> = Vec::with_capacity(v);
    let mut normals: Vec<Vec3> = Vec::with_capacity(if opts.normals { v } else { 0 });
    let mut colors: Vec<Rgb> = Vec::with_capacity(if opts.color.is_some() { v } else { 0 });
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(t);
    let vsizes: Vec<usize> = vbase.windows(2).map(|w| w[1] - w[0]).collect();
    let tsizes: Vec<usize> = tbase.windows(2).map(|w| w[1] - w[0]).collect();
    let planes: Vec<PlaneOut> = split_planes(&mut positions.spare_capacity_mut()[..v], &vsizes)
        .into_iter()
        .zip(split_planes(&mut normals.spare_capacity_mut()[..if opts.normals { v } else { 0 }], &vsizes))
        .zip(split_planes(
            &mut colors.spare_capacity_mut()[..if opts.color.is_some() { v } else { 0 }],
            &vsizes,
        ))
        .zip(split_planes(&mut indices.spare_capacity_mut()[..t], &tsizes))
        .map(|(((pos, nrm), col), tri)| PlaneOut { pos, nrm, col, tri })
        .collect();
    planes.into_par_iter().enumerate().for_each(|(z, mut out)| {
        if skip() {
            return;
        }
        for y in 0..ny {
            generate_row(&ctx, opts, y, z, &counts, &vbase, &mut out);
        }
    });
    if skipped.load(Ordering::Relaxed) {
        // (The vectors are dropped with length 0: nothing unwritten is read.)
        return Ok(None);
    }
    // SAFETY: `generate_row` checks that each row wrote exactly the vertices and triangles
    // it counted in pass 2, at its own offsets; those ranges tile `0..v` and `0..t` (prefix
    // sums of the same counts), so every element below the new lengths has been written.
    // (Plain cubes also fill up to three slots past their own, inside their plane and before
    // the cubes that own those slots write them. A failed check panics, and the vectors are
    // dropped with length 0.)
    unsafe {
        positions.set_len(v);
        if opts.normals {
            normals.set_len(v);
        }
        if opts.color.is_some() {
            colors.set_len(v);
        }
        indices.set_len(t);
    }
    let mesh = Mesh { positions, normals, colors, indices, ..Mesh::default() };
    Ok(Some(IsoSurface { mesh, stats }))
}

/// Writes the vertices of the crossed edges along `AXIS` that start in sample row `(y, z)`,
/// in increasing x, from `out` index `*k` on; `words` are the row's crossed-edge bits.
///
/// A vertex is `origin + m p` for `p` the voxel position on its edge, computed with the same
/// operations in the same order as `Vec3 + Mat3 * Vec3` (products of the matrix's columns
/// with `p`'s coordinates, summed x, y, z), four lanes at a time.
#[inline(always)]
fn edge_vertices<T: Sample, const AXIS: usize>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    out: &mut PlaneOut,
    k: &mut usize,
    y: usize,
    z: usize,
    words: impl Iterator<Item = u64>,
) {
    let (nx, ny) = (ctx.nx, ctx.ny);
    let stride = [1, nx, nx * ny][AXIS];
    let base = nx * (y + ny * z);
    // The samples at the start and at the end of the edges, indexed by x (the last x-edge
    // starts at nx - 2).
    let n = if AXIS == 0 { nx - 1 } else { nx };
    let (s0, s1) = (&ctx.s[base..][..n], &ctx.s[base + stride..][..n]);
    let (yf, zf) = (y as u32 as f32, z as u32 as f32);
    let m = &ctx.xf.m;
    let (mx, my, mz) = (Vec3A::from(m.x_axis), Vec3A::from(m.y_axis), Vec3A::from(m.z_axis));
    let origin = Vec3A::from(ctx.xf.origin);
    let (py, pz) = (my * yf, mz * zf);
    let normals = !out.nrm.is_empty();
    for (i, mut w) in words.enumerate() {
        while w != 0 {
            let x = i * 64 + w.trailing_zeros() as usize;
            w &= w - 1;
            let t = edge_t(ctx.level, s0[x].to_f32(), s1[x].to_f32());
            let xf = x as u32 as f32;
            let q = match AXIS {
                0 => (mx * (xf + t) + py) + pz,
                1 => (mx * xf + my * (yf + t)) + pz,
                _ => (mx * xf + py) + mz * (zf + t),
            };
            out.pos[*k].write(Vec3::from(origin + q));
            if normals || opts.color.is_some() {
                edge_vertex_extras::<T, AXIS>(ctx, opts, out, *k, x, y, z, t);
            }
            *k += 1;
        }
    }
}

/// The normal and colour of an edge vertex (see [`edge_vertices`]).
#[allow(clippy::too_many_arguments)]
#[inline]
fn edge_vertex_extras<T: Sample, const AXIS: usize>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    out: &mut PlaneOut,
    k: usize,
    x: usize,
    y: usize,
    z: usize,
    t: f32,
) {
    if !out.nrm.is_empty() {
        let g0 = ctx.grad(x, y, z);
        let mut q = [x, y, z];
        q[AXIS] += 1;
        let g1 = ctx.grad(q[0], q[1], q[2]);
        out.nrm[k].write(ctx.normal_from(g0.lerp(g1, t)));
    }
    if let Some(c) = &opts.color {
        let mut p = Vec3::new(x as f32, y as f32, z as f32);
        p[AXIS] += t;
        out.col[k].write((c.map)(c.field.sample_trilinear(p)));
    }
}

/// Where `level` crosses the edge from value `a` to `b` (0 to 1); the middle when a value is
/// not finite.
#[inline(always)]
fn edge_t(level: f32, a: f32, b: f32) -> f32 {
    let t = (level - a) / (b - a);
    if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 }
}

/// Room for the interior vertices of one cube's triangulation (the tables need at most six;
/// a test checks).
const MAX_CENTERS: usize = 8;

/// How many rows ahead pass 3 asks for the samples of the plane above.
const PREFETCH_ROWS: usize = 2;

/// Asks the cache for the samples of row `(y, z + 1)` at the ends of the crossed z-edges of
/// row `(y, z)`. Pass 3 reads the plane above the one it is in only there, too sparsely for
/// the hardware prefetcher, and the plane left the caches after pass 1. Only on x86-64, with
/// SSE's `prefetcht0` (part of its baseline); elsewhere this does nothing.
#[inline(always)]
fn prefetch_row<T: Sample>(ctx: &Ctx<T>, y: usize, z: usize) {
    #[cfg(target_arch = "x86_64")]
    if z + 1 < ctx.nz {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let (r, q) = (ctx.row(y, z), ctx.row(y, z + 1));
        let above = ctx.s[ctx.nx * (y + ctx.ny * (z + 1))..][..ctx.nx].as_ptr();
        for i in 0..ctx.w - 1 {
            let mut m = r[i] ^ q[i];
            while m != 0 {
                let x = i * 64 + m.trailing_zeros() as usize;
                m &= m - 1;
                // SAFETY: a prefetch never faults; x < nx (the bits past the row's end are
                // 0 in both rows), so the address is inside the row anyway.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(above.add(x) as *const i8) };
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (ctx, y, z);
}

/// The running vertex ids of the twelve edges of the current cube along a cube row (see
/// [`Step`](super::tables::Step)), in three SSE2 registers on x86-64.
struct EdgeIds {
    #[cfg(target_arch = "x86_64")]
    next: [std::arch::x86_64::__m128i; 3],
    #[cfg(not(target_arch = "x86_64"))]
    next: [u32; 12],
}

impl EdgeIds {
    #[inline(always)]
    fn new(next: [u32; 12]) -> EdgeIds {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE2 is part of the x86-64 baseline; the loads read 12 u32s.
            let next = unsafe {
                let p = next.as_ptr() as *const __m128i;
                [_mm_loadu_si128(p), _mm_loadu_si128(p.add(1)), _mm_loadu_si128(p.add(2))]
            };
            EdgeIds { next }
        }
        #[cfg(not(target_arch = "x86_64"))]
        EdgeIds { next }
    }

    /// The ids of the current cube's edges (`next + (inc & STEP_ODD)`, then four zeros), and
    /// on to the next cube (`next += inc`).
    #[inline(always)]
    fn step(&mut self, inc: &[u32; 12]) -> [u32; 16] {
        let mut ids = [0u32; 16];
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the 12 u32s of
            // `inc` and `STEP_ODD`, the stores write the first 12 of `ids`.
            unsafe {
                let (pi, po) = (inc.as_ptr() as *const __m128i, STEP_ODD.as_ptr() as *const __m128i);
                let pd = ids.as_mut_ptr() as *mut __m128i;
                for l in 0..3 {
                    let v = _mm_loadu_si128(pi.add(l));
                    let own = _mm_add_epi32(self.next[l], _mm_and_si128(v, _mm_loadu_si128(po.add(l))));
                    _mm_storeu_si128(pd.add(l), own);
                    self.next[l] = _mm_add_epi32(self.next[l], v);
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        for e in 0..12 {
            ids[e] = self.next[e] + (inc[e] & STEP_ODD[e]);
            self.next[e] += inc[e];
        }
        ids
    }
}

/// Running state of pass 3 along a cube row, for the cubes that are not plain.
struct RowCursor {
    /// Next triangle, vertex id and plane-local vertex index of an interior vertex.
    tk: usize,
    center_id: u32,
    center_k: usize,
}

/// Pass 3 for sample row `(y, z)`: its edge vertices, then the triangles (and interior
/// vertices) of its cube row.
#[allow(clippy::too_many_arguments)]
fn generate_row<T: Sample>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    y: usize,
    z: usize,
    counts: &[RowCounts],
    vbase: &[usize],
    out: &mut PlaneOut,
) {
    let (ny, nz, w) = (ctx.ny, ctx.nz, ctx.w);
    let ri = y + ny * z;
    let rc = counts[ri];
    let r = ctx.row(y, z);
    if y == 0 {
        for yy in 0..PREFETCH_ROWS.min(ny) {
            prefetch_row(ctx, yy, z);
        }
    }
    if y + PREFETCH_ROWS < ny {
        prefetch_row(ctx, y + PREFETCH_ROWS, z);
    }
    // The row's own edge vertices: x-edges, then y-edges, then z-edges.
    let mut k = rc.v0 as usize;
    let xw = (0..w - 1).map(|i| (r[i] ^ shifted(r, i)) & ctx.xmask[i]);
    edge_vertices::<T, 0>(ctx, opts, out, &mut k, y, z, xw);
    if y + 1 < ny {
        let q = ctx.row(y + 1, z);
        edge_vertices::<T, 1>(ctx, opts, out, &mut k, y, z, (0..w - 1).map(|i| r[i] ^ q[i]));
    }
    if z + 1 < nz {
        let q = ctx.row(y, z + 1);
        edge_vertices::<T, 2>(ctx, opts, out, &mut k, y, z, (0..w - 1).map(|i| r[i] ^ q[i]));
    }
    assert_eq!(k, (rc.v0 + rc.vx + rc.vy + rc.vz) as usize, "edge vertices of row ({y}, {z})");
    if y + 1 >= ny || z + 1 >= nz {
        return;
    }
    // The cube row's triangles (and interior vertices), with running counters of the
    // crossed edges passed in each of the eight edge rows the cubes touch.
    let row_of = |dy: usize, dz: usize| (y + dy) + ny * (z + dz);
    let vb = |ri: usize| (vbase[ri / ny] + counts[ri].v0 as usize) as u32;
    let bx = [row_of(0, 0), row_of(1, 0), row_of(0, 1), row_of(1, 1)].map(vb);
    let (ra, rb) = (row_of(0, 0), row_of(0, 1));
    let by = [vb(ra) + counts[ra].vx, vb(rb) + counts[rb].vx];
    let (ra, rb) = (row_of(0, 0), row_of(1, 0));
    let bz = [vb(ra) + counts[ra].vx + counts[ra].vy, vb(rb) + counts[rb].vx + counts[rb].vy];
    let mut cur = RowCursor { tk: rc.t0 as usize, center_id: vb(ri) + rc.vx + rc.vy + rc.vz, center_k: k };
    // The running ids of the current cube's edges (see `Step`).
    let mut next =
        EdgeIds::new([bx[0], bx[1], bx[2], bx[3], by[0], by[0], by[1], by[1], bz[0], bz[0], bz[1], bz[1]]);
    let steps = &ctx.t.steps[ctx.xf.flip as usize];
    // With room for four triangles past the next one, a plain cube writes its triangles
    // without a loop, into at least three slots; the ones past its own are overwritten by the
    // cubes that follow in this plane (pass 3 writes a plane's triangles in order).
    let room = out.tri.len();
    ctx.for_active(y, z, |x, mask| {
        let step = &steps[mask];
        let ids = next.step(&step.inc);
        if step.len != NOT_PLAIN && cur.tk + 4 <= room {
            let dst: &mut [MaybeUninit<[u32; 3]>; 4] =
                (&mut out.tri[cur.tk..cur.tk + 4]).try_into().expect("four slots");
            // Local ids of plain triangles are edges, below 12. Three slots cover all but
            // about 2 % of the cubes; the fourth is written when needed.
            let tri = |j: usize| step.tris[j].map(|l| ids[l as usize & 15]);
            dst[0].write(tri(0));
            dst[1].write(tri(1));
            dst[2].write(tri(2));
            if step.len > 3 {
                dst[3].write(tri(3));
            }
            cur.tk += step.len as usize;
        } else {
            general_cube(ctx, opts, out, &mut cur, &ids, mask, x, y, z);
        }
    });
    assert_eq!(cur.center_k, k + rc.vc as usize, "interior vertices of cube row ({y}, {z})");
    assert_eq!(cur.tk, (rc.t0 + rc.tris) as usize, "triangles of cube row ({y}, {z})");
}

/// Pass 3 for a cube that is not plain, or plain near the end of its plane: the resolved
/// triangulation, with its interior vertices.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn general_cube<T: Sample>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    out: &mut PlaneOut,
    cur: &mut RowCursor,
    edge_ids: &[u32; 16],
    mask: usize,
    x: usize,
    y: usize,
    z: usize,
) {
    let t = ctx.t;
    let e = ctx.entry(mask, x, y, z, &mut IsoStats::default());
    let mut ids = [0u32; 12 + MAX_CENTERS];
    ids[..12].copy_from_slice(&edge_ids[..12]);
    for j in 0..e.n_centers as usize {
        ids[12 + j] = cur.center_id;
        cur.center_id += 1;
        write_center(ctx, opts, out, cur.center_k, x, y, z, t.centers[e.center_start as usize + j]);
        cur.center_k += 1;
    }
    for tri in &t.tris[e.tri_start as usize..][..e.tri_len as usize] {
        let mut g = tri.map(|l| ids[l as usize]);
        if ctx.xf.flip {
            g.swap(1, 2);
        }
        out.tri[cur.tk].write(g);
        cur.tk += 1;
    }
}

/// Writes an interior vertex: the mean of the edge vertices in `edges` of cube `(x, y, z)`.
#[allow(clippy::too_many_arguments)]
fn write_center<T: Sample>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    out: &mut PlaneOut,
    k: usize,
    x: usize,
    y: usize,
    z: usize,
    edges: u16,
) {
    let base = Vec3::new(x as f32, y as f32, z as f32);
    let mut sum = Vec3::ZERO;
    let mut gsum = Vec3::ZERO;
    let mut n = 0.0;
    for e in 0..12 {
        if edges >> e & 1 == 0 {
            continue;
        }
        let [c0, _] = edge_corners(e);
        let q = corner_coords(c0);
        let (qx, qy, qz) = (x + q[0], y + q[1], z + q[2]);
        let axis = e / 4;
        let stride = [1, ctx.nx, ctx.nx * ctx.ny][axis];
        let i0 = qx + ctx.nx * (qy + ctx.ny * qz);
        let (a, b) = (ctx.value(i0), ctx.value(i0 + stride));
        let t = edge_t(ctx.level, a, b);
        let mut p = base + Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32);
        p[axis] += t;
        sum += p;
        if !out.nrm.is_empty() {
            let mut r = [qx, qy, qz];
            r[axis] += 1;
            gsum += ctx.grad(qx, qy, qz).lerp(ctx.grad(r[0], r[1], r[2]), t);
        }
        n += 1.0;
    }
    let p = sum / n;
    out.pos[k].write(ctx.xf.origin + ctx.xf.m * p);
    if !out.nrm.is_empty() {
        out.nrm[k].write(ctx.normal_from(gsum / n));
    }
    if let Some(c) = &opts.color {
        out.col[k].write((c.map)(c.field.sample_trilinear(p)));
    }
}

#[cfg(test)]
#[path = "surface_tests.rs"]
mod tests;
