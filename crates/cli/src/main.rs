//! `prism`: the command line. Errors are printed as one line and exit non-zero.

mod aux;
mod bench_accel;
mod bench_equal_time;
mod bench_iso;
mod bench_path;
mod bench_radiosity;
mod bench_volume;
mod bench_whitted;
mod distributed;
mod info;
mod outputs;
mod radiosity_cmd;
mod raster_cmd;
mod render_cmd;
mod report;
mod scene_arg;
mod strategies_out;
mod threads;
mod view_cmd;
mod volume_cmd;
mod volume_render;

// The readers the fuzz targets call too (src/lib.rs).
use prism::{npy, progressive};

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "prism",
    version,
    about = "Prism: realistic and realtime rendering, every classic technique"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (a .toml file, a mesh file, or a built-in name) to an image.
    Render(render_cmd::RenderArgs),
    /// Solve a scene by radiosity: coloured mesh, light maps, images, progress snapshots.
    Radiosity(radiosity_cmd::RadiosityArgs),
    /// List the built-in scenes.
    Scenes,
    /// Volume data: render, info, histogram, isosurfaces, isolines.
    #[command(subcommand)]
    Volume(volume_cmd::VolumeCommand),
    /// Benchmarks: each prints a table, or one JSON object with --json.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Serve a scene to the browser: every renderer interactive, with live statistics.
    View(view_cmd::ViewArgs),
    /// Summarise a scene, mesh or image file.
    Info {
        /// A scene (.toml or built-in name), mesh (.obj .ply .gltf .glb) or image (.png .jpg .exr .hdr .pfm).
        file: String,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// The Whitted tracer: rays per second of each kind, traversal versus shading.
    Whitted(bench_whitted::BenchWhittedArgs),
    /// The path tracer on Mitsuba's Cornell box: samples per second, error against the reference.
    Path(bench_path::BenchPathArgs),
    /// Isosurface extraction alone: time, triangles, vertices, area.
    Iso(bench_iso::BenchIsoArgs),
    /// Acceleration structures: build time, memory, closest- and any-hit Mrays/s.
    Accel(bench_accel::BenchAccelArgs),
    /// Direct volume rendering: ms per frame, samples per second, early-termination and empty-space shares.
    Volume(bench_volume::BenchVolumeArgs),
    /// Radiosity on the Cornell box at 1,000 to 100,000 elements with each method, and the hemicube's aliasing.
    Radiosity(bench_radiosity::BenchRadiosityArgs),
    /// The rasterizer along the camera paths of city and rooms with each culling stage alone and together.
    Raster(raster_cmd::BenchRasterArgs),
    /// prism view as a headless client sees it: frames per second delivered, camera-to-frame latency.
    View(view_cmd::BenchViewArgs),
}

fn main() -> ExitCode {
    // Output piped into `head` and closed early ends the program quietly, as Unix tools do,
    // instead of a panic on the next write.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    let result = match cli.command {
        Command::Render(args) => render_cmd::run(args),
        Command::Radiosity(args) => radiosity_cmd::run(args),
        Command::Scenes => {
            for (name, what) in prism_scene::builtin::BUILTINS.iter().chain(prism_raster::worlds::WORLDS) {
                println!("{name:<18} {what}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::View(args) => view_cmd::run(args),
        Command::Info { file } => info::run(&file).map(|()| ExitCode::SUCCESS),
        Command::Volume(c) => volume_cmd::run(c).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Whitted(a)) => bench_whitted::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Path(a)) => bench_path::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Iso(a)) => bench_iso::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Accel(a)) => bench_accel::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Volume(a)) => bench_volume::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Radiosity(a)) => bench_radiosity::run(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Raster(a)) => raster_cmd::bench(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::View(a)) => view_cmd::bench(a).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let msg = one_line(&e);
            eprintln!("prism: error: {msg}");
            ExitCode::FAILURE
        }
    }
}

/// A command-line mistake as one line (clap spreads it over several), exit status 2; help and
/// version requests print as clap prints them.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    let msg = parts.join(" ");
    eprintln!("prism: {}", msg.strip_prefix("error: ").map(|m| format!("error: {m}")).unwrap_or(msg.clone()));
    ExitCode::from(2)
}

/// The error and its causes on one line, skipping causes whose text the message already
/// carries (our error types print their source inline).
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !msg.contains(&text) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&text);
        }
    }
    msg.replace('\n', " ")
}
