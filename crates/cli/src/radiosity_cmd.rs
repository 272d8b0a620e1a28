//! `prism radiosity`: solve a scene by radiosity, write the coloured mesh, light maps and
//! images from its camera; progress snapshots like the notes' Figure 12.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prism_core::HdrImage;
use prism_core::image_io::{WriteOptions, write_image};
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_radiosity::display::{Display, DisplayOptions, Shading};
use prism_radiosity::formfactor::FormFactorMethod;
use prism_radiosity::lightmap::{LightmapOptions, bake, write_lightmap};
use prism_radiosity::output::coloured_mesh;
use prism_radiosity::pipeline::{Adaptive, Settings, Solved, solve_scene};
use prism_radiosity::solve::{Method, Progress, SolveSettings, SolveStats};
use prism_radiosity::transport::FormFactorSettings;
use prism_radiosity::{Discrete, Hierarchy, Sizes};
use prism_scene::Scene;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ShadingArg {
    Gouraud,
    Flat,
}

/// Options shared by `prism radiosity` and `prism render --method radiosity`.
#[derive(Args, Debug, Clone)]
pub struct SolveArgs {
    /// Solver: matrix-jacobi, matrix-gs, progressive or hierarchical.
    #[arg(long = "radiosity-method", default_value = "progressive")]
    pub radiosity_method: Method,
    /// Form factors: analytic (exact contour integral with shadow rays), hemicube or raycast.
    #[arg(long = "form-factor", default_value = "analytic")]
    pub form_factor: FormFactorMethod,
    /// Longest patch edge (shooters, matrix unknowns); default: an eighth of the largest surface.
    #[arg(long)]
    pub patch_size: Option<f32>,
    /// Longest element edge (receivers); default: a quarter of the patch size.
    #[arg(long)]
    pub element_size: Option<f32>,
    /// Pixels along the hemicube's top face.
    #[arg(long, default_value_t = 128)]
    pub hemicube_res: usize,
    /// Shadow rays per form factor (analytic, raycast, hierarchical links).
    #[arg(long, default_value_t = 4)]
    pub ff_samples: u32,
    /// Progressive: stop when this fraction of the energy is shot.
    #[arg(long, default_value_t = 0.99)]
    pub fraction: f32,
    /// Progressive: stop after this many shots even if --fraction is not reached. Meshes of
    /// many small patches have a long tail: Lucy (100k triangles) has 97.8% shot after 300
    /// shots and needs tens of thousands more for 99%.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub max_shots: u64,
    /// Matrix and hierarchical: stop when an iteration changes radiosity by less than this (relative).
    #[arg(long, default_value_t = 1e-4)]
    pub tolerance: f32,
    /// Progressive: add the ambient term (an estimate of the light not yet shot).
    #[arg(long)]
    pub ambient: bool,
    /// Hierarchical: link nodes whose form-factor estimates are below this.
    #[arg(long, default_value_t = 0.02)]
    pub f_eps: f32,
    /// Cast rays from the lights past occluder edges and subdivide where shadows will fall, before solving.
    #[arg(long)]
    pub shadow_subdivision: bool,
    /// Rounds of subdividing where neighbouring elements differ, each followed by a new solution.
    #[arg(long, default_value_t = 0)]
    pub refine: usize,
    /// --refine: relative difference between neighbours that splits them.
    #[arg(long, default_value_t = 0.25)]
    pub refine_threshold: f32,
    /// --refine and --shadow-subdivision: smallest element edge (default: a quarter of the element size).
    #[arg(long)]
    pub min_element: Option<f32>,
}

#[derive(Args, Debug)]
pub struct RadiosityArgs {
    /// A scene file (.toml), a mesh file or a built-in scene name.
    pub scene: String,
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The solved mesh with per-vertex colours: .ply, .obj, .gltf or .glb.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// An image from the scene's camera: .png, .exr, .pfm, .hdr.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Light maps on the scene's original polygons: a mesh (.obj gets a .mtl; .glb, .gltf, .ply)
    /// and its atlas beside it (PNG for .obj, EXR otherwise).
    #[arg(long)]
    pub lightmap: Option<PathBuf>,
    /// Light-map texel size in scene units.
    #[arg(long, default_value_t = 0.02)]
    pub texel: f32,
    /// Write an image after every K shots (progressive) or every iteration (matrix, hierarchical) into this folder.
    #[arg(long)]
    pub snapshots: Option<PathBuf>,
    /// Progressive snapshots: shots between images (default: a quarter of the number of patches).
    #[arg(long)]
    pub snapshot_every: Option<usize>,
    #[command(flatten)]
    pub view: ViewArgs,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    #[arg(long, value_parser = crate::threads::parse)]
    pub threads: Option<usize>,
}

/// How images of the solution are made.
#[derive(Args, Debug, Clone)]
pub struct ViewArgs {
    /// Gouraud (smooth) or flat (each element's own colour, showing the elements).
    #[arg(long, value_enum, default_value_t = ShadingArg::Gouraud)]
    pub shading: ShadingArg,
    /// Do not ray trace mirrors and glass on top of the solution.
    #[arg(long)]
    pub no_specular: bool,
    /// Samples per pixel of the display.
    #[arg(long = "display-spp", default_value_t = 4)]
    pub display_spp: u32,
    /// Image width and height (default: the scene's).
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Exposure in stops for PNG images and mesh colours.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// View from this point X,Y,Z instead of the scene camera's (same lens and field of view).
    #[arg(long)]
    pub eye: Option<String>,
    /// Look at this point X,Y,Z (default: the point the scene camera looks at, as far away as the scene's centre).
    #[arg(long)]
    pub target: Option<String>,
    /// Up direction X,Y,Z for --eye/--target (default 0,1,0).
    #[arg(long)]
    pub up: Option<String>,
    /// Write N images turning the camera about the up axis through the target, all from the
    /// one solution (IMAGE_000.png, IMAGE_001.png, ...).
    #[arg(long)]
    pub orbit: Option<usize>,
}

impl SolveArgs {
    pub fn settings(&self) -> Result<Settings> {
        let finite_pos = |x: f32| x > 0.0 && x.is_finite();
        let sizes = match (self.patch_size, self.element_size) {
            (None, None) => None,
            (p, e) => {
                for (name, v) in [("--patch-size", p), ("--element-size", e)] {
                    if let Some(v) = v
                        && !finite_pos(v)
                    {
                        bail!("{name} {v}: must be a positive number");
                    }
                }
                let patch = p.or(e.map(|e| e * 4.0)).unwrap_or(1.0);
                let element = e.unwrap_or(patch / 4.0);
                Some(Sizes { patch, element: element.min(patch) })
            }
        };
        if !(self.fraction > 0.0 && self.fraction < 1.0) {
            bail!("--fraction {}: must be between 0 and 1", self.fraction);
        }
        if !finite_pos(self.tolerance) || !finite_pos(self.f_eps) || !finite_pos(self.refine_threshold) {
            bail!("--tolerance, --f-eps and --refine-threshold must be positive numbers");
        }
        if let Some(m) = self.min_element
            && !finite_pos(m)
        {
            bail!("--min-element {m}: must be a positive number");
        }
        if self.refine > 20 {
            bail!("--refine {}: at most 20 rounds", self.refine);
        }
        Ok(Settings {
            sizes,
            form_factors: FormFactorSettings {
                method: self.form_factor,
                hemicube_res: self.hemicube_res,
                samples: self.ff_samples,
            },
            solve: SolveSettings {
                method: self.radiosity_method,
                tolerance: self.tolerance,
                shoot_fraction: self.fraction,
                max_shots: self.max_shots as usize,
                ambient: self.ambient,
                f_eps: self.f_eps,
                ..Default::default()
            },
            adaptive: Adaptive {
                shadows: self.shadow_subdivision,
                rounds: self.refine,
                threshold: self.refine_threshold,
                min_size: self.min_element.unwrap_or(0.0),
            },
            ..Default::default()
        })
    }
}

impl ViewArgs {
    fn display_options(&self) -> Result<DisplayOptions> {
        if !(1..=4096).contains(&self.display_spp) {
            bail!("--display-spp {}: must be between 1 and 4096", self.display_spp);
        }
        if !self.exposure.is_finite() {
            bail!("--exposure must be a finite number");
        }
        Ok(DisplayOptions {
            shading: match self.shading {
                ShadingArg::Gouraud => Shading::Gouraud,
                ShadingArg::Flat => Shading::Flat,
            },
            spp: self.display_spp,
            specular: !self.no_specular,
            ..Default::default()
        })
    }

    fn camera(&self, scene: &Scene) -> Result<prism_core::Camera> {
        let mut cam = scene.camera.clone();
        if self.eye.is_some() || self.target.is_some() || self.up.is_some() {
            let (eye0, target0) = scene_view(scene);
            let eye = self.eye.as_deref().map(|s| parse_vec3("--eye", s)).transpose()?.unwrap_or(eye0);
            let target =
                self.target.as_deref().map(|s| parse_vec3("--target", s)).transpose()?.unwrap_or(target0);
            let up = self.up.as_deref().map(|s| parse_vec3("--up", s)).transpose()?.unwrap_or(glam::Vec3::Y);
            cam = prism_core::Camera::look_at(cam.kind, eye, target, up, cam.width, cam.height).ok_or_else(
                || anyhow::anyhow!("--eye, --target and --up: the view direction is zero or parallel to up"),
            )?;
        }
        if self.width.is_some() || self.height.is_some() {
            let w = self.width.unwrap_or(cam.width);
            let h = self.height.unwrap_or(cam.height);
            if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
                bail!("--width and --height must be between 1 and 16384");
            }
            cam.width = w;
            cam.height = h;
        }
        Ok(cam)
    }

    /// The cameras to render: one, or `--orbit N` turning about the up axis through the target.
    fn cameras(&self, scene: &Scene) -> Result<Vec<prism_core::Camera>> {
        let base = self.camera(scene)?;
        let Some(n) = self.orbit else { return Ok(vec![base]) };
        if !(1..=3600).contains(&n) {
            bail!("--orbit {n}: must be between 1 and 3600");
        }
        let target = match &self.target {
            Some(t) => parse_vec3("--target", t)?,
            None => scene_view(scene).1,
        };
        let up = match &self.up {
            Some(u) => parse_vec3("--up", u)?.normalize_or(glam::Vec3::Y),
            None => glam::Vec3::Y,
        };
        Ok((0..n)
            .map(|i| {
                let turn = glam::Quat::from_axis_angle(up, std::f32::consts::TAU * i as f32 / n as f32);
                let m = glam::Affine3A::from_translation(target)
                    * glam::Affine3A::from_quat(turn)
                    * glam::Affine3A::from_translation(-target);
                prism_core::Camera { to_world: m * base.to_world, ..base.clone() }
            })
            .collect())
    }

    fn tone(&self) -> ToneSettings {
        ToneSettings { exposure: self.exposure, tonemap: ToneMap::Filmic }
    }
}

/// The scene camera's position and the point it looks at, at the distance of the scene's centre.
fn scene_view(scene: &Scene) -> (glam::Vec3, glam::Vec3) {
    let cam = &scene.camera;
    let eye = glam::Vec3::from(cam.position());
    let forward = -glam::Vec3::from(cam.to_world.matrix3.z_axis).normalize_or(glam::Vec3::NEG_Z);
    let mut b = prism_core::Aabb::EMPTY;
    for o in &scene.objects {
        if let Some(m) = prism_scene::tessellate::tessellate(o, &Default::default()) {
            for p in &m.positions {
                b = b.union_point(*p);
            }
        }
    }
    let centre = if b.min.x <= b.max.x { glam::Vec3::from((b.min + b.max) * 0.5) } else { eye + forward };
    let dist = (centre - eye).dot(forward).max(1e-3);
    (eye, eye + forward * dist)
}

fn parse_vec3(name: &str, s: &str) -> Result<glam::Vec3> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{name} {s:?}: expected three numbers X,Y,Z"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(x, y, z)),
        _ => bail!("{name} {s:?}: expected three finite numbers X,Y,Z"),
    }
}

/// The image of a solution from the scene's camera.
fn image_of(
    scene: &Scene,
    h: &Hierarchy,
    d: &Discrete,
    b: &[prism_core::Rgb],
    view: &ViewArgs,
) -> Result<HdrImage> {
    let mesh = coloured_mesh(h, d, b);
    let camera = view.camera(scene)?;
    Ok(Display::new(scene, &mesh, &view.display_options()?).render(&camera))
}

/// What a snapshot shows: the radiosities after `step` shots or iterations of solve number
/// `round` (adaptive rounds and hierarchical refinements solve again), on `hierarchy`.
struct Snapshot<'a> {
    round: usize,
    step: usize,
    radiosity: &'a [prism_core::Rgb],
    hierarchy: &'a Hierarchy,
}

/// Solves with a progress bar (and optional snapshots); Ctrl-C stops the solver and keeps
/// what it has.
fn solve_with_progress(
    scene: &Scene,
    settings: &Settings,
    quiet: bool,
    mut snapshot: impl FnMut(Snapshot) -> Result<()>,
    snapshot_every: usize,
) -> Result<(Solved, bool)> {
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} radiosity [{bar:40}] {percent:>3}% {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let t0 = Instant::now();
    let mut shown = false;
    let mut snap_error = None;
    // A solve after the first (an adaptive round, or hierarchical radiosity's next
    // refinement) grows the hierarchy and counts its shots or iterations from 1 again.
    let (mut round, mut last) = (1usize, None::<(usize, usize)>);
    let mut callback = |p: Progress, h: &Hierarchy| {
        if !quiet && !shown && t0.elapsed() > Duration::from_secs(1) {
            shown = true;
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        let (k, radiosity, every) = match p {
            Progress::Shot { shot, shot_fraction, radiosity } => {
                let goal = settings.solve.shoot_fraction.max(1e-6);
                bar.set_position((shot_fraction / goal * 1000.0).min(1000.0) as u64);
                bar.set_message(format!("{shot} shots, {:.2}% shot", shot_fraction * 100.0));
                (shot, radiosity, snapshot_every)
            }
            Progress::Iteration { iteration, residual, radiosity } => {
                let goal = settings.solve.tolerance.max(1e-12).ln();
                let done = if residual > 0.0 { (residual.ln() / goal).clamp(0.0, 1.0) } else { 1.0 };
                bar.set_position((done * 1000.0) as u64);
                bar.set_message(format!("iteration {iteration}, change {residual:.2e}"));
                (iteration, radiosity, 1)
            }
        };
        if last.is_some_and(|(n, k0)| n != h.nodes.len() || k <= k0) {
            round += 1;
        }
        last = Some((h.nodes.len(), k));
        if snap_error.is_none()
            && k % every.max(1) == 0
            && let Err(e) = snapshot(Snapshot { round, step: k, radiosity, hierarchy: h })
        {
            snap_error = Some(e);
        }
        !cancel.load(Ordering::SeqCst)
    };
    let solved = solve_scene(scene, settings, &mut callback)?;
    bar.finish_and_clear();
    if let Some(e) = snap_error {
        return Err(e);
    }
    Ok((solved, cancel.load(Ordering::SeqCst)))
}

pub fn run(args: RadiosityArgs) -> Result<std::process::ExitCode> {
    if let Some(n) = args.threads {
        // (1 to MAX_THREADS: the parser checked)
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().ok();
    }
    let scene = crate::scene_arg::load(&args.scene)?;
    let settings = args.solve.settings()?;
    let view = args.view.clone();
    view.display_options()?;
    view.cameras(&scene)?;
    for p in [&args.output, &args.lightmap].into_iter().flatten() {
        crate::outputs::mesh(p)?;
    }
    if let Some(p) = &args.image {
        crate::outputs::image(p)?;
    }
    if args.view.orbit.is_some() && args.image.is_none() {
        bail!("--orbit: the orbit's frames are images, give --image FILE");
    }
    if args.snapshot_every == Some(0) {
        bail!("--snapshot-every must be at least 1");
    }
    if let Some(dir) = &args.snapshots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the snapshot folder", dir.display()))?;
    }
    let t0 = Instant::now();
    let snap_dir = args.snapshots.clone();
    let every = args.snapshot_every.unwrap_or(0);
    let mut snaps = 0usize;
    // The solver hands over the hierarchy its radiosities belong to; its discretisation is
    // made once per round (a round's hierarchy does not change).
    let mut discrete: Option<(usize, Discrete)> = None;
    let snapshot = |snap: Snapshot| -> Result<()> {
        let Some(dir) = &snap_dir else { return Ok(()) };
        let (k, b, h) = (snap.step, snap.radiosity, snap.hierarchy);
        if discrete.as_ref().is_none_or(|(r, _)| *r != snap.round) {
            discrete = Some((snap.round, Discrete::new(h)));
        }
        let Some((_, d)) = discrete.as_ref().filter(|(_, d)| d.len() == b.len()) else {
            bail!("snapshot {k}: {} radiosities for a hierarchy of other elements", b.len());
        };
        let img = image_of(&scene, h, d, b, &view)?;
        let name = match snap.round {
            1 => format!("snapshot_{k:05}.png"),
            r => format!("snapshot_round{r}_{k:05}.png"),
        };
        let path = dir.join(name);
        write_image(&path, &img, &WriteOptions { tone: view.tone(), ..Default::default() })?;
        snaps += 1;
        Ok(())
    };
    // Figure 12 has six stages: by default an image every quarter of the patch count.
    let default_every = match (&args.snapshots, every) {
        (Some(_), 0) => {
            let input = prism_radiosity::scene_surfaces(&scene, &settings.tessellation)?;
            let sizes = settings.sizes.unwrap_or_else(|| prism_radiosity::pipeline::default_sizes(&input));
            // (Patches only: the count does not need the elements.)
            let patches = Sizes { element: sizes.patch, ..sizes };
            (Hierarchy::build(&scene, input, patches)?.patches.len() / 4).max(1)
        }
        _ => usize::MAX,
    };
    let (solved, interrupted) = solve_with_progress(
        &scene,
        &settings,
        args.quiet,
        snapshot,
        if every > 0 { every } else { default_every },
    )?;
    let solve_s = t0.elapsed().as_secs_f64();
    let sol = &solved.solution;
    let mesh = coloured_mesh(&solved.hierarchy, &sol.discrete, &sol.radiosity);
    if let Some(p) = &args.output {
        mesh.write(p, &view.tone())?; // (its errors name the file)
    }
    if let Some(p) = &args.image {
        let cameras = view.cameras(&scene)?;
        let display = Display::new(&scene, &mesh, &view.display_options()?);
        for (i, camera) in cameras.iter().enumerate() {
            let img = display.render(camera);
            let path = if view.orbit.is_some() { numbered(p, i) } else { p.clone() };
            write_image(&path, &img, &WriteOptions { tone: view.tone(), ..Default::default() })?;
        }
    }
    if let Some(p) = &args.lightmap {
        if !(args.texel > 0.0 && args.texel.is_finite()) {
            bail!("--texel {}: must be a positive number", args.texel);
        }
        let lm =
            bake(&solved.hierarchy, &mesh, &LightmapOptions { texel: args.texel, ..Default::default() })?;
        let image = lightmap_image_path(p);
        write_lightmap(&solved.hierarchy, &lm, p, &image, &view.tone())?; // (errors name the file)
    }
    if !args.quiet {
        let s = &sol.stats;
        eprintln!(
            "{}: {} by {} form factors; {} elements, {} patches (element {:.4}, patch {:.4}); form factors {:.0} ms, solve {:.0} ms, {} {}{}",
            scene.name,
            settings.solve.method,
            // Hierarchical radiosity computes its links' factors itself (the exact unoccluded
            // factor times a ray-cast visible share), whatever --form-factor says.
            if settings.solve.method == Method::Hierarchical {
                "link (analytic, ray-cast visibility)".to_string()
            } else {
                settings.form_factors.method.to_string()
            },
            s.elements,
            s.patches,
            solved.sizes.element,
            solved.sizes.patch,
            s.form_factor_ms,
            s.solve_ms,
            s.iterations,
            if settings.solve.method == Method::Progressive { "shots" } else { "iterations" },
            if s.links > 0 { format!(", {} links", s.links) } else { String::new() },
        );
        if let Some(r) = &solved.shadow_report {
            eprintln!(
                "shadow subdivision: {} rays past {} edges, {} leaves split, {} -> {} elements",
                r.rays, r.edges, r.leaves_split, r.elements_before, r.elements_after
            );
        }
        for (i, r) in solved.refine_reports.iter().enumerate() {
            eprintln!(
                "adaptive round {}: {} split, {} -> {} elements",
                i + 1,
                r.split,
                r.elements_before,
                r.elements_after
            );
        }
        eprintln!("energy: {}", sol.energy);
        if let Some(note) = max_shots_note(&settings, s) {
            eprintln!("{note}");
        }
        if mesh.t_vertices > 0 {
            eprintln!(
                "output mesh: {} triangles, {} T-vertices removed",
                mesh.mesh.triangle_count(),
                mesh.t_vertices
            );
        }
        if snaps > 0 {
            eprintln!(
                "{snaps} snapshots in {}",
                args.snapshots.as_deref().unwrap_or(Path::new(".")).display()
            );
        }
        eprintln!("total {:.2} s", solve_s.max(t0.elapsed().as_secs_f64()));
    }
    if interrupted {
        eprintln!("prism: interrupted; wrote the solution so far");
        return Ok(std::process::ExitCode::from(130));
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// `out.png` -> `out_007.png`.
fn numbered(p: &Path, i: usize) -> PathBuf {
    let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = p.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_else(|| "png".into());
    p.with_file_name(format!("{stem}_{i:03}.{ext}"))
}

fn lightmap_image_path(mesh: &Path) -> PathBuf {
    let ext = if crate::scene_arg::extension(mesh) == "obj" { "png" } else { "exr" };
    mesh.with_file_name(format!(
        "{}_lightmap.{ext}",
        mesh.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "lightmap".into())
    ))
}

/// What to say when a progressive solve stopped at `--max-shots` short of `--fraction`.
fn max_shots_note(settings: &Settings, s: &SolveStats) -> Option<String> {
    (settings.solve.method == Method::Progressive
        && s.iterations >= settings.solve.max_shots
        && 1.0 - s.residual < settings.solve.shoot_fraction)
        .then(|| {
            format!(
                "stopped at --max-shots {} with {:.1}% of the energy shot (--fraction {} not reached; --ambient fills in an estimate of the rest)",
                settings.solve.max_shots,
                (1.0 - s.residual) * 100.0,
                settings.solve.shoot_fraction
            )
        })
}

/// `prism render --method radiosity`: solve, then the image from the scene's camera.
pub fn render_image(
    scene: &Scene,
    solve: &SolveArgs,
    view: &ViewArgs,
    quiet: bool,
) -> Result<(HdrImage, bool)> {
    let settings = solve.settings()?;
    let (solved, interrupted) = solve_with_progress(scene, &settings, quiet, |_| Ok(()), usize::MAX)?;
    let sol = &solved.solution;
    if !quiet {
        eprintln!(
            "radiosity: {} elements, {}; energy: {}",
            sol.stats.elements, settings.solve.method, sol.energy
        );
        if let Some(note) = max_shots_note(&settings, &sol.stats) {
            eprintln!("{note}");
        }
    }
    Ok((image_of(scene, &solved.hierarchy, &sol.discrete, &sol.radiosity, view)?, interrupted))
}
