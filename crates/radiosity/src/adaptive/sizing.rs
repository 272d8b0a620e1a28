//! Discretisations of a given size, for benchmarks that need about 1,000, 10,000 or 100,000
//! elements.
//!
//! [`Hierarchy::build`] cuts each surface into the coarsest grid meeting the patch size and
//! each patch into the coarsest grid meeting the element size, so the element count is a
//! step function of the element size. [`element_size_for`] searches it for the step nearest
//! the target, keeping elements uniform; [`split_to_count`] instead reaches the target
//! within 3 by splitting the largest elements first, at the price of mixing sizes.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::geom::SIZE_SLACK;
use crate::hierarchy::{Hierarchy, MAX_DEPTH, Sizes};
use crate::surface::{Polygon, Surface};

/// At most this many cells a side per split, as [`Hierarchy::split_to`].
const GRID_CAP: usize = 15;

/// The number of elements [`Hierarchy::build`] makes from `surfaces` with `sizes`, without
/// building it (a patch size of `f32::MAX` makes every surface one patch).
pub fn element_count(surfaces: &[Surface], sizes: Sizes) -> usize {
    let element = sizes.element.min(sizes.patch);
    let mut total = 0;
    for s in surfaces {
        let mut patches = Vec::new();
        walk(&s.polygon, sizes.patch, 0, 1, &mut |p, depth, times| patches.push((*p, depth, times)));
        for (p, depth, times) in patches {
            let mut n = 0;
            walk(&p, element, depth, times, &mut |_, _, times| n += times);
            total += n;
        }
    }
    total
}

/// Calls `leaf(polygon, depth, multiplicity)` for the leaves [`Hierarchy::split_to`] makes
/// below `poly` with `size`. Grids of triangles and parallelograms are congruent cells, so
/// one cell stands for all of them; other quads are walked cell by cell.
fn walk(poly: &Polygon, size: f32, depth: u8, times: usize, leaf: &mut impl FnMut(&Polygon, u8, usize)) {
    if poly.longest_edge() <= size * SIZE_SLACK || depth >= MAX_DEPTH {
        leaf(poly, depth, times);
        return;
    }
    let (nu, nv) = poly.grid_for(size, GRID_CAP);
    let mut kids = Vec::with_capacity(nu * nv * 2);
    poly.split_grid(nu, nv, &mut kids);
    let c = &poly.corners;
    let congruent = poly.count == 3 || (c[0] + c[2] - c[1] - c[3]).length() <= 1e-6 * poly.diameter();
    if congruent {
        walk(&kids[0], size, depth + 1, times * kids.len(), leaf);
    } else {
        for k in &kids {
            walk(k, size, depth + 1, times, leaf);
        }
    }
}

/// The uniform element size (for [`Sizes::element`], with patch size `patch`) whose element
/// count for these surfaces is nearest `target` in ratio, e.g.
/// `element_size_for(10_000, &scene_surfaces(..)?.surfaces, 0.5)`. Sizes from a quarter to
/// four times `sqrt(total area / target)` are tried in steps of 2^(1/64); of the sizes
/// giving the best count the middle one is returned, away from where the count jumps. Use
/// [`element_count`] for the exact count it gives.
pub fn element_size_for(target: usize, surfaces: &[Surface], patch: f32) -> f32 {
    let area: f64 = surfaces.iter().map(|s| s.polygon.area() as f64).sum();
    let target = target.max(1);
    if area <= 0.0 || area.is_nan() {
        return 1.0;
    }
    let guess = (area / target as f64).sqrt() as f32;
    let sizes: Vec<f32> = (-128..=128).map(|k| guess * 2f32.powf(k as f32 / 64.0)).collect();
    let counts: Vec<usize> =
        sizes.iter().map(|&s| element_count(surfaces, Sizes { patch: patch.max(s), element: s })).collect();
    let miss = |c: usize| (c.max(1) as f64 / target as f64).ln().abs();
    let best =
        counts.iter().copied().min_by(|&a, &b| miss(a).total_cmp(&miss(b)).then(a.cmp(&b))).unwrap_or(1);
    let run: Vec<usize> = (0..sizes.len()).filter(|&i| counts[i] == best).collect();
    sizes[run[run.len() / 2]]
}

/// Splits the largest leaves of `h` (by area; ties to the lower node id) until there are at
/// least `target`, and returns how many there are: `target` plus at most 3. Leaves at the
/// depth limit are not split.
pub fn split_to_count(h: &mut Hierarchy, target: usize) -> usize {
    let leaves = h.leaves();
    let mut count = leaves.len();
    let mut heap: BinaryHeap<(u32, Reverse<u32>)> =
        leaves.iter().map(|&l| (h.nodes[l as usize].area.to_bits(), Reverse(l))).collect();
    while count < target {
        let Some((_, Reverse(n))) = heap.pop() else { break };
        let kids = h.subdivide(n);
        count += kids.len().saturating_sub(1);
        for k in kids {
            heap.push((h.nodes[k as usize].area.to_bits(), Reverse(k)));
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::{Discrete, Sizes};
    use crate::surface::scene_surfaces;
    use prism_scene::builtin::builtin;
    use prism_scene::tessellate::Tessellation;

    #[test]
    fn counts_match_the_built_hierarchy() {
        let scene = builtin("cornell").unwrap();
        let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        for (patch, element) in [(0.5, 0.3), (0.5, 0.125), (0.5, 0.07), (0.7, 0.7), (f32::MAX, 0.09)] {
            let sizes = Sizes { patch, element };
            let h = Hierarchy::build(&scene, input.clone(), sizes).unwrap();
            assert_eq!(element_count(&input.surfaces, sizes), Discrete::new(&h).len(), "{sizes:?}");
        }
    }

    #[test]
    fn sizes_for_benchmark_counts_are_near_the_target() {
        let scene = builtin("cornell").unwrap();
        let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        for target in [1_000, 10_000, 100_000] {
            let size = element_size_for(target, &input.surfaces, 0.5);
            let n = element_count(&input.surfaces, Sizes { patch: 0.5, element: size });
            let ratio = n as f64 / target as f64;
            // Grids per patch make steps of a few percent at these counts (up to 9% near 100,000,
            // where the grid cap of 15 cells a side makes two levels).
            assert!((0.85..=1.15).contains(&ratio), "target {target}: size {size} gives {n}");
        }
    }

    #[test]
    fn splitting_largest_first_reaches_the_target() {
        let scene = builtin("cornell").unwrap();
        let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        let total = input.surfaces.iter().map(|s| s.polygon.area() as f64).sum::<f64>();
        let mut h = Hierarchy::build(&scene, input, Sizes { patch: 0.5, element: 0.5 }).unwrap();
        let n = split_to_count(&mut h, 1_000);
        let d = Discrete::new(&h);
        assert_eq!(d.len(), n);
        assert!((1_000..=1_003).contains(&n), "{n}");
        let area: f64 = d.area.iter().map(|&a| a as f64).sum();
        assert!((area - total).abs() < 1e-4 * total);
    }
}
