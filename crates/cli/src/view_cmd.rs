//! `prism view`: load TARGET as `prism render` does and serve it to the browser.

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
    Raster,
    Bsp,
}

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// A scene file (.toml .pbrt .xml), a mesh (.obj .ply .gltf .glb) or a built-in name.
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
    let lower = a.target.to_ascii_lowercase();
    if prism_volume::EXTENSIONS.iter().any(|e| lower.ends_with(&format!(".{e}")))
        && !crate::scene_arg::MESH_EXTENSIONS.iter().any(|e| lower.ends_with(&format!(".{e}")))
    {
        bail!("{}: volumes are not shown by prism view yet (use prism volume render)", a.target);
    }
    if let Some(n) = a.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    let world = crate::raster_cmd::world_for(&a.target, None)?;
    let options = prism_view::Options {
        host: a.host,
        port: a.port,
        method: a.method.map(|m| match m {
            ViewMethod::Raycast => Method::Raycast,
            ViewMethod::Whitted => Method::Whitted,
            ViewMethod::Path => Method::Path,
            ViewMethod::Raster => Method::Raster,
            ViewMethod::Bsp => Method::Bsp,
        }),
        width: a.width,
        height: a.height,
        spp: a.spp,
        max_depth: a.max_depth,
        token: None,
    };
    let viewer = prism_view::start(world, &options)?;
    if viewer.token.is_some() {
        println!("prism view: listening on {} (the token in the address is required)", viewer.addr);
    }
    println!("prism view: open {}", viewer.url);
    viewer.wait()?;
    Ok(ExitCode::SUCCESS)
}
