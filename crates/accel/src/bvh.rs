//! The binary BVH: construction entry point, ray queries, refitting and statistics.

use crate::build::{self, MAX_DEPTH, TRAVERSAL_COST, area64, is_valid};
use crate::node::BvhNode;
use crate::ordered;
use crate::sphere_bvh::TraversalCounts;
use prism_core::{Aabb, Ray};

/// A bounding volume hierarchy over primitives known only by their boxes.
///
/// Nodes are stored depth-first (a node's left child follows it), so a traversal mostly walks
/// forward in memory. Primitive ids are positions in the `bounds` slice given to
/// [`Bvh::build`]; primitives with empty, NaN or infinite boxes are left out of the tree
/// (keep unbounded shapes such as planes in a separate list).
#[derive(Clone, Default)]
pub struct Bvh {
    nodes: Vec<BvhNode>,
    prim_indices: Vec<u32>,
    /// Length of the slice it was built from, which [`Bvh::refit`] must match.
    prim_count: usize,
}

/// Size and quality figures of a built tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    /// Depth of the deepest node; the root has depth 0.
    pub max_depth: u32,
    /// Expected cost of a random ray by the surface-area heuristic, in primitive tests
    /// (interior nodes weigh 1): compare trees, not absolute numbers.
    pub sah_cost: f32,
    /// Memory of the node and primitive-index arrays.
    pub bytes: usize,
}

/// Widening of the ray interval for box tests only, relative to the distances and origin
/// coordinates involved. Box entry distances and the caller's hit distances are rounded
/// differently; without the margin a box whose entry lies on the current best hit could be
/// culled by an ulp and a tie with a lower id missed.
const BOX_MARGIN: f32 = 1.0 / 262_144.0;

/// The ray used against boxes: `ray` with its interval widened by [`BOX_MARGIN`].
#[inline]
fn box_ray(ray: &Ray, origin_scale: f32) -> Ray {
    Ray {
        t_min: ray.t_min - (ray.t_min.abs() + origin_scale) * BOX_MARGIN,
        t_max: ray.t_max + (ray.t_max.abs() + origin_scale) * BOX_MARGIN,
        ..*ray
    }
}

impl Bvh {
    /// Build over one box per primitive (primitive `i` is `bounds[i]`), using box centres as
    /// centroids. Large inputs are built in parallel on the rayon pool.
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let (nodes, prim_indices) = build::build(bounds);
        Bvh { nodes, prim_indices, prim_count: bounds.len() }
    }

    /// The depth-first node array; node 0 is the root (empty when nothing is in the tree).
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// Primitive ids in leaf order: a leaf covers `prim_indices()[node.prim_range()]`.
    pub fn prim_indices(&self) -> &[u32] {
        &self.prim_indices
    }

    /// Whether the tree holds no primitive (every query then misses).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The box around everything in the tree ([`Aabb::EMPTY`] if nothing).
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, BvhNode::bounds)
    }

    /// The nearest hit: `(primitive, t)`.
    ///
    /// `test(prim, ray)` must return the primitive's hit distance within
    /// `ray.t_min..=ray.t_max`, or `None`. The ray it is given has `t_max` shrunk to the best
    /// hit so far, so it can reject farther hits early. Children are visited nearer first
    /// (by box entry distance) and subtrees beyond the best hit are skipped. Exact ties go to
    /// the lowest primitive id whenever the test's rounding stays within the box margin
    /// (about 2^-18 of the distances involved), so the answer rarely depends on tree shape.
    #[inline]
    pub fn closest_hit<F>(&self, ray: &Ray, test: F) -> Option<(u32, f32)>
    where
        F: FnMut(u32, &Ray) -> Option<f32>,
    {
        ordered::closest_hit(&self.nodes, &self.prim_indices, ray, test, &mut TraversalCounts::default())
    }

    /// Whether anything is hit in the ray's interval; stops at the first hit (shadow rays).
    ///
    /// `test(prim, ray)` must say whether the primitive is hit within `ray.t_min..=ray.t_max`.
    /// Children are visited in the ray's direction along the node's split axis, which is
    /// free and as good as any order when any hit will do.
    #[inline]
    pub fn any_hit<F>(&self, ray: &Ray, mut test: F) -> bool
    where
        F: FnMut(u32, &Ray) -> bool,
    {
        let Some(root) = self.nodes.first() else { return false };
        let inv_dir = ray.dir.recip();
        let bray = box_ray(ray, ray.origin.abs().max_element());
        if root.bounds().intersect(&bray, inv_dir).is_none() {
            return false;
        }
        let negative = [ray.dir.x < 0.0, ray.dir.y < 0.0, ray.dir.z < 0.0];
        let mut stack = [0u32; MAX_DEPTH];
        let mut sp = 0;
        let mut idx = 0;
        loop {
            let node = &self.nodes[idx];
            if node.is_leaf() {
                if self.prim_indices[node.prim_range()].iter().any(|&p| test(p, ray)) {
                    return true;
                }
            } else {
                let (mut a, mut b) = (idx + 1, idx + node.right_offset() as usize);
                if negative[node.axis() as usize] {
                    std::mem::swap(&mut a, &mut b);
                }
                let ha = self.nodes[a].bounds().intersect(&bray, inv_dir).is_some();
                let hb = self.nodes[b].bounds().intersect(&bray, inv_dir).is_some();
                if ha {
                    if hb {
                        stack[sp] = b as u32;
                        sp += 1;
                    }
                    idx = a;
                    continue;
                }
                if hb {
                    idx = b;
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            idx = stack[sp] as usize;
        }
    }

    /// Recompute every node box from new primitive boxes, keeping the tree's shape: much
    /// cheaper than a rebuild for animated primitives that move coherently, but the tree
    /// degrades as they drift from where it was built.
    ///
    /// Primitives left out at build time stay out; a primitive whose new box is invalid is
    /// ignored by the bounds (it stays in its leaf, and queries may still test it).
    ///
    /// # Panics
    /// If `bounds` does not have one box per primitive of the build.
    pub fn refit(&mut self, bounds: &[Aabb]) {
        assert_eq!(bounds.len(), self.prim_count, "refit needs one box per primitive of the build");
        // Children come after their parent, so a reverse sweep sees them first.
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            let b = if node.is_leaf() {
                self.prim_indices[node.prim_range()]
                    .iter()
                    .map(|&p| bounds[p as usize])
                    .filter(is_valid)
                    .fold(Aabb::EMPTY, Aabb::union)
            } else {
                self.nodes[i + 1].bounds().union(self.nodes[i + node.right_offset() as usize].bounds())
            };
            self.nodes[i].set_bounds(b);
        }
    }

    pub fn stats(&self) -> BvhStats {
        let bytes = self.nodes.len() * size_of::<BvhNode>() + self.prim_indices.len() * size_of::<u32>();
        let mut depth = vec![0u32; self.nodes.len()];
        let (mut leaves, mut max_depth, mut cost) = (0, 0, 0.0f64);
        for (i, node) in self.nodes.iter().enumerate() {
            max_depth = max_depth.max(depth[i]);
            let area = area64(&node.bounds());
            if node.is_leaf() {
                leaves += 1;
                cost += area * node.prim_count() as f64;
            } else {
                cost += area * TRAVERSAL_COST;
                depth[i + 1] = depth[i] + 1;
                depth[i + node.right_offset() as usize] = depth[i] + 1;
            }
        }
        let root_area = area64(&self.bounds());
        let sah_cost = if root_area > 0.0 { cost / root_area } else { 0.0 } as f32;
        BvhStats { nodes: self.nodes.len(), leaves, max_depth, sah_cost, bytes }
    }
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bvh").field("prims", &self.prim_indices.len()).field("stats", &self.stats()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::MAX_LEAF;
    use glam::Vec3A;

    /// Check the structural invariants: every valid primitive in exactly one leaf, boxes
    /// nested, children after parents, depth within the stack, leaves within the limit.
    pub(crate) fn check(bvh: &Bvh, bounds: &[Aabb]) {
        let valid = bounds.iter().filter(|b| is_valid(b)).count();
        assert_eq!(bvh.prim_indices.len(), valid);
        let mut seen = vec![false; bounds.len()];
        for &p in &bvh.prim_indices {
            assert!(is_valid(&bounds[p as usize]) && !std::mem::replace(&mut seen[p as usize], true));
        }
        if valid == 0 {
            assert!(bvh.nodes.is_empty());
            return;
        }
        let contains = |outer: &Aabb, inner: &Aabb| {
            inner.is_empty() || (outer.min.cmple(inner.min).all() && outer.max.cmpge(inner.max).all())
        };
        let mut covered = 0;
        let mut reached = vec![false; bvh.nodes.len()];
        reached[0] = true;
        let st = bvh.stats();
        assert!(st.max_depth < MAX_DEPTH as u32);
        for (i, n) in bvh.nodes.iter().enumerate() {
            assert!(reached[i], "node {i} is nobody's child");
            let b = n.bounds();
            if n.is_leaf() {
                assert!(n.prim_count() as usize <= MAX_LEAF);
                assert_eq!(n.prim_range().start, covered, "leaves must cover the index array in order");
                covered = n.prim_range().end;
                for &p in &bvh.prim_indices[n.prim_range()] {
                    assert!(contains(&b, &bounds[p as usize]));
                }
            } else {
                let r = i + n.right_offset() as usize;
                assert!(r > i + 1 && r < bvh.nodes.len());
                assert!(!reached[i + 1] && !reached[r]);
                reached[i + 1] = true;
                reached[r] = true;
                assert!(contains(&b, &bvh.nodes[i + 1].bounds()) && contains(&b, &bvh.nodes[r].bounds()));
            }
        }
        assert_eq!(covered, valid);
        assert_eq!(st.nodes, 2 * st.leaves - 1);
    }

    fn boxes(seed: u64, n: usize) -> Vec<Aabb> {
        let mut s = prism_core::sampling::Sampler::new(seed, 0, 0);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0;
                let h = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 0.2;
                Aabb::new(c - h, c + h)
            })
            .collect()
    }

    #[test]
    fn structure_of_random_trees() {
        for (seed, n) in [(1, 2), (2, 7), (3, 9), (4, 100), (5, 5000), (6, 20_000)] {
            let b = boxes(seed, n);
            let bvh = Bvh::build(&b);
            check(&bvh, &b);
            // Parallel construction is deterministic.
            assert_eq!(bvh.nodes, Bvh::build(&b).nodes);
            assert_eq!(bvh.prim_indices, Bvh::build(&b).prim_indices);
        }
    }

    #[test]
    fn degenerate_inputs_keep_the_invariants() {
        let unit = Aabb::new(Vec3A::ZERO, Vec3A::ONE);
        let nan = Aabb { min: Vec3A::splat(f32::NAN), max: Vec3A::ONE };
        let inf = Aabb { min: Vec3A::splat(f32::NEG_INFINITY), max: Vec3A::ONE };
        let point = Aabb::new(Vec3A::splat(2.0), Vec3A::splat(2.0));
        let huge = Aabb::new(Vec3A::splat(-f32::MAX), Vec3A::splat(f32::MAX));
        let cases: Vec<Vec<Aabb>> = vec![
            vec![],
            vec![unit],
            vec![Aabb::EMPTY],
            vec![nan, inf, Aabb::EMPTY],
            vec![unit; 1000],
            vec![point; 100_000],
            vec![huge, unit, nan, point, huge],
            (0..300).map(|i| if i % 3 == 0 { nan } else { unit }).collect(),
            // All centroids on one line, identical along two axes.
            (0..500)
                .map(|i| Aabb::new(Vec3A::new(i as f32, 0.0, 0.0), Vec3A::new(i as f32, 0.0, 0.0)))
                .collect(),
        ];
        for b in &cases {
            let bvh = Bvh::build(b);
            check(&bvh, b);
        }
    }

    #[test]
    fn depth_limit_forces_median_splits() {
        // Clustered boxes give a deep SAH tree; a low limit must flatten it without
        // breaking anything (the real limit is 64, which inputs seldom approach).
        let b: Vec<Aabb> = (0..300)
            .map(|i| {
                let x = 1.1f32.powi(i % 150) * if i < 150 { 1.0 } else { -1.0 };
                Aabb::new(Vec3A::new(x, 0.0, 0.0), Vec3A::new(x * 1.01, x.abs(), 1.0))
            })
            .collect();
        let free = Bvh::build(&b);
        check(&free, &b);
        assert!(free.stats().max_depth > 10, "{:?}", free.stats());
        let (nodes, prim_indices) = crate::build::build_limited(&b, 10);
        let limited = Bvh { nodes, prim_indices, prim_count: b.len() };
        check(&limited, &b);
        assert!(limited.stats().max_depth < 10, "{:?}", limited.stats());
    }

    fn special_box() -> impl proptest::strategy::Strategy<Value = Aabb> {
        use proptest::prelude::*;
        let coord = prop_oneof![
            8 => (-4i8..=4).prop_map(|x| x as f32 * 0.25),
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
            1 => Just(-f32::MAX),
            1 => Just(f32::MAX),
            1 => Just(1e-40f32),
        ];
        prop::array::uniform6(coord)
            .prop_map(|c| Aabb { min: Vec3A::new(c[0], c[1], c[2]), max: Vec3A::new(c[3], c[4], c[5]) })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// Grid, NaN, infinite, huge, denormal and inverted boxes never break the invariants.
        #[test]
        fn special_boxes_keep_the_invariants(b in proptest::collection::vec(special_box(), 0..200)) {
            check(&Bvh::build(&b), &b);
        }
    }

    #[test]
    fn node_is_32_bytes_and_pod() {
        let bvh = Bvh::build(&boxes(9, 50));
        let bytes: &[u8] = bytemuck::cast_slice(bvh.nodes());
        assert_eq!(bytes.len(), bvh.nodes().len() * 32);
        assert_eq!(bvh.stats().bytes, bytes.len() + 50 * 4);
    }
}
