//! `prism bench path`: path-tracing throughput on Mitsuba 3's Cornell box (samples per
//! second), and the error against Mitsuba's 4096-spp reference at the same sample count.

use crate::render_cmd::SamplerArg;
use crate::report::Table;
use anyhow::Result;
use clap::Args;
use prism_core::{Filter, HdrImage};
use prism_trace::path::PathOptions;
use prism_trace::{AccelKind, Method, PixelSampling, RenderOptions, Renderer, RendererOptions};
use serde_json::json;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchPathArgs {
    /// Image width and height (default 256; with `--scene`, the scene's own size).
    #[arg(long)]
    pub size: Option<u32>,
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    #[arg(long, default_value_t = 8)]
    pub max_depth: u32,
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// How each pixel's random numbers are spread (Mitsuba's scene uses independent ones).
    #[arg(long, value_enum, default_value_t = SamplerArg::Independent)]
    pub sampler: SamplerArg,
    #[arg(long)]
    pub json: bool,
    /// Render this scene (a file or a built-in) instead of Mitsuba's Cornell box, at its own
    /// size unless `--size` is given; the relMSE column then reads `n/a`.
    #[arg(long)]
    pub scene: Option<String>,
    /// Trace with the wavefront core (paths in batches, SIMD shading) instead of the scalar
    /// one; with `--json` the row says which core ran.
    #[arg(long)]
    pub wavefront: bool,
    /// Compare path, bdpt and sppm given this many seconds each, on the Cornell box and on
    /// Bitterli's water-caustic (relMSE against Mitsuba's and Tungsten's references).
    #[arg(long, value_name = "SECONDS")]
    pub equal_time: Option<f64>,
}

/// The lanes the wavefront core's `f32x8` compiles to in this build (`wide` chooses when
/// it is compiled).
const SIMD: &str = if cfg!(target_feature = "avx") { "avx" } else { "sse" };

/// Which copy of the wavefront core's Lambertian kernel this CPU runs.
fn kernel_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return "avx2";
    }
    "baseline"
}

/// relMSE as `../shared/peers/image_diff.py` defines it.
pub fn relmse(a: &HdrImage, b: &HdrImage) -> f64 {
    let mut s = 0.0;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            s += (x - y) * (x - y) / (y * y + 1e-2);
        }
    }
    s / (3 * a.pixels.len().max(1)) as f64
}

pub fn run(args: BenchPathArgs) -> Result<()> {
    if let Some(budget) = args.equal_time {
        return crate::bench_equal_time::run(budget, args.size.unwrap_or(256), args.json);
    }
    let mut scene = match &args.scene {
        Some(name) => crate::scene_arg::load(name)?,
        None => prism_scene::builtin::cornell(),
    };
    if let Some(size) = args.size.or(args.scene.is_none().then_some(256)) {
        scene.camera.width = size;
        scene.camera.height = size;
    }
    let (width, height) = (scene.camera.width, scene.camera.height);
    let renderer = Renderer::new(&scene, AccelKind::Bvh);
    let mut times = Vec::new();
    let mut errors = Vec::new();
    let reference =
        prism_core::test_data::workspace_root().join("../shared/peers/refs/cornell_mitsuba_4096spp.exr");
    let reference = prism_core::image_io::read_image(&reference)
        .ok()
        .filter(|r| args.scene.is_none() && r.width == width as usize);
    for k in 0..args.repeats.max(1) {
        let opts = RendererOptions {
            method: Method::Path,
            render: RenderOptions {
                spp: args.spp,
                seed: 1000 + k as u64,
                filter: Filter::default(),
                sampling: PixelSampling::Jittered,
                sampler: args.sampler.into(),
                tile: 16,
                ..Default::default()
            },
            path: PathOptions { max_depth: args.max_depth, ..Default::default() },
            wavefront: args.wavefront,
            ..Default::default()
        };
        let t = Instant::now();
        let out = renderer.render(&opts, &AtomicBool::new(false), &|_| {});
        times.push(t.elapsed().as_secs_f64());
        if let Some(r) = &reference {
            errors.push(relmse(&out.film.resolve(), r));
        }
    }
    let mut sorted = times.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = sorted[sorted.len() / 2];
    let samples = width as f64 * height as f64 * args.spp as f64;
    let msps = samples / median / 1e6;
    let err = if errors.is_empty() { None } else { Some(errors.iter().sum::<f64>() / errors.len() as f64) };
    let threads = rayon::current_num_threads();
    let core = match (args.wavefront, renderer.wavefront_fallback(&RenderOptions::default())) {
        (false, _) => "scalar",
        (true, None) => "wavefront",
        (true, Some(_)) => "scalar (fallback)",
    };
    let ns_per_sample = median * threads as f64 * 1e9 / samples;
    let scene_name = if args.scene.is_some() { scene.name.as_str() } else { "cornell" };
    if args.json {
        println!(
            "{}",
            json!({"bench": "path", "scene": scene_name, "size": width, "height": height, "spp": args.spp, "max_depth": args.max_depth,
                "threads": threads, "repeats": args.repeats, "sampler": format!("{:?}", args.sampler).to_lowercase(), "seconds_median": median, "times_s": times,
                "msamples_per_s": msps, "relmse_vs_mitsuba_4096spp": err, "core": core,
                "ns_per_sample_per_core": ns_per_sample, "simd": SIMD, "kernel": kernel_isa()})
        );
        return Ok(());
    }
    println!(
        "path tracing, {scene_name}, {width}x{height}, {0} spp, depth {1}, {threads} threads, {2:?} sampler, {core} core ({SIMD} lanes, {3} kernel)",
        args.spp,
        args.max_depth,
        args.sampler,
        kernel_isa()
    );
    let mut t =
        Table::new(&["seconds (median)", "Msamples/s", "ns/sample/core", "relMSE vs Mitsuba 4096 spp"]);
    t.row(vec![
        format!("{median:.3}"),
        format!("{msps:.3}"),
        format!("{ns_per_sample:.0}"),
        err.map_or("n/a".into(), |e| format!("{e:.5}")),
    ]);
    t.print();
    Ok(())
}
