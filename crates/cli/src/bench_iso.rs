//! `prism bench iso`: isosurface extraction time alone (volume in memory, nothing written),
//! with the figures `../shared/peers/marching_cubes.py` prints beside it.

use crate::report::Table;
use crate::volume_cmd::RawArgs;
use anyhow::{Result, bail};
use clap::Args;
use prism_volume::iso::{IsoOptions, extract_any};
use prism_volume::{AnyVolume, Volume};
use serde_json::json;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchIsoArgs {
    /// A volume file (or use --ml).
    pub file: Option<std::path::PathBuf>,
    /// The Marschner-Lobb signal at N^3 samples on [-1, 1]^3 (as the peer script makes it).
    #[arg(long)]
    pub ml: Option<usize>,
    #[command(flatten)]
    pub raw: RawArgs,
    /// Isovalue (default 0.5 for --ml).
    #[arg(long)]
    pub level: Option<f32>,
    /// Also compute gradient normals (VTK's figures are without unless --normals).
    #[arg(long)]
    pub normals: bool,
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    #[arg(long)]
    pub json: bool,
}

/// ML(x, y, z) = (1 - sin(pi z / 2) + a (1 + cos(2 pi f cos(pi r / 2)))) / (2 (1 + a)),
/// a = 0.25, f = 6, in f64, stored as f32; origin -1, spacing 2 / (n - 1).
pub fn marschner_lobb(n: usize) -> Result<Volume<f32>> {
    use std::f64::consts::PI;
    if !(2..=1024).contains(&n) {
        bail!("--ml {n}: must be between 2 and 1024");
    }
    let (a, f) = (0.25f64, 6.0f64);
    let c = |i: usize| -1.0 + 2.0 * i as f64 / (n - 1) as f64;
    let vol = Volume::from_fn([n, n, n], |x, y, z| {
        let (x, y, z) = (c(x), c(y), c(z));
        let r = (x * x + y * y).sqrt();
        ((1.0 - (PI * z / 2.0).sin() + a * (1.0 + (2.0 * PI * f * (PI * r / 2.0).cos()).cos()))
            / (2.0 * (1.0 + a))) as f32
    });
    let s = 2.0 / (n - 1) as f32;
    Ok(vol.with_spacing(prism_core::Vec3::splat(s)).with_origin(prism_core::Vec3::splat(-1.0)))
}

pub fn run(args: BenchIsoArgs) -> Result<()> {
    let (name, vol) = match (&args.file, args.ml) {
        (_, Some(n)) => (format!("marschner-lobb {n}^3"), AnyVolume::F32(marschner_lobb(n)?)),
        (Some(f), None) => (f.display().to_string(), args.raw.load(f)?),
        (None, None) => bail!("give a volume FILE or --ml N"),
    };
    let level = match (args.level, args.ml) {
        (Some(l), _) => l,
        (None, Some(_)) => 0.5,
        (None, None) => bail!("--level is required for a volume file"),
    };
    let opts = IsoOptions { normals: args.normals, ..Default::default() };
    let _ = extract_any(&vol, &[level], &opts)?; // warm-up (and the tables)
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..args.repeats.max(1) {
        let t = Instant::now();
        let iso = extract_any(&vol, &[level], &opts)?;
        times.push(t.elapsed().as_secs_f64());
        last = Some(iso);
    }
    let iso = last.expect("one repeat at least");
    let mut sorted = times.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = sorted[sorted.len() / 2];
    let area = iso.mesh.area();
    let threads = rayon::current_num_threads();
    if args.json {
        println!(
            "{}",
            json!({"bench": "iso", "volume": name, "level": level, "normals": args.normals, "threads": threads,
                "repeats": args.repeats, "median_s": median, "min_s": sorted[0], "runs_s": times,
                "triangles": iso.stats.triangles, "vertices": iso.stats.vertices, "area": area})
        );
        return Ok(());
    }
    println!("isosurface of {name} at {level}, {threads} threads, median of {}", args.repeats);
    let mut t = Table::new(&["median ms", "min ms", "triangles", "vertices", "area"]);
    t.row(vec![
        format!("{:.1}", median * 1e3),
        format!("{:.1}", sorted[0] * 1e3),
        iso.stats.triangles.to_string(),
        iso.stats.vertices.to_string(),
        format!("{area:.4}"),
    ]);
    t.print();
    Ok(())
}
