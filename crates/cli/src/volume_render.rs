//! `prism volume render`: direct volume rendering of a volume file to an image, or to a
//! turntable of images. The pieces `prism bench volume` shares with it live here too: the
//! transfer function argument, the renderer choice, the orbit camera of a frame and the
//! one-line figures of a render.

use crate::volume_cmd::VolumeFile;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prism_core::image_io::{WriteOptions, write_image};
use prism_core::{Camera, Rgb};
use prism_volume::render::{
    Mode, OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, RenderStats, Shading,
    ShearWarpSettings, SliceOrientation, SliceSettings, SplatSettings, raycast, shear_warp, slices, splat,
};
use prism_volume::transfer::{PreIntegrated, TransferFunction};
use prism_volume::{AnyVolume, Classification, Histogram, PeakOptions};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The largest image side.
const MAX_SIDE: u32 = 16_384;
/// The most pixels in one image (about 1.9 GB of buffers).
const MAX_PIXELS: u64 = 1 << 26;
/// The most turntable frames.
const MAX_FRAMES: usize = 100_000;
/// The shortest step, in voxel lengths.
const MIN_STEP: f32 = 0.01;
/// The longest step, in voxel lengths.
const MAX_STEP: f32 = 64.0;
/// The transfer function presets `--tf` knows (besides files).
pub const PRESETS: &str = "auto, ramp, grey, ct-bone, ct-skin";

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// A ray per pixel, front-to-back compositing, early termination, empty-space skipping.
    Raycast,
    /// Lacroute and Levoy's shear-warp factorisation.
    ShearWarp,
    /// Westover's splatting of Gaussian footprints, back to front.
    Splat,
    /// Axis-aligned slice polygons blended back to front.
    SlicesAxis,
    /// View-aligned slice polygons blended back to front.
    SlicesView,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Front-to-back compositing of classified samples.
    Composite,
    /// Maximum intensity projection.
    Mip,
    /// The mean value along the ray.
    Average,
    /// The first crossing of --iso-level, shaded.
    Iso,
}

#[derive(Args, Debug)]
pub struct VolumeRenderArgs {
    #[command(flatten)]
    pub file: VolumeFile,
    /// Transfer function: a preset (auto, ramp, grey, ct-bone, ct-skin) or a .toml/.json file
    /// (default: auto, from the materials of the histogram).
    #[arg(long, value_name = "PRESET|FILE")]
    pub tf: Option<String>,
    #[arg(long, value_enum, default_value_t = MethodArg::Raycast)]
    pub method: MethodArg,
    /// Raycast only: what a ray computes (default composite; iso with --iso-level).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Iso mode: the isovalue (default: the middle of the value range).
    #[arg(long, allow_negative_numbers = true)]
    pub iso_level: Option<f32>,
    /// Raycast and slices: distance between samples (slices) in voxel lengths (default 0.5).
    #[arg(long, allow_negative_numbers = true)]
    pub step: Option<f32>,
    /// Raycast composite and iso: Blinn-Phong gradient shading with a headlight (the default).
    #[arg(long, overrides_with = "no_shade")]
    pub shade: bool,
    /// No shading: the transfer function's colours as they are.
    #[arg(long, overrides_with = "shade")]
    pub no_shade: bool,
    /// Raycast composite: pre-integrated transfer function (a 256 x 256 table of whole
    /// segments between two samples, Engel et al. 2001) instead of a lookup per sample.
    #[arg(long)]
    pub preintegrate: bool,
    /// Degrees about the up axis (+z); 0 looks along +y.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub azimuth: f32,
    /// Degrees above the volume's middle plane.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub elevation: f32,
    /// Distance from the volume centre in world units (default: the whole volume in view).
    #[arg(long, allow_negative_numbers = true)]
    pub distance: Option<f32>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Write N frames turning 360/N degrees about the up axis: OUTPUT_000.png, OUTPUT_001.png, ...
    #[arg(long, value_name = "N")]
    pub turntable: Option<usize>,
    /// Background colour R,G,B (linear, 0 to 1).
    #[arg(long, default_value = "0,0,0")]
    pub background: String,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = crate::threads::parse)]
    pub threads: Option<usize>,
    /// .png (sRGB 8-bit), .exr, .pfm or .hdr (linear).
    #[arg(short, long, default_value = "volume.png")]
    pub output: PathBuf,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Sort-last rendering across an MPI job (`mpirun -n N prism volume render ...
    /// --distributed`; needs a prism built with `--features mpi`): the volume split into N
    /// bricks, each rank ray casts one, binary-swap compositing; rank 0 writes. Raycast
    /// composite only.
    #[arg(long)]
    pub distributed: bool,
}

/// One of the four renderers with its settings.
#[derive(Clone, Debug)]
pub enum Renderer {
    Raycast(RayCastSettings),
    ShearWarp(ShearWarpSettings),
    Splat(SplatSettings),
    Slices(SliceSettings),
}

impl Renderer {
    /// The renderer of `method` with its default settings, samples `step` voxel lengths
    /// apart where the method has a step (raycast, slices).
    pub fn new(method: MethodArg, step: Option<f32>) -> Renderer {
        let slices = |o: SliceOrientation| {
            let mut s = SliceSettings::default().with_orientation(o);
            if let Some(step) = step {
                s.slices_per_voxel = 1.0 / step;
            }
            Renderer::Slices(s)
        };
        match method {
            MethodArg::Raycast => {
                let s = RayCastSettings::default();
                Renderer::Raycast(match step {
                    Some(step) => s.with_step(step),
                    None => s,
                })
            }
            MethodArg::ShearWarp => Renderer::ShearWarp(ShearWarpSettings::default()),
            MethodArg::Splat => Renderer::Splat(SplatSettings::default()),
            MethodArg::SlicesAxis => slices(SliceOrientation::Axis),
            MethodArg::SlicesView => slices(SliceOrientation::View),
        }
    }

    /// A ray caster in `mode`, shaded or not.
    pub fn raycast(mode: Mode, step: Option<f32>, shade: bool) -> Renderer {
        let mut r = Renderer::new(MethodArg::Raycast, step);
        if let Renderer::Raycast(s) = &mut r {
            s.mode = mode;
            s.shading = shade.then(Shading::default);
        }
        r
    }

    pub fn with_background(mut self, bg: Rgb) -> Renderer {
        match &mut self {
            Renderer::Raycast(s) => s.background = bg,
            Renderer::ShearWarp(s) => s.background = bg,
            Renderer::Splat(s) => s.background = bg,
            Renderer::Slices(s) => s.background = bg,
        }
        self
    }

    /// Whether a render needs the gradients (built once per volume, on first use).
    pub fn shaded(&self) -> bool {
        let Renderer::Raycast(s) = self else { return false };
        s.shading.is_some() && matches!(s.mode, Mode::Composite | Mode::Iso { .. })
    }

    pub fn render(&self, pv: &PreparedVolume, tf: &TransferFunction, camera: &Camera) -> RenderOutput {
        match self {
            Renderer::Raycast(s) => raycast::render(pv, tf, camera, s),
            Renderer::ShearWarp(s) => shear_warp::render(pv, tf, camera, s),
            Renderer::Splat(s) => splat::render(pv, tf, camera, s),
            Renderer::Slices(s) => slices::render(pv, tf, camera, s),
        }
    }
}

/// The camera of frame `frame` of `frames` turning 360 degrees about the up axis from
/// `orbit`'s azimuth.
pub fn frame_camera(
    orbit: &OrbitCamera,
    pv: &PreparedVolume,
    frame: usize,
    frames: usize,
    (w, h): (u32, u32),
) -> Camera {
    let mut o = orbit.clone();
    o.azimuth += 360.0 * frame as f32 / frames.max(1) as f32;
    o.camera(pv, w, h)
}

/// The middle of the value range: the default isovalue.
pub fn default_iso_level(pv: &PreparedVolume) -> f32 {
    let (lo, hi) = pv.value_range();
    0.5 * (lo + hi)
}

/// Checks that a volume can be rendered and prepares it (bricks for empty-space skipping).
pub fn prepare(name: &Path, vol: AnyVolume) -> Result<PreparedVolume> {
    let d = vol.dims();
    if d.iter().any(|&n| n < 2) {
        bail!(
            "{}: a {}x{}x{} volume has no inside to render (at least 2 samples along each axis)",
            name.display(),
            d[0],
            d[1],
            d[2]
        );
    }
    let (lo, hi) = vol.value_range();
    if !(lo.is_finite() && hi.is_finite()) {
        bail!(
            "{}: the value range {lo} .. {hi} is not finite (infinite samples, or NaN only)",
            name.display()
        );
    }
    Ok(PreparedVolume::new(vol))
}

/// The transfer function of `--tf`: `auto` (or none) from the histogram, a preset over the
/// value range, or a .toml/.json file.
pub fn transfer_function(spec: Option<&str>, pv: &PreparedVolume) -> Result<TransferFunction> {
    let (lo, hi) = pv.value_range();
    let Some(spec) = spec.filter(|s| *s != "auto") else {
        return Ok(automatic_tf(pv.volume(), lo, hi));
    };
    if let Some(tf) = TransferFunction::preset(spec, lo, hi) {
        return Ok(tf);
    }
    let path = Path::new(spec);
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext == "toml" || ext == "json" || path.is_file() {
        return Ok(TransferFunction::load(path)?);
    }
    bail!("--tf {spec}: no such preset ({PRESETS}) and not a .toml or .json transfer function file")
}

/// One flat step per material the histogram shows, or, without peaks, the quantile
/// materials; a grey ramp when neither gives two materials. The lowest material (usually
/// air) is transparent and material `i` of `n` gets opacity `0.8 (i / (n - 1))^2`, so the
/// low materials stay translucent and the densest nearly opaque.
fn automatic_tf(vol: &AnyVolume, lo: f32, hi: f32) -> TransferFunction {
    let h = Histogram::new(vol, 256);
    let mut c = Classification::automatic(&h, &PeakOptions::default());
    if c.materials.len() < 2 {
        c = Classification::quantile_preset(&h);
    }
    let top = c.materials.len().saturating_sub(1).max(1) as f32;
    for (i, m) in c.materials.iter_mut().enumerate() {
        m.opacity = 0.8 * (i as f32 / top).powi(2);
    }
    if c.materials.len() >= 2
        && let Ok(tf) = TransferFunction::from_classification(&c, 0.02 * (hi - lo))
    {
        return tf.named(&format!("auto ({} materials)", c.materials.len()));
    }
    TransferFunction::grey_ramp(lo, hi, 0.05).named("auto (grey ramp)")
}

/// The figures of renders: ms per frame, samples per second and the shares saved.
pub fn figures(total: &RenderStats, frames: usize) -> String {
    format!(
        "{:.1} ms/frame, {:.1} Msamples/s, early termination saved {:.1}%, empty-space skipping {:.1}%",
        total.millis / frames.max(1) as f64,
        total.samples_per_second() / 1e6,
        100.0 * total.early_share(),
        100.0 * total.empty_share()
    )
}

/// A rayon pool of `threads` workers (all cores for `None`).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    // (1 to MAX_THREADS when given: the parser checked)
    rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().context("setting up threads")
}

/// `WxH` as two sides of at most [`MAX_SIDE`] and [`MAX_PIXELS`] together.
fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || anyhow::anyhow!("--size {s}: expected WxH, e.g. 512x512");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        bail!("--size {s}: width and height must be between 1 and {MAX_SIDE}");
    }
    if w as u64 * h as u64 > MAX_PIXELS {
        bail!("--size {s}: at most {MAX_PIXELS} pixels");
    }
    Ok((w, h))
}

fn parse_background(s: &str) -> Result<Rgb> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--background {s}: expected R,G,B, e.g. 0,0,0"))?;
    if v.len() != 3 || v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        bail!("--background {s}: expected three finite numbers R,G,B, none negative");
    }
    Ok(Rgb::new(v[0], v[1], v[2]))
}

/// The checked step: finite, from [`MIN_STEP`] to [`MAX_STEP`].
pub fn check_step(step: Option<f32>) -> Result<Option<f32>> {
    if let Some(s) = step
        && !(s.is_finite() && (MIN_STEP..=MAX_STEP).contains(&s))
    {
        bail!("--step {s}: must be between {MIN_STEP} and {MAX_STEP} voxel lengths");
    }
    Ok(step)
}

/// The command-line spelling of a value.
fn value_name(v: impl ValueEnum) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

/// The renderer the options ask for, or why they do not fit together.
fn renderer(args: &VolumeRenderArgs, pv: &PreparedVolume) -> Result<(Renderer, String)> {
    let step = check_step(args.step)?;
    if let Some(l) = args.iso_level
        && !l.is_finite()
    {
        bail!("--iso-level {l}: must be a finite number");
    }
    let mode = match (args.mode, args.iso_level) {
        (None, Some(_)) | (Some(ModeArg::Iso), _) => ModeArg::Iso,
        (Some(m), Some(l)) => bail!("--iso-level {l} needs --mode iso, not {}", value_name(m)),
        (m, None) => m.unwrap_or(ModeArg::Composite),
    };
    let method_name = value_name(args.method);
    if args.method != MethodArg::Raycast {
        if args.mode.is_some() || args.iso_level.is_some() {
            bail!("--mode and --iso-level need --method raycast ({method_name} composites only)");
        }
        if args.shade {
            bail!("--shade needs --method raycast ({method_name} is unshaded)");
        }
        if args.preintegrate {
            bail!("--preintegrate needs --method raycast ({method_name} has no ray segments)");
        }
        if step.is_some() && matches!(args.method, MethodArg::ShearWarp | MethodArg::Splat) {
            bail!("--step applies to raycast and slices; {method_name} samples each voxel (slice) once");
        }
        return Ok((Renderer::new(args.method, step), method_name));
    }
    let shadeable = matches!(mode, ModeArg::Composite | ModeArg::Iso);
    if args.shade && !shadeable {
        bail!("--shade: only the composite and iso modes are shaded");
    }
    let shade = shadeable && !args.no_shade;
    if args.preintegrate && mode != ModeArg::Composite {
        bail!("--preintegrate: only the composite mode composites ray segments");
    }
    let m = match mode {
        ModeArg::Composite => Mode::Composite,
        ModeArg::Mip => Mode::Mip,
        ModeArg::Average => Mode::Average,
        ModeArg::Iso => Mode::Iso { value: args.iso_level.unwrap_or_else(|| default_iso_level(pv)) },
    };
    let mode_name = match m {
        Mode::Iso { value } => format!("iso {value}"),
        _ => value_name(mode),
    };
    let name = format!("raycast {mode_name}{}", if shade { " shaded" } else { "" });
    Ok((Renderer::raycast(m, step, shade), name))
}

/// Refuses a camera too close to (or too far from) the volume to make a view of it, which
/// [`OrbitCamera::camera`] would not survive.
fn check_camera(orbit: &OrbitCamera, pv: &PreparedVolume, given: bool) -> Result<()> {
    let diagonal = prism_core::Vec3::from(pv.world_bounds().extent()).length();
    let fit = 0.5 * diagonal / (0.5 * orbit.fov.to_radians()).sin();
    let d = orbit.distance.unwrap_or(fit);
    let c = pv.center();
    let eye = c + orbit.eye_direction() * d;
    if given && d > 1e4 * diagonal {
        bail!("--distance {d}: at most 10000 times the volume's diagonal ({diagonal})");
    }
    if !diagonal.is_finite() || (c - eye).try_normalize().is_none() {
        let what = if given { format!("--distance {d}") } else { "the volume".to_string() };
        bail!("{what}: cannot place the eye apart from the centre {c} (the volume is {diagonal} across)");
    }
    Ok(())
}

/// `out.png` -> `out_007.png` (at least three digits).
fn frame_path(output: &Path, frame: usize, frames: usize) -> PathBuf {
    let digits = (frames.saturating_sub(1)).to_string().len().max(3);
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = output.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
    output.with_file_name(format!("{stem}_{frame:0digits$}.{ext}"))
}

/// A frame bar that appears once rendering has taken a second (never with `quiet`).
struct Progress {
    bar: ProgressBar,
    stop: Option<mpsc::Sender<()>>,
    shower: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    fn new(frames: usize, quiet: bool) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(frames as u64), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} rendering [{bar:40}] {pos}/{len} frames {elapsed_precise} ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        if quiet {
            return Progress { bar, stop: None, shower: None };
        }
        let (tx, rx) = mpsc::channel::<()>();
        let b = bar.clone();
        let shower = std::thread::spawn(move || {
            if rx.recv_timeout(Duration::from_secs(1)) == Err(mpsc::RecvTimeoutError::Timeout) {
                b.set_draw_target(ProgressDrawTarget::stderr());
                b.enable_steady_tick(Duration::from_millis(100));
            }
        });
        Progress { bar, stop: Some(tx), shower: Some(shower) }
    }

    fn finish(mut self) {
        drop(self.stop.take());
        if let Some(h) = self.shower.take() {
            let _ = h.join();
        }
        self.bar.finish_and_clear();
    }
}

pub fn run(args: VolumeRenderArgs) -> Result<()> {
    let size = parse_size(&args.size)?;
    let background = parse_background(&args.background)?;
    for (name, v) in [("--azimuth", args.azimuth), ("--elevation", args.elevation)] {
        if !v.is_finite() {
            bail!("{name} {v}: must be a finite number of degrees");
        }
    }
    if let Some(d) = args.distance
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--distance {d}: must be a positive number");
    }
    if let Some(n) = args.turntable
        && !(1..=MAX_FRAMES).contains(&n)
    {
        bail!("--turntable {n}: must be between 1 and {MAX_FRAMES} frames");
    }
    check_step(args.step)?;
    crate::outputs::image(&args.output)?;
    if args.distributed {
        if args.method != MethodArg::Raycast || !matches!(args.mode, None | Some(ModeArg::Composite)) {
            bail!("--distributed: sort-last compositing takes --method raycast in composite mode only");
        }
        if args.iso_level.is_some() {
            bail!("--distributed: --iso-level needs --mode iso, which sort-last compositing does not take");
        }
        crate::distributed::check()?;
    }
    let pool = thread_pool(args.threads)?;

    let file = &args.file.file;
    let vol = args.file.load()?;
    let pv = pool.install(|| prepare(file, vol))?;
    let tf = transfer_function(args.tf.as_deref(), &pv)?;
    let (mut renderer, mut what) = renderer(&args, &pv)?;
    if args.preintegrate
        && let Renderer::Raycast(s) = &mut renderer
    {
        let table = pool.install(|| PreIntegrated::new(&tf, 256, s.step));
        s.preintegrated = Some(std::sync::Arc::new(table));
        what += " pre-integrated";
    }
    let renderer = renderer.with_background(background);
    let mut orbit = OrbitCamera::new(args.azimuth, args.elevation);
    if let Some(d) = args.distance {
        orbit = orbit.with_distance(d);
    }
    check_camera(&orbit, &pv, args.distance.is_some())?;
    if renderer.shaded() {
        pool.install(|| pv.gradients().len());
    }

    let mut session = if args.distributed { Some(crate::distributed::VolumeSession::start()?) } else { None };
    if let (Some(s), Renderer::Raycast(settings)) = (session.as_mut(), &renderer) {
        s.prepare(&pool, &pv, settings)?;
    }
    let root = session.as_ref().is_none_or(|s| s.is_root());
    let frames = args.turntable.unwrap_or(1);
    let progress = Progress::new(frames, args.quiet || !root);
    let mut total = RenderStats::default();
    let t0 = Instant::now();
    let mut written = Vec::new();
    for f in 0..frames {
        let camera = frame_camera(&orbit, &pv, f, frames, size);
        let out = match (&session, &renderer) {
            (Some(session), Renderer::Raycast(settings)) => {
                match session.frame(&pool, &pv, &tf, &camera, settings)? {
                    Some(out) => out,
                    // Not rank 0: nothing to write.
                    None => continue,
                }
            }
            _ => pool.install(|| renderer.render(&pv, &tf, &camera)),
        };
        total.add(&out.stats);
        total.millis += out.stats.millis;
        let path =
            if args.turntable.is_some() { frame_path(&args.output, f, frames) } else { args.output.clone() };
        write_image(&path, &out.image, &WriteOptions::default())?;
        written.push(path);
        progress.bar.inc(1);
    }
    progress.finish();
    if !args.quiet && root {
        let dest = match written.as_slice() {
            [one] => one.display().to_string(),
            [first, .., last] => format!("{} .. {}", first.display(), last.display()),
            [] => String::new(),
        };
        let tf_name = if tf.name.is_empty() { args.tf.clone().unwrap_or_default() } else { tf.name.clone() };
        eprintln!(
            "{}: {}x{} {what}, tf {tf_name}, {frames} frame{} in {:.3} s: {} -> {dest}",
            file.display(),
            size.0,
            size.1,
            if frames == 1 { "" } else { "s" },
            t0.elapsed().as_secs_f64(),
            figures(&total, frames),
        );
    }
    Ok(())
}
