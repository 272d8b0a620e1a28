//! The painter's algorithm over a polygon-aligned BSP tree (sections 11.5 and 11.6).
//!
//! Every scene triangle goes into `prism_accel`'s BSP tree, which splits the triangles that
//! straddle another's plane. Walking the tree from the eye gives the pieces farthest first;
//! drawing them in that order, each overwriting what is behind it, needs no depth buffer.
//! Pieces are convex polygons in the plane of their source triangle; each corner gets its
//! weights of the source triangle's corners, so a piece is shaded exactly like the part of
//! the triangle it covers. The pieces then go through the same clipping, setup, tiles and
//! shading as the z-buffer path (tiles keep submission order, so the back-to-front order
//! holds per pixel).

use crate::camera::{Projection, RasterCamera};
use crate::clip::ClipVertex;
use crate::error::Result;
use crate::pipeline::{self, Primitives, RasterOutput, Visibility};
use crate::scene::RasterScene;
use glam::{DVec3, Vec3, Vec3A};
use prism_accel::{BspConfig, BspTree, PieceId};
use prism_core::Camera;
use std::ops::Range;
use std::time::Instant;

/// A scene's triangles in a BSP tree, ready to be painted from any viewpoint.
#[derive(Clone, Debug)]
pub struct BspPainter {
    tree: BspTree,
    /// Corners of every piece: position and weights of the source triangle's corners.
    corners: Vec<(Vec3A, Vec3)>,
    /// Each piece's range of `corners`.
    ranges: Vec<Range<u32>>,
}

impl BspPainter {
    /// Build the tree over every triangle of `scene` (each triangle is a polygon named by
    /// its index).
    pub fn new(scene: &RasterScene, config: impl Into<BspConfig>) -> BspPainter {
        let polygons: Vec<Vec<Vec3>> =
            (0..scene.triangles.len()).map(|t| scene.positions(t).map(Vec3::from).to_vec()).collect();
        let tree = BspTree::build(&polygons, config);
        let mut corners = Vec::new();
        let mut ranges = Vec::with_capacity(tree.pieces().len());
        for piece in tree.pieces() {
            let tri = scene.positions(piece.source);
            let start = corners.len() as u32;
            corners.extend(piece.vertices.iter().map(|&q| (Vec3A::from(q), weights(&tri, q.into()))));
            ranges.push(start..corners.len() as u32);
        }
        BspPainter { tree, corners, ranges }
    }

    pub fn tree(&self) -> &BspTree {
        &self.tree
    }

    /// The pieces in painter's order for `camera`, farthest first. A parallel projection's
    /// eye is at infinity behind the image, so the tree is walked by the view direction
    /// (prism_accel's traversal takes an eye point).
    pub fn order(&self, camera: &RasterCamera) -> Vec<PieceId> {
        match camera.projection {
            Projection::Perspective => self.tree.back_to_front(camera.eye().into()),
            Projection::Orthographic => back_to_front_along(&self.tree, camera.forward()),
        }
    }

    /// Paint the scene back to front as seen by `camera`, without a depth buffer.
    pub fn render(
        &self,
        scene: &RasterScene,
        camera: &Camera,
        options: &crate::RasterOptions,
    ) -> Result<RasterOutput> {
        self.render_until(scene, camera, options, None)
    }

    /// [`BspPainter::render`] that stops painting once `cancel` is raised (an interactive
    /// viewer's camera moved): the chunks and screen tiles not yet begun are skipped, and the
    /// caller, which raised the flag, throws the partial frame away.
    pub fn render_cancellable(
        &self,
        scene: &RasterScene,
        camera: &Camera,
        options: &crate::RasterOptions,
        cancel: &std::sync::atomic::AtomicBool,
    ) -> Result<RasterOutput> {
        self.render_until(scene, camera, options, Some(cancel))
    }

    fn render_until(
        &self,
        scene: &RasterScene,
        camera: &Camera,
        options: &crate::RasterOptions,
        cancel: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<RasterOutput> {
        let start = Instant::now();
        options.validate()?;
        let rc = RasterCamera::fitted(camera, &scene.bounds, options.near, options.far)?;
        let mut fan = Vec::with_capacity(self.ranges.len());
        for p in self.order(&rc) {
            let r = &self.ranges[p.0 as usize];
            for k in 1..(r.len() as u32).saturating_sub(1) {
                fan.push((p.0, k));
            }
        }
        let prims = PieceTriangles { painter: self, camera: &rc, fan };
        let mut out = pipeline::draw(scene, &rc, options, &prims, Visibility::Painter, cancel);
        out.stats.time = start.elapsed();
        Ok(out)
    }
}

/// The fan triangles of the pieces, in painter's order.
struct PieceTriangles<'a> {
    painter: &'a BspPainter,
    camera: &'a RasterCamera,
    /// (piece, k): the piece's triangle of corners 0, k, k + 1.
    fan: Vec<(u32, u32)>,
}

impl Primitives for PieceTriangles<'_> {
    type Cursor = usize;

    fn len(&self) -> usize {
        self.fan.len()
    }

    fn cursor(&self, i: usize) -> usize {
        i
    }

    #[inline]
    fn next(&self, i: &mut usize) -> ([ClipVertex; 3], u32) {
        let (p, k) = self.fan[*i];
        *i += 1;
        let start = self.painter.ranges[p as usize].start;
        let corner = |j: u32| {
            let (pos, bary) = self.painter.corners[(start + j) as usize];
            ClipVertex { pos: self.camera.to_clip(pos), bary }
        };
        let source = self.painter.tree.piece(PieceId(p)).source as u32;
        ([corner(0), corner(k), corner(k + 1)], source)
    }
}

/// Weights of `tri`'s corners at `q` (a point of its plane), exactly a unit vector at a
/// corner, otherwise solved in f64 in the plane.
fn weights(tri: &[Vec3A; 3], q: Vec3A) -> Vec3 {
    if let Some(k) = tri.iter().position(|&c| c == q) {
        let mut b = Vec3::ZERO;
        b[k] = 1.0;
        return b;
    }
    let d = |v: Vec3A| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
    let (e1, e2, r) = (d(tri[1]) - d(tri[0]), d(tri[2]) - d(tri[0]), d(q) - d(tri[0]));
    let (a, b, c) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (r1, r2) = (r.dot(e1), r.dot(e2));
    let det = a * c - b * b;
    if det <= 0.0 {
        return Vec3::new(1.0, 0.0, 0.0);
    }
    let b1 = (c * r1 - b * r2) / det;
    let b2 = (a * r2 - b * r1) / det;
    Vec3::new((1.0 - b1 - b2) as f32, b1 as f32, b2 as f32)
}

/// Section 11.6's traversal for an eye at infinity opposite `forward`: at each node the side
/// away from the eye first, then the node's polygons, then the eye's side.
fn back_to_front_along(tree: &BspTree, forward: Vec3A) -> Vec<PieceId> {
    enum Item {
        Visit(usize),
        Draw(usize),
    }
    let nodes = tree.nodes();
    let mut out = Vec::with_capacity(tree.pieces().len());
    let mut stack: Vec<Item> = tree.root().map(Item::Visit).into_iter().collect();
    while let Some(item) = stack.pop() {
        match item {
            Item::Draw(n) => out.extend(nodes[n].pieces.iter()),
            Item::Visit(n) => {
                let node = &nodes[n];
                let eye_in_front = node.plane.normal.dot(-forward) > 0.0;
                let (far, near) =
                    if eye_in_front { (node.back, node.front) } else { (node.front, node.back) };
                stack.extend(near.map(Item::Visit));
                stack.push(Item::Draw(n));
                stack.extend(far.map(Item::Visit));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_reproduce_points_and_corners() {
        let tri = [Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(0.0, 2.0, 0.0), Vec3A::new(0.0, 0.0, 3.0)];
        assert_eq!(weights(&tri, tri[1]), Vec3::Y);
        let b = Vec3::new(0.2, 0.3, 0.5);
        let q = tri[0] * b.x + tri[1] * b.y + tri[2] * b.z;
        assert!((weights(&tri, q) - b).length() < 1e-6);
    }

    #[test]
    fn directional_order_puts_far_pieces_first() {
        // Three parallel squares at z = 0, -1, -2 facing +z, seen along -z.
        let sq = |z: f32| {
            vec![
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(-1.0, 1.0, z),
            ]
        };
        let tree = BspTree::build(&[sq(-1.0), sq(0.0), sq(-2.0)], prism_accel::SplitChoice::First);
        let name = |o: Vec<PieceId>| o.iter().map(|&p| tree.piece(p).name.clone()).collect::<Vec<_>>();
        assert_eq!(name(back_to_front_along(&tree, Vec3A::NEG_Z)), ["C", "A", "B"]);
        assert_eq!(name(back_to_front_along(&tree, Vec3A::Z)), ["B", "A", "C"]);
        assert_eq!(
            name(back_to_front_along(&tree, Vec3A::NEG_Z)),
            name(tree.back_to_front(Vec3::new(0.0, 0.0, 50.0)))
        );
    }
}
