//! Patches and elements as one quadtree per input polygon (Cohen, Greenberg, Immel and
//! Brock's substructuring; Hanrahan, Salzman and Aupperle's hierarchy uses the same tree).
//!
//! Every input [`Surface`] is a root. Splitting it until its nodes are no larger than the
//! patch size gives the **patches** (the shooters of progressive radiosity, the unknowns of
//! the matrix); splitting those further to the element size gives the **elements** (the
//! receivers, where radiosity is stored and displayed). Adaptive subdivision splits
//! elements further; the hierarchical solver links nodes at any level.

use glam::Vec3;
use prism_core::Rgb;
use prism_scene::Scene;

use crate::error::{RadiosityError, Result};
use crate::surface::{Polygon, SceneSurfaces, Surface};

/// One node of a surface's quadtree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    pub polygon: Polygon,
    pub surface: u32,
    /// `NONE` for roots.
    pub parent: u32,
    /// Index of the first of `children` consecutive nodes; meaningless for leaves.
    pub first_child: u32,
    pub children: u8,
    pub depth: u8,
    pub area: f32,
    pub centre: Vec3,
    /// Diffuse reflectance, averaged over the node's texture footprint.
    pub rho: Rgb,
    /// Emitted radiosity (exitance, W/m^2): pi times the material's emitted radiance.
    pub emission: Rgb,
}

pub const NONE: u32 = u32::MAX;

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.children == 0
    }

    pub fn children(&self) -> std::ops::Range<u32> {
        self.first_child..self.first_child + self.children as u32
    }
}

/// Splits never go deeper than this below a root (2^-20 of the root's size).
pub const MAX_DEPTH: u8 = 20;

/// The most elements a hierarchy may have (of the order of a gigabyte of nodes, element
/// data and solver vectors).
pub const MAX_ELEMENTS: usize = 4_000_000;

/// About how many elements splitting `input`'s surfaces to `sizes` makes, from above: a
/// polygon of longest edge L is cut into at most ceil(L / s)^2 pieces (a triangle into
/// exactly that many, slivers included), first into patches, then each patch into elements.
pub fn element_bound(input: &SceneSurfaces, sizes: Sizes) -> f64 {
    let (p, e) = (sizes.patch as f64, sizes.element.min(sizes.patch) as f64);
    let cells = |len: f64, size: f64| (len / size * 0.9999).ceil().max(1.0);
    input
        .surfaces
        .iter()
        .map(|f| {
            let l = f.polygon.longest_edge() as f64;
            let patches = cells(l, p);
            patches * patches * cells(l / patches, e).powi(2)
        })
        .sum()
}

/// Refuse sizes that would make more than [`MAX_ELEMENTS`] elements, before building (or
/// refining down to) them.
pub fn check_element_budget(input: &SceneSurfaces, sizes: Sizes) -> Result<()> {
    let estimate = element_bound(input, sizes);
    if estimate > MAX_ELEMENTS as f64 {
        return Err(RadiosityError::Settings(format!(
            "element size {} would make up to {estimate:.3e} elements, more than {MAX_ELEMENTS}: choose a larger --element-size or --patch-size",
            sizes.element.min(sizes.patch)
        )));
    }
    Ok(())
}

/// Sizes of the discretisation, as the longest edge in scene units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sizes {
    pub patch: f32,
    pub element: f32,
}

impl Sizes {
    pub fn check(&self) -> Result<()> {
        let ok = |x: f32| x > 0.0 && x.is_finite();
        if !ok(self.patch) {
            return Err(RadiosityError::Settings(format!("patch size {} must be positive", self.patch)));
        }
        if !ok(self.element) {
            return Err(RadiosityError::Settings(format!("element size {} must be positive", self.element)));
        }
        Ok(())
    }
}

/// The quadtrees of all surfaces, and which nodes are the patches.
#[derive(Clone, Debug)]
pub struct Hierarchy {
    pub surfaces: Vec<Surface>,
    pub nodes: Vec<Node>,
    /// Patches, in surface order; their leaves are the elements.
    pub patches: Vec<u32>,
    scratch: Vec<Polygon>,
    /// Per-material data kept for splitting (reflectance needs the textures).
    materials: Vec<MaterialData>,
}

#[derive(Clone, Debug)]
struct MaterialData {
    emission: Rgb,
    value: Rgb,
    texture: Option<prism_scene::Texture>,
}

impl Hierarchy {
    /// Roots only: one node per surface.
    pub fn new(scene: &Scene, input: SceneSurfaces) -> Hierarchy {
        let materials = scene
            .materials
            .iter()
            .map(|m| MaterialData {
                emission: m.emission * std::f32::consts::PI,
                value: m.diffuse.value,
                texture: m.diffuse.texture.and_then(|t| scene.textures.get(t as usize)).cloned(),
            })
            .collect();
        let mut h = Hierarchy {
            surfaces: input.surfaces,
            nodes: Vec::new(),
            patches: Vec::new(),
            scratch: Vec::new(),
            materials,
        };
        for (i, s) in h.surfaces.clone().iter().enumerate() {
            let node = h.make_node(s.polygon, i as u32, NONE, 0);
            h.nodes.push(node);
        }
        h
    }

    /// Roots split to `sizes.patch` (the patches), and those to `sizes.element`.
    pub fn build(scene: &Scene, input: SceneSurfaces, sizes: Sizes) -> Result<Hierarchy> {
        sizes.check()?;
        check_element_budget(&input, sizes)?;
        let mut h = Hierarchy::new(scene, input);
        let roots = h.nodes.len() as u32;
        let mut patches = Vec::new();
        for r in 0..roots {
            h.split_to(r, sizes.patch, &mut patches);
        }
        let mut leaves = Vec::new();
        for &p in &patches {
            h.split_to(p, sizes.element.min(sizes.patch), &mut leaves);
        }
        h.patches = patches;
        Ok(h)
    }

    fn make_node(&self, polygon: Polygon, surface: u32, parent: u32, depth: u8) -> Node {
        let s = &self.surfaces[surface as usize];
        let m = &self.materials[s.material as usize];
        let footprint = polygon.diameter() / self.surfaces[surface as usize].polygon.diameter().max(1e-30);
        let rho = match &m.texture {
            Some(t) => m.value * t.eval_filtered(polygon.centroid_uv(), footprint),
            None => m.value,
        };
        Node {
            polygon,
            surface,
            parent,
            first_child: 0,
            children: 0,
            depth,
            area: polygon.area(),
            centre: polygon.centroid(),
            rho: rho.clamp(Rgb::ZERO, Rgb::splat(0.999)),
            emission: m.emission,
        }
    }

    /// Splits a leaf into its 2 or 4 children and returns them; a node at `MAX_DEPTH` or an
    /// inner node is left alone (empty range for a leaf that cannot split).
    pub fn subdivide(&mut self, node: u32) -> std::ops::Range<u32> {
        self.split_with(node, |p, out| p.split(out))
    }

    /// Adds the children `split` cuts a leaf into (or returns an inner node's own).
    fn split_with(
        &mut self,
        node: u32,
        split: impl FnOnce(&Polygon, &mut Vec<Polygon>),
    ) -> std::ops::Range<u32> {
        let n = self.nodes[node as usize];
        if !n.is_leaf() {
            return n.children();
        }
        if n.depth >= MAX_DEPTH {
            return 0..0;
        }
        let mut kids = std::mem::take(&mut self.scratch);
        kids.clear();
        split(&n.polygon, &mut kids);
        let first = self.nodes.len() as u32;
        for k in &kids {
            let child = self.make_node(*k, n.surface, node, n.depth + 1);
            self.nodes.push(child);
        }
        let count = kids.len() as u8;
        self.scratch = kids;
        let parent = &mut self.nodes[node as usize];
        parent.first_child = first;
        parent.children = count;
        first..first + count as u32
    }

    /// Splits a leaf into a grid of children ([`Polygon::split_grid`]); like
    /// [`Hierarchy::subdivide`] otherwise.
    pub fn subdivide_grid(&mut self, node: u32, nu: usize, nv: usize) -> std::ops::Range<u32> {
        self.split_with(node, |p, out| p.split_grid(nu, nv, out))
    }

    /// Splits `node` until every leaf below it has no edge longer than `size`, pushing those
    /// leaves (or the node itself if it is small enough) onto `out`. Leaves are cut into the
    /// coarsest grid that meets the size in one step (at most 15 cells a side per level), so
    /// elements come out as close to `size` as the surface allows, not a power of two
    /// smaller.
    pub fn split_to(&mut self, node: u32, size: f32, out: &mut Vec<u32>) {
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            let nd = self.nodes[n as usize];
            if nd.polygon.longest_edge() <= size * 1.0001 || nd.depth >= MAX_DEPTH {
                if nd.is_leaf() {
                    out.push(n);
                } else {
                    stack.extend(nd.children().rev());
                }
                continue;
            }
            let kids = if nd.is_leaf() {
                let (nu, nv) = nd.polygon.grid_for(size, 15);
                self.subdivide_grid(n, nu, nv)
            } else {
                nd.children()
            };
            stack.extend(kids.rev());
        }
    }

    /// The leaves under `node` (itself if a leaf), depth first.
    pub fn leaves_under(&self, node: u32, out: &mut Vec<u32>) {
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            let nd = &self.nodes[n as usize];
            if nd.is_leaf() {
                out.push(n);
            } else {
                stack.extend(nd.children().rev());
            }
        }
    }

    /// All leaves, patch by patch: the elements.
    pub fn leaves(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for &p in &self.patches {
            self.leaves_under(p, &mut out);
        }
        out
    }

    pub fn total_area(&self) -> f64 {
        self.surfaces.iter().map(|s| s.polygon.area() as f64).sum()
    }
}

/// The elements (leaves) and patches flattened into arrays for the solvers: element `e`
/// belongs to patch `patch[e]`, and each patch's elements are consecutive.
#[derive(Clone, Debug, Default)]
pub struct Discrete {
    pub elements: Vec<u32>,
    pub patch_of: Vec<u32>,
    /// `elements[patch_start[p]..patch_start[p + 1]]` are patch `p`'s.
    pub patch_start: Vec<u32>,
    pub area: Vec<f32>,
    pub centre: Vec<Vec3>,
    pub normal: Vec<Vec3>,
    pub rho: Vec<Rgb>,
    pub emission: Vec<Rgb>,
    pub polygon: Vec<Polygon>,
    /// Per patch: its node, polygon, normal and area (the sum of its elements').
    pub patch_node: Vec<u32>,
    pub patch_poly: Vec<Polygon>,
    pub patch_normals: Vec<Vec3>,
    pub patch_areas: Vec<f32>,
}

impl Discrete {
    pub fn new(h: &Hierarchy) -> Discrete {
        let mut d = Discrete::default();
        let mut leaves = Vec::new();
        for (p, &pn) in h.patches.iter().enumerate() {
            d.patch_start.push(d.elements.len() as u32);
            let node = &h.nodes[pn as usize];
            d.patch_node.push(pn);
            d.patch_poly.push(node.polygon);
            d.patch_normals.push(h.surfaces[node.surface as usize].normal);
            leaves.clear();
            h.leaves_under(pn, &mut leaves);
            for &l in &leaves {
                let n = &h.nodes[l as usize];
                d.elements.push(l);
                d.patch_of.push(p as u32);
                d.area.push(n.area);
                d.centre.push(n.centre);
                d.normal.push(h.surfaces[n.surface as usize].normal);
                d.rho.push(n.rho);
                d.emission.push(n.emission);
                d.polygon.push(n.polygon);
            }
        }
        d.patch_start.push(d.elements.len() as u32);
        d.patch_areas = (0..d.patch_count()).map(|p| d.patch_elements(p).map(|e| d.area[e]).sum()).collect();
        d
    }

    pub fn len(&self) -> usize {
        self.elements.len()
    }

    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    pub fn patch_count(&self) -> usize {
        self.patch_start.len() - 1
    }

    pub fn patch_elements(&self, p: usize) -> std::ops::Range<usize> {
        self.patch_start[p] as usize..self.patch_start[p + 1] as usize
    }

    /// Area-weighted mean over a patch's elements.
    pub fn patch_mean(&self, p: usize, values: &[Rgb]) -> Rgb {
        let (mut s, mut a) = (Rgb::ZERO, 0.0);
        for e in self.patch_elements(p) {
            s += values[e] * self.area[e];
            a += self.area[e];
        }
        if a > 0.0 { s / a } else { Rgb::ZERO }
    }

    pub fn patch_area(&self, p: usize) -> f32 {
        self.patch_areas[p]
    }

    /// The patch's corners (only the first `count` are used) and corner count.
    pub fn patch_polygon(&self, p: usize) -> ([Vec3; 4], usize) {
        (self.patch_poly[p].corners, self.patch_poly[p].count as usize)
    }

    pub fn patch_centre(&self, p: usize) -> Vec3 {
        self.patch_poly[p].centroid()
    }

    pub fn patch_normal(&self, p: usize) -> Vec3 {
        self.patch_normals[p]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::scene_surfaces;
    use prism_scene::builtin::builtin;
    use prism_scene::tessellate::Tessellation;

    /// The element bound is one from above, and not far above, on the Cornell box's
    /// rectangles and triangles at several sizes; sizes past the budget are refused.
    #[test]
    fn element_bound_holds_and_refuses_absurd_sizes() {
        for name in ["cornell", "whitted"] {
            let scene = builtin(name).unwrap();
            let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
            for (patch, element) in [(0.5, 0.125), (0.3, 0.1), (1.0, 0.99), (0.21, 0.05)] {
                let sizes = Sizes { patch, element };
                let bound = element_bound(&input, sizes);
                let n = Discrete::new(&Hierarchy::build(&scene, input.clone(), sizes).unwrap()).len() as f64;
                assert!(n <= bound && bound <= 4.0 * n, "{name} {sizes:?}: {n} elements, bound {bound}");
            }
            let tiny = Sizes { patch: 1e-4, element: 1e-4 };
            assert!(Hierarchy::build(&scene, input, tiny).is_err(), "{name}: tiny elements refused");
        }
    }

    #[test]
    fn cornell_patches_and_elements_tile_every_surface() {
        let scene = builtin("cornell").unwrap();
        let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        let total: f64 = input.surfaces.iter().map(|s| s.polygon.area() as f64).sum();
        let h = Hierarchy::build(&scene, input, Sizes { patch: 0.5, element: 0.125 }).unwrap();
        let d = Discrete::new(&h);
        let area: f64 = d.area.iter().map(|&a| a as f64).sum();
        assert!((area - total).abs() < 1e-4 * total, "{area} vs {total}");
        assert!(d.polygon.iter().all(|p| p.longest_edge() <= 0.125 * 1.0001));
        // Each 2x2 wall at patch size 0.5: 4x4 patches of 4x4 elements.
        assert!(d.patch_count() >= 16 * 5);
        assert!(d.len() >= 16 * 16 * 5);
        for p in 0..d.patch_count() {
            let r = d.patch_elements(p);
            assert!(!r.is_empty());
            assert!(r.clone().all(|e| d.patch_of[e] as usize == p));
        }
        // The light's elements emit pi times its radiance.
        let light = d.emission.iter().find(|e| e.x > 0.0).unwrap();
        assert!((light.x - 18.387 * std::f32::consts::PI).abs() < 1e-3);
    }

    #[test]
    fn bad_sizes_are_errors() {
        let scene = builtin("cornell").unwrap();
        let input = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        assert!(Hierarchy::build(&scene, input, Sizes { patch: 0.0, element: f32::NAN }).is_err());
    }
}
