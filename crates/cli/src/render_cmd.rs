//! `prism render`: load a scene, render it with the chosen method, write the image.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prism_core::image_io::{ExrPrecision, WriteOptions, write_image};
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_core::{Filter, HdrImage};
use prism_trace::raycast::Raycast;
use prism_trace::{Emitters, RenderOptions, World, render};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Method {
    /// Primary rays with local illumination and shadow feelers.
    Raycast,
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
    /// Output image: .png (tone mapped, sRGB), .exr (linear), .pfm (linear float).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    #[arg(long, value_enum, default_value_t = Method::Raycast)]
    pub method: Method,
    /// Image width in pixels (default: the scene's).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: the scene's).
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (default: the scene's).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Random seed: the same seed gives the same image at any thread count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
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
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
}

const MAX_SPP: u32 = 1 << 20;

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let tonemap: ToneMap = args.tonemap.parse().map_err(|e| anyhow::anyhow!("--tonemap: {e}"))?;
    if !args.exposure.is_finite() {
        bail!("--exposure must be finite");
    }
    if let Some(n) = args.threads {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().context("setting up threads")?;
    }
    let t_load = Instant::now();
    let mut scene = crate::scene_arg::load(&args.scene)?;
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
    let filter = match args.filter {
        None => scene.settings.filter,
        Some(FilterArg::Box) => Filter::Box,
        Some(FilterArg::Tent) => Filter::Tent { radius: 1.0 },
        Some(FilterArg::Gaussian) => Filter::default(),
    };
    let world = World::new(&scene);
    let emitters = Emitters::new(&world);
    let load_s = t_load.elapsed().as_secs_f64();

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // Ctrl-C stops handing out tiles; the image so far is written, then we exit non-zero.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::SeqCst));
    }
    let opts = RenderOptions { spp, seed: args.seed, filter, tile: 16 };
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let tiles_total = w.div_ceil(opts.tile) * h.div_ceil(opts.tile);
    let bar = ProgressBar::with_draw_target(Some(tiles_total as u64), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed_precise} ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let shown = AtomicBool::new(false);
    let t0 = Instant::now();
    let progress = |done: usize| {
        // Only renders longer than a second get a bar.
        if !args.quiet && !shown.load(Ordering::Relaxed) && t0.elapsed() > Duration::from_secs(1) {
            shown.store(true, Ordering::Relaxed);
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(done as u64);
    };
    let out = match args.method {
        Method::Raycast => {
            let integrator = Raycast::new(&scene, &world, &emitters);
            render(&scene.camera, &opts, &cancel, &progress, |ray, s, st| integrator.radiance(ray, s, st))
        }
    };
    let secs = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let image: HdrImage = out.film.resolve();
    let wopts = WriteOptions {
        tone: ToneSettings { exposure: args.exposure, tonemap },
        exr_precision: if args.half { ExrPrecision::Half } else { ExrPrecision::Float },
    };
    write_image(&args.output, &image, &wopts)?;
    if !args.quiet || args.stats {
        eprintln!(
            "{}: {}x{} {} spp, {} primitives, {:.3} s ({:.3} s loading) -> {}",
            scene.name,
            w,
            h,
            spp,
            world.primitive_count(),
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
    }
    if !out.complete {
        eprintln!(
            "prism: interrupted: wrote the {} of {} tiles finished so far to {}",
            out.tiles_done,
            out.tiles_total,
            args.output.display()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}
