//! `prism bench whitted`: rays per second of each kind for the Whitted tracer, and the share
//! of time spent finding hits (traversal) against shading.

use crate::report::Table;
use anyhow::Result;
use clap::Args;
use prism_core::Filter;
use prism_scene::Scene;
use prism_trace::whitted::WhittedOptions;
use prism_trace::{AccelKind, Method, PixelSampling, RenderOptions, Renderer, RendererOptions};
use serde_json::json;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchWhittedArgs {
    /// Image side in pixels.
    #[arg(long, default_value_t = 1024)]
    pub size: u32,
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    #[arg(long, default_value_t = 8)]
    pub max_depth: u32,
    /// Timed repetitions per scene (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

struct Row {
    scene: String,
    seconds: f64,
    stats: prism_trace::RayStats,
    traversal_share: f64,
}

pub fn run(args: BenchWhittedArgs) -> Result<()> {
    let mut scenes = vec![prism_scene::builtin::whitted()];
    match prism_scene::builtin::bunny() {
        Ok(s) => scenes.push(s),
        Err(e) => eprintln!("bench: skipping the mesh scene: {e}"),
    }
    let mut rows = Vec::new();
    for mut scene in scenes {
        scene.camera.width = args.size;
        scene.camera.height = args.size;
        rows.push(bench_scene(&scene, &args)?);
    }
    let threads = rayon::current_num_threads();
    if args.json {
        let scenes: Vec<_> = rows
            .iter()
            .map(|r| {
                let s = &r.stats;
                json!({
                    "scene": r.scene, "seconds_median": r.seconds,
                    "rays": {"primary": s.primary, "shadow": s.shadow, "reflection": s.reflection, "refraction": s.refraction},
                    "mrays_per_s": {
                        "total": s.total() as f64 / r.seconds / 1e6,
                        "primary": s.primary as f64 / r.seconds / 1e6,
                        "shadow": s.shadow as f64 / r.seconds / 1e6,
                        "reflection": s.reflection as f64 / r.seconds / 1e6,
                        "refraction": s.refraction as f64 / r.seconds / 1e6,
                    },
                    "max_depth": s.max_depth, "traversal_share": r.traversal_share,
                })
            })
            .collect();
        let out = json!({"bench": "whitted", "size": args.size, "spp": args.spp, "max_depth": args.max_depth,
            "threads": threads, "repeats": args.repeats, "scenes": scenes});
        println!("{out}");
        return Ok(());
    }
    println!(
        "whitted ray tracing, {0}x{0}, {1} spp, depth {2}, {threads} threads, median of {3}",
        args.size, args.spp, args.max_depth, args.repeats
    );
    let mut t = Table::new(&[
        "scene",
        "seconds",
        "primary Mr/s",
        "shadow Mr/s",
        "reflect Mr/s",
        "refract Mr/s",
        "total Mr/s",
        "max depth",
        "traversal",
    ]);
    for r in &rows {
        let s = &r.stats;
        let rate = |n: u64| format!("{:.2}", n as f64 / r.seconds / 1e6);
        t.row(vec![
            r.scene.clone(),
            format!("{:.3}", r.seconds),
            rate(s.primary),
            rate(s.shadow),
            rate(s.reflection),
            rate(s.refraction),
            rate(s.total()),
            s.max_depth.to_string(),
            format!("{:.0}%", 100.0 * r.traversal_share),
        ]);
    }
    t.print();
    println!("traversal = time inside intersect/occluded, from a separate run with per-call timers");
    Ok(())
}

fn bench_scene(scene: &Scene, args: &BenchWhittedArgs) -> Result<Row> {
    let mut renderer = Renderer::new(scene, AccelKind::Bvh);
    let opts = RendererOptions {
        method: Method::Whitted,
        render: RenderOptions {
            spp: args.spp,
            seed: 0,
            filter: Filter::default(),
            sampling: PixelSampling::Jittered,
            tile: 16,
            ..Default::default()
        },
        whitted: WhittedOptions { max_depth: args.max_depth, ..Default::default() },
        ..Default::default()
    };
    let cancel = AtomicBool::new(false);
    let mut times = Vec::new();
    let mut stats = prism_trace::RayStats::default();
    for _ in 0..args.repeats.max(1) {
        let t = Instant::now();
        let out = renderer.render(&opts, &cancel, &|_| {});
        times.push(t.elapsed().as_secs_f64());
        stats = out.stats;
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let seconds = times[times.len() / 2];
    // The share of traversal, from one instrumented run (timers add their own cost, so its
    // total is not the one reported above).
    renderer.world.clock.enabled = true;
    let t = Instant::now();
    renderer.render(&opts, &cancel, &|_| {});
    let wall = t.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads() as f64;
    let traversal_share = (renderer.world.clock.seconds() / (wall * threads)).min(1.0);
    Ok(Row { scene: scene.name.clone(), seconds, stats, traversal_share })
}
