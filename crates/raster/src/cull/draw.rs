//! What culling hands the rasterizer: runs of scene triangles whose vertices were
//! transformed into a buffer kept from frame to frame, and for the occluder pass, boxes.

use crate::camera::RasterCamera;
use crate::clip::ClipVertex;
use crate::pipeline::Primitives;
use crate::scene::RasterScene;
use glam::{Vec3, Vec4};
use std::ops::Range;

const CORNERS: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];

/// Scene triangles in runs, read from pre-transformed clip-space vertices.
pub struct Runs<'a> {
    pub scene: &'a RasterScene,
    pub clip: &'a [Vec4],
    pub runs: &'a [Range<u32>],
    /// Primitive index where each run starts, and the total at the end.
    pub starts: &'a [usize],
}

/// Fill `starts` for `runs`.
pub fn run_starts(runs: &[Range<u32>], starts: &mut Vec<usize>) {
    starts.clear();
    let mut n = 0;
    for r in runs {
        starts.push(n);
        n += r.len();
    }
    starts.push(n);
}

impl Primitives for Runs<'_> {
    type Cursor = (usize, u32);

    fn len(&self) -> usize {
        *self.starts.last().unwrap_or(&0)
    }

    fn cursor(&self, i: usize) -> (usize, u32) {
        let r =
            self.starts.partition_point(|&s| s <= i).saturating_sub(1).min(self.runs.len().saturating_sub(1));
        (r, self.runs.get(r).map_or(0, |run| run.start + (i - self.starts[r]) as u32))
    }

    #[inline]
    fn next(&self, (r, t): &mut (usize, u32)) -> ([ClipVertex; 3], u32) {
        while *t >= self.runs[*r].end {
            *r += 1;
            *t = self.runs[*r].start;
        }
        let tri = *t;
        *t += 1;
        let v = self.scene.triangles[tri as usize].v;
        (std::array::from_fn(|k| ClipVertex { pos: self.clip[v[k] as usize], bary: CORNERS[k] }), tri)
    }
}

/// The twelve triangles of each occluder box (corner `k` has bit 0: max x, 1: max y,
/// 2: max z), then scene triangle runs; for the depth-only pass.
pub struct Occluders<'a> {
    /// Eight clip-space corners per box.
    pub boxes: &'a [[Vec4; 8]],
    pub runs: Runs<'a>,
}

const BOX_TRIANGLES: [[usize; 3]; 12] = [
    [0, 2, 3],
    [0, 3, 1],
    [4, 5, 7],
    [4, 7, 6],
    [0, 1, 5],
    [0, 5, 4],
    [2, 6, 7],
    [2, 7, 3],
    [0, 4, 6],
    [0, 6, 2],
    [1, 3, 7],
    [1, 7, 5],
];

impl Primitives for Occluders<'_> {
    type Cursor = (usize, (usize, u32));

    fn len(&self) -> usize {
        12 * self.boxes.len() + self.runs.len()
    }

    fn cursor(&self, i: usize) -> (usize, (usize, u32)) {
        let n = 12 * self.boxes.len();
        (i, if i < n { (0, 0) } else { self.runs.cursor(i - n) })
    }

    #[inline]
    fn next(&self, (i, inner): &mut (usize, (usize, u32))) -> ([ClipVertex; 3], u32) {
        let n = 12 * self.boxes.len();
        let k = *i;
        *i += 1;
        if k < n {
            let (b, t) = (k / 12, BOX_TRIANGLES[k % 12]);
            (std::array::from_fn(|j| ClipVertex { pos: self.boxes[b][t[j]], bary: CORNERS[j] }), 0)
        } else {
            self.runs.next(inner)
        }
    }
}

/// The clip-space corners of a box.
pub fn box_corners(rc: &RasterCamera, b: &prism_core::Aabb) -> [Vec4; 8] {
    std::array::from_fn(|k| {
        let p = glam::Vec3A::select(glam::BVec3A::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), b.max, b.min);
        rc.to_clip(p)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Affine3A;
    use prism_scene::{Material, Scene, Shape};

    #[test]
    fn a_cursor_anywhere_continues_the_sequence() {
        let mut s = Scene {
            materials: vec![Material::default()],
            ..Scene::new("boxes", prism_scene::builtin::cornell().camera)
        };
        for k in 0..2 {
            let min = Vec3::splat(k as f32 * 3.0);
            s.add_object("b", Shape::Box { min, max: min + Vec3::ONE }, 0, Affine3A::IDENTITY);
        }
        let rs = RasterScene::new(&s);
        let clip = vec![Vec4::ZERO; rs.vertices.len()];
        let runs = [3..5, 9..10, 10..14, 20..21];
        let mut starts = Vec::new();
        run_starts(&runs, &mut starts);
        assert_eq!(starts, [0, 2, 3, 7, 8]);
        let prims = Runs { scene: &rs, clip: &clip, runs: &runs, starts: &starts };
        let want: Vec<u32> = runs.iter().flat_map(|r| r.clone()).collect();
        assert_eq!(prims.len(), want.len());
        for start in 0..want.len() {
            let mut c = prims.cursor(start);
            for &w in &want[start..] {
                assert_eq!(prims.next(&mut c).1, w);
            }
        }
    }
}
