//! A hashed uniform grid over the visible points of one SPPM iteration: spatial
//! enumeration (the notes' chapter on it) with cells as wide as the largest search radius,
//! so a photon looks in one cell. Each point is filed under every cell its search sphere
//! overlaps. Built with a counting sort into two flat arrays: no allocation per point, and
//! the points of a cell are contiguous in memory.

use glam::{IVec3, Vec3A};

pub struct HashGrid {
    origin: Vec3A,
    inv_cell: f32,
    /// `start[h]..start[h + 1]` index `items` for hash bucket `h`.
    start: Vec<u32>,
    items: Vec<u32>,
}

#[inline]
fn hash(c: IVec3, buckets: usize) -> usize {
    let h = (c.x as u32).wrapping_mul(73_856_093)
        ^ (c.y as u32).wrapping_mul(19_349_663)
        ^ (c.z as u32).wrapping_mul(83_492_791);
    h as usize % buckets
}

impl HashGrid {
    /// A grid over points `p[i]` with search radii `r[i]` (`r[i] <= 0`: left out).
    pub fn build(points: &[(Vec3A, f32)]) -> Self {
        let live = || points.iter().enumerate().filter(|(_, (p, r))| *r > 0.0 && p.is_finite());
        let (mut lo, mut hi, mut r_max) =
            (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY), 0.0f32);
        for (_, &(p, r)) in live() {
            lo = lo.min(p - r);
            hi = hi.max(p + r);
            r_max = r_max.max(r);
        }
        let buckets = points.len().max(1);
        let mut grid = HashGrid { origin: lo, inv_cell: 0.0, start: vec![0; buckets + 1], items: Vec::new() };
        if r_max <= 0.0 {
            return grid;
        }
        // Cells twice the largest radius across: a point's sphere overlaps at most 8.
        grid.inv_cell = 1.0 / (2.0 * r_max);
        let cells = |p: Vec3A, r: f32| {
            let (a, b) = (grid.cell(p - r), grid.cell(p + r));
            (a.z..=b.z).flat_map(move |z| {
                (a.y..=b.y).flat_map(move |y| (a.x..=b.x).map(move |x| IVec3::new(x, y, z)))
            })
        };
        // A point whose cells share a bucket is filed there once: twice would give it a
        // photon twice.
        let mut last = vec![u32::MAX; buckets];
        let mut count = vec![0u32; buckets + 1];
        for (i, &(p, r)) in live() {
            for c in cells(p, r) {
                let h = hash(c, buckets);
                if last[h] != i as u32 {
                    last[h] = i as u32;
                    count[h + 1] += 1;
                }
            }
        }
        last.fill(u32::MAX);
        for h in 0..buckets {
            count[h + 1] += count[h];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[buckets] as usize];
        for (i, &(p, r)) in live() {
            for c in cells(p, r) {
                let h = hash(c, buckets);
                if last[h] != i as u32 {
                    last[h] = i as u32;
                    items[fill[h] as usize] = i as u32;
                    fill[h] += 1;
                }
            }
        }
        grid.start = count;
        grid.items = items;
        grid
    }

    #[inline]
    fn cell(&self, p: Vec3A) -> IVec3 {
        ((p - self.origin) * self.inv_cell).floor().as_ivec3()
    }

    /// The points filed under the cell of `p` (some farther than their radius: the caller
    /// tests the distance; hash collisions add a few more).
    #[inline]
    pub fn near(&self, p: Vec3A) -> &[u32] {
        if self.items.is_empty() {
            return &[];
        }
        let h = hash(self.cell(p), self.start.len() - 1);
        &self.items[self.start[h] as usize..self.start[h + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::Sampler;

    /// Every point within its radius of a query is among the candidates, once.
    #[test]
    fn finds_every_point_in_reach() {
        let mut s = Sampler::new(1, 0, 0);
        let pts: Vec<(Vec3A, f32)> = (0..500)
            .map(|_| (Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 4.0, 0.05 + 0.2 * s.next_f32()))
            .collect();
        let g = HashGrid::build(&pts);
        for _ in 0..2000 {
            let q = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 4.0;
            let near = g.near(q);
            for (i, &(p, r)) in pts.iter().enumerate() {
                if (p - q).length() < r {
                    assert_eq!(near.iter().filter(|&&k| k == i as u32).count(), 1, "point {i}");
                }
            }
        }
    }
}
