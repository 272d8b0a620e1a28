//! False colour for traversal cost: one primary ray per pixel through a binary box BVH over
//! the scene's triangles (the `prism-accel` BVH the ray tracer's `--accel bvh` builds on),
//! each pixel coloured by how many boxes its closest-hit walk tested, on a log scale from
//! blue (few) through green and yellow to red (the most in the frame). The legend's range
//! comes with the statistics; where the walk is deep the image is hot, which is where the
//! structure costs time (silhouettes, thin geometry seen edge-on, empty space the boxes
//! overlap).

use crate::protocol::CellStructure;
use glam::Vec2;
use prism_accel::sphere_bvh::box_node_tests;
use prism_accel::{BspConfig, BspTree, Bvh, Grid, KdTree, Octree, Primitives, Triangles};
use prism_core::shape::Triangle;
use prism_core::{Camera, HdrImage, Rgb};
use prism_raster::RasterScene;
use rayon::prelude::*;
use serde_json::{Value, json};
use std::sync::OnceLock;
use std::time::Instant;

/// The scene's triangles and their BVH, built once (a kd-tree, an octree, a grid and a BSP
/// tree over them too, on first use, for their cells).
pub struct CostView {
    tris: Triangles,
    bvh: Bvh,
    build_ms: f64,
    kd: OnceLock<KdTree>,
    octree: OnceLock<Octree>,
    grid: OnceLock<Grid>,
    bsp: OnceLock<BspTree>,
}

/// The cells of one structure at one depth: boxes, or a BSP tree's splitting polygons.
struct Cells {
    boxes: Vec<prism_core::Aabb>,
    planes: Vec<Vec<glam::Vec3>>,
    /// Cells at the depth (the boxes, or the BSP's convex cells).
    count: usize,
    /// What the page shows besides the count.
    extra: Value,
}

/// Blue, cyan, green, yellow, red at `t` in 0..=1.
pub fn heat(t: f32) -> Rgb {
    const STOPS: [Rgb; 5] = [
        Rgb::new(0.0, 0.0, 0.6),
        Rgb::new(0.0, 0.6, 1.0),
        Rgb::new(0.0, 0.9, 0.1),
        Rgb::new(1.0, 0.9, 0.0),
        Rgb::new(1.0, 0.05, 0.0),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    STOPS[i].lerp(STOPS[i + 1], x - i as f32)
}

impl CostView {
    pub fn new(scene: &RasterScene) -> CostView {
        let t = Instant::now();
        let tris = Triangles(
            (0..scene.triangle_count())
                .map(|i| Triangle::from_array(scene.positions(i).map(Into::into)))
                .collect(),
        );
        let bvh = Bvh::build(&tris.bounds());
        CostView {
            tris,
            bvh,
            build_ms: t.elapsed().as_secs_f64() * 1e3,
            kd: OnceLock::new(),
            octree: OnceLock::new(),
            grid: OnceLock::new(),
            bsp: OnceLock::new(),
        }
    }

    /// Whether drawing the cells of `structure` builds a structure that can take a while
    /// (the BSP tree: its splits grow faster than the triangles), so the caller can say so.
    pub fn builds_slowly(&self, structure: CellStructure) -> bool {
        structure == CellStructure::Bsp && self.bsp.get().is_none()
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.count()
    }

    /// The cells of `structure` `cells` levels down (1: the root).
    fn cells(&self, structure: CellStructure, cells: u32) -> Cells {
        let boxes = |boxes: Vec<prism_core::Aabb>, extra| Cells {
            count: boxes.len(),
            boxes,
            planes: Vec::new(),
            extra,
        };
        match structure {
            CellStructure::Bvh => boxes(crate::cells::accel_cells_at(&self.bvh, cells), Value::Null),
            CellStructure::Kdtree => boxes(
                crate::cells::kd_cells_at(self.kd.get_or_init(|| KdTree::build(&self.tris)), cells),
                Value::Null,
            ),
            CellStructure::Octree => {
                let o = self.octree.get_or_init(|| {
                    Octree::build(&self.tris, Octree::DEFAULT_MAX_PER_LEAF, Octree::DEFAULT_MAX_DEPTH)
                });
                boxes(crate::cells::octree_cells_at(o, cells), Value::Null)
            }
            CellStructure::Grid => {
                let g = self.grid.get_or_init(|| Grid::build(&self.tris, Grid::DEFAULT_DENSITY));
                let extra = json!({"resolution": g.resolution(), "grid_cells": g.cell_count()});
                boxes(crate::cells::grid_cells_at(g, cells), extra)
            }
            CellStructure::Bsp => {
                let t = self.bsp.get_or_init(|| {
                    let polygons: Vec<Vec<glam::Vec3>> =
                        self.tris.0.iter().map(|t| t.v.map(glam::Vec3::from).to_vec()).collect();
                    BspTree::build(&polygons, BspConfig::default())
                });
                let root = self.bvh.bounds();
                let c = crate::bsp_cells::bsp_cells_at(t, &root, cells);
                let extra = json!({"planes": c.planes.len(), "bsp_nodes": t.nodes().len(), "bsp_depth": t.stats().depth});
                // The box the cells cut, then the planes.
                Cells { boxes: vec![root], count: c.cells, planes: c.planes, extra }
            }
        }
    }

    /// The node tests of every pixel's primary ray as false colour, the boxes of `structure`
    /// `cells` levels down over it (0: none).
    pub fn draw(
        &self,
        camera: &Camera,
        cells: u32,
        structure: CellStructure,
    ) -> Result<(HdrImage, Value, f64), String> {
        let t = Instant::now();
        let (w, h) = (camera.width as usize, camera.height as usize);
        let rays = camera.ray_generator();
        let mut tests = vec![0u32; w * h];
        tests.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, n) in row.iter_mut().enumerate() {
                let ray = rays.generate(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.5);
                let (_, c) = box_node_tests(&self.bvh, &ray, |i, r| self.tris.intersect(i, r));
                *n = c.node_tests.min(u32::MAX as u64) as u32;
            }
        });
        let most = tests.iter().copied().max().unwrap_or(0);
        let total: u64 = tests.iter().map(|&n| n as u64).sum();
        let scale = ((most as f32) + 1.0).ln().max(1e-6);
        let mut img = HdrImage::new(w, h);
        for (p, &n) in img.pixels.iter_mut().zip(&tests) {
            *p = heat(((n as f32) + 1.0).ln() / scale);
        }
        let mut drawn = None;
        if cells > 0 {
            let c = self.cells(structure, cells);
            let root = self.bvh.bounds();
            let rc =
                prism_raster::RasterCamera::fitted(camera, &root, None, None).map_err(|e| e.to_string())?;
            let size = root.extent().length();
            let near = 1e-6 * if size.is_finite() { size.max(1e-3) } else { 1.0 };
            crate::cells::draw_boxes(&mut img, &rc, &c.boxes, near);
            crate::cells::draw_polygons(&mut img, &rc, &c.planes, near);
            drawn = Some(c);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let mut stats = json!({
            "kind": "cost",
            "triangles": self.tris.count(),
            "bvh_nodes": self.bvh.nodes().len(),
            "build_ms": self.build_ms,
            "max_node_tests": most,
            "mean_node_tests": total as f64 / tests.len().max(1) as f64,
            "scale": "log",
        });
        if let Some(c) = drawn {
            let mut j = json!({"depth": cells, "boxes": c.count, "structure": structure});
            if let (Value::Object(j), Value::Object(extra)) = (&mut j, c.extra) {
                j.extend(extra);
            }
            stats["cells"] = j;
        }
        Ok((img, stats, ms))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_blue_to_red() {
        assert_eq!(heat(0.0), Rgb::new(0.0, 0.0, 0.6));
        assert_eq!(heat(1.0), Rgb::new(1.0, 0.05, 0.0));
        assert_eq!(heat(2.0), heat(1.0));
        let mid = heat(0.5);
        assert!(mid.y > mid.x && mid.y > mid.z, "{mid}");
    }
}
