//! Shadow-discontinuity pre-subdivision (section 8.2 of the notes): before any solving,
//! "shooting rays from light sources past the edges of potential occluders and onto large
//! surfaces" shows where shadow boundaries will fall, so elements can be made small there
//! and left large in the boring regions.
//!
//! Sources are points on every emitting surface (its corners, which trace the outer limits
//! of the penumbrae, plus stratified interior points) and the scene's point lights. Edges are
//! those of the occluder triangles, welded by position; an edge between two coplanar
//! triangles of the same orientation (a quad's diagonal) can never cast a shadow and is
//! dropped, and of the rest only those on the silhouette from a source are used: an open
//! edge, or one whose faces turn one toward and one away from the source. A concave corner
//! (floor meeting wall) faces the light on both sides and casts nothing.
//!
//! Each ray from a source through a point of an edge that the source sees is continued
//! beyond it; where it first lands on the front of another surface is a point of that
//! source's shadow outline, and the leaf holding it is split (and the child holding it,
//! and so on) down to the minimum size. Points along an edge start as a few stratified ones
//! and are bisected wherever neighbouring landing points are far apart or land on different
//! surfaces, so the outline is followed without gaps however much it is magnified.

use glam::{Vec3, Vec3A};
use prism_accel::Bvh;
use prism_core::sampling::{Sampler, SamplerKind, mix64, uniform_triangle};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray};
use prism_scene::Light;
use rayon::prelude::*;
use std::collections::HashMap;

use super::geom::{root_of, split_towards};
use crate::hierarchy::{Hierarchy, NONE};
use crate::surface::{Polygon, SceneSurfaces};

/// How [`presubdivide_shadows`] samples lights and edges.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowSettings {
    /// Leaves holding a shadow-outline point are split until their longest edge is at most
    /// this (scene units): the element size along shadow boundaries.
    pub min_size: f32,
    /// Stratified points per emitting surface, besides its corners. More points trace more
    /// outlines across each penumbra, so wide penumbrae are covered without holes.
    pub light_samples: u32,
    /// Points per occluder edge to start with (its two ends, nearly, and stratified ones
    /// between); more are added by bisection where needed.
    pub edge_samples: u32,
    /// How many times the gap between two neighbouring edge points may be halved: bounds the
    /// rays per edge to `edge_samples * 2^max_bisections`.
    pub max_bisections: u32,
    /// Positions of point and spot lights (spot cones are ignored, which can only split
    /// more); see [`ShadowSettings::with_lights`].
    pub point_lights: Vec<Vec3>,
    /// Directions of travel of directional lights.
    pub directions: Vec<Vec3>,
    pub seed: u64,
}

impl Default for ShadowSettings {
    /// Suits a scene a few units across, such as the Cornell box with its 2-unit walls.
    fn default() -> Self {
        ShadowSettings {
            min_size: 0.05,
            light_samples: 16,
            edge_samples: 4,
            max_bisections: 6,
            point_lights: Vec::new(),
            directions: Vec::new(),
            seed: 0x5ad0_0001,
        }
    }
}

impl ShadowSettings {
    pub fn new(min_size: f32) -> Self {
        ShadowSettings { min_size, ..Default::default() }
    }

    /// Adds the scene's point, spot and directional lights as sources (emitting surfaces are
    /// found in the hierarchy).
    pub fn with_lights(mut self, lights: &[Light]) -> Self {
        for l in lights {
            match *l {
                Light::Point { position, .. }
                | Light::Spot { position, .. }
                | Light::Profiled { position, .. } => self.point_lights.push(position),
                Light::Directional { direction, .. } => self.directions.push(direction),
            }
        }
        self
    }
}

/// What [`presubdivide_shadows`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShadowReport {
    /// Source points: samples on emitting surfaces plus point and directional lights.
    pub light_points: usize,
    /// Occluder edges that can cast a shadow boundary (open edges and creases).
    pub edges: usize,
    /// Rays cast past edge points (closest-hit queries); each also needed one visibility
    /// query from the source to the edge point.
    pub rays: usize,
    /// Edge points the source does not see (no ray continues past them).
    pub hidden: usize,
    /// Rays that landed on the front of a surface other than the edge's own.
    pub hits: usize,
    /// Leaves split (each into 2 or 4).
    pub leaves_split: usize,
    pub elements_before: usize,
    pub elements_after: usize,
}

/// Splits the elements of `h` that shadow boundaries will cross, before solving. `input`
/// must be what `h` was built from (its occluders and their surfaces). Deterministic: rays
/// are cast in parallel but their landing points are applied in a fixed order.
///
/// # Panics
/// If `input` has a different number of surfaces than `h`.
pub fn presubdivide_shadows(
    h: &mut Hierarchy,
    input: &SceneSurfaces,
    settings: &ShadowSettings,
) -> ShadowReport {
    assert_eq!(
        h.surfaces.len(),
        input.surfaces.len(),
        "presubdivide_shadows needs the input the hierarchy was built from"
    );
    let mut report = ShadowReport { elements_before: leaf_count(h), ..Default::default() };
    let sources = sources(h, settings);
    let edges = occluder_edges(input);
    report.light_points = sources.len();
    report.edges = edges.len();
    let positive = settings.min_size > 0.0; // false for NaN too
    if sources.is_empty() || edges.is_empty() || !positive {
        report.elements_after = report.elements_before;
        return report;
    }
    let caster = Caster::new(input, h);
    // Every (source, edge) pair where the edge is on the source's silhouette.
    let pairs: Vec<(u32, u32)> = (0..sources.len() as u32)
        .flat_map(|s| (0..edges.len() as u32).map(move |e| (s, e)))
        .filter(|&(s, e)| {
            let edge = &edges[e as usize];
            edge.on_silhouette(sources[s as usize].toward(edge.a))
        })
        .collect();
    let traced: Vec<(Vec<(u32, Vec3)>, Counts)> = pairs
        .par_iter()
        .map(|&(s, e)| {
            let mut t = Tracer { caster: &caster, settings, out: Vec::new(), counts: Counts::default() };
            t.edge(&sources[s as usize], s, &edges[e as usize], e);
            (t.out, t.counts)
        })
        .collect();
    for (hits, counts) in &traced {
        report.rays += counts.rays;
        report.hidden += counts.hidden;
        report.hits += hits.len();
        for &(surface, p) in hits {
            if let Some(root) = root_of(h, surface) {
                report.leaves_split += split_towards(h, root, p, settings.min_size).1;
            }
        }
    }
    report.elements_after = leaf_count(h);
    report
}

fn leaf_count(h: &Hierarchy) -> usize {
    h.nodes.iter().filter(|n| n.is_leaf()).count()
}

/// A point light seen from the edges.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// A point of an emitting surface, which emits only in front of `normal`.
    Area {
        p: Vec3,
        normal: Vec3,
        surface: u32,
    },
    Point(Vec3),
    /// Light travelling along this unit direction.
    Distant(Vec3),
}

impl Source {
    /// From a point `e` toward the light (not normalised).
    fn toward(&self, e: Vec3) -> Vec3 {
        match *self {
            Source::Area { p, .. } | Source::Point(p) => p - e,
            Source::Distant(d) => -d,
        }
    }

    /// Where a ray toward `e` starts; `far` puts distant lights outside the scene.
    fn origin(&self, e: Vec3, far: f32) -> Vec3 {
        match *self {
            Source::Area { p, .. } | Source::Point(p) => p,
            Source::Distant(d) => e - d * far,
        }
    }

    fn surface(&self) -> u32 {
        match *self {
            Source::Area { surface, .. } => surface,
            _ => NONE,
        }
    }

    /// Whether light from here can reach `e` at all (one-sided emitters light their front).
    fn reaches(&self, e: Vec3) -> bool {
        match *self {
            Source::Area { p, normal, .. } => (e - p).dot(normal) > 1e-6 * e.distance(p),
            _ => true,
        }
    }
}

/// Corners and stratified points of every emitting surface, then the point and distant lights.
fn sources(h: &Hierarchy, settings: &ShadowSettings) -> Vec<Source> {
    let mut out = Vec::new();
    for (s, surf) in h.surfaces.iter().enumerate() {
        let Some(root) = root_of(h, s as u32) else { continue };
        if h.nodes[root as usize].emission.max_element() <= 0.0 {
            continue;
        }
        let (poly, normal, surface) = (&surf.polygon, surf.normal, s as u32);
        for &p in poly.vertices() {
            out.push(Source::Area { p, normal, surface });
        }
        let n = settings.light_samples;
        for i in 0..n {
            let u = Sampler::with_kind(SamplerKind::Stratified, settings.seed, s as u64, i, n).next_2d();
            out.push(Source::Area { p: point_in(poly, u.x, u.y), normal, surface });
        }
    }
    out.extend(settings.point_lights.iter().map(|&p| Source::Point(p)));
    out.extend(settings.directions.iter().filter_map(|d| d.try_normalize()).map(Source::Distant));
    out
}

/// The point of a polygon at (u, v) in [0, 1)^2: bilinear for quads (uniform on
/// parallelograms), uniform for triangles.
fn point_in(poly: &Polygon, u: f32, v: f32) -> Vec3 {
    let c = &poly.corners;
    if poly.count == 3 {
        let b = uniform_triangle(glam::Vec2::new(u, v));
        return c[0] * (1.0 - b.x - b.y) + c[1] * b.x + c[2] * b.y;
    }
    c[0].lerp(c[1], u).lerp(c[3].lerp(c[2], u), v)
}

/// An occluder edge with the triangles around it.
#[derive(Clone, Debug)]
struct Edge {
    a: Vec3,
    b: Vec3,
    normals: Vec<Vec3>,
    tris: Vec<u32>,
    /// Surfaces of those triangles (transparent ones have none).
    surfaces: Vec<u32>,
}

impl Edge {
    /// Whether the edge is on the silhouette seen along `toward` (from the edge to the
    /// light): open, or with faces turned both toward and away from the light. The sign is
    /// the same from every point of the edge, since all the faces contain it.
    fn on_silhouette(&self, toward: Vec3) -> bool {
        if self.normals.len() == 1 {
            return true;
        }
        let front = self.normals.iter().any(|n| n.dot(toward) > 0.0);
        let back = self.normals.iter().any(|n| n.dot(toward) <= 0.0);
        front && back
    }
}

/// The edges of the occluder triangles, welded by exact position, in first-seen order. Edges
/// inside a flat region (two faces with the same normal: a quad's diagonal) are dropped.
fn occluder_edges(input: &SceneSurfaces) -> Vec<Edge> {
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut index: HashMap<(u32, u32), usize> = HashMap::new();
    let mut edges: Vec<Edge> = Vec::new();
    for (t, tri) in input.occluders.iter().enumerate() {
        let Some(normal) = (tri[1] - tri[0]).cross(tri[2] - tri[0]).try_normalize() else { continue };
        let v = tri.map(|p| {
            let n = ids.len() as u32;
            *ids.entry(key(p)).or_insert(n)
        });
        let surface = input.occluder_surface.get(t).copied().unwrap_or(NONE);
        for k in 0..3 {
            let (i, j) = (v[k], v[(k + 1) % 3]);
            if i == j {
                continue;
            }
            let e = *index.entry((i.min(j), i.max(j))).or_insert_with(|| {
                edges.push(Edge {
                    a: tri[k],
                    b: tri[(k + 1) % 3],
                    normals: Vec::new(),
                    tris: Vec::new(),
                    surfaces: Vec::new(),
                });
                edges.len() - 1
            });
            let edge = &mut edges[e];
            edge.normals.push(normal);
            edge.tris.push(t as u32);
            if surface != NONE && !edge.surfaces.contains(&surface) {
                edge.surfaces.push(surface);
            }
        }
    }
    edges.retain(|e| !(e.normals.len() == 2 && e.normals[0].dot(e.normals[1]) > 1.0 - 1e-6));
    edges
}

/// End margins of the rays, as in the form factors' visibility test: relative to the
/// distance, plus a few ulps of the coordinates.
const END_REL: f32 = 1e-4;
const END_ULPS: f32 = 4e-6;
/// Edge points start this fraction of the edge in from its ends: at the very vertex the ray
/// would graze the faces of the other edges there.
const END_T: f32 = 1e-3;

/// The occluders as a BVH, with what a landing point needs to know about its surface.
struct Caster<'a> {
    tris: Vec<Triangle>,
    bvh: Bvh,
    surface_of: &'a [u32],
    normals: Vec<Vec3>,
    far: f32,
}

impl<'a> Caster<'a> {
    fn new(input: &'a SceneSurfaces, h: &Hierarchy) -> Self {
        let tris: Vec<Triangle> = input.occluders.iter().map(|&t| Triangle::from_array(t)).collect();
        let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])).collect();
        let all = bounds.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        let far = if all.is_empty() { 1.0 } else { 2.0 * all.extent().length() + 1.0 };
        Caster {
            bvh: Bvh::build(&bounds),
            tris,
            surface_of: &input.occluder_surface,
            normals: h.surfaces.iter().map(|s| s.normal).collect(),
            far,
        }
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    rays: usize,
    hidden: usize,
}

/// Where a ray past an edge point ended up.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Landing {
    /// On the front of surface `surface`, at `point`.
    On { surface: u32, point: Vec3 },
    /// Anything else: no ray (edge point hidden, or behind the emitter), a miss, the back of
    /// a surface, a transparent occluder.
    Nowhere,
}

/// The rays of one (source, edge) pair.
struct Tracer<'c, 's> {
    caster: &'c Caster<'c>,
    settings: &'s ShadowSettings,
    out: Vec<(u32, Vec3)>,
    counts: Counts,
}

impl Tracer<'_, '_> {
    fn edge(&mut self, src: &Source, s: u32, edge: &Edge, e: u32) {
        let n = self.settings.edge_samples.max(2);
        let inner = n - 2;
        let stream = mix64(((s as u64) << 32) | e as u64);
        let mut ts = vec![END_T, 1.0 - END_T];
        for i in 0..inner {
            let u =
                Sampler::with_kind(SamplerKind::Stratified, self.settings.seed, stream, i, inner).next_f32();
            ts.push(END_T + (1.0 - 2.0 * END_T) * u);
        }
        ts.sort_by(f32::total_cmp);
        let landings: Vec<Landing> = ts.iter().map(|&t| self.cast(src, edge, t)).collect();
        for i in 0..ts.len() {
            self.keep(landings[i]);
            if i + 1 < ts.len() {
                self.bisect(src, edge, (ts[i], landings[i]), (ts[i + 1], landings[i + 1]), 0);
            }
        }
    }

    /// Adds points between two edge points whose landings are far apart (more than half the
    /// minimum size, so no element along the outline is skipped) or on different surfaces
    /// (the outline turns a corner or runs off a surface there).
    fn bisect(&mut self, src: &Source, edge: &Edge, a: (f32, Landing), b: (f32, Landing), depth: u32) {
        if depth >= self.settings.max_bisections {
            return;
        }
        let apart = match (a.1, b.1) {
            (Landing::On { surface: s, point: p }, Landing::On { surface: t, point: q }) => {
                s != t || p.distance(q) > 0.5 * self.settings.min_size
            }
            (Landing::Nowhere, Landing::Nowhere) => false,
            _ => true,
        };
        if !apart {
            return;
        }
        let tm = 0.5 * (a.0 + b.0);
        let m = (tm, self.cast(src, edge, tm));
        self.bisect(src, edge, a, m, depth + 1);
        self.keep(m.1);
        self.bisect(src, edge, m, b, depth + 1);
    }

    fn keep(&mut self, l: Landing) {
        if let Landing::On { surface, point } = l {
            self.out.push((surface, point));
        }
    }

    /// The ray from `src` through the point at `t` along `edge`, continued past it.
    fn cast(&mut self, src: &Source, edge: &Edge, t: f32) -> Landing {
        let c = self.caster;
        let e = edge.a.lerp(edge.b, t);
        if !src.reaches(e) {
            return Landing::Nowhere;
        }
        let o = src.origin(e, c.far);
        let len = o.distance(e);
        if !(len > 0.0 && len.is_finite()) {
            return Landing::Nowhere;
        }
        let dir = (e - o) / len;
        let eps = len * END_REL + END_ULPS * o.abs().max(e.abs()).max_element();
        // The edge's own faces meet the ray only at the edge point, and the source's own
        // surface only where it starts: neither can block or receive.
        let own = |i: u32| {
            edge.tris.contains(&i) || {
                let s = c.surface_of[i as usize];
                s != NONE && (s == src.surface() || edge.surfaces.contains(&s))
            }
        };
        let ray =
            Ray { origin: Vec3A::from(o), dir: Vec3A::from(dir), t_min: eps, t_max: len - eps, time: 0.0 };
        if ray.t_max > ray.t_min {
            let w = WatertightRay::new(&ray);
            if c.bvh.any_hit(&ray, |i, _| !own(i) && c.tris[i as usize].intersect_watertight(&w).is_some()) {
                self.counts.hidden += 1;
                return Landing::Nowhere;
            }
        }
        self.counts.rays += 1;
        let beyond = Ray { t_min: len + eps, t_max: f32::INFINITY, ..ray };
        let w = WatertightRay::new(&beyond);
        let hit = c.bvh.closest_hit(&beyond, |i, r| {
            if own(i) {
                return None;
            }
            c.tris[i as usize].intersect_watertight(&w).map(|h| h.t).filter(|&t| t <= r.t_max)
        });
        let Some((tri, t)) = hit else { return Landing::Nowhere };
        let surface = c.surface_of[tri as usize];
        // Only the front of a surface receives light (and holds elements that show it).
        if surface == NONE || c.normals[surface as usize].dot(dir) >= 0.0 {
            return Landing::Nowhere;
        }
        Landing::On { surface, point: o + dir * t }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn quad(c: [Vec3; 4]) -> Polygon {
        Polygon { corners: c, uvs: [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y], count: 4 }
    }

    #[test]
    fn a_cube_has_twelve_creases_and_no_diagonals() {
        let mut input = SceneSurfaces::default();
        let m = prism_core::mesh::cube();
        for i in 0..m.triangle_count() {
            input.occluders.push(m.triangle(i));
            input.occluder_surface.push(NONE);
        }
        let edges = occluder_edges(&input);
        assert_eq!(edges.len(), 12);
        assert!(edges.iter().all(|e| e.normals.len() == 2 && e.normals[0].dot(e.normals[1]).abs() < 1e-6));
        // Seen from above, only the top rim has a face turned each way: the side faces turn
        // away, and so does the bottom.
        let sil: Vec<&Edge> =
            edges.iter().filter(|e| e.on_silhouette(Vec3::new(0.0, 10.0, 0.0) - e.a)).collect();
        assert_eq!(sil.len(), 4, "from above only the top face's rim turns both ways");
        assert!(sil.iter().all(|e| e.a.y > 0.0 && e.b.y > 0.0));
    }

    #[test]
    fn quad_points_cover_the_quad() {
        let q = quad([Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]);
        assert_eq!(point_in(&q, 0.25, 0.75), Vec3::new(0.25, 0.75, 0.0));
        let t = Polygon::triangle([Vec3::ZERO, Vec3::X, Vec3::Y], [Vec2::ZERO; 3]);
        for (u, v) in [(0.0, 0.0), (0.99, 0.99), (0.5, 0.1)] {
            let p = point_in(&t, u, v);
            assert!(p.x >= 0.0 && p.y >= 0.0 && p.x + p.y <= 1.0 + 1e-6, "{p}");
        }
    }
}
