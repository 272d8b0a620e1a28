//! `prism render`: load a scene, render it with the chosen method, write the image.

use crate::progressive::{self, Plan};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prism_core::image_io::{ExrPrecision, WriteOptions, write_image};
use prism_core::sampling::SamplerKind;
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_core::{Filter, HdrImage};
use prism_scene::{SceneMethod, SceneSampler};
use prism_trace::local::{LightSampling, SpecularModel};
use prism_trace::optics::FresnelMode;
use prism_trace::whitted::WhittedOptions;
use prism_trace::{AccelKind, PixelSampling, RenderOptions, Renderer, RendererOptions};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Method {
    /// Primary rays with local illumination and shadow feelers.
    Raycast,
    /// Whitted's recursive ray tracing: reflection, refraction, shadows.
    Whitted,
    /// Monte Carlo path tracing (next-event estimation, MIS, Russian roulette).
    Path,
    /// Bidirectional path tracing: light and camera subpaths joined at every vertex pair,
    /// weighted by MIS (finds caustics and light through small openings).
    Bdpt,
    /// Stochastic progressive photon mapping: --spp iterations of a camera pass and a
    /// photon pass (caustics seen through specular surfaces).
    Sppm,
    /// Radiosity (diffuse interreflection solved on patches), displayed from the camera with
    /// mirrors and glass ray traced on top; see `prism radiosity` for every option.
    Radiosity,
    /// The software rasterizer (z-buffer) with the culling pipeline of `--cull`.
    Raster,
    /// Polygons drawn back to front in the order of a polygon-aligned BSP tree, no z-buffer.
    Bsp,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum AccelArg {
    /// Bounding volume hierarchy (binned SAH).
    Bvh,
    /// Test every primitive (the reference).
    Brute,
    /// Uniform grid, 3D-DDA.
    Grid,
    /// Adaptive octree.
    Octree,
    /// Axis-aligned BSP (kd-tree), SAH.
    Kdtree,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplingArg {
    /// A regular sub-pixel grid.
    Grid,
    /// Stratified jitter.
    Jittered,
    /// Refine pixels whose corner samples differ (see --adaptive-threshold).
    Adaptive,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SpecularArg {
    Phong,
    BlinnPhong,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplerArg {
    Independent,
    Stratified,
    Halton,
    Sobol,
}

impl From<SamplerArg> for SamplerKind {
    fn from(s: SamplerArg) -> SamplerKind {
        match s {
            SamplerArg::Independent => SamplerKind::Independent,
            SamplerArg::Stratified => SamplerKind::Stratified,
            SamplerArg::Halton => SamplerKind::Halton,
            SamplerArg::Sobol => SamplerKind::Sobol,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FresnelArg {
    Exact,
    Schlick,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FilterArg {
    Box,
    Tent,
    Gaussian,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A scene file (.toml), a mesh file (.obj .ply .gltf .glb) or a built-in scene name (see `prism scenes`).
    pub scene: String,
    /// Output image: .png (tone mapped, sRGB), .exr (linear), .pfm (linear float), .hdr
    /// (Radiance RGBE, linear).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    /// Rendering method (default: the one the scene names, e.g. a pbrt-v4 `Integrator`;
    /// raycast for scenes that name none).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Acceleration structure.
    #[arg(long, value_enum, default_value_t = AccelArg::Bvh)]
    pub accel: AccelArg,
    /// Where samples go in each pixel.
    #[arg(long, value_enum, default_value_t = SamplingArg::Jittered)]
    pub sampling: SamplingArg,
    /// Adaptive sampling: relative luminance contrast between corners that splits a square.
    #[arg(long, default_value_t = 0.1)]
    pub adaptive_threshold: f32,
    /// Adaptive sampling: most levels of splitting (1..=3).
    #[arg(long, default_value_t = 3)]
    pub adaptive_depth: u32,
    /// Shadow feelers per area light at each shading point (soft shadows).
    #[arg(long, default_value_t = 1)]
    pub light_samples: u32,
    /// Fire 4 probe feelers first, the rest only where they disagree (shadow boundaries).
    #[arg(long)]
    pub adaptive_shadows: bool,
    /// Specular lobe of the local illumination model.
    #[arg(long, value_enum, default_value_t = SpecularArg::Phong)]
    pub specular: SpecularArg,
    /// Whitted: most ray segments from the eye (default: the scene's).
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Whitted: stop rays whose weight falls below this.
    #[arg(long, default_value_t = 1e-3)]
    pub min_weight: f32,
    /// Whitted: dielectric reflectance by the exact Fresnel equations or Schlick's approximation.
    #[arg(long, value_enum, default_value_t = FresnelArg::Exact)]
    pub fresnel: FresnelArg,
    /// Ray-marching steps through participating media (fog).
    #[arg(long, default_value_t = 32)]
    pub media_steps: u32,
    /// Image width in pixels (default: the scene's).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: the scene's).
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (default: the scene's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_SPP as i64))]
    pub spp: Option<u32>,
    /// Random seed: the same seed gives the same image at any thread count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = crate::threads::parse)]
    pub threads: Option<usize>,
    /// Reconstruction filter (default: the scene's, usually Gaussian sigma 0.5 radius 2).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Exposure in stops (the image is scaled by 2^exposure before tone mapping).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Tone curve for PNG output: clamp, reinhard or filmic.
    #[arg(long, default_value = "clamp")]
    pub tonemap: String,
    /// Write EXR as 16-bit half floats instead of 32-bit floats.
    #[arg(long)]
    pub half: bool,
    /// Print ray counts and rays per second after the render.
    #[arg(long)]
    pub stats: bool,
    /// Random-number spreading: independent, stratified, halton or sobol (default: the
    /// scene's `Sampler`, else independent).
    #[arg(long, value_enum)]
    pub sampler: Option<SamplerArg>,
    /// Render for this many seconds (in passes), then stop; with --spp, whichever comes first.
    #[arg(long)]
    pub time: Option<f64>,
    /// Samples per pixel in each progressive pass (default: all at once, or 4 with --time,
    /// --checkpoint or --resume).
    #[arg(long)]
    pub pass_spp: Option<u32>,
    /// Write the image and OUTPUT.ckpt every this many seconds.
    #[arg(long)]
    pub checkpoint: Option<f64>,
    /// Continue from OUTPUT.ckpt (same scene and settings, --spp included) to its end.
    #[arg(long)]
    pub resume: bool,
    /// Also write first-hit albedo, normal and depth images (OUTPUT.albedo.exr, ...).
    #[arg(long)]
    pub aux: bool,
    /// With `--method bdpt`: also write each strategy (s light vertices, t camera vertices)
    /// of paths up to `--strategy-depth` segments into this folder, as `s{s}_t{t}.exr`
    /// (MIS-weighted: the strategies of one length sum to its light) and
    /// `s{s}_t{t}_unweighted.exr`, with both as one contact sheet, `strategies.png`.
    #[arg(long, value_name = "DIR")]
    pub strategies: Option<PathBuf>,
    /// `path`: trace with the wavefront core (paths in batches, eight Lambertian vertices
    /// shaded per SIMD instruction) where it supports the scene, else the scalar core
    /// (`--stats` says which ran, and why).
    #[arg(long)]
    pub wavefront: bool,
    /// `sppm`: photons per iteration (default: the scene's `photonsperiteration`, else one
    /// per pixel).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1 << 32))]
    pub photons: Option<u64>,
    /// `sppm`: the initial photon search radius in world units (default: the scene's
    /// `radius`, else 1/500 of the scene's diagonal).
    #[arg(long)]
    pub radius: Option<f32>,
    /// Longest path, in segments, that `--strategies` writes images for.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub strategy_depth: u32,
    /// Render across the ranks of an MPI job (`mpirun -n N prism render ... --distributed`;
    /// needs a prism built with `--features mpi`): rank 0 hands out tiles, every rank traces
    /// them, rank 0 writes the image (the same as one process gives). raycast, whitted, path
    /// and bdpt.
    #[arg(long)]
    pub distributed: bool,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub radiosity: crate::radiosity_cmd::SolveArgs,
    #[command(flatten)]
    pub raster: crate::raster_cmd::RasterArgs,
}

const MAX_SPP: u32 = 1 << 20;

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let tonemap: ToneMap = args.tonemap.parse().map_err(|e| anyhow::anyhow!("--tonemap: {e}"))?;
    if !args.exposure.is_finite() {
        bail!("--exposure must be finite");
    }
    if let Some(t) = args.checkpoint
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--checkpoint must be a positive number of seconds");
    }
    if args.pass_spp == Some(0) {
        bail!("--pass-spp must be at least 1");
    }
    if args.distributed {
        crate::distributed::check()?;
    }
    if let Some(n) = args.threads {
        // (1 to MAX_THREADS: the parser checked)
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().context("setting up threads")?;
    }
    let t_load = Instant::now();
    let mut scene = crate::scene_arg::load(&args.scene)?;
    // Before the render: a long render must not be lost to the output's name.
    crate::outputs::image(&args.output)?;
    let max = prism_scene::format::MAX_RESOLUTION;
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if let Some(v) = v
            && (v == 0 || v > max)
        {
            bail!("{name} {v}: must be between 1 and {max}");
        }
    }
    if let Some(w) = args.width {
        scene.camera.width = w;
    }
    if let Some(h) = args.height {
        scene.camera.height = h;
    }
    let spp = args.spp.unwrap_or(scene.settings.spp);
    if spp == 0 || spp > MAX_SPP {
        bail!("--spp {spp}: must be between 1 and {MAX_SPP}");
    }
    let method = scene_method(&args, &scene);
    refuse_unused(&args, method)?;
    if args.distributed {
        refuse_distributed(&args, method)?;
    }
    if let Method::Raster | Method::Bsp = method {
        let wopts = WriteOptions {
            tone: ToneSettings { exposure: args.exposure, tonemap },
            exr_precision: if args.half { ExrPrecision::Half } else { ExrPrecision::Float },
        };
        let painter = matches!(method, Method::Bsp);
        let out = crate::raster_cmd::Output {
            path: &args.output,
            write: wopts,
            stats: args.stats,
            quiet: args.quiet,
        };
        return crate::raster_cmd::run(&args.scene, scene, painter, &args.raster, &out);
    }
    if let Method::Radiosity = method {
        let view = crate::radiosity_cmd::ViewArgs {
            shading: crate::radiosity_cmd::ShadingArg::Gouraud,
            no_specular: false,
            display_spp: spp.min(4096),
            width: Some(scene.camera.width),
            height: Some(scene.camera.height),
            exposure: args.exposure,
            eye: None,
            target: None,
            up: None,
            orbit: None,
        };
        let t = Instant::now();
        let (image, interrupted) =
            crate::radiosity_cmd::render_image(&scene, &args.radiosity, &view, args.quiet)?;
        let wopts =
            WriteOptions { tone: ToneSettings { exposure: args.exposure, tonemap }, ..Default::default() };
        write_image(&args.output, &image, &wopts)?;
        if !args.quiet {
            eprintln!(
                "{}: radiosity, {:.3} s -> {}",
                scene.name,
                t.elapsed().as_secs_f64(),
                args.output.display()
            );
        }
        return Ok(if interrupted { ExitCode::from(130) } else { ExitCode::SUCCESS });
    }
    let filter = match args.filter {
        None => scene.settings.filter,
        Some(FilterArg::Box) => Filter::Box,
        Some(FilterArg::Tent) => Filter::Tent { radius: 1.0 },
        Some(FilterArg::Gaussian) => Filter::default(),
    };
    let accel = match args.accel {
        AccelArg::Bvh => AccelKind::Bvh,
        AccelArg::Brute => AccelKind::BruteForce,
        AccelArg::Grid => AccelKind::Grid,
        AccelArg::Octree => AccelKind::Octree,
        AccelArg::Kdtree => AccelKind::KdTree,
    };
    if args.adaptive_threshold.is_nan()
        || args.adaptive_threshold < 0.0
        || !(1..=3).contains(&args.adaptive_depth)
    {
        bail!("--adaptive-threshold must be >= 0 and --adaptive-depth in 1..=3");
    }
    if args.light_samples == 0 || args.light_samples > 4096 {
        bail!("--light-samples {}: must be between 1 and 4096", args.light_samples);
    }
    if args.media_steps == 0 || args.media_steps > 4096 {
        bail!("--media-steps {}: must be between 1 and 4096", args.media_steps);
    }
    if !args.min_weight.is_finite() || args.min_weight < 0.0 {
        bail!("--min-weight must be a finite number >= 0");
    }
    let renderer = Renderer::new(&scene, accel);
    let load_s = t_load.elapsed().as_secs_f64();

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // Ctrl-C stops the render within a pixel; the finished tiles are written, then we
        // exit non-zero.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::SeqCst));
    }
    let sampling = match args.sampling {
        SamplingArg::Grid => PixelSampling::Grid,
        SamplingArg::Jittered => PixelSampling::Jittered,
        SamplingArg::Adaptive => {
            PixelSampling::Adaptive { threshold: args.adaptive_threshold, max_depth: args.adaptive_depth }
        }
    };
    let opts = RendererOptions {
        method: match method {
            Method::Raycast => prism_trace::Method::Raycast,
            Method::Whitted => prism_trace::Method::Whitted,
            Method::Path => prism_trace::Method::Path,
            Method::Bdpt => prism_trace::Method::Bdpt,
            Method::Sppm => prism_trace::Method::Sppm,
            Method::Radiosity | Method::Raster | Method::Bsp => unreachable!("handled above"),
        },
        render: RenderOptions {
            spp,
            seed: args.seed,
            filter,
            sampling,
            tile: 16,
            total_spp: spp,
            sampler: sampler(args.sampler, &scene).into(),
            ..Default::default()
        },
        lights: LightSampling { samples: args.light_samples, adaptive: args.adaptive_shadows },
        specular: match args.specular {
            SpecularArg::Phong => SpecularModel::Phong,
            SpecularArg::BlinnPhong => SpecularModel::BlinnPhong,
        },
        whitted: WhittedOptions {
            max_depth: args.max_depth.unwrap_or(scene.settings.max_depth).max(1),
            min_weight: args.min_weight,
            fresnel: match args.fresnel {
                FresnelArg::Exact => FresnelMode::Exact,
                FresnelArg::Schlick => FresnelMode::Schlick,
            },
        },
        media_steps: args.media_steps,
        strategy_images: if args.strategies.is_some() { args.strategy_depth as usize } else { 0 },
        sppm: prism_trace::sppm::SppmOptions {
            photons: args.photons.or(scene.settings.photons).unwrap_or(0),
            radius: args.radius.or(scene.settings.photon_radius).unwrap_or(0.0),
            ..Default::default()
        },
        path: prism_trace::path::PathOptions {
            max_depth: args.max_depth.unwrap_or(scene.settings.max_depth).max(1),
            rr_depth: 5,
            blinn: matches!(args.specular, SpecularArg::BlinnPhong),
        },
        wavefront: args.wavefront,
    };
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let tiles_total = w.div_ceil(opts.render.tile) * h.div_ceil(opts.render.tile);
    let pass_guess = args
        .pass_spp
        .unwrap_or(if args.time.is_some() || args.checkpoint.is_some() || args.resume { 4 } else { spp })
        .max(1);
    let bar_len = tiles_total as u64 * spp.div_ceil(pass_guess) as u64;
    let bar = ProgressBar::with_draw_target(Some(bar_len), ProgressDrawTarget::hidden());
    let ticks = std::sync::atomic::AtomicU64::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed_precise} ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let shown = AtomicBool::new(false);
    let t0 = Instant::now();
    let progress = |_done: usize| {
        // Only renders longer than a second get a bar.
        if !args.quiet && !shown.load(Ordering::Relaxed) && t0.elapsed() > Duration::from_secs(1) {
            shown.store(true, Ordering::Relaxed);
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        // One call per finished tile, over all passes.
        bar.set_position(ticks.fetch_add(1, Ordering::Relaxed) + 1);
    };
    let wopts = WriteOptions {
        tone: ToneSettings { exposure: args.exposure, tonemap },
        exr_precision: if args.half { ExrPrecision::Half } else { ExrPrecision::Float },
    };
    let write = |film: &prism_core::Film| -> Result<()> {
        let image: HdrImage = film.resolve();
        Ok(write_image(&args.output, &image, &wopts)?)
    };
    let progressive =
        args.time.is_some() || args.checkpoint.is_some() || args.resume || args.pass_spp.is_some();
    let plan = Plan {
        spp: if args.time.is_some() && args.spp.is_none() { None } else { Some(spp) },
        pass_spp: args.pass_spp.unwrap_or(if progressive { 4 } else { spp }).max(1),
        time_limit: args.time,
        checkpoint_every: args.checkpoint,
        checkpoint_path: checkpoint_path(&args.output),
        identity: progressive::identity(&scene.name, w, h, &opts),
        quiet: args.quiet,
    };
    if let Some(t) = args.time
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--time must be a positive number of seconds");
    }
    if let Some(dir) = &args.strategies {
        if !matches!(method, Method::Bdpt) {
            bail!("--strategies needs --method bdpt");
        }
        if progressive {
            bail!("--strategies renders in one pass: drop --time, --checkpoint, --resume and --pass-spp");
        }
        let out = renderer.render(&opts, &cancel, &progress);
        bar.finish_and_clear();
        write(&out.film)?;
        crate::strategies_out::write(dir, &out.strategies, &wopts)?;
        if !args.quiet {
            eprintln!(
                "{}: bdpt, {}x{} {} spp -> {} and {} strategy images in {}",
                scene.name,
                w,
                h,
                spp,
                args.output.display(),
                out.strategies.len(),
                dir.display()
            );
        }
        return Ok(if out.complete { ExitCode::SUCCESS } else { ExitCode::from(130) });
    }
    if matches!(method, Method::Sppm) {
        if progressive {
            bail!(
                "sppm keeps per-pixel photon statistics across its iterations and renders them in one pass: drop --time, --checkpoint, --resume and --pass-spp"
            );
        }
        if !scene.media.is_empty() {
            bail!(
                "sppm does not gather photons in participating media; this scene has media: use --method bdpt or path"
            );
        }
    }
    if let Some(r) = args.radius
        && !(r.is_finite() && r > 0.0)
    {
        bail!("--radius must be a positive number of world units");
    }
    let id = plan.identity.clone();
    let mut acc = if args.resume {
        progressive::load(&plan.checkpoint_path, &id, w, h, filter)?
    } else {
        progressive::Accumulation::new(w, h, filter)
    };
    let complete = if args.distributed {
        match crate::distributed::render(&renderer, &opts, &plan, &mut acc, &cancel, &progress, &write)? {
            crate::distributed::Role::Root(complete, tiles) => {
                if args.stats {
                    eprintln!("{}", crate::distributed::balance_line(&tiles));
                }
                complete
            }
            // Rank 0 writes and reports; the other ranks are done.
            crate::distributed::Role::Worker => return Ok(ExitCode::SUCCESS),
        }
    } else {
        progressive::run(&renderer, &opts, &plan, &mut acc, &cancel, &progress, &write)?
    };
    let secs = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if complete {
        write(&acc.film())?;
        if progressive {
            progressive::save(&plan.checkpoint_path, &id, &acc)?;
        }
    } else if progressive && acc.passes > 0 {
        progressive::save(&plan.checkpoint_path, &id, &acc)?;
    }
    if args.aux {
        crate::aux::write_aux(&renderer, &args.output, &opts)?;
    }
    let out = AuxOut { stats: acc.stats, complete, spp_done: acc.spp_done };
    let spp = out.spp_done;
    if !args.quiet || args.stats {
        eprintln!(
            "{}: {}, {}x{} {} spp, {} primitives, {:.3} s ({:.3} s loading) -> {}",
            scene.name,
            format!("{method:?}").to_lowercase(),
            w,
            h,
            spp,
            renderer.world.primitive_count(),
            secs,
            load_s,
            args.output.display()
        );
    }
    if args.stats {
        let s = out.stats;
        eprintln!(
            "rays: {} primary, {} shadow, {} reflection, {} refraction; max depth {}; {:.2} Mrays/s",
            s.primary,
            s.shadow,
            s.reflection,
            s.refraction,
            s.max_depth,
            s.total() as f64 / secs / 1e6
        );
        if matches!(method, Method::Path) {
            let core = match (args.wavefront, renderer.wavefront_fallback(&opts.render)) {
                (false, _) => "scalar".to_string(),
                (true, None) => "wavefront".to_string(),
                (true, Some(why)) => format!("scalar (the wavefront core does not trace {why})"),
            };
            eprintln!("path core: {core}");
        }
    }
    if !out.complete {
        eprintln!(
            "prism: interrupted: wrote the {} spp finished so far (and the tiles of the pass in progress) to {}{}",
            out.spp_done,
            args.output.display(),
            if progressive {
                format!("; resume with --resume from {}", plan.checkpoint_path.display())
            } else {
                String::new()
            }
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// What the summary lines report.
struct AuxOut {
    stats: prism_trace::RayStats,
    complete: bool,
    spp_done: u32,
}

/// OUTPUT.ckpt beside the output image.
fn checkpoint_path(output: &std::path::Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".ckpt");
    PathBuf::from(s)
}

/// The method to render with: `--method`, else the one the scene names (with one warning
/// line when the file names an integrator Prism lacks and the path tracer stands in), else
/// raycast.
fn scene_method(args: &RenderArgs, scene: &prism_scene::Scene) -> Method {
    if let Some(m) = args.method {
        return m;
    }
    let Some(i) = &scene.settings.integrator else { return Method::Raycast };
    if let Some(name) = &i.fallback_from {
        let stand_in = match i.method {
            SceneMethod::Bdpt => "the bidirectional path tracer",
            _ => "the path tracer",
        };
        eprintln!(
            "warning: {}: integrator \"{name}\" is not implemented; rendering with {stand_in} (same image, more noise where light is hard to reach)",
            args.scene
        );
    }
    match i.method {
        SceneMethod::Raycast => Method::Raycast,
        SceneMethod::Whitted => Method::Whitted,
        SceneMethod::Path => Method::Path,
        SceneMethod::Bdpt => Method::Bdpt,
        SceneMethod::Sppm => Method::Sppm,
        SceneMethod::Radiosity => Method::Radiosity,
        SceneMethod::Raster => Method::Raster,
    }
}

/// The sample pattern: `--sampler`, else the scene's, else independent.
fn sampler(arg: Option<SamplerArg>, scene: &prism_scene::Scene) -> SamplerArg {
    arg.unwrap_or(match scene.settings.sampler {
        None | Some(SceneSampler::Independent) => SamplerArg::Independent,
        Some(SceneSampler::Stratified) => SamplerArg::Stratified,
        Some(SceneSampler::Halton) => SamplerArg::Halton,
        Some(SceneSampler::Sobol) => SamplerArg::Sobol,
    })
}

/// What `--distributed` does not split across ranks is refused with one line.
fn refuse_distributed(args: &RenderArgs, method: Method) -> Result<()> {
    match method {
        Method::Raycast | Method::Whitted | Method::Path | Method::Bdpt => {}
        Method::Sppm => bail!(
            "--distributed: sppm keeps per-pixel photon statistics across its iterations and is not split into tiles; use --method path or bdpt"
        ),
        Method::Radiosity | Method::Raster | Method::Bsp => {
            bail!(
                "--distributed: only the ray tracers (--method raycast, whitted, path and bdpt) render by tiles"
            )
        }
    }
    if args.strategies.is_some() {
        bail!("--distributed: --strategies renders in one process; drop one of them");
    }
    Ok(())
}

/// Options the chosen method would ignore are refused with one line, rather than dropped
/// without a word.
fn refuse_unused(args: &RenderArgs, method: Method) -> Result<()> {
    // (Here, before the rasterizers' early branch, which would otherwise ignore it.)
    if args.wavefront && !matches!(method, Method::Path) {
        bail!("--wavefront needs --method path");
    }
    let ray_traced = !matches!(method, Method::Raster | Method::Bsp | Method::Radiosity);
    if !ray_traced {
        let passes = [
            ("--aux", args.aux),
            ("--time", args.time.is_some()),
            ("--pass-spp", args.pass_spp.is_some()),
            ("--checkpoint", args.checkpoint.is_some()),
            ("--resume", args.resume),
        ];
        if let Some((name, _)) = passes.iter().find(|(_, on)| *on) {
            bail!("{name}: only the ray tracers (--method raycast, whitted or path) take it");
        }
    }
    if args.raster.camera_path.is_some() && !matches!(method, Method::Raster | Method::Bsp) {
        bail!("--camera-path: only --method raster and bsp draw camera paths");
    }
    Ok(())
}
