//! Fast sample access for the renderers: trilinear interpolation with precomputed strides,
//! the min/max brick grid of empty-space skipping, gradients and permuted copies.

use glam::{Vec3, Vec3A, Vec4};
use rayon::prelude::*;

use crate::sample::Sample;
use crate::transfer::Lut;
use crate::volume::Volume;

/// A borrowed volume with what trilinear interpolation needs precomputed. An axis of one
/// sample has stride 0, so its "neighbour" is the sample itself.
///
/// This is the renderers' inner loop, so it reads samples without bounds checks: a
/// [`Cell`] can only come from [`Grid::cell`], which clamps the point into the grid, so the
/// eight corners of a cell are always inside `data` (whose length is checked here).
#[derive(Clone, Copy)]
pub(crate) struct Grid<'a, T> {
    data: &'a [T],
    pub dims: [usize; 3],
    pub stride: [usize; 3],
    /// `n - 1` per axis: the largest coordinate.
    pub top: Vec3,
    /// The largest cell index per axis (`n - 2`, or 0).
    cell_top: [usize; 3],
}

/// The cell of a point: the index of its lowest corner and the weights of the upper ones.
/// Only [`Grid::cell`] makes one, so `base` is always a valid corner.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cell {
    base: usize,
    pub f: Vec3,
}

impl Cell {
    /// A cell from its parts, for the packet renderer, which computes `base` and `f` for
    /// eight rays at once exactly as [`Grid::cell`] does.
    ///
    /// # Safety
    /// `base` must be what [`Grid::cell`] would give for some point: the lowest corner of a
    /// cell whose corners are all inside the grid.
    #[inline(always)]
    pub(crate) unsafe fn from_parts(base: usize, f: Vec3) -> Cell {
        Cell { base, f }
    }
}

#[inline(always)]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

impl<'a, T: Sample> Grid<'a, T> {
    pub fn new(v: &'a Volume<T>) -> Self {
        Grid::from_slice(v.as_slice(), v.dims())
    }

    /// Panics unless `data` holds `dims` samples and every size is 1 to 2^24 (so that
    /// coordinates are exact in `f32`).
    pub fn from_slice(data: &'a [T], dims: [usize; 3]) -> Self {
        let [nx, ny, nz] = dims;
        assert!(dims.iter().all(|&n| (1..=1 << 24).contains(&n)), "grid sizes {dims:?} out of range");
        assert_eq!(data.len(), nx * ny * nz, "grid of {dims:?} needs {} samples", nx * ny * nz);
        let s = |n: usize, s: usize| if n > 1 { s } else { 0 };
        Grid {
            data,
            dims,
            stride: [s(nx, 1), s(ny, nx), s(nz, nx * ny)],
            top: Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32),
            cell_top: [nx.saturating_sub(2), ny.saturating_sub(2), nz.saturating_sub(2)],
        }
    }

    /// The samples, x fastest.
    #[inline(always)]
    pub fn data(&self) -> &'a [T] {
        self.data
    }

    /// The largest cell index per axis (`n - 2`, or 0 along an axis of one sample).
    #[inline(always)]
    pub fn cell_top(&self) -> [usize; 3] {
        self.cell_top
    }

    /// The cell of `p` (voxel coordinates, clamped to the grid; NaN counts as 0).
    #[inline(always)]
    pub fn cell(&self, p: Vec3) -> Cell {
        // f32::max and min return the other operand for NaN: the results are finite and
        // within [0, n - 1] <= 2^24.
        let x = p.x.max(0.0).min(self.top.x);
        let y = p.y.max(0.0).min(self.top.y);
        let z = p.z.max(0.0).min(self.top.z);
        // SAFETY: x, y and z are finite and in [0, 2^24], so they fit in i32.
        let (ix, iy, iz) = unsafe {
            (x.to_int_unchecked::<i32>(), y.to_int_unchecked::<i32>(), z.to_int_unchecked::<i32>())
        };
        let ix = (ix as usize).min(self.cell_top[0]);
        let iy = (iy as usize).min(self.cell_top[1]);
        let iz = (iz as usize).min(self.cell_top[2]);
        let base = ix + self.dims[0] * (iy + self.dims[1] * iz);
        Cell { base, f: Vec3::new(x - ix as i32 as f32, y - iy as i32 as f32, z - iz as i32 as f32) }
    }

    /// The eight corner samples of a cell, x fastest.
    #[inline(always)]
    fn corners<V: Copy>(&self, field: &[V], c: Cell) -> [V; 8] {
        // A field laid out like the grid: same length.
        assert_eq!(field.len(), self.data.len());
        let [sx, sy, sz] = self.stride;
        let b = c.base;
        // SAFETY: `Grid::cell` clamps each corner index to at most n - 2 on axes of more than
        // one sample (stride 0 otherwise), so b + sx + sy + sz <= (nx-1) + nx (ny-1) +
        // nx ny (nz-1) = len - 1, and `field` has that length.
        unsafe {
            [
                *field.get_unchecked(b),
                *field.get_unchecked(b + sx),
                *field.get_unchecked(b + sy),
                *field.get_unchecked(b + sy + sx),
                *field.get_unchecked(b + sz),
                *field.get_unchecked(b + sz + sx),
                *field.get_unchecked(b + sz + sy),
                *field.get_unchecked(b + sz + sy + sx),
            ]
        }
    }

    /// The trilinearly interpolated value in a cell.
    #[inline(always)]
    pub fn value(&self, c: Cell) -> f32 {
        let w = self.corners(self.data, c).map(|s| s.to_f32());
        let c00 = lerp(w[0], w[1], c.f.x);
        let c10 = lerp(w[2], w[3], c.f.x);
        let c01 = lerp(w[4], w[5], c.f.x);
        let c11 = lerp(w[6], w[7], c.f.x);
        lerp(lerp(c00, c10, c.f.y), lerp(c01, c11, c.f.y), c.f.z)
    }

    /// Trilinear interpolation at `p` (voxel coordinates, clamped).
    #[inline(always)]
    pub fn sample(&self, p: Vec3) -> f32 {
        self.value(self.cell(p))
    }

    /// Interpolates a per-voxel vector field laid out like this grid.
    #[inline(always)]
    pub fn vec3(&self, field: &[Vec3A], c: Cell) -> Vec3A {
        let w = self.corners(field, c);
        let f = Vec3A::from(c.f);
        let c00 = w[0].lerp(w[1], f.x);
        let c10 = w[2].lerp(w[3], f.x);
        let c01 = w[4].lerp(w[5], f.x);
        let c11 = w[6].lerp(w[7], f.x);
        c00.lerp(c10, f.y).lerp(c01.lerp(c11, f.y), f.z)
    }

    /// Interpolates a per-voxel RGBA field laid out like this grid.
    #[inline(always)]
    pub fn vec4(&self, field: &[Vec4], c: Cell) -> Vec4 {
        let w = self.corners(field, c);
        let f = c.f;
        let c00 = w[0].lerp(w[1], f.x);
        let c10 = w[2].lerp(w[3], f.x);
        let c01 = w[4].lerp(w[5], f.x);
        let c11 = w[6].lerp(w[7], f.x);
        c00.lerp(c10, f.y).lerp(c01.lerp(c11, f.y), f.z)
    }
}

/// The smallest and largest sample of each brick of `size`^3 cells: what empty-space
/// skipping tests against a transfer function. Brick `b` along an axis covers cells
/// `b*size .. (b+1)*size`, so its samples run from `b*size` to `(b+1)*size` inclusive:
/// everything trilinear interpolation inside it can read.
#[derive(Clone, Debug)]
pub struct BrickGrid {
    pub size: usize,
    /// Bricks along x, y and z.
    pub counts: [usize; 3],
    pub min: Vec<f32>,
    pub max: Vec<f32>,
}

impl BrickGrid {
    pub fn build<T: Sample>(v: &Volume<T>, size: usize) -> BrickGrid {
        let dims = v.dims();
        let counts = dims.map(|n| n.saturating_sub(1).div_ceil(size).max(1));
        let data = v.as_slice();
        let per_z: Vec<Vec<(f32, f32)>> = (0..counts[2])
            .into_par_iter()
            .map(|bz| {
                let mut out = Vec::with_capacity(counts[0] * counts[1]);
                let range = |b: usize, a: usize| (b * size, ((b + 1) * size).min(dims[a] - 1));
                let (z0, z1) = range(bz, 2);
                for by in 0..counts[1] {
                    let (y0, y1) = range(by, 1);
                    for bx in 0..counts[0] {
                        let (x0, x1) = range(bx, 0);
                        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                        for z in z0..=z1 {
                            for y in y0..=y1 {
                                let row = x0 + dims[0] * (y + dims[1] * z);
                                for s in &data[row..=row + (x1 - x0)] {
                                    let s = s.to_f32();
                                    if s < lo {
                                        lo = s;
                                    }
                                    if s > hi {
                                        hi = s;
                                    }
                                }
                            }
                        }
                        out.push((lo, hi));
                    }
                }
                out
            })
            .collect();
        let (min, max) = per_z.into_iter().flatten().unzip();
        BrickGrid { size, counts, min, max }
    }

    /// Number of bricks.
    pub fn len(&self) -> usize {
        self.min.len()
    }

    pub fn is_empty(&self) -> bool {
        self.min.is_empty()
    }

    #[inline(always)]
    pub fn index(&self, b: [usize; 3]) -> usize {
        b[0] + self.counts[0] * (b[1] + self.counts[1] * b[2])
    }

    /// The brick holding voxel-space point `p` (clamped to the grid).
    #[inline(always)]
    pub fn brick_of(&self, p: Vec3) -> [usize; 3] {
        let s = self.size as f32;
        [0, 1, 2].map(|a| ((p[a].max(0.0) / s) as usize).min(self.counts[a] - 1))
    }

    /// For each brick: true when every value in its range maps to zero opacity in `lut`.
    /// A brick holding NaN is never transparent.
    pub fn transparent(&self, lut: &Lut) -> Vec<bool> {
        self.min.iter().zip(&self.max).map(|(&lo, &hi)| lo <= hi && lut.is_transparent(lo, hi)).collect()
    }
}

/// Central-difference gradients at every voxel (one-sided at the borders, 0 along an axis
/// of one sample), as [`Volume::gradient_at`], in value units per voxel.
pub(crate) fn gradient_volume<T: Sample>(v: &Volume<T>) -> Vec<Vec3A> {
    let [nx, ny, nz] = v.dims();
    let s = v.as_slice();
    let mut out = vec![Vec3A::ZERO; nx * ny * nz];
    // Neighbours clamped to the grid and the reciprocal of their distance: (i+1, i-1, 1/2)
    // inside, one-sided (1) at the borders, 0 along an axis of one sample.
    let around = |i: usize, n: usize| {
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
        (lo, hi, if hi > lo { 1.0 / (hi - lo) as f32 } else { 0.0 })
    };
    out.par_chunks_mut(nx * ny).enumerate().for_each(|(z, slab)| {
        let (z0, z1, wz) = around(z, nz);
        for y in 0..ny {
            let (y0, y1, wy) = around(y, ny);
            let row = |yy: usize, zz: usize| &s[nx * (yy + ny * zz)..][..nx];
            let (here, ym, yp, zm, zp) = (row(y, z), row(y0, z), row(y1, z), row(y, z0), row(y, z1));
            for x in 0..nx {
                let (x0, x1, wx) = around(x, nx);
                slab[x + nx * y] = Vec3A::new(
                    (here[x1].to_f32() - here[x0].to_f32()) * wx,
                    (yp[x].to_f32() - ym[x].to_f32()) * wy,
                    (zp[x].to_f32() - zm[x].to_f32()) * wz,
                );
            }
        }
    });
    out
}

/// The volume with its axes reordered so that `axis` is the slowest (slice) axis and the
/// other two keep their order: axis 0 gives `(y, z, x)`, axis 1 `(x, z, y)`, axis 2 the
/// volume itself. Geometry is not carried over (callers map coordinates themselves).
pub(crate) fn permute<T: Sample>(v: &Volume<T>, axis: usize) -> Volume<T> {
    let [nx, ny, nz] = v.dims();
    let s = v.as_slice();
    match axis {
        0 => Volume::from_fn([ny, nz, nx], |i, j, k| s[k + nx * (i + ny * j)]),
        1 => Volume::from_fn([nx, nz, ny], |i, j, k| s[i + nx * (k + ny * j)]),
        _ => Volume::from_fn([nx, ny, nz], |i, j, k| s[i + nx * (j + ny * k)]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_matches_volume_trilinear_and_gradient() {
        let v = Volume::from_fn([5, 4, 3], |x, y, z| ((x * 7 + y * 3 + z * 11) % 13) as f32);
        let g = Grid::new(&v);
        let grads = gradient_volume(&v);
        for p in [Vec3::new(0.3, 1.7, 0.2), Vec3::new(4.0, 3.0, 2.0), Vec3::new(-1.0, 9.0, 1.5)] {
            assert!((g.sample(p) - v.sample_trilinear(p)).abs() < 1e-4, "{p}");
            let gr = Vec3::from(g.vec3(&grads, g.cell(p)));
            assert!((gr - v.gradient(p)).length() < 1e-4, "{p}");
        }
        let flat = Volume::from_fn([3, 1, 1], |x, _, _| x as f32);
        assert_eq!(Grid::new(&flat).sample(Vec3::new(1.5, 0.0, 0.0)), 1.5);
    }

    #[test]
    fn bricks_cover_their_boundary_samples() {
        let v = Volume::from_fn([10, 3, 1], |x, _, _| x as f32);
        let b = BrickGrid::build(&v, 4);
        assert_eq!(b.counts, [3, 1, 1]);
        assert_eq!((b.min[0], b.max[0]), (0.0, 4.0));
        assert_eq!((b.min[1], b.max[1]), (4.0, 8.0));
        assert_eq!((b.min[2], b.max[2]), (8.0, 9.0));
        assert_eq!(b.brick_of(Vec3::new(9.0, 0.0, 0.0)), [2, 0, 0]);
    }

    #[test]
    fn permutation_puts_the_axis_last() {
        let v = Volume::from_fn([2, 3, 4], |x, y, z| (x + 10 * y + 100 * z) as u16);
        let p0 = permute(&v, 0);
        assert_eq!(p0.dims(), [3, 4, 2]);
        assert_eq!(p0.get(2, 3, 1), v.get(1, 2, 3));
        let p1 = permute(&v, 1);
        assert_eq!(p1.dims(), [2, 4, 3]);
        assert_eq!(p1.get(1, 3, 2), v.get(1, 2, 3));
    }
}
