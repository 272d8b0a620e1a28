//! Isosurface extraction: topologically consistent marching cubes run in three lock-free
//! parallel passes over the rows of the volume, flying-edges style (see the
//! [module documentation](super)).

use glam::{Mat3, Vec3};
use prism_core::{Mesh, Rgb};
use rayon::prelude::*;

use super::cube::{corner_coords, edge_corners};
use super::tables::{Entry, Tables, tables};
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
    match vol {
        AnyVolume::U8(v) => extract(v, levels, opts),
        AnyVolume::U16(v) => extract(v, levels, opts),
        AnyVolume::I16(v) => extract(v, levels, opts),
        AnyVolume::F32(v) => extract(v, levels, opts),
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
        let part = extract_level(vol, level, opts)?;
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
    Ok(out)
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

/// Bits `x` and `x + 1` of a row of sign bits.
#[inline(always)]
fn pair(r: &[u64], x: usize) -> usize {
    let i = x >> 6;
    let s = x & 63;
    (((r[i] >> s) | ((r[i + 1] << 1) << (63 - s))) & 3) as usize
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
        let (r0, r1, r2, r3) =
            (self.row(y, z), self.row(y + 1, z), self.row(y, z + 1), self.row(y + 1, z + 1));
        for i in 0..self.w - 1 {
            let o = r0[i] | r1[i] | r2[i] | r3[i];
            let a = r0[i] & r1[i] & r2[i] & r3[i];
            let os = shifted(r0, i) | shifted(r1, i) | shifted(r2, i) | shifted(r3, i);
            let as_ = shifted(r0, i) & shifted(r1, i) & shifted(r2, i) & shifted(r3, i);
            let mut act = (o | os) & !(a & as_) & self.xmask[i];
            while act != 0 {
                let x = i * 64 + act.trailing_zeros() as usize;
                act &= act - 1;
                let mask = pair(r0, x) | pair(r1, x) << 2 | pair(r2, x) << 4 | pair(r3, x) << 6;
                f(x, mask);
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
            self.for_active(y, z, |x, mask| {
                st.active_cubes += 1;
                let e = self.entry(mask, x, y, z, st);
                tris += e.tri_len as u32;
                centers += e.n_centers as u32;
                st.tunnels += e.tunnels as u64;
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

/// Mutable output for one plane of rows.
struct PlaneOut<'a> {
    pos: &'a mut [Vec3],
    nrm: &'a mut [Vec3],
    col: &'a mut [Rgb],
    tri: &'a mut [[u32; 3]],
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

fn extract_level<T: Sample>(vol: &Volume<T>, level: f32, opts: &IsoOptions) -> Result<IsoSurface> {
    let [nx, ny, nz] = vol.dims();
    if nx < 2 || ny < 2 || nz < 2 || level.is_nan() {
        return Ok(IsoSurface::default());
    }
    let s = vol.as_slice();
    let m = vol.direction * Mat3::from_diagonal(vol.spacing);
    let xf = Xform { origin: vol.origin, m, g: m.inverse().transpose(), flip: m.determinant() < 0.0 };
    let w = nx.div_ceil(64) + 1;
    let rows = ny * nz;

    // Pass 1: sign bits of every sample, a row at a time.
    let mut bits = vec![0u64; rows * w];
    bits.par_chunks_mut(w * ny).enumerate().for_each(|(z, plane)| {
        for y in 0..ny {
            let src = &s[(y + ny * z) * nx..][..nx];
            let dst = &mut plane[y * w..][..w];
            sign_bits(src, level, dst);
        }
    });
    let xmask: Vec<u64> = (0..w)
        .map(|i| {
            let lo = i * 64;
            let valid = (nx - 1).saturating_sub(lo).min(64);
            if valid == 64 { u64::MAX } else { (1u64 << valid) - 1 }
        })
        .collect();
    let ctx = Ctx { s, nx, ny, nz, level, w, bits, xmask, t: tables(), xf };

    // Pass 2: per row, the vertices it owns and the triangles of its cube row.
    let mut counts = vec![RowCounts::default(); rows];
    let mut stats = counts
        .par_chunks_mut(ny)
        .enumerate()
        .map(|(z, plane)| {
            let mut st = IsoStats::default();
            for (y, c) in plane.iter_mut().enumerate() {
                *c = ctx.count_row(y, z, &mut st);
            }
            st
        })
        .reduce(IsoStats::default, IsoStats::add);

    // Prefix sums: where each row's vertices and triangles go.
    let mut vbase = Vec::with_capacity(rows + 1);
    let mut tbase = Vec::with_capacity(rows + 1);
    let (mut v, mut t) = (0usize, 0usize);
    for c in &counts {
        vbase.push(v);
        tbase.push(t);
        v += c.vertices() as usize;
        t += c.tris as usize;
    }
    vbase.push(v);
    tbase.push(t);
    if v > u32::MAX as usize {
        return Err(VolumeError::Invalid(format!("isosurface has {v} vertices, more than 2^32")));
    }
    stats.vertices = v;
    stats.triangles = t;
    stats.interior_vertices = counts.iter().map(|c| c.vc as usize).sum();

    // Pass 3: every row writes its own vertices and triangles.
    let mut positions = vec![Vec3::ZERO; v];
    let mut normals = if opts.normals { vec![Vec3::ZERO; v] } else { Vec::new() };
    let mut colors = if opts.color.is_some() { vec![Rgb::ZERO; v] } else { Vec::new() };
    let mut indices = vec![[0u32; 3]; t];
    let vsizes: Vec<usize> = (0..nz).map(|z| vbase[(z + 1) * ny] - vbase[z * ny]).collect();
    let tsizes: Vec<usize> = (0..nz).map(|z| tbase[(z + 1) * ny] - tbase[z * ny]).collect();
    let planes: Vec<PlaneOut> = split_planes(&mut positions, &vsizes)
        .into_iter()
        .zip(split_planes(&mut normals, &vsizes))
        .zip(split_planes(&mut colors, &vsizes))
        .zip(split_planes(&mut indices, &tsizes))
        .map(|(((pos, nrm), col), tri)| PlaneOut { pos, nrm, col, tri })
        .collect();
    planes.into_par_iter().enumerate().for_each(|(z, mut out)| {
        let v0 = vbase[z * ny];
        let t0 = tbase[z * ny];
        for y in 0..ny {
            let r = y + ny * z;
            generate_row(&ctx, opts, y, z, &counts, &vbase, vbase[r] - v0, tbase[r] - t0, &mut out);
        }
    });
    let mesh = Mesh { positions, normals, colors, indices, ..Mesh::default() };
    Ok(IsoSurface { mesh, stats })
}

/// Packs `v >= level` of each sample into bits, 64 to a word (eight at a time, which the
/// compiler turns into vector compares).
#[inline]
fn sign_bits<T: Sample>(src: &[T], level: f32, dst: &mut [u64]) {
    let mut chunks = src.chunks_exact(64);
    for (word, chunk) in dst.iter_mut().zip(&mut chunks) {
        let mut acc = 0u64;
        for (k, c) in chunk.chunks_exact(8).enumerate() {
            let mut b = 0u64;
            for (i, v) in c.iter().enumerate() {
                b |= ((v.to_f32() >= level) as u64) << i;
            }
            acc |= b << (8 * k);
        }
        *word = acc;
    }
    let rest = chunks.remainder();
    if !rest.is_empty() {
        let word = &mut dst[src.len() / 64];
        *word = rest.iter().enumerate().fold(0u64, |acc, (b, v)| acc | ((v.to_f32() >= level) as u64) << b);
    }
}

/// Writes one vertex at voxel position `p`, on the edge from sample `(x0, y0, z0)` along
/// `axis` with parameter `t` and field value interpolation.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn write_edge_vertex<T: Sample>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    out: &mut PlaneOut,
    k: usize,
    x: usize,
    y: usize,
    z: usize,
    axis: usize,
) {
    let stride = [1, ctx.nx, ctx.nx * ctx.ny][axis];
    let i0 = x + ctx.nx * (y + ctx.ny * z);
    let (a, b) = (ctx.value(i0), ctx.value(i0 + stride));
    let t = edge_t(ctx.level, a, b);
    let mut p = Vec3::new(x as f32, y as f32, z as f32);
    p[axis] += t;
    out.pos[k] = ctx.xf.origin + ctx.xf.m * p;
    if !out.nrm.is_empty() {
        let g0 = ctx.grad(x, y, z);
        let mut q = [x, y, z];
        q[axis] += 1;
        let g1 = ctx.grad(q[0], q[1], q[2]);
        out.nrm[k] = ctx.normal_from(g0.lerp(g1, t));
    }
    if let Some(c) = &opts.color {
        out.col[k] = (c.map)(c.field.sample_trilinear(p));
    }
}

/// Where `level` crosses the edge from value `a` to `b` (0 to 1); the middle when a value is
/// not finite.
#[inline(always)]
fn edge_t(level: f32, a: f32, b: f32) -> f32 {
    let t = (level - a) / (b - a);
    if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 }
}

/// Iterates the set bits of `words` (bit `x` = word `x / 64`, bit `x % 64`).
#[inline(always)]
fn for_bits(words: impl Iterator<Item = u64>, mut f: impl FnMut(usize)) {
    for (i, mut w) in words.enumerate() {
        while w != 0 {
            f(i * 64 + w.trailing_zeros() as usize);
            w &= w - 1;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn generate_row<T: Sample>(
    ctx: &Ctx<T>,
    opts: &IsoOptions,
    y: usize,
    z: usize,
    counts: &[RowCounts],
    vbase: &[usize],
    vlocal: usize,
    tlocal: usize,
    out: &mut PlaneOut,
) {
    let (ny, nz, w) = (ctx.ny, ctx.nz, ctx.w);
    let ri = y + ny * z;
    let rc = counts[ri];
    let r = ctx.row(y, z);
    // The row's own edge vertices: x-edges, then y-edges, then z-edges.
    let mut k = vlocal;
    for_bits((0..w - 1).map(|i| (r[i] ^ shifted(r, i)) & ctx.xmask[i]), |x| {
        write_edge_vertex(ctx, opts, out, k, x, y, z, 0);
        k += 1;
    });
    if y + 1 < ny {
        let q = ctx.row(y + 1, z);
        for_bits((0..w - 1).map(|i| r[i] ^ q[i]), |x| {
            write_edge_vertex(ctx, opts, out, k, x, y, z, 1);
            k += 1;
        });
    }
    if z + 1 < nz {
        let q = ctx.row(y, z + 1);
        for_bits((0..w - 1).map(|i| r[i] ^ q[i]), |x| {
            write_edge_vertex(ctx, opts, out, k, x, y, z, 2);
            k += 1;
        });
    }
    if y + 1 >= ny || z + 1 >= nz {
        return;
    }
    // The cube row's triangles (and interior vertices), with running counters of the
    // crossed edges passed in each of the eight edge rows the cubes touch.
    let row_of = |dy: usize, dz: usize| (y + dy) + ny * (z + dz);
    let vb = |ri: usize| vbase[ri] as u32;
    let bx = [row_of(0, 0), row_of(1, 0), row_of(0, 1), row_of(1, 1)].map(vb);
    let (ra, rb) = (row_of(0, 0), row_of(0, 1));
    let by = [vb(ra) + counts[ra].vx, vb(rb) + counts[rb].vx];
    let (ra, rb) = (row_of(0, 0), row_of(1, 0));
    let bz = [vb(ra) + counts[ra].vx + counts[ra].vy, vb(rb) + counts[rb].vx + counts[rb].vy];
    let mut center_id = vb(ri) + rc.vx + rc.vy + rc.vz;
    let mut center_k = k;
    let (mut cx, mut cy, mut cz) = ([0u32; 4], [0u32; 2], [0u32; 2]);
    let mut tk = tlocal;
    let t = ctx.t;
    let mut st = IsoStats::default();
    ctx.for_active(y, z, |x, mask| {
        let c = t.masks[mask].crossed as u32;
        let bit = |e: u32| (c >> e) & 1;
        let mut ids = [0u32; 16];
        ids[0] = bx[0] + cx[0];
        ids[1] = bx[1] + cx[1];
        ids[2] = bx[2] + cx[2];
        ids[3] = bx[3] + cx[3];
        ids[4] = by[0] + cy[0];
        ids[5] = ids[4] + bit(4);
        ids[6] = by[1] + cy[1];
        ids[7] = ids[6] + bit(6);
        ids[8] = bz[0] + cz[0];
        ids[9] = ids[8] + bit(8);
        ids[10] = bz[1] + cz[1];
        ids[11] = ids[10] + bit(10);
        cx[0] += bit(0);
        cx[1] += bit(1);
        cx[2] += bit(2);
        cx[3] += bit(3);
        cy[0] += bit(4);
        cy[1] += bit(6);
        cz[0] += bit(8);
        cz[1] += bit(10);
        let e = ctx.entry(mask, x, y, z, &mut st);
        for j in 0..e.n_centers as usize {
            ids[12 + j] = center_id;
            center_id += 1;
            write_center(ctx, opts, out, center_k, x, y, z, t.centers[e.center_start as usize + j]);
            center_k += 1;
        }
        for tri in &t.tris[e.tri_start as usize..][..e.tri_len as usize] {
            let mut g = tri.map(|l| ids[l as usize]);
            if ctx.xf.flip {
                g.swap(1, 2);
            }
            out.tri[tk] = g;
            tk += 1;
        }
    });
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
    out.pos[k] = ctx.xf.origin + ctx.xf.m * p;
    if !out.nrm.is_empty() {
        out.nrm[k] = ctx.normal_from(gsum / n);
    }
    if let Some(c) = &opts.color {
        out.col[k] = (c.map)(c.field.sample_trilinear(p));
    }
}
