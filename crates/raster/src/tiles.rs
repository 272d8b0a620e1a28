//! Screen tiles and triangle binning.
//!
//! The image is cut into square tiles that threads render independently, each with its own
//! small depth buffer that stays in cache. Binning lists, for every tile, the triangles whose
//! bounding box touches it, in submission order: a tile then draws exactly what a serial
//! renderer would draw there, in the same order, so the image does not depend on how many
//! threads there are or which tile finishes first. The lists are one flat array indexed by
//! per-tile offsets (a counting sort), not a vector per tile.

use crate::setup::RasterTri;

/// The tile grid over a `width` x `height` image. Tiles are a power of two wide, so finding
/// a pixel's tile is a shift (binning does it four times per triangle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tiles {
    pub size: u32,
    shift: u32,
    pub nx: u32,
    pub ny: u32,
    pub width: u32,
    pub height: u32,
}

/// A tile's pixel rectangle, `x0..x1` by `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl TileRect {
    pub fn width(&self) -> usize {
        (self.x1 - self.x0) as usize
    }

    pub fn pixels(&self) -> usize {
        self.width() * (self.y1 - self.y0) as usize
    }
}

impl Tiles {
    /// `size` is rounded up to a power of two.
    pub fn new(width: u32, height: u32, size: u32) -> Tiles {
        let size = size.max(1).next_power_of_two();
        Tiles {
            size,
            shift: size.trailing_zeros(),
            nx: width.div_ceil(size),
            ny: height.div_ceil(size),
            width,
            height,
        }
    }

    pub fn count(&self) -> usize {
        (self.nx * self.ny) as usize
    }

    pub fn rect(&self, t: usize) -> TileRect {
        let (tx, ty) = (t as u32 % self.nx, t as u32 / self.nx);
        let (x0, y0) = (tx * self.size, ty * self.size);
        TileRect { x0, y0, x1: (x0 + self.size).min(self.width), y1: (y0 + self.size).min(self.height) }
    }

    /// Tile columns and rows a pixel bounding box (inclusive, inside the image) touches.
    #[inline]
    fn span(&self, bbox: &[i32; 4]) -> (u32, u32, u32, u32) {
        let s = self.shift;
        (bbox[0] as u32 >> s, bbox[1] as u32 >> s, bbox[2] as u32 >> s, bbox[3] as u32 >> s)
    }
}

/// For each tile, the ids of the triangles touching it, in submission order.
#[derive(Clone, Debug, Default)]
pub struct Bins {
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl Bins {
    /// Bin triangles given as (id, triangle) in submission order (ids increasing); the
    /// sequence is walked twice (count, then fill).
    pub fn build<'a>(tiles: &Tiles, tris: impl Iterator<Item = (u32, &'a RasterTri)> + Clone) -> Bins {
        Bins::build_boxes(tiles, tris.map(|(i, t)| (i, &t.bbox)))
    }

    /// [`Bins::build`] from the triangles' pixel bounds alone (kept in an array of their own,
    /// the two passes read 16 bytes a triangle).
    pub fn build_boxes<'a>(tiles: &Tiles, tris: impl Iterator<Item = (u32, &'a [i32; 4])> + Clone) -> Bins {
        let n = tiles.count();
        let mut offsets = vec![0u32; n + 1];
        for (_, bbox) in tris.clone() {
            let (tx0, ty0, tx1, ty1) = tiles.span(bbox);
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    offsets[(ty * tiles.nx + tx) as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut cursor = offsets.clone();
        let mut items = vec![0u32; offsets[n] as usize];
        for (i, bbox) in tris {
            let (tx0, ty0, tx1, ty1) = tiles.span(bbox);
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    let c = &mut cursor[(ty * tiles.nx + tx) as usize];
                    items[*c as usize] = i;
                    *c += 1;
                }
            }
        }
        Bins { offsets, items }
    }

    pub fn tile(&self, t: usize) -> &[u32] {
        &self.items[self.offsets[t] as usize..self.offsets[t + 1] as usize]
    }

    /// Triangle references over all tiles.
    pub fn references(&self) -> usize {
        self.items.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(bbox: [i32; 4]) -> RasterTri {
        RasterTri { edge: [0; 3], step_x: [0; 3], step_y: [0; 3], bbox, z: [0.0; 3] }
    }

    #[test]
    fn bins_keep_order_and_cover_bounding_boxes() {
        let tiles = Tiles::new(100, 70, 32);
        assert_eq!((tiles.nx, tiles.ny, tiles.count()), (4, 3, 12));
        assert_eq!(tiles.rect(11), TileRect { x0: 96, y0: 64, x1: 100, y1: 70 });
        let tris = [tri([0, 0, 99, 69]), tri([40, 10, 41, 11]), tri([31, 31, 32, 32]), tri([0, 0, 0, 0])];
        let bins = Bins::build(&tiles, tris.iter().enumerate().map(|(i, t)| (i as u32, t)));
        assert_eq!(bins.tile(0), &[0, 2, 3]);
        assert_eq!(bins.tile(1), &[0, 1, 2]);
        assert_eq!(bins.tile(5), &[0, 2]);
        assert_eq!(bins.tile(11), &[0]);
        assert_eq!(bins.references(), 12 + 1 + 4 + 1);
    }
}
