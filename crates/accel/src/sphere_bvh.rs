//! A bounding-sphere hierarchy (section 11.3 of the notes, Figure 43): the binary SAH tree's
//! topology with every node bounded by a sphere instead of a box.
//!
//! A sphere is the cheapest volume to test a ray against (one dot product and a
//! discriminant, no divisions), but it fits boxes and thin objects loosely, so rays enter
//! more nodes: [`SphereBvh::closest_hit_counted`] and [`box_node_tests`] count node tests on
//! both trees for the comparison.
//!
//! Leaf spheres enclose the corners of their primitives' boxes (Ritter's approximation);
//! interior spheres are the smaller of the sphere merging the two child spheres and the
//! sphere around the node's box. Every radius is the largest distance from the chosen
//! centre to what it must contain, plus a little, so containment survives rounding.

use crate::build::MAX_DEPTH;
use crate::bvh::Bvh;
use crate::ordered::{self, BinaryNode};
use crate::query::{IndexStats, Primitives, Region, SpatialIndex, sort_hits};
use crate::wide::{widen_max, widen_min};
use bytemuck::{Pod, Zeroable};
use glam::Vec3A;
use prism_core::{Aabb, Ray};

/// One node: its sphere, then the binary tree's child/leaf fields (as in [`crate::BvhNode`]:
/// the left child follows the node; `index` is the right child's offset or the leaf's first
/// primitive; `meta` is `count << 2` for a leaf, else the split axis).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SphereNode {
    pub center: [f32; 3],
    pub radius: f32,
    index: u32,
    meta: u32,
}

const _: () = assert!(size_of::<SphereNode>() == 24);

impl SphereNode {
    #[inline]
    pub fn center(&self) -> Vec3A {
        Vec3A::from_array(self.center)
    }

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.meta >= 4
    }

    /// A leaf's range in [`SphereBvh::prim_indices`].
    #[inline]
    pub fn prim_range(&self) -> std::ops::Range<usize> {
        let first = self.index as usize;
        first..first + (self.meta >> 2) as usize
    }

    /// An interior node's right child is at `own index + right_offset()`.
    #[inline]
    pub fn right_offset(&self) -> u32 {
        self.index
    }

    /// The ray's entry distance into the sphere within `[t_min, t_max]`, if it meets it.
    ///
    /// The discriminant is taken as `r^2 - |oc - b d|^2` (the squared distance from the
    /// centre to the line), which keeps its digits for far or small spheres; the radius is
    /// padded by the rounding of `oc`, so the test never misses a point inside the sphere.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        let oc = self.center() - ray.origin;
        let b = oc.dot(ray.dir);
        let r = self.radius + (oc.abs().max_element() + self.radius) * 4e-6;
        let perp2 = (oc - ray.dir * b).length_squared();
        let disc = r * r - perp2;
        // (NaN from a degenerate ray fails this too.)
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let h = disc.sqrt();
        let enter = (b - h).max(t_min);
        (enter <= (b + h).min(t_max)).then_some(enter)
    }

    /// Whether the sphere may meet `region` (never false when a box inside it does).
    fn may_overlap(&self, region: &Region) -> bool {
        let c = self.center();
        let r = self.radius * (1.0 + 1e-5) + c.abs().max_element() * 1e-6;
        match region {
            Region::Box(b) => (c.clamp(b.min, b.max) - c).length_squared() <= r * r,
            Region::Sphere { center, radius } => (*center - c).length() <= r + radius * (1.0 + 1e-6),
            Region::Frustum(f) => f.planes.iter().all(|&(n, d)| n.dot(c) + d >= -r * (1.0 + 1e-5)),
        }
    }

    /// A lower bound on the distance from `eye` to anything inside.
    fn distance(&self, eye: Vec3A) -> f32 {
        let d = (eye - self.center()).length() - self.radius;
        (d - 1e-5 * (1.0 + d.abs() + self.radius)).max(0.0)
    }
}

/// Node-test counts of one traversal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalCounts {
    /// Bounding volumes tested against the ray.
    pub node_tests: u64,
    /// Primitives tested.
    pub prim_tests: u64,
}

impl std::ops::AddAssign for TraversalCounts {
    fn add_assign(&mut self, o: Self) {
        self.node_tests += o.node_tests;
        self.prim_tests += o.prim_tests;
    }
}

/// A binary hierarchy of bounding spheres over primitives known by their boxes.
#[derive(Clone, Debug, Default)]
pub struct SphereBvh {
    nodes: Vec<SphereNode>,
    prim_indices: Vec<u32>,
}

/// A sphere through a centre and a radius covering `points` (with a little padding).
fn cover(center: Vec3A, points: impl Iterator<Item = (Vec3A, f32)>) -> (Vec3A, f32) {
    let r = points.map(|(p, pr)| (p - center).length() + pr).fold(0.0f32, f32::max);
    (center, r * (1.0 + 4.0 * f32::EPSILON) + center.abs().max_element() * f32::EPSILON)
}

fn corners(b: &Aabb) -> impl Iterator<Item = Vec3A> + '_ {
    (0..8).map(move |i| {
        Vec3A::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        )
    })
}

/// Ritter's bounding sphere of `points` (a pass for a diameter, a pass to grow), with the
/// radius then recomputed from the final centre.
fn ritter(points: &[Vec3A]) -> (Vec3A, f32) {
    let far = |from: Vec3A| {
        points
            .iter()
            .copied()
            .max_by(|a, b| (*a - from).length_squared().total_cmp(&(*b - from).length_squared()))
    };
    let Some(y) = far(points[0]) else { return (Vec3A::ZERO, 0.0) };
    let z = far(y).unwrap_or(y);
    let (mut c, mut r) = ((y + z) * 0.5, (z - y).length() * 0.5);
    for &p in points {
        let d = (p - c).length();
        if d > r {
            let nr = (r + d) * 0.5;
            c += (p - c) * ((nr - r) / d);
            r = nr;
        }
    }
    cover(c, points.iter().map(|&p| (p, 0.0)))
}

/// The sphere around a box: centre and half diagonal.
fn box_sphere(b: &Aabb) -> (Vec3A, f32) {
    let c = b.center();
    cover(c, corners(b).map(|p| (p, 0.0)))
}

/// The smallest sphere around two spheres.
fn merge(a: (Vec3A, f32), b: (Vec3A, f32)) -> (Vec3A, f32) {
    let d = (b.0 - a.0).length();
    if d + b.1 <= a.1 {
        return a;
    }
    if d + a.1 <= b.1 {
        return b;
    }
    let r = (d + a.1 + b.1) * 0.5;
    let c = a.0 + (b.0 - a.0) * ((r - a.1) / d);
    cover(c, [a, b].into_iter())
}

impl SphereBvh {
    /// Build the binary SAH tree over the boxes and bound its nodes by spheres.
    pub fn build(bounds: &[Aabb]) -> SphereBvh {
        Self::from_bvh(&Bvh::build(bounds), bounds)
    }

    /// Spheres over `bvh`'s topology; `bounds` are the primitive boxes it was built from.
    pub fn from_bvh(bvh: &Bvh, bounds: &[Aabb]) -> SphereBvh {
        let bin = bvh.nodes();
        let ids = bvh.prim_indices();
        let mut nodes = vec![SphereNode::zeroed(); bin.len()];
        let mut pts = Vec::new();
        // Children follow their parent: a reverse sweep sees them first.
        for i in (0..bin.len()).rev() {
            let n = &bin[i];
            let boxed = box_sphere(&n.bounds());
            let (c, r) = if n.is_leaf() {
                pts.clear();
                pts.extend(ids[n.prim_range()].iter().flat_map(|&p| corners(&bounds[p as usize])));
                let rit = ritter(&pts);
                if rit.1 < boxed.1 { rit } else { boxed }
            } else {
                let (l, r) = (&nodes[i + 1], &nodes[i + n.right_offset() as usize]);
                let m = merge((l.center(), l.radius), (r.center(), r.radius));
                if m.1 < boxed.1 { m } else { boxed }
            };
            let (index, meta) = if n.is_leaf() {
                (n.prim_range().start as u32, n.prim_count() << 2)
            } else {
                (n.right_offset(), n.axis())
            };
            nodes[i] = SphereNode { center: c.to_array(), radius: r, index, meta };
        }
        SphereBvh { nodes, prim_indices: ids.to_vec() }
    }

    pub fn nodes(&self) -> &[SphereNode] {
        &self.nodes
    }

    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The nearest hit `(primitive, t)`, with the contract of [`Bvh::closest_hit`].
    #[inline]
    pub fn closest_hit<F>(&self, ray: &Ray, test: F) -> Option<(u32, f32)>
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        self.closest_hit_counted(ray, test).0
    }

    /// [`SphereBvh::closest_hit`], also counting sphere and primitive tests.
    pub fn closest_hit_counted<F>(&self, ray: &Ray, test: F) -> (Option<(u32, f32)>, TraversalCounts)
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        let mut counts = TraversalCounts::default();
        let hit = ordered::closest_hit(&self.nodes, &self.prim_indices, ray, test, &mut counts);
        (hit, counts)
    }

    /// Whether anything is hit in the ray's interval; stops at the first hit.
    pub fn any_hit<F>(&self, ray: &Ray, mut test: F) -> bool
    where
        F: FnMut(u32, &Ray) -> bool,
    {
        let s = ray.origin.abs().max_element();
        let (t_min, t_max) = (widen_min(ray.t_min, s), widen_max(ray.t_max, s));
        let mut found = false;
        self.walk(
            |n| n.intersect(ray, t_min, t_max).is_some(),
            |p| {
                found = test(p, ray);
                found
            },
        );
        found
    }

    /// Visit the primitives of every leaf whose sphere `enter` accepts, until `leaf`
    /// returns true.
    fn walk(&self, mut enter: impl FnMut(&SphereNode) -> bool, mut leaf: impl FnMut(u32) -> bool) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0u32; MAX_DEPTH + 1];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let i = stack[sp] as usize;
            let node = &self.nodes[i];
            if !enter(node) {
                continue;
            }
            if node.is_leaf() {
                for &p in &self.prim_indices[node.prim_range()] {
                    if leaf(p) {
                        return;
                    }
                }
            } else {
                stack[sp] = (i + node.right_offset() as usize) as u32;
                stack[sp + 1] = (i + 1) as u32;
                sp += 2;
            }
        }
    }
}

/// The binary box BVH's closest-hit traversal (the algorithm of [`Bvh::closest_hit`]) with
/// counters, for comparing node tests with [`SphereBvh::closest_hit_counted`] on the same
/// topology. Returns the same answer as [`Bvh::closest_hit`].
pub fn box_node_tests<F>(bvh: &Bvh, ray: &Ray, test: F) -> (Option<(u32, f32)>, TraversalCounts)
where
    F: FnMut(u32, &Ray) -> Option<f32>,
{
    let mut counts = TraversalCounts::default();
    let hit = ordered::closest_hit(bvh.nodes(), bvh.prim_indices(), ray, test, &mut counts);
    (hit, counts)
}

impl BinaryNode for SphereNode {
    #[inline(always)]
    fn layout(&self) -> Result<std::ops::Range<usize>, u32> {
        if self.is_leaf() { Ok(self.prim_range()) } else { Err(self.right_offset()) }
    }

    #[inline(always)]
    fn enter(&self, ray: &Ray, _: Vec3A) -> Option<f32> {
        self.intersect(ray, ray.t_min, ray.t_max)
    }
}

impl SpatialIndex for SphereBvh {
    #[inline]
    fn closest_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> Option<(u32, f32)> {
        SphereBvh::closest_hit(self, ray, |i, r| prims.intersect(i, r))
    }

    #[inline]
    fn any_hit<P: Primitives>(&self, prims: &P, ray: &Ray) -> bool {
        SphereBvh::any_hit(self, ray, |i, r| prims.intersect(i, r).is_some())
    }

    fn all_hits<P: Primitives>(&self, prims: &P, ray: &Ray, out: &mut Vec<(u32, f32)>) {
        out.clear();
        let s = ray.origin.abs().max_element();
        let t_min = ray.t_min - 1e-5 * (1.0 + ray.t_min.abs() + s);
        let t_max = ray.t_max + 1e-5 * (1.0 + ray.t_max.abs() + s);
        self.walk(
            |n| n.intersect(ray, t_min, t_max).is_some(),
            |p| {
                if let Some(t) = prims.intersect(p, ray) {
                    out.push((p, t));
                }
                false
            },
        );
        sort_hits(out);
    }

    fn find_in<P: Primitives>(&self, prims: &P, region: &Region, out: &mut Vec<u32>) {
        out.clear();
        self.walk(
            |n| n.may_overlap(region),
            |p| {
                if prims.overlaps(p, region) {
                    out.push(p);
                }
                false
            },
        );
        out.sort_unstable();
    }

    fn front_to_back<P: Primitives>(&self, prims: &P, eye: Vec3A, out: &mut Vec<u32>) {
        use crate::query::box_distance;
        use crate::wide::Key;
        use std::cmp::Reverse;
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        // Best-first: a sphere contains its primitives' boxes, so its (lowered) distance is
        // a lower bound and the order is exact. At equal keys nodes open before primitives
        // are emitted (keys clamp to 0 around the eye), and primitives come out by id.
        const NODE: u8 = 0;
        const PRIM: u8 = 1;
        let mut heap = std::collections::BinaryHeap::new();
        heap.push(Reverse((Key(self.nodes[0].distance(eye)), NODE, 0u32)));
        while let Some(Reverse((_, kind, i))) = heap.pop() {
            if kind == PRIM {
                out.push(i);
                continue;
            }
            let node = &self.nodes[i as usize];
            if node.is_leaf() {
                for &p in &self.prim_indices[node.prim_range()] {
                    heap.push(Reverse((Key(box_distance(&prims.bounds(p), eye)), PRIM, p)));
                }
            } else {
                for c in [i as usize + 1, i as usize + node.right_offset() as usize] {
                    heap.push(Reverse((Key(self.nodes[c].distance(eye)), NODE, c as u32)));
                }
            }
        }
    }

    fn index_stats(&self) -> IndexStats {
        let mut depth = vec![0u32; self.nodes.len()];
        let (mut leaves, mut max_depth) = (0, 0);
        for (i, n) in self.nodes.iter().enumerate() {
            max_depth = max_depth.max(depth[i]);
            if n.is_leaf() {
                leaves += 1;
            } else {
                depth[i + 1] = depth[i] + 1;
                depth[i + n.right_offset() as usize] = depth[i] + 1;
            }
        }
        IndexStats {
            nodes: self.nodes.len(),
            leaves,
            max_depth,
            bytes: self.nodes.len() * size_of::<SphereNode>() + self.prim_indices.len() * 4,
            references: self.prim_indices.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_contain_their_contents() {
        let mut s = prism_core::sampling::Sampler::new(5, 0, 0);
        let bounds: Vec<Aabb> = (0..3000)
            .map(|i| {
                let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 100.0 - 50.0;
                let h =
                    Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * if i % 7 == 0 { 5.0 } else { 0.5 };
                Aabb::new(c - h, c + h)
            })
            .collect();
        let bvh = Bvh::build(&bounds);
        let sb = SphereBvh::from_bvh(&bvh, &bounds);
        let within = |n: &SphereNode, p: Vec3A| (p - n.center()).length() <= n.radius;
        // Never looser than the sphere around the node's box (it is one of the candidates).
        for (i, n) in sb.nodes().iter().enumerate() {
            let b = bvh.nodes()[i].bounds();
            assert!(n.radius <= b.extent().length() * 0.5 * (1.0 + 1e-5) + 1e-4, "node {i}");
        }
        // Depth-first with the path of ancestors: every leaf's boxes lie in all of them.
        let mut stack = vec![(0usize, vec![])];
        while let Some((i, mut path)) = stack.pop() {
            let n = &sb.nodes()[i];
            path.push(i);
            if n.is_leaf() {
                for &p in &sb.prim_indices()[n.prim_range()] {
                    for &a in &path {
                        assert!(corners(&bounds[p as usize]).all(|c| within(&sb.nodes()[a], c)));
                    }
                }
            } else {
                stack.push((i + 1, path.clone()));
                stack.push((i + n.right_offset() as usize, path));
            }
        }
    }
}
