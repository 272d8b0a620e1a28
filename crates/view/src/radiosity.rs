//! Radiosity in the viewer: the scene solved once by progressive refinement (as `prism
//! radiosity` solves it, with its default settings), then the view-independent coloured mesh
//! walked through with the rasterizer at frame rate.
//!
//! * The coloured mesh becomes a [`RasterScene`] of one white material lit only by an
//!   ambient of 1, so each pixel shows the mesh's radiance `B / pi` (Gouraud-interpolated
//!   between vertices, or each element's own value with flat shading, which shows the
//!   elements as the notes' Figure 12 does).
//! * Snapshots of the radiosities along the solve (after 1, 2, 3, 4, 6, 8, 12, 16, ...
//!   shots) are kept, so the page can step through how the light spread shot by shot.
//! * A wireframe draws element edges (darkened) and patch edges (orange) over the image,
//!   hidden where the depth buffer has something nearer: where adaptive subdivision split
//!   elements, the wireframe is denser.
//!
//! A solve takes seconds (form factors); it runs on its own thread ([`crate::solver`]) while
//! the camera stays live over the partly solved mesh, and stops early (and is thrown away)
//! when the page leaves the method or changes what it depends on ([`SolveKey`]).

use crate::lines::draw_lines;
use crate::protocol::MAX_STEP;
use crate::rasterize::Drawn;
use glam::{Vec2, Vec3};
use prism_core::{Aabb, Camera, Mesh, Rgb};
use prism_radiosity::output::{ColouredMesh, coloured_mesh};
use prism_radiosity::pipeline::{Adaptive, Settings as SolveConfig, Solved, solve_scene_until};
use prism_radiosity::solve::{Progress, SolveSettings};
use prism_radiosity::{Discrete, Hierarchy, Sizes};
use prism_raster::{
    DebugView, RasterCamera, RasterObject, RasterOptions, RasterScene, Shading, Triangle, Vertex,
};
use prism_scene::{Material, Scene};
use serde_json::json;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Element edges: the image under them times this.
const ELEMENT_LINE_DIM: f32 = 0.35;
/// Patch edges (linear radiance, bright enough to show at the default exposure).
const PATCH_LINE: Rgb = Rgb::new(1.0, 0.55, 0.05);

/// The radiosities after `shot` shots.
struct Snapshot {
    shot: usize,
    shot_fraction: f32,
    radiosity: Vec<Rgb>,
}

/// What a solution depends on besides the scene: a change solves again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveKey {
    /// Rounds of adaptive subdivision.
    pub refine: u32,
    /// Longest patch and element edges (0: the scene's defaults).
    pub patch_size: f32,
    pub element_size: f32,
}

impl SolveKey {
    pub fn of(s: &crate::settings::Settings) -> SolveKey {
        SolveKey { refine: s.refine, patch_size: s.patch_size, element_size: s.element_size }
    }

    /// The sizes to solve `input` with: the scene's default patch where none is given, an
    /// element a quarter of the patch where none is given, and never larger than its patch.
    pub fn sizes(&self, input: &prism_radiosity::SceneSurfaces) -> Sizes {
        let d = prism_radiosity::pipeline::default_sizes(input);
        let patch = if self.patch_size > 0.0 { self.patch_size } else { d.patch };
        let element = if self.element_size > 0.0 { self.element_size } else { patch / 4.0 };
        Sizes { patch, element: element.min(patch) }
    }
}

/// A solved scene ready to draw.
pub struct RadiosityView {
    /// What it was solved with.
    pub key: SolveKey,
    solved: Solved,
    snapshots: Vec<Snapshot>,
    solve_ms: f64,
    background: Rgb,
    bounds: Aabb,
    /// The step shown and its two meshes (smooth, flat), rebuilt when the step changes.
    shown: Option<(u32, RasterScene, RasterScene)>,
    element_edges: Vec<[Vec3; 2]>,
    patch_edges: Vec<[Vec3; 2]>,
}

/// The most elements the viewer solves (the Cornell box has 7,296 at the default sizes; a
/// solve grows with elements times shots, and the page waits for it).
pub const MAX_ELEMENTS: f64 = 200_000.0;

/// Shots after which a snapshot is kept: 1 to 4, then 1 and 1.5 times each power of two.
fn keeps(shot: usize) -> bool {
    shot <= 4 || shot.is_power_of_two() || (shot % 3 == 0 && (shot / 3).is_power_of_two())
}

/// The viewer's solve settings: `prism radiosity`'s defaults, `refine` adaptive rounds.
pub fn solve_config(refine: u32) -> SolveConfig {
    SolveConfig {
        solve: SolveSettings { max_shots: 10_000, ..Default::default() },
        adaptive: Adaptive { shadows: false, rounds: refine as usize, threshold: 0.25, min_size: 0.0 },
        ..Default::default()
    }
}

impl RadiosityView {
    /// Solve `scene`; `report` is told every shot (false: stop, `Ok(None)`), and raising
    /// `cancel` stops it too, also before the first shot (while patches, elements and
    /// visibility are set up).
    pub fn solve(
        scene: &Scene,
        key: SolveKey,
        report: &mut dyn FnMut(&Progress, &Hierarchy) -> bool,
        cancel: Option<&AtomicBool>,
    ) -> Result<Option<Self>, String> {
        let t = Instant::now();
        let input = prism_radiosity::scene_surfaces(scene, &Default::default()).map_err(|e| e.to_string())?;
        let sizes = key.sizes(&input);
        sizes.check().map_err(|e| e.to_string())?;
        let bound = prism_radiosity::hierarchy::element_bound(&input, sizes);
        if bound > MAX_ELEMENTS {
            return Err(format!(
                "{} would make up to {bound:.0} elements with patches of {} and elements of {}, more than the viewer solves ({MAX_ELEMENTS}); choose larger sizes",
                scene.name, sizes.patch, sizes.element
            ));
        }
        drop(input);
        let mut config = solve_config(key.refine);
        config.sizes = Some(sizes);
        let mut snapshots: Vec<Snapshot> = Vec::new();
        let mut round_nodes = usize::MAX;
        let mut stopped = false;
        let mut progress = |p: Progress, h: &Hierarchy| {
            if let Progress::Shot { shot, shot_fraction, radiosity } = &p {
                let (shot, shot_fraction) = (*shot, *shot_fraction);
                // A new round (adaptive subdivision solves again on a grown hierarchy):
                // only the last round's snapshots belong to the final mesh.
                if h.nodes.len() != round_nodes || snapshots.last().is_some_and(|s| s.shot >= shot) {
                    snapshots.clear();
                    round_nodes = h.nodes.len();
                }
                if keeps(shot) && snapshots.len() < MAX_STEP as usize {
                    snapshots.push(Snapshot { shot, shot_fraction, radiosity: radiosity.to_vec() });
                }
            }
            let go = report(&p, h);
            stopped |= !go;
            go
        };
        let solved = solve_scene_until(scene, &config, &mut progress, cancel).map_err(|e| e.to_string())?;
        let Some(solved) = solved else { return Ok(None) };
        if stopped || solved.solution.stats.interrupted {
            return Ok(None);
        }
        let d = &solved.solution.discrete;
        snapshots.retain(|s| s.radiosity.len() == d.len());
        let edges = |polys: &[prism_radiosity::Polygon]| -> Vec<[Vec3; 2]> {
            polys
                .iter()
                .flat_map(|p| {
                    let v = p.vertices();
                    (0..v.len()).map(move |i| [v[i], v[(i + 1) % v.len()]])
                })
                .collect()
        };
        let element_edges = edges(&d.polygon);
        let patch_edges = edges(&d.patch_poly);
        let bounds =
            solved.input.occluders.iter().flat_map(|t| t.iter()).fold(Aabb::EMPTY, |b, &p| b.union_point(p));
        Ok(Some(RadiosityView {
            key,
            solved,
            snapshots,
            solve_ms: t.elapsed().as_secs_f64() * 1e3,
            background: scene.settings.background,
            bounds,
            shown: None,
            element_edges,
            patch_edges,
        }))
    }

    /// Step `k`'s radiosities (0 or past the last snapshot: the solution) and its shot count.
    fn step(&self, k: u32) -> (&[Rgb], usize, f32) {
        let sol = &self.solved.solution;
        match self.snapshots.get((k as usize).wrapping_sub(1)) {
            Some(s) if k > 0 => (&s.radiosity, s.shot, s.shot_fraction),
            _ => (&sol.radiosity, sol.stats.iterations, 1.0 - sol.stats.residual),
        }
    }

    /// Make step `k`'s meshes the shown ones; returns the step shown.
    fn prepare(&mut self, k: u32, camera: &Camera) -> u32 {
        let k = if (k as usize) <= self.snapshots.len() { k } else { 0 };
        if self.shown.as_ref().is_none_or(|s| s.0 != k) {
            let (b, _, _) = self.step(k);
            let d: &Discrete = &self.solved.solution.discrete;
            let cm = coloured_mesh(&self.solved.hierarchy, d, b);
            let smooth = raster_scene(&cm.mesh, camera, self.background, self.bounds);
            let flat = raster_scene(&flat_mesh(&cm), camera, self.background, self.bounds);
            self.shown = Some((k, smooth, flat));
        }
        k
    }

    /// One frame: the coloured mesh from `camera`, the wireframe over it when asked. Raising
    /// `cancel` stops it (its image is then partial: throw it away).
    pub fn draw(
        &mut self,
        camera: &Camera,
        s: &crate::settings::Settings,
        cancel: Option<&AtomicBool>,
    ) -> Result<Drawn, String> {
        let t = Instant::now();
        let k = self.prepare(s.step, camera);
        let Some((_, smooth, flat)) = &self.shown else { return Err("no mesh to draw".into()) };
        let scene = if s.shading == crate::protocol::ShadingMode::Flat { flat } else { smooth };
        let options =
            RasterOptions { shading: Shading::Gouraud, emitters_as_lights: false, ..Default::default() };
        let out = crate::rasterize::render(scene, camera, &options, cancel)?;
        let mut image = out.image;
        let mut lines = 0;
        if s.wireframe {
            let depth_options = RasterOptions { debug: Some(DebugView::Depth), ..options };
            let depth = crate::rasterize::render(scene, camera, &depth_options, cancel)?.image;
            let rc = RasterCamera::fitted(camera, &self.bounds, None, None).map_err(|e| e.to_string())?;
            let near = 1e-4 * self.bounds.extent().length().max(1e-3);
            let dim = |c: Rgb| c * ELEMENT_LINE_DIM;
            lines += draw_lines(&mut image, Some(&depth), &rc, near, &self.element_edges, &dim);
            lines += draw_lines(&mut image, Some(&depth), &rc, near, &self.patch_edges, &|_| PATCH_LINE);
        }
        let sol = &self.solved.solution;
        let (_, shots, fraction) = self.step(k);
        let [absorbed, unshot, lost] = sol.energy.shares();
        let stats = json!({
            "kind": "radiosity",
            "elements": sol.stats.elements,
            "patches": sol.stats.patches,
            "element_size": self.solved.sizes.element,
            "patch_size": self.solved.sizes.patch,
            "refine": self.key.refine,
            "refined": self.solved.refine_reports.iter().map(|r| r.split).collect::<Vec<_>>(),
            "shots": sol.stats.iterations,
            "form_factor_ms": sol.stats.form_factor_ms,
            "solve_ms": self.solve_ms,
            "energy": {
                "emitted_w": prism_core::color::luminance(sol.energy.emitted),
                "absorbed": absorbed, "unshot": unshot, "lost": lost,
            },
            "steps": self.snapshots.iter().map(|s| s.shot).collect::<Vec<_>>(),
            "step": k,
            "step_shots": shots,
            "step_shot_fraction": fraction,
            "mesh_triangles": scene.triangle_count(),
            "triangles_drawn": out.stats.triangles_drawn,
            "wireframe_lines": lines,
        });
        Ok(Drawn { image, stats, time_ms: t.elapsed().as_secs_f64() * 1e3 })
    }
}

/// Each triangle with its own corners, coloured by its element's radiance.
fn flat_mesh(cm: &ColouredMesh) -> Mesh {
    let m = &cm.mesh;
    let mut out = Mesh::default();
    for (t, tri) in m.indices.iter().enumerate() {
        let c = cm.element.get(t).and_then(|&e| cm.element_radiance.get(e as usize)).copied();
        let base = out.positions.len() as u32;
        for &v in tri {
            out.positions.push(m.positions[v as usize]);
            if let Some(n) = m.normals.get(v as usize) {
                out.normals.push(*n);
            }
            out.colors.push(c.unwrap_or(Rgb::ZERO));
        }
        out.indices.push([base, base + 1, base + 2]);
    }
    if out.normals.len() != out.positions.len() {
        out.normals.clear();
    }
    out
}

/// A mesh whose vertex colours are radiances, as a scene whose pixels show them: one white
/// material, no lights, an ambient of 1 (`colour = Kd * ambient`, Kd the vertex colour).
pub fn raster_scene(mesh: &Mesh, camera: &Camera, background: Rgb, bounds: Aabb) -> RasterScene {
    let mut flags = Triangle::BARYCENTRIC_UV;
    if mesh.normals.len() != mesh.positions.len() {
        flags |= Triangle::FLAT_NORMALS;
    }
    let vertices: Vec<Vertex> = (0..mesh.positions.len())
        .map(|i| Vertex {
            position: mesh.positions[i],
            normal: mesh.normals.get(i).and_then(|n| n.try_normalize()).unwrap_or(Vec3::Y),
            uv: Vec2::ZERO,
            color: mesh.colors.get(i).copied().unwrap_or(Rgb::ZERO),
        })
        .collect();
    let triangles: Vec<Triangle> = mesh.indices.iter().map(|&v| Triangle { v, material: 0, flags }).collect();
    let mesh_bounds = vertices.iter().fold(Aabb::EMPTY, |b, v| b.union_point(v.position));
    RasterScene {
        objects: vec![RasterObject {
            name: "radiosity".into(),
            kind: "mesh",
            triangles: 0..triangles.len() as u32,
            vertices: 0..vertices.len() as u32,
            bounds: mesh_bounds,
        }],
        vertices,
        triangles,
        materials: vec![Material::diffuse("radiosity", Rgb::ONE)],
        textures: Vec::new(),
        lights: Vec::new(),
        emitters: Vec::new(),
        camera: camera.clone(),
        background,
        ambient: Rgb::ONE,
        environment: None,
        bounds: mesh_bounds.union(bounds),
    }
}

/// The status line the page shows while a solve runs.
pub fn solving_message(scene: &Scene, refine: u32) -> String {
    let round = if refine > 0 { format!(" with {refine} adaptive rounds") } else { String::new() };
    format!("solving radiosity for {}{round} (this takes seconds; the camera stays live)", scene.name)
}
