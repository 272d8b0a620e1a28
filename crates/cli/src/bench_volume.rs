//! `prism bench volume`: direct volume rendering with each method and ray-casting mode, in
//! the view of the peers' `vtk_volume.py`: median ms per frame, samples per second and the
//! shares of sample positions saved by early ray termination and empty-space skipping.

use crate::report::{Table, median};
use crate::volume_cmd::RawArgs;
use crate::volume_render::{
    MethodArg, Renderer, check_step, default_iso_level, frame_camera, prepare, thread_pool, transfer_function,
};
use anyhow::{Context, Result, bail};
use clap::Args;
use prism_core::image_io::{WriteOptions, write_image};
use prism_volume::render::{Mode, OrbitCamera, PreparedVolume, RenderStats, Simd};
use prism_volume::transfer::TransferFunction;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// The default volume, under the data folder.
const ENGINE: &str = "volumes/engine_256x256x128_uint8.raw";

#[derive(Args, Debug)]
pub struct BenchVolumeArgs {
    /// A volume file (default: the engine, 256 x 256 x 128 u8, from the data folder).
    pub volume: Option<PathBuf>,
    #[command(flatten)]
    pub raw: RawArgs,
    /// Image side in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Worker threads.
    #[arg(long, default_value_t = 2, value_parser = crate::threads::parse)]
    pub threads: usize,
    /// Timed frames per method, turning 360/frames degrees about the up axis (after one
    /// untimed warm-up frame).
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// Distance between samples (ray casting) and slices in voxel lengths (1 as VTK's).
    #[arg(long, default_value_t = 1.0)]
    pub step: f32,
    /// Transfer function of the rows other than vtk-*: a preset or a .toml/.json file
    /// (default: auto, as `prism volume render`).
    #[arg(long, value_name = "PRESET|FILE")]
    pub tf: Option<String>,
    /// Only the rows whose name contains this.
    #[arg(long, value_name = "NAME")]
    pub only: Option<String>,
    /// Write the warm-up frame of each row to DIR/NAME.png.
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Ray casting: packets of 8 rays in SIMD lanes (auto: AVX2 where the CPU has it),
    /// the baseline-instruction packets (portable), or one ray at a time (off, the reference).
    #[arg(long, value_enum, default_value_t = SimdArg::Auto)]
    pub simd: SimdArg,
}

/// `--simd`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdArg {
    Auto,
    Portable,
    Off,
}

impl SimdArg {
    pub fn simd(self) -> Simd {
        match self {
            SimdArg::Auto => Simd::Auto,
            SimdArg::Portable => Simd::Portable,
            SimdArg::Off => Simd::Off,
        }
    }
}

/// One row: a renderer with its transfer function.
struct Setup<'a> {
    name: &'static str,
    method: &'static str,
    mode: &'static str,
    renderer: Renderer,
    tf: &'a TransferFunction,
}

struct Row {
    name: &'static str,
    method: &'static str,
    mode: &'static str,
    shaded: bool,
    times: Vec<f64>,
    total: RenderStats,
}

/// The rows: VTK's setup (blue-white-red ramp, opacity 0.05 per voxel length, unshaded), with
/// and without empty-space skipping; every ray-casting mode with `tf`; the other methods.
fn setups<'a>(
    pv: &PreparedVolume,
    tf: &'a TransferFunction,
    ramp: &'a TransferFunction,
    step: f32,
) -> Vec<Setup<'a>> {
    let s = Some(step);
    let raycast = |mode, shade| Renderer::raycast(mode, s, shade);
    let noskip = match raycast(Mode::Composite, false) {
        Renderer::Raycast(r) => Renderer::Raycast(r.with_empty_space_skipping(false)),
        other => other,
    };
    let iso = Mode::Iso { value: default_iso_level(pv) };
    let row = |name, method, mode, renderer, tf| Setup { name, method, mode, renderer, tf };
    vec![
        row("raycast vtk-ramp", "raycast", "composite", raycast(Mode::Composite, false), ramp),
        row("raycast vtk-noskip", "raycast", "composite", noskip, ramp),
        row("raycast shaded", "raycast", "composite", raycast(Mode::Composite, true), tf),
        row("raycast composite", "raycast", "composite", raycast(Mode::Composite, false), tf),
        row("raycast mip", "raycast", "mip", raycast(Mode::Mip, false), tf),
        row("raycast average", "raycast", "average", raycast(Mode::Average, false), tf),
        row("raycast iso", "raycast", "iso", raycast(iso, true), tf),
        row("shear-warp", "shear-warp", "composite", Renderer::new(MethodArg::ShearWarp, s), tf),
        row("splat", "splat", "composite", Renderer::new(MethodArg::Splat, s), tf),
        row("slices axis", "slices-axis", "composite", Renderer::new(MethodArg::SlicesAxis, s), tf),
        row("slices view", "slices-view", "composite", Renderer::new(MethodArg::SlicesView, s), tf),
    ]
}

pub fn run(args: BenchVolumeArgs) -> Result<()> {
    if args.size == 0 || args.size > 16_384 {
        bail!("--size {}: must be between 1 and 16384", args.size);
    }
    if args.frames == 0 || args.frames > 100_000 {
        bail!("--frames {}: must be between 1 and 100000", args.frames);
    }
    check_step(Some(args.step))?;
    let pool = thread_pool(Some(args.threads))?;
    let path = match &args.volume {
        Some(p) => p.clone(),
        None => {
            prism_core::test_data::data_dir().map(|d| d.canonicalize().unwrap_or(d).join(ENGINE)).context(
                "no VOLUME given and the data folder (PRISM_DATA, default ../shared/data) was not found",
            )?
        }
    };
    let vol = args.raw.load(&path)?;
    let (dims, scalar) = (vol.dims(), vol.scalar_type());
    let t = Instant::now();
    let pv = pool.install(|| prepare(&path, vol))?;
    let bricks_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    pool.install(|| pv.gradients().len());
    let gradients_ms = t.elapsed().as_secs_f64() * 1e3;
    let (lo, hi) = pv.value_range();
    let tf = transfer_function(args.tf.as_deref(), &pv)?;
    let ramp = TransferFunction::ramp(lo, hi, 0.05);
    if let Some(dir) = &args.png {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot make the folder", dir.display()))?;
    }

    let size = (args.size, args.size);
    let orbit = OrbitCamera::vtk();
    let mut rows = Vec::new();
    for mut s in setups(&pv, &tf, &ramp, args.step) {
        if args.only.as_deref().is_some_and(|o| !s.name.contains(o)) {
            continue;
        }
        if let Renderer::Raycast(r) = &mut s.renderer {
            r.simd = args.simd.simd();
        }
        let render = |f: usize| {
            let camera = frame_camera(&orbit, &pv, f, args.frames, size);
            pool.install(|| s.renderer.render(&pv, s.tf, &camera))
        };
        let first = render(0);
        if let Some(dir) = &args.png {
            write_image(
                &dir.join(format!("{}.png", s.name.replace(' ', "_"))),
                &first.image,
                &WriteOptions::default(),
            )?;
        }
        let mut times = Vec::with_capacity(args.frames);
        let mut total = RenderStats::default();
        for f in 0..args.frames {
            let out = render(f);
            times.push(out.stats.millis);
            total.add(&out.stats);
            total.millis += out.stats.millis;
        }
        rows.push(Row {
            name: s.name,
            method: s.method,
            mode: s.mode,
            shaded: s.renderer.shaded(),
            times,
            total,
        });
    }

    let name = path.display().to_string();
    let frames = args.frames as f64;
    if args.json {
        let methods: Vec<_> = rows
            .iter()
            .map(|r| {
                let t = &r.total;
                json!({
                    "name": r.name, "method": r.method, "mode": r.mode, "shaded": r.shaded,
                    "ms_per_frame_median": median(r.times.clone()),
                    "ms_per_frame_min": r.times.iter().copied().fold(f64::INFINITY, f64::min),
                    "samples_per_s": t.samples_per_second(),
                    "samples_per_frame": t.samples as f64 / frames,
                    "rays_per_frame": t.rays as f64 / frames,
                    "early_termination_share": t.early_share(),
                    "empty_space_share": t.empty_share(),
                })
            })
            .collect();
        let out = json!({
            "bench": "volume", "volume": name, "dims": dims, "type": scalar.to_string(),
            "value_range": [lo, hi], "size": [args.size, args.size], "threads": args.threads,
            "frames": args.frames, "step": args.step, "tf": tf.name, "simd": format!("{:?}", args.simd).to_lowercase(),
            "prepare_ms": {"bricks": bricks_ms, "gradients": gradients_ms},
            "methods": methods,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{name}: {}x{}x{} {scalar}, range {lo} .. {hi}; {size}x{size} image, {} threads, {} frames per row, step {}, tf {}",
        dims[0],
        dims[1],
        dims[2],
        args.threads,
        args.frames,
        args.step,
        tf.name,
        size = args.size
    );
    println!(
        "prepare: bricks {bricks_ms:.1} ms, gradients {gradients_ms:.1} ms (once per volume, not in the frames)"
    );
    let mut table = Table::new(&[
        "method",
        "ms/frame",
        "min ms",
        "Msamples/s",
        "ET saved",
        "ESS saved",
        "Msamples/frame",
    ]);
    for r in &rows {
        let t = &r.total;
        table.row(vec![
            r.name.to_string(),
            format!("{:.1}", median(r.times.clone())),
            format!("{:.1}", r.times.iter().copied().fold(f64::INFINITY, f64::min)),
            format!("{:.1}", t.samples_per_second() / 1e6),
            format!("{:.1}%", 100.0 * t.early_share()),
            format!("{:.1}%", 100.0 * t.empty_share()),
            format!("{:.2}", t.samples as f64 / frames / 1e6),
        ]);
    }
    table.print();
    println!(
        "ms/frame = median over the frames; ET/ESS saved = share of sample positions skipped by early ray termination / empty-space skipping"
    );
    Ok(())
}
