//! The view-independent result (section 8.3): the solved elements as one triangle mesh with
//! a radiance per vertex, for Gouraud shading (question 8.4.3) and for mesh files.
//!
//! * **Smoothing groups.** A vertex's value is the area-weighted mean of the elements that
//!   touch it, but only over elements of its group: the same plane (orientation included)
//!   and the same material. A wall/floor corner or a red/white border keeps one vertex per
//!   side, each with its own side's colour, instead of bleeding colour round the crease.
//! * **No T-vertices.** Adaptive subdivision leaves corners of small elements in the middle
//!   of a larger neighbour's edge. Gouraud shading across such a T-junction is discontinuous
//!   and rasterisers open pixel cracks along it, so every element's outline gets the points
//!   lying on its edges (from any group) inserted, and such an element is fanned from an
//!   added centre vertex holding the element's own value. Within a group the result is a
//!   conforming mesh: every interior edge is shared by exactly two triangles.
//! * **Files.** Vertex colours are radiance L = B / pi (W m^-2 sr^-1), linear and unbounded;
//!   [`ColouredMesh::write`] applies an exposure and tone curve to bring them into [0, 1]
//!   (PLY then stores them as 8-bit sRGB, glTF's `COLOR_0` as linear floats).

use std::collections::HashMap;
use std::f32::consts::PI;
use std::path::Path;

use glam::{Vec3, Vec3A};
use prism_accel::{Bvh, Primitives, Region, SpatialIndex};
use prism_core::tonemap::ToneSettings;
use prism_core::{Aabb, Mesh, Ray, Rgb};
use rayon::prelude::*;

use crate::hierarchy::{Discrete, Hierarchy};

/// The solution as a mesh. `mesh.colors` are the vertex radiances (B / pi, linear),
/// `mesh.normals` the planes' normals and `mesh.material_ids` the surfaces' materials.
#[derive(Clone, Debug, Default)]
pub struct ColouredMesh {
    pub mesh: Mesh,
    /// Radiosity B (W/m^2) per vertex: `mesh.colors[v] * pi`.
    pub radiosity: Vec<Rgb>,
    /// Smoothing group of each vertex.
    pub group: Vec<u32>,
    /// Per triangle: the element (index into the `Discrete`) it is part of.
    pub element: Vec<u32>,
    /// Per triangle: the input surface (root of the hierarchy) it lies on.
    pub surface: Vec<u32>,
    /// Per element: its own radiance B_e / pi, for flat shading (the patches of Figure 12).
    pub element_radiance: Vec<Rgb>,
    /// How many points were inserted into element outlines to remove T-vertices.
    pub t_vertices: usize,
}

impl ColouredMesh {
    /// Display colours in [0, 1] (linear): each vertex radiance times `2^exposure`, through
    /// the tone curve. Choose the exposure so the walls come out mid-grey; the light will
    /// then clip (with `Clamp`) or roll off (`Reinhard`, `Filmic`).
    pub fn display_colours(&self, tone: &ToneSettings) -> Vec<Rgb> {
        self.mesh.colors.iter().map(|&c| tone.apply(c)).collect()
    }

    /// The mesh with display colours (see [`ColouredMesh::display_colours`]), as written.
    pub fn display_mesh(&self, tone: &ToneSettings) -> Mesh {
        Mesh { colors: self.display_colours(tone), ..self.mesh.clone() }
    }

    /// Writes the mesh with display colours, by extension: `.ply` (binary, colours as 8-bit
    /// sRGB), `.gltf` / `.glb` (`COLOR_0` linear, white unlit materials so viewers show the
    /// colours as baked, not lit again) or `.obj` (linear colours after each `v`).
    pub fn write(&self, path: &Path, tone: &ToneSettings) -> prism_scene::Result<()> {
        let mesh = self.display_mesh(tone);
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("gltf" | "glb") => prism_scene::gltf_io::write_gltf_unlit(path, &mesh),
            _ => prism_scene::mesh_io::write_mesh_file(path, &mesh),
        }
    }
}

/// Builds the coloured mesh of a solution: `radiosity[e]` is element `e`'s B (in `d` order).
///
/// # Panics
/// If `radiosity` does not have one value per element of `d`.
pub fn coloured_mesh(h: &Hierarchy, d: &Discrete, radiosity: &[Rgb]) -> ColouredMesh {
    assert_eq!(radiosity.len(), d.len(), "one radiosity per element");
    let mut out =
        ColouredMesh { element_radiance: radiosity.iter().map(|&b| b / PI).collect(), ..Default::default() };
    if d.is_empty() {
        return out;
    }
    let tol = Tolerance::of(h, d);
    let groups = smoothing_groups(h, &tol);
    let surface_of = |e: usize| h.nodes[d.elements[e] as usize].surface;
    let group_of = |e: usize| groups[surface_of(e) as usize];

    // Corners welded within their group.
    let mut corner_pos = Vec::new();
    let mut corner_group = Vec::new();
    let mut corner_start = Vec::with_capacity(d.len() + 1);
    for e in 0..d.len() {
        corner_start.push(corner_pos.len());
        for &p in d.polygon[e].vertices() {
            corner_pos.push(p);
            corner_group.push(group_of(e));
        }
    }
    corner_start.push(corner_pos.len());
    let (mut verts, corner_vertex) = weld(&corner_pos, &corner_group, tol.point);

    // Points lying on each element's edges, found among all welded vertices.
    let points = Points::new(&verts.pos, tol.point);
    let inserted: Vec<Vec<(usize, u32)>> = (0..d.len())
        .into_par_iter()
        .map_init(Vec::new, |scratch, e| {
            let c = &corner_vertex[corner_start[e]..corner_start[e + 1]];
            edge_points(&points, &verts, c, group_of(e), tol.point, scratch)
        })
        .collect();

    // Outlines with the inserted points mapped into the element's own group.
    let mut cross: HashMap<(u32, u32), u32> = HashMap::new();
    let mut outline_start = Vec::with_capacity(d.len() + 1);
    let mut outline = Vec::new();
    for e in 0..d.len() {
        outline_start.push(outline.len());
        let g = group_of(e);
        let c = &corner_vertex[corner_start[e]..corner_start[e + 1]];
        for (k, &v) in c.iter().enumerate() {
            outline.push(v);
            for &(_, p) in inserted[e].iter().filter(|x| x.0 == k) {
                let v = if verts.group[p as usize] == g {
                    p
                } else {
                    *cross.entry((g, p)).or_insert_with(|| verts.push(verts.pos[p as usize], g))
                };
                outline.push(v);
            }
        }
        out.t_vertices += inserted[e].len();
    }
    outline_start.push(outline.len());

    // Area-weighted means, taken relative to a first value so a constant field stays exact.
    let mut mean = vec![Mean::default(); verts.pos.len()];
    for e in 0..d.len() {
        for &v in &outline[outline_start[e]..outline_start[e + 1]] {
            mean[v as usize].add(radiosity[e], d.area[e]);
        }
    }
    let mut radiosity_v: Vec<Rgb> = mean.iter().map(Mean::value).collect();
    let mut normals: Vec<Vec3> = vec![Vec3::ZERO; verts.pos.len()];
    for e in 0..d.len() {
        for &v in &outline[outline_start[e]..outline_start[e + 1]] {
            normals[v as usize] = d.normal[e];
        }
    }

    // Triangles: quads split along 0-2, elements with inserted points fanned from the centre.
    let mesh = &mut out.mesh;
    for e in 0..d.len() {
        let o = &outline[outline_start[e]..outline_start[e + 1]];
        let material = h.surfaces[surface_of(e) as usize].material;
        let mut push = |t: [u32; 3], mesh: &mut Mesh| {
            mesh.indices.push(t);
            mesh.material_ids.push(material);
            out.element.push(e as u32);
            out.surface.push(surface_of(e));
        };
        let corners = d.polygon[e].count as usize;
        if o.len() == corners {
            push([o[0], o[1], o[2]], mesh);
            if corners == 4 {
                push([o[0], o[2], o[3]], mesh);
            }
            continue;
        }
        let c = verts.push(d.polygon[e].centroid(), group_of(e));
        radiosity_v.push(radiosity[e]);
        normals.push(d.normal[e]);
        for i in 0..o.len() {
            push([c, o[i], o[(i + 1) % o.len()]], mesh);
        }
    }
    mesh.positions = verts.pos;
    mesh.normals = normals;
    mesh.colors = radiosity_v.iter().map(|&b| b / PI).collect();
    out.radiosity = radiosity_v;
    out.group = verts.group;
    out
}

/// Distances below which points are the same point, from the scene's size and the smallest
/// element: loose enough for the rounding of split midpoints, tight enough for deep splits.
struct Tolerance {
    point: f32,
    plane: f32,
}

impl Tolerance {
    fn of(h: &Hierarchy, d: &Discrete) -> Tolerance {
        let bounds = h.surfaces.iter().flat_map(|s| s.polygon.vertices().iter().copied());
        let b = bounds.fold(Aabb::EMPTY, |b, p| b.union_point(p));
        let scale = (b.max - b.min).length().max(f32::MIN_POSITIVE);
        let magnitude = b.min.abs().max(b.max.abs()).max_element();
        let shortest = d
            .polygon
            .iter()
            .flat_map(|p| {
                let v = p.vertices();
                (0..v.len()).map(move |i| v[i].distance(v[(i + 1) % v.len()]))
            })
            .filter(|&l| l > 0.0)
            .fold(f32::INFINITY, f32::min);
        let point = (1e-3 * shortest).min(1e-5 * scale).max(8.0 * f32::EPSILON * magnitude);
        Tolerance { point, plane: (1e-4 * scale).max(point) }
    }
}

/// A smoothing group per surface: surfaces share one when they have the same material and
/// lie in the same oriented plane (within tolerance).
fn smoothing_groups(h: &Hierarchy, tol: &Tolerance) -> Vec<u32> {
    const NORMAL_TOL: f32 = 1e-3;
    let bin = |n: Vec3, dist: f32| {
        let q = (n / (10.0 * NORMAL_TOL)).round();
        (q.x as i32, q.y as i32, q.z as i32, (dist / (10.0 * tol.plane)).round() as i64)
    };
    let mut bins: HashMap<(u32, i32, i32, i32, i64), Vec<u32>> = HashMap::new();
    let mut planes: Vec<(Vec3, f32)> = Vec::new();
    let mut out = Vec::with_capacity(h.surfaces.len());
    for s in &h.surfaces {
        let n = s.normal;
        let dist = n.dot(s.polygon.centroid());
        let (x, y, z, w) = bin(n, dist);
        let mut found = None;
        'probe: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for dw in -1..=1 {
                        let Some(list) = bins.get(&(s.material, x + dx, y + dy, z + dz, w + dw)) else {
                            continue;
                        };
                        if let Some(&g) = list.iter().find(|&&g| {
                            let (m, e) = planes[g as usize];
                            (m - n).length() < NORMAL_TOL && (e - dist).abs() < tol.plane
                        }) {
                            found = Some(g);
                            break 'probe;
                        }
                    }
                }
            }
        }
        let g = found.unwrap_or_else(|| {
            planes.push((n, dist));
            let g = planes.len() as u32 - 1;
            bins.entry((s.material, x, y, z, w)).or_default().push(g);
            g
        });
        out.push(g);
    }
    out
}

/// Welded vertices: positions and groups.
struct Vertices {
    pos: Vec<Vec3>,
    group: Vec<u32>,
}

impl Vertices {
    fn push(&mut self, p: Vec3, g: u32) -> u32 {
        self.pos.push(p);
        self.group.push(g);
        self.pos.len() as u32 - 1
    }
}

/// Merges points of one group closer than `tol`; returns the vertices and each point's one.
/// Vertices are hashed into cells of side 4 `tol`, so a point's matches lie in its own cell
/// or in the neighbours on the sides it is nearer to: 8 cells to look in.
fn weld(pos: &[Vec3], group: &[u32], tol: f32) -> (Vertices, Vec<u32>) {
    let cell = 4.0 * tol;
    let mut verts = Vertices { pos: Vec::new(), group: Vec::new() };
    let mut heads: HashMap<(u32, [i64; 3]), u32> = HashMap::with_capacity(pos.len());
    // Vertices sharing a cell, as linked lists.
    let mut next: Vec<u32> = Vec::new();
    let mut of = Vec::with_capacity(pos.len());
    for (&p, &g) in pos.iter().zip(group) {
        let q = (p / cell).as_dvec3();
        let base = q.floor();
        let side = (q - base).to_array().map(|f| if f < 0.5 { -1 } else { 1 });
        let base = base.to_array().map(|b| b as i64);
        let mut found = None;
        'cells: for k in 0..8 {
            let c = [0, 1, 2].map(|a| base[a] + if k >> a & 1 == 1 { side[a] } else { 0 });
            let mut v = heads.get(&(g, c)).copied().unwrap_or(u32::MAX);
            while v != u32::MAX {
                if verts.pos[v as usize].distance(p) <= tol {
                    found = Some(v);
                    break 'cells;
                }
                v = next[v as usize];
            }
        }
        let v = found.unwrap_or_else(|| {
            let v = verts.push(p, g);
            let head = heads.entry((g, base)).or_insert(u32::MAX);
            next.push(*head);
            *head = v;
            v
        });
        of.push(v);
    }
    (verts, of)
}

/// The points on the open edges of one element (corners `c`, counter-clockwise): per point,
/// the edge it lies on (`k`: from corner k to k+1) and the vertex, in outline order. Where
/// vertices of several groups coincide, the element's own group's one is taken, else the
/// lowest id, so every element sharing the point picks the same one.
fn edge_points(
    points: &Points,
    verts: &Vertices,
    c: &[u32],
    g: u32,
    tol: f32,
    scratch: &mut Vec<u32>,
) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    let mut on_edge: Vec<(f32, u32)> = Vec::new();
    for k in 0..c.len() {
        let (a, b) = (verts.pos[c[k] as usize], verts.pos[c[(k + 1) % c.len()] as usize]);
        let len = a.distance(b);
        if len <= 2.0 * tol {
            continue;
        }
        let dir = (b - a) / len;
        points.near(a, b, scratch);
        on_edge.clear();
        for &v in scratch.iter() {
            let p = verts.pos[v as usize];
            let s = (p - a).dot(dir);
            if s > tol && s < len - tol && (p - a - dir * s).length() <= tol {
                on_edge.push((s, v));
            }
        }
        on_edge.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut i = 0;
        while i < on_edge.len() {
            // A run of coincident points is one point.
            let mut j = i + 1;
            while j < on_edge.len() && on_edge[j].0 - on_edge[j - 1].0 <= tol {
                j += 1;
            }
            let run = &on_edge[i..j];
            let pick = run
                .iter()
                .find(|x| verts.group[x.1 as usize] == g)
                .unwrap_or_else(|| run.iter().min_by_key(|x| x.1).expect("runs are not empty"));
            out.push((k, pick.1));
            i = j;
        }
    }
    out
}

/// Points indexed by a BVH for "which points lie in this box" questions.
struct Points {
    bvh: Bvh,
    boxes: Vec<Aabb>,
}

impl Points {
    fn new(pos: &[Vec3], pad: f32) -> Points {
        let boxes: Vec<Aabb> = pos
            .iter()
            .map(|&p| Aabb {
                min: Vec3A::from(p) - Vec3A::splat(pad),
                max: Vec3A::from(p) + Vec3A::splat(pad),
            })
            .collect();
        Points { bvh: Bvh::build(&boxes), boxes }
    }

    /// The points within `pad` of the box around `a` and `b`, sorted by id.
    fn near(&self, a: Vec3, b: Vec3, out: &mut Vec<u32>) {
        let region = Region::Box(Aabb { min: a.min(b).into(), max: a.max(b).into() });
        self.bvh.find_in(self, &region, out);
    }
}

impl Primitives for Points {
    fn count(&self) -> usize {
        self.boxes.len()
    }
    fn bounds(&self, i: u32) -> Aabb {
        self.boxes[i as usize]
    }
    fn intersect(&self, _i: u32, _ray: &Ray) -> Option<f32> {
        None
    }
}

/// An area-weighted mean kept as `first + sum w (x - first) / sum w`: exactly `first` when
/// every value is the same.
#[derive(Clone, Copy, Default)]
struct Mean {
    first: Option<Rgb>,
    dx: [f64; 3],
    w: f64,
}

impl Mean {
    fn add(&mut self, x: Rgb, w: f32) {
        let f = *self.first.get_or_insert(x);
        let d = x - f;
        for k in 0..3 {
            self.dx[k] += w as f64 * d[k] as f64;
        }
        self.w += w as f64;
    }

    fn value(&self) -> Rgb {
        let f = self.first.unwrap_or(Rgb::ZERO);
        if self.w <= 0.0 {
            return f;
        }
        f + Rgb::new((self.dx[0] / self.w) as f32, (self.dx[1] / self.w) as f32, (self.dx[2] / self.w) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_keeps_constants_exact_and_weights_by_area() {
        let mut m = Mean::default();
        for w in [0.1, 0.7, 0.33] {
            m.add(Rgb::splat(0.3), w);
        }
        assert_eq!(m.value(), Rgb::splat(0.3));
        let mut m = Mean::default();
        m.add(Rgb::splat(1.0), 1.0);
        m.add(Rgb::splat(4.0), 2.0);
        assert!((m.value() - Rgb::splat(3.0)).abs().max_element() < 1e-6);
        assert_eq!(Mean::default().value(), Rgb::ZERO);
    }

    #[test]
    fn weld_merges_close_points_of_one_group_only() {
        let tol = 1e-5;
        // The last two straddle a hash-cell boundary (cells are 4 tol wide).
        let p = [
            Vec3::ZERO,
            Vec3::splat(1e-7),
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0 + 3e-6, 0.0, 0.0),
            Vec3::new(4e-5 - 1e-6, 5.0, 0.0),
            Vec3::new(4e-5 + 1e-6, 5.0, 0.0),
            Vec3::new(4e-5 + 2e-5, 5.0, 0.0),
        ];
        let g = [0, 0, 1, 0, 0, 0, 0, 0];
        let (v, of) = weld(&p, &g, tol);
        assert_eq!(of, [0, 0, 1, 2, 2, 3, 3, 4]);
        assert_eq!(v.pos.len(), 5);
        assert_eq!(v.group, [0, 1, 0, 0, 0]);
    }
}
