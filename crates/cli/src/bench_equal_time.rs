//! `prism bench path --equal-time SECONDS`: the error of path tracing, bidirectional path
//! tracing and photon mapping given the same time, on the Cornell box (against Mitsuba 3's
//! 4096-spp render) and on Bitterli's `water-caustic` (against its Tungsten reference), so
//! that the methods are compared by what a user gets in a given wait.
//!
//! Each method is timed at a few samples first, then run at the sample count that fills
//! the budget; the table gives the count, the time it took and the relMSE.

use crate::bench_path::relmse;
use crate::report::Table;
use anyhow::{Context, Result, bail};
use prism_core::{Filter, HdrImage, Rgb};
use prism_trace::path::PathOptions;
use prism_trace::{AccelKind, Method, PixelSampling, RenderOptions, Renderer, RendererOptions};
use serde_json::{Value, json};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// `img` averaged down by an integer factor to `size` x `size`.
fn shrink(img: &HdrImage, size: usize) -> Option<HdrImage> {
    let k = img.width / size;
    if k == 0 || img.width != k * size || img.height != k * size {
        return None;
    }
    Some(HdrImage::from_fn(size, size, |x, y| {
        let mut s = Rgb::ZERO;
        let mut n = 0;
        for j in 0..k {
            for i in 0..k {
                let p = img.get(x * k + i, y * k + j);
                if p.is_finite() {
                    s += p;
                    n += 1;
                }
            }
        }
        if n > 0 { s / n as f32 } else { Rgb::splat(f32::NAN) }
    }))
}

fn options(method: Method, spp: u32, depth: u32, scene: &prism_scene::Scene) -> RendererOptions {
    RendererOptions {
        method,
        render: RenderOptions {
            spp,
            seed: 7,
            filter: Filter::Box,
            sampling: PixelSampling::Jittered,
            tile: 16,
            ..Default::default()
        },
        path: PathOptions { max_depth: depth, ..Default::default() },
        sppm: prism_trace::sppm::SppmOptions {
            photons: scene.settings.photons.unwrap_or(0),
            radius: scene.settings.photon_radius.unwrap_or(0.0),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// relMSE over the pixels where the reference is finite (Tungsten's water-caustic has
/// pixels that overflowed its half floats).
fn finite_relmse(img: &HdrImage, reference: &HdrImage) -> f64 {
    let keep: Vec<usize> = (0..reference.pixels.len()).filter(|&i| reference.pixels[i].is_finite()).collect();
    let pick = |im: &HdrImage| HdrImage {
        width: keep.len(),
        height: 1,
        pixels: keep.iter().map(|&i| im.pixels[i]).collect(),
    };
    relmse(&pick(img), &pick(reference))
}

/// One row of the table: method, spp, seconds, relMSE.
type Row = (String, u32, f64, f64);

/// The rows for one scene.
fn compare(name: &str, scene: &prism_scene::Scene, reference: &HdrImage, budget: f64) -> Vec<Row> {
    let renderer = Renderer::new(scene, AccelKind::Bvh);
    let depth = scene.settings.max_depth;
    let mut rows = Vec::new();
    for method in [Method::Path, Method::Bdpt, Method::Sppm] {
        let run = |spp: u32| {
            let t = Instant::now();
            let out = renderer.render(&options(method, spp, depth, scene), &AtomicBool::new(false), &|_| {});
            (t.elapsed().as_secs_f64(), out.film.resolve())
        };
        let (t4, _) = run(4);
        let mut spp = ((budget / (t4 / 4.0)).floor() as u32).clamp(1, 1 << 20);
        let (mut secs, mut img) = run(spp);
        // Few samples overstate the cost of each: one more run at the count that fills the
        // budget by the first full run's rate.
        if secs < 0.8 * budget {
            spp = ((spp as f64 * budget / secs).floor() as u32).clamp(1, 1 << 20);
            (secs, img) = run(spp);
        }
        eprintln!("{name}: {method:?} {spp} spp in {secs:.1} s");
        rows.push((format!("{method:?}").to_lowercase(), spp, secs, finite_relmse(&img, reference)));
    }
    rows
}

pub fn run(budget: f64, size: u32, json_out: bool) -> Result<()> {
    if !(budget.is_finite() && budget > 0.0) {
        bail!("--equal-time must be a positive number of seconds");
    }
    let size = size as usize;
    let mut tables: Vec<(String, Vec<Row>)> = Vec::new();
    // The Cornell box against Mitsuba.
    let mref =
        prism_core::test_data::workspace_root().join("../shared/peers/refs/cornell_mitsuba_4096spp.exr");
    if let Some(r) = prism_core::image_io::read_image(&mref).ok().and_then(|r| shrink(&r, size)) {
        let mut scene = prism_scene::builtin::cornell();
        scene.camera.width = size as u32;
        scene.camera.height = size as u32;
        tables.push(("cornell (Mitsuba 3, 4096 spp)".into(), compare("cornell", &scene, &r, budget)));
    }
    // Water under a light 5 mm across, against Tungsten.
    let dir = "scenes/bitterli_water_caustic";
    if let (Some(file), Some(rfile)) = (
        prism_core::test_data::data_file(&format!("{dir}/pbrt-v4/scene-v4.pbrt")),
        prism_core::test_data::data_file(&format!("{dir}/reference/TungstenRender.exr")),
    ) {
        let mut scene = prism_scene::pbrt::load_pbrt(&file).with_context(|| file.display().to_string())?;
        scene.camera.width = size as u32;
        scene.camera.height = size as u32;
        let r = prism_core::image_io::read_image(&rfile)?;
        let r = shrink(&r, size)
            .with_context(|| format!("--size {size} does not divide the reference's {}", r.width))?;
        tables.push(("water-caustic (Tungsten)".into(), compare("water-caustic", &scene, &r, budget)));
    }
    if json_out {
        let v: Vec<Value> = tables
            .iter()
            .map(|(s, rows)| {
                json!({"scene": s, "rows": rows.iter().map(|(m, spp, t, e)| json!({"method": m, "spp": spp, "seconds": t, "relmse": e})).collect::<Vec<_>>()})
            })
            .collect();
        println!(
            "{}",
            json!({"bench": "path-equal-time", "budget_s": budget, "size": size, "threads": rayon::current_num_threads(), "scenes": v})
        );
        return Ok(());
    }
    for (scene, rows) in &tables {
        println!("{scene}, {size}x{size}, {budget} s each, {} threads", rayon::current_num_threads());
        let path_err = rows.first().map_or(1.0, |r| r.3);
        let mut t = Table::new(&["method", "spp", "seconds", "relMSE", "path's relMSE / this"]);
        for (m, spp, secs, e) in rows {
            t.row(vec![
                m.clone(),
                spp.to_string(),
                format!("{secs:.1}"),
                format!("{e:.5}"),
                format!("{:.2}", path_err / e),
            ]);
        }
        t.print();
    }
    Ok(())
}
