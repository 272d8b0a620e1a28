//! A bounding volume hierarchy over the scene's objects (section 11.3), for culling whole
//! groups of objects at once.
//!
//! prism-accel's BVH is built for rays over primitives; culling wants per-node object and
//! triangle counts (to report what a culled node removed) and front-to-back and frustum
//! walks, so this small tree over object boxes is built here: median splits on the longest
//! axis, depth-first, the left child right after its parent.

use super::frustum::{self, ALL_PLANES};
use glam::Vec3A;
use prism_accel::Frustum;
use prism_core::{Aabb, Ray};

/// Objects per leaf at most.
const LEAF: usize = 2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    pub bounds: Aabb,
    /// Leaf: the first of its objects in [`ObjectBvh::objects`]; interior: the right child.
    pub index: u32,
    /// Objects in a leaf; 0 for an interior node.
    pub count: u32,
    /// Objects and triangles in the subtree.
    pub objects: u32,
    pub triangles: u64,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

#[derive(Clone, Debug, Default)]
pub struct ObjectBvh {
    pub nodes: Vec<Node>,
    /// Object ids in leaf order.
    pub objects: Vec<u32>,
}

impl ObjectBvh {
    /// Build over `bounds[i]` (object i) with `triangles[i]` triangles; objects with empty
    /// boxes are left out (they have nothing to draw).
    pub fn build(bounds: &[Aabb], triangles: &[u32]) -> ObjectBvh {
        let mut ids: Vec<u32> =
            (0..bounds.len() as u32).filter(|&i| !bounds[i as usize].is_empty()).collect();
        let mut bvh =
            ObjectBvh { nodes: Vec::with_capacity(2 * ids.len()), objects: Vec::with_capacity(ids.len()) };
        if !ids.is_empty() {
            bvh.split(bounds, triangles, &mut ids);
        }
        bvh
    }

    fn split(&mut self, bounds: &[Aabb], triangles: &[u32], ids: &mut [u32]) -> usize {
        let me = self.nodes.len();
        let b = ids.iter().fold(Aabb::EMPTY, |b, &i| b.union(bounds[i as usize]));
        let tris = ids.iter().map(|&i| triangles[i as usize] as u64).sum();
        self.nodes.push(Node { bounds: b, index: 0, count: 0, objects: ids.len() as u32, triangles: tris });
        if ids.len() <= LEAF {
            self.nodes[me].index = self.objects.len() as u32;
            self.nodes[me].count = ids.len() as u32;
            self.objects.extend_from_slice(ids);
            return me;
        }
        let c = ids.iter().fold(Aabb::EMPTY, |c, &i| c.union_point(bounds[i as usize].center()));
        let e = c.extent();
        let axis = if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        };
        let mid = ids.len() / 2;
        ids.select_nth_unstable_by(mid, |&a, &b| {
            let (ca, cb) = (bounds[a as usize].center()[axis], bounds[b as usize].center()[axis]);
            ca.total_cmp(&cb).then(a.cmp(&b))
        });
        let (left, right) = ids.split_at_mut(mid);
        self.split(bounds, triangles, left);
        let r = self.split(bounds, triangles, right);
        self.nodes[me].index = r as u32;
        me
    }

    /// The objects of a leaf.
    pub fn leaf(&self, n: &Node) -> &[u32] {
        &self.objects[n.index as usize..(n.index + n.count) as usize]
    }

    /// Children of interior node `i`.
    pub fn children(&self, i: usize) -> (usize, usize) {
        (i + 1, self.nodes[i].index as usize)
    }

    /// Hierarchical frustum culling with plane masking: the objects (boxes `bounds`, as
    /// built) in view, sorted, and how many nodes were visited.
    pub fn frustum_cull(&self, f: &Frustum, bounds: &[Aabb], out: &mut Vec<u32>) -> usize {
        out.clear();
        let mut visited = 0;
        let mut stack = vec![(0usize, ALL_PLANES)];
        while let Some((i, mask)) = stack.pop() {
            if self.nodes.is_empty() {
                break;
            }
            visited += 1;
            let node = &self.nodes[i];
            let Some(mask) = (if mask == 0 { Some(0) } else { frustum::classify(f, &node.bounds, mask) })
            else {
                continue;
            };
            if node.is_leaf() {
                let inside =
                    |&&o: &&u32| mask == 0 || frustum::classify(f, &bounds[o as usize], mask).is_some();
                out.extend(self.leaf(node).iter().filter(inside));
            } else {
                let (l, r) = self.children(i);
                stack.push((r, mask));
                stack.push((l, mask));
            }
        }
        out.sort_unstable();
        visited
    }

    /// Every object whose box (`bounds`, as built) `ray` enters before `t_max`.
    pub fn along_ray(
        &self,
        bounds: &[Aabb],
        ray: &Ray,
        t_max: f32,
        stack: &mut Vec<u32>,
        mut hit: impl FnMut(u32),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = ray.dir.recip();
        let r = Ray { t_max, ..*ray };
        stack.clear();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            if node.bounds.intersect(&r, inv).is_none() {
                continue;
            }
            if node.is_leaf() {
                for &o in self.leaf(node) {
                    if bounds[o as usize].intersect(&r, inv).is_some() {
                        hit(o);
                    }
                }
            } else {
                let (l, rr) = self.children(i as usize);
                stack.push(rr as u32);
                stack.push(l as u32);
            }
        }
    }
}

/// Distance from `p` to box `b` squared (0 inside): the front-to-back key.
#[inline]
pub fn distance2(b: &Aabb, p: Vec3A) -> f32 {
    (p.clamp(b.min, b.max) - p).length_squared()
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::Sampler;

    fn boxes(n: u32) -> Vec<Aabb> {
        (0..n)
            .map(|i| {
                let mut s = Sampler::new(3, i as u64, 0);
                let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 50.0;
                Aabb::new(c, c + Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 3.0)
            })
            .collect()
    }

    #[test]
    fn every_object_is_in_one_leaf_and_counts_add_up() {
        let b = boxes(101);
        let tris: Vec<u32> = (0..101).collect();
        let bvh = ObjectBvh::build(&b, &tris);
        let mut seen = bvh.objects.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..101).collect::<Vec<u32>>());
        for (i, n) in bvh.nodes.iter().enumerate() {
            if n.is_leaf() {
                assert!(bvh.leaf(n).iter().all(|&o| n.bounds.contains(b[o as usize].min)));
                assert_eq!(n.objects, n.count);
            } else {
                let (l, r) = bvh.children(i);
                assert_eq!(n.objects, bvh.nodes[l].objects + bvh.nodes[r].objects);
                assert_eq!(n.triangles, bvh.nodes[l].triangles + bvh.nodes[r].triangles);
            }
        }
        assert_eq!(bvh.nodes[0].triangles, (0..101u64).sum::<u64>());
    }

    #[test]
    fn rays_find_every_box_they_enter_before_the_limit() {
        let b = boxes(200);
        let bvh = ObjectBvh::build(&b, &[1; 200]);
        let mut stack = Vec::new();
        for k in 0..50 {
            let mut s = Sampler::new(9, k, 0);
            let o = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 50.0;
            let ray = Ray::new(o, Vec3A::new(s.next_f32() - 0.5, s.next_f32() - 0.5, s.next_f32() - 0.5));
            let mut got = Vec::new();
            bvh.along_ray(&b, &ray, 30.0, &mut stack, |o| got.push(o));
            got.sort_unstable();
            let r = Ray { t_max: 30.0, ..ray };
            let want: Vec<u32> =
                (0..200).filter(|&i| b[i as usize].intersect(&r, ray.dir.recip()).is_some()).collect();
            assert_eq!(got, want);
        }
    }
}
