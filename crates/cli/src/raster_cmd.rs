//! `prism render --method raster|bsp`: the software rasterizer with the culling pipeline,
//! single frames or a world's camera path, and `prism bench raster`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use prism_core::image_io::{WriteOptions, write_image};
use prism_raster::cull::{self, CullOptions, CullStats, Culler};
use prism_raster::worlds::{self, World};
use prism_raster::{BspPainter, RasterOptions, RasterScene, Shading};
use prism_scene::Scene;
use serde_json::json;

use crate::report::Table;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ShadingArg {
    Flat,
    Gouraud,
    Phong,
}

/// Options of the rasterizer (used with `--method raster` or `bsp`).
#[derive(Args, Debug, Clone)]
pub struct RasterArgs {
    /// Culling stages: none, all, conservative (all but detail), or a list of
    /// detail[=PIXELS], backface[=object|screen], frustum, hzb, pvs, portals.
    #[arg(long, default_value = "conservative")]
    pub cull: String,
    /// Raster shading: flat, gouraud, or phong (per pixel, Appendix C's model).
    #[arg(long, value_enum, default_value_t = ShadingArg::Phong)]
    pub shading: ShadingArg,
    /// Render the world's camera path into this folder (frame_0000.png, ...) with per-frame
    /// statistics in stats.csv.
    #[arg(long)]
    pub camera_path: Option<PathBuf>,
    /// With --camera-path: every Nth frame only.
    #[arg(long, default_value_t = 1)]
    pub frame_step: usize,
}

impl RasterArgs {
    fn options(&self) -> RasterOptions {
        RasterOptions {
            shading: match self.shading {
                ShadingArg::Flat => Shading::Flat,
                ShadingArg::Gouraud => Shading::Gouraud,
                ShadingArg::Phong => Shading::Phong,
            },
            ..Default::default()
        }
    }

    fn cull(&self) -> Result<CullOptions> {
        CullOptions::parse(&self.cull).map_err(|e| anyhow::anyhow!("--cull {}: {e}", self.cull))
    }
}

/// A built-in world by name, or any scene as a world with one camera and no cells.
pub fn world_for(name: &str, scene: Option<Scene>) -> Result<World> {
    if let Some(w) = worlds::world(name) {
        return Ok(w);
    }
    let scene = match scene {
        Some(s) => s,
        None => crate::scene_arg::load(name)?,
    };
    Ok(World {
        name: scene.name.clone(),
        path: vec![scene.camera.clone()],
        cells: Vec::new(),
        portals: Vec::new(),
        mirrors: Vec::new(),
        occluders: vec![None; scene.objects.len()],
        scene,
    })
}

/// Where and how `prism render` writes what the rasterizer made.
pub struct Output<'a> {
    pub path: &'a Path,
    pub write: WriteOptions,
    pub stats: bool,
    pub quiet: bool,
}

/// Renders one frame (the scene's camera, resized to `width` x `height`) or the camera path.
pub fn run(name: &str, scene: Scene, painter: bool, args: &RasterArgs, o: &Output) -> Result<ExitCode> {
    let (output, wopts, stats, quiet) = (o.path, &o.write, o.stats, o.quiet);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let options = args.options();
    let cull = args.cull()?;
    if args.frame_step == 0 {
        bail!("--frame-step must be at least 1");
    }
    let mut world = world_for(name, Some(scene))?;
    // The scene's camera (as resized by --width/--height) for single frames.
    world.scene.camera.width = w;
    world.scene.camera.height = h;
    if painter {
        if args.camera_path.is_some() {
            bail!("--camera-path works with --method raster (the painter draws single frames)");
        }
        let rs = RasterScene::new(&world.scene);
        let t = std::time::Instant::now();
        let bsp = BspPainter::new(&rs, prism_accel::BspConfig::default());
        let build = t.elapsed();
        let out = bsp.render(&rs, &world.scene.camera, &options)?;
        write_image(output, &out.image, wopts)?;
        if !quiet || stats {
            eprintln!(
                "{}: BSP painter, {} triangles in {} pieces (tree {:.1} ms), frame {:.1} ms -> {}",
                world.name,
                rs.triangle_count(),
                bsp.tree().pieces().len(),
                build.as_secs_f64() * 1e3,
                out.stats.time.as_secs_f64() * 1e3,
                output.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut culler = Culler::new(world);
    match &args.camera_path {
        None => {
            let camera = culler.world().scene.camera.clone();
            let (out, s) = culler.render(&camera, &options, &cull)?;
            write_image(output, &out.image, wopts)?;
            if stats {
                eprintln!("{s}");
            }
            if !quiet {
                // A mirror is a second view of the world, its triangles submitted again.
                let views = if s.views > 1 { format!(" over {} views", s.views) } else { String::new() };
                eprintln!(
                    "{}: raster ({}), {} triangles submitted{views} (the world has {}), {:.1} ms -> {}",
                    culler.world().name,
                    cull,
                    s.triangles_submitted,
                    culler.scene().triangle_count(),
                    s.time.as_secs_f64() * 1e3,
                    output.display()
                );
            }
        }
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
            let path = culler.world().path_at(w, h);
            let frames: Vec<usize> = (0..path.len()).step_by(args.frame_step).collect();
            let ext = output.extension().and_then(|e| e.to_str()).unwrap_or("png").to_string();
            let csv_path = dir.join("stats.csv");
            let mut csv = std::fs::File::create(&csv_path).with_context(|| csv_path.display().to_string())?;
            writeln!(csv, "frame,{}", CullStats::csv_header())?;
            let bar = indicatif::ProgressBar::new(frames.len() as u64);
            if quiet {
                bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            }
            let mut total = 0.0;
            for &f in &frames {
                let (out, s) = culler.render(&path[f], &options, &cull)?;
                write_image(&dir.join(format!("frame_{f:04}.{ext}")), &out.image, wopts)?;
                culler.recycle(out.image);
                writeln!(csv, "{f},{}", s.csv_row())?;
                total += s.time.as_secs_f64();
                bar.inc(1);
            }
            bar.finish_and_clear();
            if !quiet {
                eprintln!(
                    "{}: {} frames ({}) in {}, mean {:.1} ms a frame; statistics in {}",
                    culler.world().name,
                    frames.len(),
                    cull,
                    dir.display(),
                    total * 1e3 / frames.len().max(1) as f64,
                    csv_path.display()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct BenchRasterArgs {
    /// Worlds, comma separated (city, rooms, model).
    #[arg(long, default_value = "city,rooms", value_delimiter = ',')]
    pub worlds: Vec<String>,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Every Nth frame of each path.
    #[arg(long, default_value_t = 1)]
    pub step: usize,
    #[arg(long, value_enum, default_value_t = ShadingArg::Phong)]
    pub shading: ShadingArg,
    #[arg(long, default_value_t = 2, value_parser = crate::threads::parse)]
    pub threads: usize,
    /// Only these culling configurations, in this order (repeat the option; each takes
    /// `prism render --cull`'s syntax); speedups are against the first. Default: none, each
    /// stage alone, frustum,hzb, conservative, all.
    #[arg(long = "cull")]
    pub cull: Vec<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn bench(a: BenchRasterArgs) -> Result<()> {
    if a.threads == 0 || a.step == 0 {
        bail!("--threads and --step must be at least 1");
    }
    if !(16..=8192).contains(&a.width) || !(16..=8192).contains(&a.height) {
        bail!("--width and --height must be between 16 and 8192");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads).build()?;
    let options =
        RasterArgs { cull: "none".into(), shading: a.shading, camera_path: None, frame_step: 1 }.options();
    let mut out = Vec::new();
    for name in &a.worlds {
        let Some(world) = worlds::world(name) else {
            bail!("--worlds: no world {name:?} (city, rooms, model)");
        };
        let t = std::time::Instant::now();
        let mut culler = Culler::new(world);
        let built_s = t.elapsed().as_secs_f64();
        let frames: Vec<usize> = (0..culler.world().path.len()).step_by(a.step).collect();
        let path = culler.world().path_at(a.width, a.height);
        let t = std::time::Instant::now();
        pool.install(|| culler.precompute_pvs(&path));
        let pvs_s = t.elapsed().as_secs_f64();
        let configs = if a.cull.is_empty() {
            cull::bench_configs(&culler)
        } else {
            let mut v = Vec::new();
            for c in &a.cull {
                let o = CullOptions::parse(c).map_err(|e| anyhow::anyhow!("--cull {c}: {e}"))?;
                v.push((c.clone(), o));
            }
            v
        };
        let rows =
            pool.install(|| cull::bench(&mut culler, a.width, a.height, &options, &configs, Some(&frames)))?;
        let triangles = culler.scene().triangle_count();
        if !a.json {
            println!(
                "{name}: {triangles} triangles, {} objects; built in {built_s:.2} s, PVS {pvs_s:.2} s; {}x{}, {} frames, {} threads",
                culler.scene().objects.len(),
                a.width,
                a.height,
                frames.len(),
                a.threads
            );
            let mut t = Table::new(&[
                "culling",
                "mean ms",
                "median ms",
                "cull ms",
                "occluders",
                "setup",
                "tiles",
                "objects",
                "submitted",
                "set up",
                "fragments",
                "speedup",
                "fewer tris",
            ]);
            for r in &rows {
                t.row(vec![
                    r.label.clone(),
                    format!("{:.1}", r.mean_ms),
                    format!("{:.1}", r.median_ms),
                    format!("{:.2}", r.cull_ms),
                    format!("{:.2}", r.occluder_ms),
                    format!("{:.2}", r.setup_ms),
                    format!("{:.2}", r.tiles_ms),
                    format!("{:.0}", r.objects_drawn),
                    format!("{:.0}", r.triangles_submitted),
                    format!("{:.0}", r.triangles_drawn),
                    format!("{:.2}M", r.fragments / 1e6),
                    format!("{:.2}x", r.speedup),
                    format!("{:.1}x", r.triangle_ratio),
                ]);
            }
            t.print();
            println!();
        }
        out.push(json!({
            "world": name, "triangles": triangles, "frames": frames.len(), "build_s": built_s, "pvs_s": pvs_s,
            "rows": rows.iter().map(|r| json!({
                "culling": r.label, "mean_ms": r.mean_ms, "median_ms": r.median_ms, "cull_ms": r.cull_ms,
                "occluder_ms": r.occluder_ms, "setup_ms": r.setup_ms, "tiles_ms": r.tiles_ms,
                "objects": r.objects_drawn, "triangles_submitted": r.triangles_submitted,
                "triangles_set_up": r.triangles_drawn,
                "fragments": r.fragments, "pixels_shaded": r.pixels_shaded, "speedup": r.speedup, "triangle_ratio": r.triangle_ratio,
            })).collect::<Vec<_>>(),
        }));
    }
    if a.json {
        println!(
            "{}",
            json!({"bench": "raster", "width": a.width, "height": a.height, "threads": a.threads, "worlds": out})
        );
    } else {
        println!(
            "ms per frame; occluders: the z-pyramid's occluder pass and build (part of cull); setup: vertex transform, clipping, setup, binning; tiles: rasterizing, shading, copying\nsubmitted: triangles culling hands the rasterizer; set up: those left after its clipping and setup; speedup and fewer tris against the first row"
        );
    }
    Ok(())
}
