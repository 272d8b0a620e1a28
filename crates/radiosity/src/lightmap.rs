//! Light maps (section 8.3): the solution baked into textures on the scene's original
//! coarse polygons, so a real-time viewer draws one textured quad per wall instead of the
//! thousands of elements.
//!
//! Each input surface gets a chart: a rectangle of texels of side `texel` (world units) over
//! the polygon, in an orthonormal frame of its plane along its first edge. The chart is an
//! isometry of the plane, so the affine texture interpolation a viewer does on any
//! triangulation of the polygon lands exactly where the texels were sampled (a bilinear
//! chart would not, for a non-parallelogram quad). Each texel holds the coloured mesh's
//! radiance at its centre; texels whose centre is off the polygon, and a gutter of `gutter`
//! texels round the chart, copy their nearest covered texel so bilinear filtering at the
//! polygon's border never reads a neighbouring chart. Charts are packed in shelves.

use std::collections::VecDeque;
use std::io::Write;
use std::path::Path;

use glam::{Vec2, Vec3};
use prism_core::image_io::{WriteOptions, write_image};
use prism_core::tonemap::ToneSettings;
use prism_core::{HdrImage, Mesh, Rgb};
use prism_scene::SceneError;
use rayon::prelude::*;

use crate::error::{RadiosityError, Result};
use crate::hierarchy::Hierarchy;
use crate::output::ColouredMesh;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightmapOptions {
    /// Side of a texel in world units.
    pub texel: f32,
    /// Texels of border round each chart.
    pub gutter: u32,
    /// The largest atlas accepted, in texels.
    pub max_texels: usize,
}

impl Default for LightmapOptions {
    fn default() -> Self {
        LightmapOptions { texel: 0.05, gutter: 1, max_texels: 1 << 24 }
    }
}

/// One surface's place in the atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chart {
    pub surface: u32,
    /// The texel rectangle in the atlas, gutter included (x right, y down from the top).
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
    /// The world point at the chart's inner corner (texel (gutter, gutter)'s outer corner),
    /// and the unit axes along chart x and y, in the surface's plane.
    pub origin: Vec3,
    pub axis_x: Vec3,
    pub axis_y: Vec3,
}

/// The atlas of radiance (linear, W m^-2 sr^-1) and where each surface is in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Lightmap {
    pub atlas: HdrImage,
    /// One per surface, in surface order.
    pub charts: Vec<Chart>,
    pub texel: f32,
    pub gutter: u32,
}

impl Lightmap {
    /// Continuous atlas coordinates of a world point of surface `s` (texel centres at +0.5).
    pub fn texel_coords(&self, s: usize, p: Vec3) -> Vec2 {
        let c = &self.charts[s];
        let q = p - c.origin;
        let g = self.gutter as f32;
        Vec2::new(
            c.x as f32 + g + q.dot(c.axis_x) / self.texel,
            c.y as f32 + g + q.dot(c.axis_y) / self.texel,
        )
    }

    /// The texture coordinate of a world point of surface `s`, with v = 0 at the bottom of
    /// the image as [`Mesh`] has it.
    pub fn uv(&self, s: usize, p: Vec3) -> Vec2 {
        let t = self.texel_coords(s, p);
        Vec2::new(t.x / self.atlas.width as f32, 1.0 - t.y / self.atlas.height as f32)
    }

    /// Surface `s`'s rectangle in texture coordinates, gutter excluded: (min, max).
    pub fn uv_rect(&self, s: usize) -> (Vec2, Vec2) {
        let c = &self.charts[s];
        let g = self.gutter;
        let (w, h) = (self.atlas.width as f32, self.atlas.height as f32);
        let (x0, x1) = ((c.x + g) as f32 / w, (c.x + c.width - g) as f32 / w);
        let (y0, y1) = ((c.y + g) as f32 / h, (c.y + c.height - g) as f32 / h);
        (Vec2::new(x0, 1.0 - y1), Vec2::new(x1, 1.0 - y0))
    }

    /// The atlas filtered bilinearly at `uv`, as a viewer samples it.
    pub fn sample(&self, uv: Vec2) -> Rgb {
        let a = &self.atlas;
        let x = uv.x * a.width as f32 - 0.5;
        let y = (1.0 - uv.y) * a.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |i: f32, j: f32| {
            a.get(
                (i as i64).clamp(0, a.width as i64 - 1) as usize,
                (j as i64).clamp(0, a.height as i64 - 1) as usize,
            )
        };
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
        let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Bakes `mesh` (the coloured mesh of a solution on `h`) into a light map.
pub fn bake(h: &Hierarchy, mesh: &ColouredMesh, opts: &LightmapOptions) -> Result<Lightmap> {
    if !(opts.texel > 0.0 && opts.texel.is_finite()) {
        return Err(RadiosityError::Settings(format!(
            "light-map texel size {} must be positive",
            opts.texel
        )));
    }
    let g = opts.gutter;
    let mut charts = Vec::with_capacity(h.surfaces.len());
    let mut texels = 0f64;
    for (s, surface) in h.surfaces.iter().enumerate() {
        let v = surface.polygon.vertices();
        let axis_x = (v[1] - v[0]).normalize_or(Vec3::X);
        let axis_y = surface.normal.cross(axis_x).normalize_or(Vec3::Y);
        let (lo, hi) = v.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), &p| {
            let q = Vec2::new((p - v[0]).dot(axis_x), (p - v[0]).dot(axis_y));
            (lo.min(q), hi.max(q))
        });
        // Rounding must not add a column of texels off the polygon when the side is a whole
        // number of texels.
        let size = ((hi - lo) / opts.texel - 1e-3).ceil().max(Vec2::ONE);
        texels += (size.x as f64 + 2.0 * g as f64) * (size.y as f64 + 2.0 * g as f64);
        if texels > opts.max_texels as f64 {
            return Err(RadiosityError::TooLarge(format!(
                "light map over {} texels at texel size {}: use larger texels",
                opts.max_texels, opts.texel
            )));
        }
        charts.push(Chart {
            surface: s as u32,
            x: 0,
            y: 0,
            width: size.x as u32 + 2 * g,
            height: size.y as u32 + 2 * g,
            origin: v[0] + axis_x * lo.x + axis_y * lo.y,
            axis_x,
            axis_y,
        });
    }
    let (width, height) = pack(&mut charts);
    if width as usize * height as usize > opts.max_texels {
        return Err(RadiosityError::TooLarge(format!(
            "light map of {width} x {height} texels is over {} texels: use larger texels",
            opts.max_texels
        )));
    }
    let mut lm = Lightmap {
        atlas: HdrImage::new(width as usize, height as usize),
        charts,
        texel: opts.texel,
        gutter: g,
    };
    // Each surface's coloured-mesh triangles.
    let mut start = vec![0usize; h.surfaces.len() + 1];
    for &s in &mesh.surface {
        start[s as usize + 1] += 1;
    }
    for i in 0..h.surfaces.len() {
        start[i + 1] += start[i];
    }
    let mut order = vec![0u32; mesh.surface.len()];
    let mut next = start.clone();
    for (t, &s) in mesh.surface.iter().enumerate() {
        order[next[s as usize]] = t as u32;
        next[s as usize] += 1;
    }
    let blocks: Vec<Vec<Rgb>> = (0..lm.charts.len())
        .into_par_iter()
        .map(|s| chart_texels(&lm, s, mesh, &order[start[s]..start[s + 1]]))
        .collect();
    for (c, block) in lm.charts.iter().zip(blocks) {
        for j in 0..c.height as usize {
            for i in 0..c.width as usize {
                lm.atlas.set(c.x as usize + i, c.y as usize + j, block[j * c.width as usize + i]);
            }
        }
    }
    Ok(lm)
}

/// Shelf packing: charts by decreasing height, left to right, a new shelf when the row is
/// full. Returns the atlas size.
fn pack(charts: &mut [Chart]) -> (u32, u32) {
    let area: f64 = charts.iter().map(|c| c.width as f64 * c.height as f64).sum();
    let widest = charts.iter().map(|c| c.width).max().unwrap_or(1);
    let width = widest.max((area.sqrt() * 1.1).ceil() as u32).max(1);
    let mut order: Vec<usize> = (0..charts.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(charts[i].height), i));
    let (mut x, mut y, mut shelf) = (0u32, 0u32, 0u32);
    for i in order {
        let c = &mut charts[i];
        if x + c.width > width {
            (x, y, shelf) = (0, y + shelf, 0);
        }
        (c.x, c.y) = (x, y);
        x += c.width;
        shelf = shelf.max(c.height);
    }
    (width, (y + shelf).max(1))
}

/// The texels of chart `s`, row by row: the coloured mesh rasterised at texel centres, then
/// every texel not covered filled from its nearest covered one (breadth first).
fn chart_texels(lm: &Lightmap, s: usize, mesh: &ColouredMesh, tris: &[u32]) -> Vec<Rgb> {
    let c = lm.charts[s];
    let (w, h) = (c.width as usize, c.height as usize);
    let mut value = vec![Rgb::ZERO; w * h];
    let mut covered = vec![false; w * h];
    // Block coordinates in which texel (i, j)'s centre is the point (i, j).
    let local = |p: Vec3| lm.texel_coords(s, p) - Vec2::new(c.x as f32 + 0.5, c.y as f32 + 0.5);
    let (mut fallback, mut fallback_area) = (Rgb::ZERO, 0.0);
    for &t in tris {
        let idx = mesh.mesh.indices[t as usize];
        let q = idx.map(|v| local(mesh.mesh.positions[v as usize]));
        let col = idx.map(|v| mesh.mesh.colors[v as usize]);
        let det = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if det.abs() <= f32::MIN_POSITIVE {
            continue;
        }
        fallback += (col[0] + col[1] + col[2]) / 3.0 * det.abs();
        fallback_area += det.abs();
        let (lo, hi) = (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]));
        let (i0, i1) = ((lo.x.ceil() as i64).max(0), (hi.x.floor() as i64).min(w as i64 - 1));
        let (j0, j1) = ((lo.y.ceil() as i64).max(0), (hi.y.floor() as i64).min(h as i64 - 1));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let p = Vec2::new(i as f32, j as f32);
                let b1 = (p - q[0]).perp_dot(q[2] - q[0]) / det;
                let b2 = (q[1] - q[0]).perp_dot(p - q[0]) / det;
                if b1.min(b2).min(1.0 - b1 - b2) < -1e-5 {
                    continue;
                }
                let (i, j) = (i as usize, j as usize);
                value[j * w + i] = col[0] + (col[1] - col[0]) * b1 + (col[2] - col[0]) * b2;
                covered[j * w + i] = true;
            }
        }
    }
    let mut queue: VecDeque<usize> = (0..w * h).filter(|&k| covered[k]).collect();
    if queue.is_empty() {
        // A polygon smaller than a texel: its mean radiance everywhere.
        let mean = if fallback_area > 0.0 { fallback / fallback_area } else { Rgb::ZERO };
        return vec![mean; w * h];
    }
    while let Some(k) = queue.pop_front() {
        let (i, j) = (k % w, k / w);
        let mut visit = |n: usize| {
            if !covered[n] {
                covered[n] = true;
                value[n] = value[k];
                queue.push_back(n);
            }
        };
        if i > 0 {
            visit(k - 1);
        }
        if i + 1 < w {
            visit(k + 1);
        }
        if j > 0 {
            visit(k - w);
        }
        if j + 1 < h {
            visit(k + w);
        }
    }
    value
}

/// The scene's original polygons, one quad or triangle per surface, with light-map texture
/// coordinates, the surfaces' normals and materials.
pub fn coarse_mesh(h: &Hierarchy, lm: &Lightmap) -> Mesh {
    let mut m = Mesh::default();
    for (s, surface) in h.surfaces.iter().enumerate() {
        let base = m.positions.len() as u32;
        for &p in surface.polygon.vertices() {
            m.positions.push(p);
            m.normals.push(surface.normal);
            m.uvs.push(lm.uv(s, p));
        }
        m.indices.push([base, base + 1, base + 2]);
        m.material_ids.push(surface.material);
        if surface.polygon.count == 4 {
            m.indices.push([base, base + 2, base + 3]);
            m.material_ids.push(surface.material);
        }
    }
    m
}

/// Writes the light-mapped coarse mesh and its atlas. The atlas goes to `image_path`
/// (`.exr`, `.hdr` and `.pfm` linear; `.png` through `tone`). The mesh goes to `mesh_path`:
/// an `.obj` also gets a `.mtl` beside it whose unlit (`illum 0`) material maps the atlas,
/// so ordinary viewers show the baked light; `.ply`, `.gltf` and `.glb` carry the light-map
/// texture coordinates only.
pub fn write_lightmap(
    h: &Hierarchy,
    lm: &Lightmap,
    mesh_path: &Path,
    image_path: &Path,
    tone: &ToneSettings,
) -> prism_scene::Result<()> {
    write_image(image_path, &lm.atlas, &WriteOptions { tone: *tone, ..Default::default() })?;
    let mesh = coarse_mesh(h, lm);
    let ext = mesh_path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("obj") {
        return prism_scene::mesh_io::write_mesh_file(mesh_path, &mesh);
    }
    let mtl = mesh_path.with_extension("mtl");
    let same_dir = image_path.parent().filter(|p| !p.as_os_str().is_empty())
        == mesh_path.parent().filter(|p| !p.as_os_str().is_empty());
    let image_ref = match (same_dir, image_path.file_name()) {
        (true, Some(name)) => name.to_string_lossy().into_owned(),
        _ => std::path::absolute(image_path).unwrap_or(image_path.to_path_buf()).display().to_string(),
    };
    let mut m = std::io::BufWriter::new(std::fs::File::create(&mtl).map_err(io(&mtl))?);
    writeln!(m, "# light map written by Prism\nnewmtl lightmap\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nillum 0")
        .and_then(|_| writeln!(m, "map_Kd {image_ref}"))
        .and_then(|_| m.flush())
        .map_err(io(&mtl))?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(mesh_path).map_err(io(mesh_path))?);
    let mtl_name = mtl.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut write = || -> std::io::Result<()> {
        writeln!(w, "# light-mapped coarse mesh written by Prism\nmtllib {mtl_name}\nusemtl lightmap")?;
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for t in &mesh.uvs {
            writeln!(w, "vt {} {}", t.x, t.y)?;
        }
        for n in &mesh.normals {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
        for t in &mesh.indices {
            let [a, b, c] = t.map(|i| i + 1);
            writeln!(w, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
        }
        w.flush()
    };
    write().map_err(io(mesh_path))
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> SceneError + '_ {
    move |e| SceneError::io(p, e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shelves_hold_every_chart_without_overlap() {
        let chart = |w: u32, h: u32| Chart {
            surface: 0,
            x: 0,
            y: 0,
            width: w,
            height: h,
            origin: Vec3::ZERO,
            axis_x: Vec3::X,
            axis_y: Vec3::Y,
        };
        let mut charts: Vec<Chart> = (0..40).map(|i| chart(3 + (i * 7) % 11, 2 + (i * 5) % 13)).collect();
        charts.push(chart(60, 1));
        let (w, h) = pack(&mut charts);
        let mut used = vec![false; (w * h) as usize];
        for c in &charts {
            assert!(c.x + c.width <= w && c.y + c.height <= h);
            for y in c.y..c.y + c.height {
                for x in c.x..c.x + c.width {
                    assert!(!std::mem::replace(&mut used[(y * w + x) as usize], true), "overlap at {x},{y}");
                }
            }
        }
        let area: u32 = charts.iter().map(|c| c.width * c.height).sum();
        assert!(area * 2 >= w * h, "{w} x {h} for {area} texels");
    }
}
