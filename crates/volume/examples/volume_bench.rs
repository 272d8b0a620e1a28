//! Times direct volume rendering of a volume (by default the engine, 256 x 256 x 128 u8)
//! with each method at 512 x 512 on 2 threads, in the view of the peers' `vtk_volume.py`.
//!
//! ```sh
//! cargo run --release -p prism-volume --example volume_bench -- \
//!     [VOLUME] [--size 512] [--threads 2] [--frames 10] [--step 1] [--png DIR]
//! ```
//!
//! Each method renders `--frames` frames turning 360/frames degrees about the up axis (one
//! untimed warm-up frame first) and prints the median ms per frame, samples per second and
//! the share of sample positions saved by early ray termination and empty-space skipping.
//! Rows:
//! * `raycast vtk-ramp`: the exact `vtk_volume.py` setup (blue-white-red ramp over the data
//!   range, opacity 0.05 per voxel length, step 1, unshaded), for side-by-side runs;
//! * `raycast shaded`: an engine transfer function (air transparent) with Blinn-Phong
//!   gradient shading and a headlight;
//! * `raycast composite`: the same transfer function unshaded;
//! * `raycast mip`, `raycast iso`;
//! * `shear-warp`, `splat`, `slices axis`, `slices view`: the engine transfer function,
//!   unshaded.

use std::path::PathBuf;
use std::time::Instant;

use prism_core::image_io::{WriteOptions, write_image};
use prism_volume::render::{
    Mode, OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, RenderStats, Shading,
    ShearWarpSettings, SliceOrientation, SliceSettings, SplatSettings, raycast, shear_warp, slices, splat,
};
use prism_volume::transfer::TransferFunction;
use prism_volume::{RawHint, load_volume};

struct Args {
    path: PathBuf,
    size: u32,
    threads: usize,
    frames: usize,
    step: f32,
    png: Option<PathBuf>,
    only: Option<String>,
}

fn parse_args() -> Args {
    let mut a = Args {
        path: prism_core::test_data::data_dir()
            .unwrap_or_else(|| PathBuf::from("../shared/data"))
            .join("volumes/engine_256x256x128_uint8.raw"),
        size: 512,
        threads: 2,
        frames: 10,
        step: 1.0,
        png: None,
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        let mut val = || it.next().unwrap_or_else(|| panic!("{s} needs a value"));
        match s.as_str() {
            "--size" => a.size = val().parse().expect("--size N"),
            "--threads" => a.threads = val().parse().expect("--threads N"),
            "--frames" => a.frames = val().parse().expect("--frames N"),
            "--step" => a.step = val().parse().expect("--step X"),
            "--png" => a.png = Some(PathBuf::from(val())),
            "--only" => a.only = Some(val()),
            p if !p.starts_with("--") => a.path = PathBuf::from(p),
            other => panic!("unknown option {other}"),
        }
    }
    a
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args = parse_args();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().expect("thread pool");
    let vol = load_volume(&args.path, &RawHint::default()).unwrap_or_else(|e| panic!("{e}"));
    let (lo, hi) = vol.value_range();
    println!(
        "{}: {:?} {} range {lo}..{hi}; {}x{} image, {} threads, {} frames per method",
        args.path.display(),
        vol.dims(),
        vol.scalar_type(),
        args.size,
        args.size,
        args.threads,
        args.frames
    );
    let t = Instant::now();
    let pv = pool.install(|| PreparedVolume::new(vol));
    let prep_bricks = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    pool.install(|| pv.gradients().len());
    let prep_grad = t.elapsed().as_secs_f64() * 1e3;
    println!(
        "prepare: bricks {prep_bricks:.1} ms, gradients {prep_grad:.1} ms (once per volume, not in the frames)"
    );

    let vtk_tf = TransferFunction::ramp(lo, hi, 0.05);
    // The engine: air and noise (below ~60) transparent, the block grey-blue, the dense
    // parts white to red.
    let engine_tf = TransferFunction::from_tables(
        vec![
            (0.0, [0.3, 0.35, 0.6]),
            (80.0, [0.55, 0.6, 0.8]),
            (160.0, [0.9, 0.9, 0.85]),
            (255.0, [0.9, 0.3, 0.15]),
        ],
        vec![(0.0, 0.0), (60.0, 0.0), (100.0, 0.05), (160.0, 0.3), (255.0, 0.8)],
    )
    .expect("engine transfer function");

    let size = args.size;
    let frames = args.frames.max(1);
    let step = args.step;
    type Renderer<'a> = Box<dyn Fn(&prism_core::Camera) -> RenderOutput + Sync + 'a>;
    let methods: Vec<(&str, Renderer)> = vec![
        (
            "raycast vtk-ramp",
            Box::new(|c| raycast::render(&pv, &vtk_tf, c, &RayCastSettings::default().with_step(step))),
        ),
        (
            "raycast vtk-noskip",
            Box::new(|c| {
                raycast::render(
                    &pv,
                    &vtk_tf,
                    c,
                    &RayCastSettings::default().with_step(step).with_empty_space_skipping(false),
                )
            }),
        ),
        (
            "raycast shaded",
            Box::new(|c| {
                raycast::render(
                    &pv,
                    &engine_tf,
                    c,
                    &RayCastSettings::default().with_step(step).with_shading(Shading::default()),
                )
            }),
        ),
        (
            "raycast composite",
            Box::new(|c| raycast::render(&pv, &engine_tf, c, &RayCastSettings::default().with_step(step))),
        ),
        (
            "raycast mip",
            Box::new(|c| {
                raycast::render(
                    &pv,
                    &engine_tf,
                    c,
                    &RayCastSettings::default().with_step(step).with_mode(Mode::Mip),
                )
            }),
        ),
        (
            "raycast iso",
            Box::new(|c| {
                raycast::render(
                    &pv,
                    &engine_tf,
                    c,
                    &RayCastSettings::default()
                        .with_step(step)
                        .with_mode(Mode::Iso { value: 100.0 })
                        .with_shading(Shading::default()),
                )
            }),
        ),
        ("shear-warp", Box::new(|c| shear_warp::render(&pv, &engine_tf, c, &ShearWarpSettings::default()))),
        ("splat", Box::new(|c| splat::render(&pv, &engine_tf, c, &SplatSettings::default()))),
        (
            "slices axis",
            Box::new(|c| {
                slices::render(
                    &pv,
                    &engine_tf,
                    c,
                    &SliceSettings::default().with_orientation(SliceOrientation::Axis),
                )
            }),
        ),
        (
            "slices view",
            Box::new(|c| {
                slices::render(
                    &pv,
                    &engine_tf,
                    c,
                    &SliceSettings::default().with_orientation(SliceOrientation::View),
                )
            }),
        ),
    ];

    println!(
        "{:<18} {:>9} {:>9} {:>11} {:>8} {:>8} {:>9}",
        "method", "ms/frame", "min ms", "Msamples/s", "ET save", "ESS save", "samples"
    );
    for (name, render) in &methods {
        if args.only.as_deref().is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let cam = |f: usize| OrbitCamera::new(360.0 * f as f32 / frames as f32, 20.0).camera(&pv, size, size);
        let first = pool.install(|| render(&cam(0)));
        if let Some(dir) = &args.png {
            std::fs::create_dir_all(dir).expect("png folder");
            let file = dir.join(format!("{}.png", name.replace(' ', "_")));
            write_image(&file, &first.image, &WriteOptions::default()).expect("write png");
        }
        let mut times = Vec::new();
        let mut total = RenderStats::default();
        for f in 0..frames {
            let c = cam(f);
            let out = pool.install(|| render(&c));
            times.push(out.stats.millis);
            total.add(&out.stats);
            total.millis += out.stats.millis;
        }
        println!(
            "{:<18} {:>9.1} {:>9.1} {:>11.1} {:>7.1}% {:>7.1}% {:>9.2}M",
            name,
            median(times.clone()),
            times.iter().copied().fold(f64::INFINITY, f64::min),
            total.samples_per_second() / 1e6,
            100.0 * total.early_share(),
            100.0 * total.empty_share(),
            total.samples as f64 / frames as f64 / 1e6,
        );
    }
}
