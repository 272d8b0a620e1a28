//! The scene as radiosity sees it: planar convex polygons (quads where two triangles make
//! one, else triangles), each with one material, plus every triangle as an occluder.
//!
//! Quads matter: the Cornell box's walls arrive as triangle pairs, and subdividing a pair of
//! thin triangles gives slivers where a quad gives square elements (the notes' Figure 10).

use std::collections::HashMap;

use glam::{Vec2, Vec3};
use prism_core::Mesh;
use prism_scene::tessellate::{Tessellation, tessellate};
use prism_scene::{Material, Scene};

use crate::error::{RadiosityError, Result};

/// A planar convex triangle (`count == 3`) or quad (`count == 4`), counter-clockwise seen
/// from its front.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polygon {
    pub corners: [Vec3; 4],
    pub uvs: [Vec2; 4],
    pub count: u8,
}

impl Polygon {
    pub fn triangle(p: [Vec3; 3], uv: [Vec2; 3]) -> Polygon {
        Polygon { corners: [p[0], p[1], p[2], p[2]], uvs: [uv[0], uv[1], uv[2], uv[2]], count: 3 }
    }

    pub fn vertices(&self) -> &[Vec3] {
        &self.corners[..self.count as usize]
    }

    /// Newell's normal times twice the area (exact for planar polygons).
    fn area_vector(&self) -> Vec3 {
        let v = self.vertices();
        let mut n = Vec3::ZERO;
        for i in 0..v.len() {
            n += v[i].cross(v[(i + 1) % v.len()]);
        }
        n
    }

    pub fn normal(&self) -> Vec3 {
        self.area_vector().normalize_or_zero()
    }

    pub fn area(&self) -> f32 {
        self.area_vector().length() * 0.5
    }

    /// The area-weighted centroid.
    pub fn centroid(&self) -> Vec3 {
        let v = self.vertices();
        let (mut c, mut w) = (Vec3::ZERO, 0.0);
        for i in 1..v.len() - 1 {
            let a = (v[i] - v[0]).cross(v[i + 1] - v[0]).length();
            c += (v[0] + v[i] + v[i + 1]) * (a / 3.0);
            w += a;
        }
        if w > 0.0 { c / w } else { v[0] }
    }

    pub fn centroid_uv(&self) -> Vec2 {
        let n = self.count as usize;
        self.uvs[..n].iter().copied().sum::<Vec2>() / n as f32
    }

    /// The longest edge.
    pub fn diameter(&self) -> f32 {
        let v = self.vertices();
        let mut d: f32 = 0.0;
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                d = d.max(v[i].distance(v[j]));
            }
        }
        d
    }

    /// The longest edge: the size that patch and element sizes refer to.
    pub fn longest_edge(&self) -> f32 {
        let v = self.vertices();
        (0..v.len()).map(|i| v[i].distance(v[(i + 1) % v.len()])).fold(0.0, f32::max)
    }

    /// Splits into a grid: `nu x nv` bilinear cells for a quad (`nu` along the first edge),
    /// `nu^2` triangles for a triangle (`nv` ignored), orientation kept.
    pub fn split_grid(&self, nu: usize, nv: usize, out: &mut Vec<Polygon>) {
        let c = &self.corners;
        let u = &self.uvs;
        if self.count == 3 {
            let n = nu.max(1);
            let at = |i: usize, j: usize| {
                let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
                (c[0] + (c[1] - c[0]) * a + (c[2] - c[0]) * b, u[0] + (u[1] - u[0]) * a + (u[2] - u[0]) * b)
            };
            for j in 0..n {
                for i in 0..n - j {
                    let (p0, p1, p2) = (at(i, j), at(i + 1, j), at(i, j + 1));
                    out.push(Polygon::triangle([p0.0, p1.0, p2.0], [p0.1, p1.1, p2.1]));
                    if i + j + 1 < n {
                        let p3 = at(i + 1, j + 1);
                        out.push(Polygon::triangle([p1.0, p3.0, p2.0], [p1.1, p3.1, p2.1]));
                    }
                }
            }
            return;
        }
        let (nu, nv) = (nu.max(1), nv.max(1));
        let at = |s: f32, t: f32| {
            let p = (c[0] * (1.0 - s) + c[1] * s) * (1.0 - t) + (c[3] * (1.0 - s) + c[2] * s) * t;
            let uv = (u[0] * (1.0 - s) + u[1] * s) * (1.0 - t) + (u[3] * (1.0 - s) + u[2] * s) * t;
            (p, uv)
        };
        for j in 0..nv {
            for i in 0..nu {
                let (s0, s1) = (i as f32 / nu as f32, (i + 1) as f32 / nu as f32);
                let (t0, t1) = (j as f32 / nv as f32, (j + 1) as f32 / nv as f32);
                let k = [at(s0, t0), at(s1, t0), at(s1, t1), at(s0, t1)];
                out.push(Polygon { corners: k.map(|x| x.0), uvs: k.map(|x| x.1), count: 4 });
            }
        }
    }

    /// The grid [`Polygon::split_grid`] needs so no cell edge is longer than `size`, at most
    /// `cap` cells a side.
    pub fn grid_for(&self, size: f32, cap: usize) -> (usize, usize) {
        let c = &self.corners;
        let cells = |len: f32| ((len / size * 0.9999).ceil() as usize).clamp(1, cap);
        if self.count == 3 {
            (cells(self.longest_edge()), 1)
        } else {
            let ls = (c[1] - c[0]).length().max((c[2] - c[3]).length());
            let lt = (c[3] - c[0]).length().max((c[2] - c[1]).length());
            (cells(ls), cells(lt))
        }
    }

    /// Splits into 2 or 4 children: triangles by their edge midpoints; quads bilinearly, in
    /// both directions unless one is over 1.5 times the other, so elements stay square-ish.
    pub fn split(&self, out: &mut Vec<Polygon>) {
        let mid = |a: usize, b: usize| {
            ((self.corners[a] + self.corners[b]) * 0.5, (self.uvs[a] + self.uvs[b]) * 0.5)
        };
        if self.count == 3 {
            let (m01, u01) = mid(0, 1);
            let (m12, u12) = mid(1, 2);
            let (m20, u20) = mid(2, 0);
            let [a, b, c] = [self.corners[0], self.corners[1], self.corners[2]];
            let [ua, ub, uc] = [self.uvs[0], self.uvs[1], self.uvs[2]];
            out.push(Polygon::triangle([a, m01, m20], [ua, u01, u20]));
            out.push(Polygon::triangle([m01, b, m12], [u01, ub, u12]));
            out.push(Polygon::triangle([m20, m12, c], [u20, u12, uc]));
            out.push(Polygon::triangle([m01, m12, m20], [u01, u12, u20]));
            return;
        }
        let c = &self.corners;
        let ls = (c[1] - c[0]).length() + (c[2] - c[3]).length();
        let lt = (c[3] - c[0]).length() + (c[2] - c[1]).length();
        let (ns, nt) = if ls > 1.5 * lt {
            (2, 1)
        } else if lt > 1.5 * ls {
            (1, 2)
        } else {
            (2, 2)
        };
        let at = |s: f32, t: f32| {
            let p = (c[0] * (1.0 - s) + c[1] * s) * (1.0 - t) + (c[3] * (1.0 - s) + c[2] * s) * t;
            let u = &self.uvs;
            let uv = (u[0] * (1.0 - s) + u[1] * s) * (1.0 - t) + (u[3] * (1.0 - s) + u[2] * s) * t;
            (p, uv)
        };
        for j in 0..nt {
            for i in 0..ns {
                let (s0, s1) = (i as f32 / ns as f32, (i + 1) as f32 / ns as f32);
                let (t0, t1) = (j as f32 / nt as f32, (j + 1) as f32 / nt as f32);
                let k = [at(s0, t0), at(s1, t0), at(s1, t1), at(s0, t1)];
                out.push(Polygon { corners: k.map(|x| x.0), uvs: k.map(|x| x.1), count: 4 });
            }
        }
    }
}

/// One polygon of the input with its material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub polygon: Polygon,
    pub normal: Vec3,
    pub material: u32,
    /// Index of the scene object it came from.
    pub object: u32,
}

/// What radiosity takes from a scene.
#[derive(Clone, Debug, Default)]
pub struct SceneSurfaces {
    /// Opaque surfaces: they become patches and elements.
    pub surfaces: Vec<Surface>,
    /// Every triangle of the scene, transparent ones included: they block light.
    pub occluders: Vec<[Vec3; 3]>,
    /// For each occluder, the surface it is part of (`NONE` for transparent ones).
    pub occluder_surface: Vec<u32>,
    /// Triangles of transparent objects (not patches; the specular pass draws them).
    pub transparent_triangles: usize,
}

/// Whether a material takes part in the radiosity exchange: everything opaque does (its
/// mirror part, if any, is left to the specular pass).
pub fn is_patch_material(m: &Material) -> bool {
    m.transparency <= 0.0
}

/// Every object of `scene` as polygons. Curved shapes are tessellated with `tess`.
pub fn scene_surfaces(scene: &Scene, tess: &Tessellation) -> Result<SceneSurfaces> {
    let mut out = SceneSurfaces::default();
    for (oi, object) in scene.objects.iter().enumerate() {
        let Some(mesh) = tessellate(object, tess) else {
            continue; // degenerate shapes have no area: nothing to light or to block
        };
        let first = out.occluders.len();
        for i in 0..mesh.triangle_count() {
            out.occluders.push(mesh.triangle(i));
            out.occluder_surface.push(crate::hierarchy::NONE);
        }
        let opaque = |mat: u32| scene.materials.get(mat as usize).is_some_and(is_patch_material);
        if let Some(&bad) = mesh.material_ids.iter().find(|&&m| m as usize >= scene.materials.len()) {
            return Err(RadiosityError::Input(format!(
                "object {} ({}) refers to material {bad}, but the scene has {}",
                oi,
                object.name,
                scene.materials.len()
            )));
        }
        for (polygon, material, tris) in pair_into_quads(&mesh) {
            if !opaque(material) {
                out.transparent_triangles += 1;
                continue;
            }
            let normal = polygon.normal();
            if normal == Vec3::ZERO || !polygon.area().is_finite() {
                continue;
            }
            for t in tris.into_iter().flatten() {
                out.occluder_surface[first + t as usize] = out.surfaces.len() as u32;
            }
            out.surfaces.push(Surface { polygon, normal, material, object: oi as u32 });
        }
    }
    if out.surfaces.is_empty() {
        return Err(RadiosityError::Input("the scene has no opaque polygons to make patches from".into()));
    }
    Ok(out)
}

/// Welds vertices by exact position, then joins each triangle with the neighbour across its
/// longest edge when both are coplanar, share the material and make a convex quad. Returns
/// each polygon with its material and the mesh triangles it covers.
pub fn pair_into_quads(mesh: &Mesh) -> Vec<(Polygon, u32, [Option<u32>; 2])> {
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let weld: Vec<u32> = mesh
        .positions
        .iter()
        .map(|&p| {
            let n = ids.len() as u32;
            *ids.entry(key(p)).or_insert(n)
        })
        .collect();
    let tri = |t: usize| mesh.indices[t].map(|i| weld[i as usize]);
    let material = |t: usize| mesh.material_ids.get(t).copied().unwrap_or(0);
    let uv = |t: usize, k: usize| {
        mesh.uvs.get(mesh.indices[t][k] as usize).copied().unwrap_or_else(|| default_uv(mesh, t, k))
    };
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in 0..mesh.triangle_count() {
        let v = tri(t);
        for k in 0..3 {
            edges.insert((v[k], v[(k + 1) % 3]), t);
        }
    }
    let mut used = vec![false; mesh.triangle_count()];
    let mut out = Vec::with_capacity(mesh.triangle_count());
    for t in 0..mesh.triangle_count() {
        if used[t] {
            continue;
        }
        used[t] = true;
        let p = mesh.triangle(t);
        let v = tri(t);
        // The longest edge k -> k+1 is the candidate diagonal.
        let k = (0..3)
            .max_by(|&a, &b| {
                p[a].distance_squared(p[(a + 1) % 3]).total_cmp(&p[b].distance_squared(p[(b + 1) % 3]))
            })
            .unwrap_or(0);
        let (b, c) = ((k + 1) % 3, k);
        let a = (k + 2) % 3;
        let quad =
            edges.get(&(v[b], v[c])).copied().filter(|&u| !used[u] && material(u) == material(t)).and_then(
                |u| {
                    let w = tri(u);
                    let d = (0..3).find(|&i| w[i] != v[b] && w[i] != v[c])?;
                    let pu = mesh.triangle(u);
                    // Quad a, c(k), d, b: t is (a, k, k+1) turning the same way.
                    let q = Polygon {
                        corners: [p[a], p[c], pu[d], p[b]],
                        uvs: [uv(t, a), uv(t, c), uv(u, d), uv(t, b)],
                        count: 4,
                    };
                    (is_planar_convex(&q)).then_some((u, q))
                },
            );
        match quad {
            Some((u, q)) => {
                used[u] = true;
                out.push((q, material(t), [Some(t as u32), Some(u as u32)]));
            }
            None => {
                let tri = Polygon::triangle(p, [uv(t, 0), uv(t, 1), uv(t, 2)]);
                out.push((tri, material(t), [Some(t as u32), None]))
            }
        }
    }
    out
}

/// Without texture coordinates, the triangle's own corners (0,0), (1,0), (0,1).
fn default_uv(_mesh: &Mesh, _t: usize, k: usize) -> Vec2 {
    [Vec2::ZERO, Vec2::X, Vec2::Y][k]
}

fn is_planar_convex(q: &Polygon) -> bool {
    let n = q.normal();
    if n == Vec3::ZERO {
        return false;
    }
    let size = q.diameter();
    let c = &q.corners;
    (0..4).all(|i| {
        let turn = (c[(i + 1) % 4] - c[i]).cross(c[(i + 2) % 4] - c[(i + 1) % 4]);
        turn.dot(n) > 1e-6 * size * size && ((c[i] - c[0]).dot(n)).abs() <= 1e-4 * size
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_scene::builtin::builtin;

    #[test]
    fn cornell_box_walls_become_quads() {
        let scene = builtin("cornell").unwrap();
        let s = scene_surfaces(&scene, &Tessellation::default()).unwrap();
        // Five walls and the light, plus two boxes of six faces each: all quads.
        assert_eq!(
            s.surfaces.len(),
            6 + 12,
            "{:?}",
            s.surfaces.iter().map(|s| s.polygon.count).collect::<Vec<_>>()
        );
        assert!(s.surfaces.iter().all(|s| s.polygon.count == 4));
        let area: f32 = s.surfaces.iter().take(5).map(|s| s.polygon.area()).sum();
        assert!((area - 20.0).abs() < 1e-4, "walls {area}");
        // The floor faces up, into the box.
        assert!(s.surfaces[0].normal.dot(Vec3::Y) > 0.999);
        assert_eq!(s.occluders.len(), 2 * 6 + 2 * 12);
        assert!(s.occluder_surface.iter().all(|&o| (o as usize) < s.surfaces.len()));
        for (t, &o) in s.occluder_surface.iter().enumerate() {
            let n = (s.occluders[t][1] - s.occluders[t][0]).cross(s.occluders[t][2] - s.occluders[t][0]);
            assert!(n.normalize().dot(s.surfaces[o as usize].normal) > 0.9999);
        }
    }

    #[test]
    fn grid_splits_tile_the_polygon() {
        let q = Polygon {
            corners: [
                Vec3::ZERO,
                Vec3::new(3.0, 0.0, 0.0),
                Vec3::new(3.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            uvs: [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            count: 4,
        };
        assert_eq!(q.grid_for(0.5, 15), (6, 2));
        assert_eq!(q.grid_for(0.01, 15), (15, 15), "capped");
        let mut kids = Vec::new();
        q.split_grid(6, 2, &mut kids);
        assert_eq!(kids.len(), 12);
        assert!(kids.iter().all(|k| (k.area() - 0.25).abs() < 1e-6 && k.longest_edge() <= 0.5 + 1e-6));
        let t = Polygon::triangle([Vec3::ZERO, Vec3::X * 2.0, Vec3::Y * 2.0], [Vec2::ZERO, Vec2::X, Vec2::Y]);
        kids.clear();
        t.split_grid(5, 1, &mut kids);
        assert_eq!(kids.len(), 25);
        let area: f32 = kids.iter().map(Polygon::area).sum();
        assert!((area - 2.0).abs() < 1e-5);
        assert!(kids.iter().all(|k| k.normal().dot(Vec3::Z) > 0.9999 && (k.area() - 0.08).abs() < 1e-5));
    }

    #[test]
    fn splitting_keeps_area_and_orientation() {
        let q = Polygon {
            corners: [
                Vec3::ZERO,
                Vec3::new(4.0, 0.0, 0.0),
                Vec3::new(4.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            uvs: [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            count: 4,
        };
        let mut kids = Vec::new();
        q.split(&mut kids);
        assert_eq!(kids.len(), 2, "a 4:1 quad splits along its long side only");
        let t = Polygon::triangle([Vec3::ZERO, Vec3::X, Vec3::Y], [Vec2::ZERO, Vec2::X, Vec2::Y]);
        t.split(&mut kids);
        assert_eq!(kids.len(), 6);
        let a: f32 = kids[..2].iter().map(Polygon::area).sum();
        let b: f32 = kids[2..].iter().map(Polygon::area).sum();
        assert!((a - 4.0).abs() < 1e-5 && (b - 0.5).abs() < 1e-6);
        assert!(kids.iter().all(|k| k.normal().dot(Vec3::Z) > 0.9999));
    }
}
