//! `prism view`: load TARGET as `prism render` (or, for volumes, `prism volume render`)
//! does and serve it to the browser.

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use prism_view::protocol::Method;
use std::net::IpAddr;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ViewMethod {
    Raycast,
    Whitted,
    Path,
    /// Bidirectional path tracing.
    Bdpt,
    /// Stochastic progressive photon mapping (each pass a whole render of twice the iterations).
    Sppm,
    Raster,
    Bsp,
    /// Solve once by progressive radiosity, then rasterize the coloured mesh.
    Radiosity,
    /// False colour: the BVH boxes each pixel's primary ray tests.
    Cost,
    /// Volumes: ray casting, composited and shaded.
    Dvr,
    /// Volumes: maximum intensity projection.
    Mip,
    ShearWarp,
    Splat,
    SlicesAxis,
    SlicesView,
    /// Volumes: the marching-cubes isosurface, rasterized (its level a control on the page).
    Iso,
}

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// A scene file (.toml .pbrt .xml), a mesh (.obj .ply .gltf .glb), a built-in name, or a
    /// volume (as for `prism volume render`).
    pub target: String,
    /// Port to listen on (0: any free port).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Address to listen on. Anything but loopback requires the random token printed at start.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// First method shown (default: raster for the rasterizer's worlds, path otherwise).
    #[arg(long, value_enum)]
    pub method: Option<ViewMethod>,
    /// Frame size (default: the scene's).
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel a progressive render accumulates (default: 64 or the scene's).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Most ray segments from the eye (default: the scene's).
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Render threads (default: all cores).
    #[arg(long, value_parser = crate::threads::parse)]
    pub threads: Option<usize>,
    /// Volumes: the starting transfer function (as `prism volume render --tf`; default auto).
    #[arg(long)]
    pub tf: Option<String>,
    #[command(flatten)]
    pub raw: crate::volume_cmd::RawArgs,
}

pub fn run(a: ViewArgs) -> Result<ExitCode> {
    use prism_view::protocol::{MAX_DEPTH, MAX_SIZE, MAX_SPP, MIN_SIZE};
    for (name, v) in [("--width", a.width), ("--height", a.height)] {
        if let Some(v) = v
            && !(MIN_SIZE..=MAX_SIZE).contains(&v)
        {
            bail!("{name} {v}: must be between {MIN_SIZE} and {MAX_SIZE}");
        }
    }
    if let Some(n) = a.spp
        && !(1..=MAX_SPP).contains(&n)
    {
        bail!("--spp {n}: must be between 1 and {MAX_SPP}");
    }
    if let Some(n) = a.max_depth
        && !(1..=MAX_DEPTH).contains(&n)
    {
        bail!("--max-depth {n}: must be between 1 and {MAX_DEPTH}");
    }
    if let Some(n) = a.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    let path = std::path::Path::new(&a.target);
    let lower = a.target.to_ascii_lowercase();
    let is_volume = path.is_dir()
        || prism_volume::EXTENSIONS.iter().any(|e| lower.ends_with(&format!(".{e}")))
            && !crate::scene_arg::MESH_EXTENSIONS.iter().any(|e| lower.ends_with(&format!(".{e}")));
    let target: prism_view::Target = if is_volume {
        volume_target(path, &a.raw, a.tf.as_deref())?
    } else {
        if a.tf.is_some() {
            bail!("--tf: only volumes take a transfer function");
        }
        crate::raster_cmd::world_for(&a.target, None)?.into()
    };
    let options = prism_view::Options {
        host: a.host,
        port: a.port,
        method: a.method.map(|m| match m {
            ViewMethod::Raycast => Method::Raycast,
            ViewMethod::Whitted => Method::Whitted,
            ViewMethod::Path => Method::Path,
            ViewMethod::Bdpt => Method::Bdpt,
            ViewMethod::Sppm => Method::Sppm,
            ViewMethod::Raster => Method::Raster,
            ViewMethod::Bsp => Method::Bsp,
            ViewMethod::Radiosity => Method::Radiosity,
            ViewMethod::Cost => Method::Cost,
            ViewMethod::Dvr => Method::Dvr,
            ViewMethod::Mip => Method::Mip,
            ViewMethod::ShearWarp => Method::ShearWarp,
            ViewMethod::Splat => Method::Splat,
            ViewMethod::SlicesAxis => Method::SlicesAxis,
            ViewMethod::SlicesView => Method::SlicesView,
            ViewMethod::Iso => Method::Iso,
        }),
        width: a.width,
        height: a.height,
        spp: a.spp,
        max_depth: a.max_depth,
        token: None,
    };
    if let Some(m) = options.method {
        let (fits, kind) = match &target {
            prism_view::Target::Volume(_) => (Method::VOLUME.contains(&m), "volumes"),
            prism_view::Target::World(_) => (Method::SURFACE.contains(&m), "scenes and meshes"),
        };
        if !fits {
            bail!("--method {}: not a method for {kind}", m.name().replace('_', "-"));
        }
    }
    let viewer = prism_view::start(target, &options)?;
    if viewer.token.is_some() {
        println!("prism view: listening on {} (the token in the address is required)", viewer.addr);
    }
    println!("prism view: open {}", viewer.url);
    viewer.wait()?;
    Ok(ExitCode::SUCCESS)
}

/// A volume file as `prism volume render` reads it, prepared, with its transfer function.
fn volume_target(
    path: &std::path::Path,
    raw: &crate::volume_cmd::RawArgs,
    tf: Option<&str>,
) -> Result<prism_view::Target> {
    let vol = prism_volume::load_volume(path, &raw.hint()?)?;
    let volume = crate::volume_render::prepare(path, vol)?;
    let transfer = crate::volume_render::transfer_function(tf, &volume)?;
    let name =
        path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    Ok(prism_view::Target::Volume(Box::new(prism_view::volume::VolumeTarget { name, volume, transfer })))
}

#[derive(Args, Debug)]
pub struct BenchViewArgs {
    /// The raster row's world, drawn with conservative culling.
    #[arg(long, default_value = "city")]
    pub world: String,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// The path-tracing preview row's scene (frames at --preview-width x --preview-height).
    #[arg(long, default_value = "cornell")]
    pub preview_scene: String,
    #[arg(long, default_value_t = 640)]
    pub preview_width: u32,
    #[arg(long, default_value_t = 360)]
    pub preview_height: u32,
    /// The volume row's volume (default: the engine in the data folder; the row is left out
    /// when there is none), drawn by shaded ray casting at --volume-size squared.
    #[arg(long)]
    pub volume: Option<std::path::PathBuf>,
    #[arg(long, default_value_t = 512)]
    pub volume_size: u32,
    #[command(flatten)]
    pub raw: crate::volume_cmd::RawArgs,
    /// Camera messages timed for the latency figures, per row.
    #[arg(long, default_value_t = 30)]
    pub moves: usize,
    /// Seconds of back-to-back frames for frames per second, per row.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    #[arg(long, default_value_t = 2, value_parser = crate::threads::parse)]
    pub threads: usize,
    #[arg(long)]
    pub json: bool,
}

pub fn bench(a: BenchViewArgs) -> Result<()> {
    use prism_view::protocol::{MAX_SIZE, MIN_SIZE};
    for (name, v) in [
        ("--width", a.width),
        ("--height", a.height),
        ("--preview-width", a.preview_width),
        ("--preview-height", a.preview_height),
        ("--volume-size", a.volume_size),
    ] {
        if !(MIN_SIZE..=MAX_SIZE).contains(&v) {
            bail!("{name} {v}: must be between {MIN_SIZE} and {MAX_SIZE}");
        }
    }
    if a.moves == 0 || !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--moves must be at least 1 and --seconds between 0 and 3600");
    }
    rayon::ThreadPoolBuilder::new().num_threads(a.threads).build_global()?;
    let rows = [
        (a.world.as_str(), Method::Raster, a.width, a.height, false),
        (a.preview_scene.as_str(), Method::Path, a.preview_width, a.preview_height, true),
    ];
    let mut out = Vec::new();
    for (target, method, width, height, interactive) in rows {
        let world = crate::raster_cmd::world_for(target, None)?;
        let run =
            prism_view::bench::Run { method, width, height, moves: a.moves, seconds: a.seconds, interactive };
        out.push(
            prism_view::bench::run(world, &run).map_err(|e| anyhow::anyhow!("bench view {target}: {e}"))?,
        );
    }
    let volume = a.volume.clone().or_else(|| {
        let p = prism_core::test_data::data_dir()?.join("volumes/engine_256x256x128_uint8.raw");
        p.exists().then_some(p)
    });
    match &volume {
        Some(path) => {
            let target = volume_target(path, &a.raw, None)?;
            let (n, moves, seconds) = (a.volume_size, a.moves, a.seconds);
            let run = prism_view::bench::Run {
                method: Method::Dvr,
                width: n,
                height: n,
                moves,
                seconds,
                interactive: false,
            };
            out.push(
                prism_view::bench::run(target, &run)
                    .map_err(|e| anyhow::anyhow!("bench view {}: {e}", path.display()))?,
            );
        }
        None => eprintln!("bench view: no volume row (no --volume, and no engine in the data folder)"),
    }
    if a.json {
        println!("{}", serde_json::json!({"bench": "view", "threads": a.threads, "rows": out}));
        return Ok(());
    }
    let mut t = crate::report::Table::new(&[
        "scene",
        "method",
        "size",
        "fps",
        "latency median ms",
        "p90 ms",
        "render ms",
        "encode ms",
        "KB/frame",
        "tf edit ms",
    ]);
    for r in &out {
        let f = |k: &str, q: &str| format!("{:.1}", r[k][q].as_f64().unwrap_or(f64::NAN));
        t.row(vec![
            r["scene"].as_str().unwrap_or_default().to_string(),
            format!(
                "{}{}",
                r["method"].as_str().unwrap_or_default(),
                if r["method"] == "path" { " (preview)" } else { "" }
            ),
            format!("{}x{}", r["width"], r["height"]),
            format!("{:.1}", r["fps"].as_f64().unwrap_or(f64::NAN)),
            f("latency_ms", "median"),
            f("latency_ms", "p90"),
            f("render_ms", "median"),
            f("encode_ms", "median"),
            format!("{:.0}", r["frame_bytes"]["median"].as_f64().unwrap_or(f64::NAN) / 1024.0),
            r["transfer_latency_ms"]["median"].as_f64().map_or("-".into(), |v| format!("{v:.1}")),
        ]);
    }
    t.print();
    println!(
        "{} threads; fps: frames delivered to a headless client over loopback that streams 60 interactive camera messages a second, as the page does while the user drags; latency: from one camera message, waited for, to the first frame from that camera (interactive messages for the preview row, so it measures the preview); render and encode: the server's ms per frame; tf edit: from a transfer-function message to the frame drawn with it",
        a.threads
    );
    Ok(())
}
