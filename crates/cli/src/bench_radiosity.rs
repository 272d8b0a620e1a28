//! `prism bench radiosity`: the Cornell box cut into about 1,000, 10,000 and 100,000
//! elements, solved by each method: form-factor time, solve time, memory, and how the time
//! grows with the element count; then the hemicube's aliasing against the exact form factor
//! (the notes' Figure 18).

use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use prism_radiosity::formfactor::{FormFactorMethod, aliasing_report};
use prism_radiosity::pipeline::{Settings, element_size_for, quiet, solve_scene};
use prism_radiosity::solve::{Method, SolveSettings};
use prism_radiosity::transport::FormFactorSettings;
use prism_radiosity::{Sizes, scene_surfaces};
use serde_json::json;

use crate::report::Table;

#[derive(Args, Debug)]
pub struct BenchRadiosityArgs {
    /// Scene (a built-in name or a file).
    #[arg(default_value = "cornell")]
    pub scene: String,
    /// Target element counts, comma separated.
    #[arg(long, default_value = "1000,10000,100000", value_delimiter = ',')]
    pub elements: Vec<usize>,
    /// Methods, comma separated (matrix-jacobi, matrix-gs, progressive, hierarchical).
    #[arg(long, default_value = "matrix-jacobi,matrix-gs,progressive,hierarchical", value_delimiter = ',')]
    pub methods: Vec<Method>,
    #[arg(long = "form-factor", default_value = "analytic")]
    pub form_factor: FormFactorMethod,
    /// Shadow rays per form factor (analytic, raycast).
    #[arg(long, default_value_t = 4)]
    pub samples: u32,
    #[arg(long, default_value_t = 128)]
    pub hemicube_res: usize,
    /// Elements per patch side (patches are this many element sizes wide): shooters and
    /// matrix unknowns are patches, so this sets the cost; receivers are elements.
    #[arg(long, default_value_t = 8.0)]
    pub patch_factor: f32,
    /// Progressive: the fraction of the energy to shoot.
    #[arg(long, default_value_t = 0.99)]
    pub fraction: f32,
    /// Hierarchical: link nodes once both form-factor estimates are below this.
    #[arg(long, default_value_t = 0.02)]
    pub f_eps: f32,
    /// Skip full-matrix rows with more form factors than this (they are n^2).
    #[arg(long, default_value_t = 100_000_000)]
    pub max_matrix: u64,
    /// Skip progressive rows with more elements than this (each shot visits every element).
    #[arg(long, default_value_t = 20_000)]
    pub max_progressive: usize,
    #[arg(long, default_value_t = 2, value_parser = crate::threads::parse)]
    pub threads: usize,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchRadiosityArgs) -> Result<()> {
    if a.threads == 0 || a.elements.is_empty() || a.elements.contains(&0) {
        bail!("--threads and every --elements count must be positive");
    }
    if !(a.patch_factor >= 1.0 && a.patch_factor.is_finite()) {
        bail!("--patch-factor {}: must be at least 1", a.patch_factor);
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads).build()?;
    let scene = crate::scene_arg::load(&a.scene)?;
    let input = scene_surfaces(&scene, &Default::default()).with_context(|| a.scene.clone())?;
    let area: f64 = input.surfaces.iter().map(|s| s.polygon.area() as f64).sum();
    let mut rows = Vec::new();
    for &n in &a.elements {
        let element = element_size_for(area, n);
        let sizes = Sizes { patch: element * a.patch_factor, element };
        for &method in &a.methods {
            let settings = Settings {
                sizes: Some(sizes),
                form_factors: FormFactorSettings {
                    method: a.form_factor,
                    hemicube_res: a.hemicube_res,
                    samples: a.samples,
                },
                solve: SolveSettings {
                    method,
                    shoot_fraction: a.fraction,
                    f_eps: a.f_eps,
                    ..Default::default()
                },
                ..Default::default()
            };
            let approx_patches = n as f64 / (a.patch_factor as f64).powi(2);
            let skip = match method {
                Method::MatrixJacobi | Method::MatrixGaussSeidel
                    if n as f64 * approx_patches > a.max_matrix as f64 =>
                {
                    Some(format!("{:.1e} form factors > --max-matrix", n as f64 * approx_patches))
                }
                Method::Progressive if n > a.max_progressive => {
                    Some(format!("{n} elements > --max-progressive"))
                }
                _ => None,
            };
            if let Some(why) = skip {
                rows.push(json!({"target": n, "method": method.name(), "skipped": why}));
                continue;
            }
            let t = Instant::now();
            let solved = pool.install(|| solve_scene(&scene, &settings, &mut quiet))?;
            let total_ms = t.elapsed().as_secs_f64() * 1e3;
            let s = &solved.solution.stats;
            let [absorbed, unshot, lost] = solved.solution.energy.shares();
            let nodes_bytes = solved.hierarchy.nodes.len() * std::mem::size_of::<prism_radiosity::Node>();
            rows.push(json!({
                "target": n,
                "method": method.name(),
                "form_factor": a.form_factor.to_string(),
                "elements": s.elements,
                "patches": s.patches,
                "form_factors": s.form_factors,
                "form_factor_ms": s.form_factor_ms,
                "solve_ms": s.solve_ms,
                "total_ms": total_ms,
                "iterations": s.iterations,
                "residual": s.residual,
                "links": s.links,
                "solver_mb": s.memory_bytes as f64 / 1e6,
                "hierarchy_mb": nodes_bytes as f64 / 1e6,
                "absorbed": absorbed, "unshot": unshot, "lost": lost,
            }));
        }
    }
    // Growth exponent: time ~ elements^k between consecutive sizes of one method.
    for method in &a.methods {
        let mut prev: Option<(f64, f64)> = None;
        for r in rows.iter_mut().filter(|r| r["method"] == method.name() && r.get("skipped").is_none()) {
            let (n, t) = (r["elements"].as_f64().unwrap_or(0.0), r["total_ms"].as_f64().unwrap_or(0.0));
            if let Some((n0, t0)) = prev
                && n > n0
                && t0 > 0.0
            {
                r["growth"] = json!((t / t0).ln() / (n / n0).ln());
            }
            prev = Some((n, t));
        }
    }
    // Rendered once: the JSON and the table show the same rows.
    let report = aliasing_report();
    let aliasing: Vec<_> = report
        .iter()
        .map(|r| json!({"case": r.case, "resolution": r.resolution, "exact": r.exact, "hemicube": r.hemicube, "relative_error": r.relative_error}))
        .collect();
    if a.json {
        let out = json!({
            "bench": "radiosity", "scene": a.scene, "threads": a.threads, "form_factor": a.form_factor.to_string(),
            "samples": a.samples, "hemicube_res": a.hemicube_res, "f_eps": a.f_eps, "patch_factor": a.patch_factor, "fraction": a.fraction, "rows": rows, "aliasing": aliasing,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{}: {} surfaces, {area:.2} area; {} form factors ({} samples, hemicube {}), {} threads",
        a.scene,
        input.surfaces.len(),
        a.form_factor,
        a.samples,
        a.hemicube_res,
        a.threads
    );
    let mut t = Table::new(&[
        "method",
        "target",
        "elements",
        "patches",
        "FF ms",
        "solve ms",
        "total ms",
        "iter/shots",
        "links",
        "solver MB",
        "lost",
        "growth",
    ]);
    let f =
        |r: &serde_json::Value, k: &str, p: usize| r[k].as_f64().map_or("-".into(), |v| format!("{v:.p$}"));
    for r in &rows {
        let method = r["method"].as_str().unwrap_or("").to_string();
        if let Some(why) = r["skipped"].as_str() {
            let mut cells = vec![method, r["target"].to_string()];
            cells.extend(std::iter::repeat_n("-".to_string(), 10));
            cells.push(format!("skipped: {why}"));
            t.row(cells);
            continue;
        }
        t.row(vec![
            method,
            r["target"].to_string(),
            r["elements"].to_string(),
            r["patches"].to_string(),
            f(r, "form_factor_ms", 0),
            f(r, "solve_ms", 0),
            f(r, "total_ms", 0),
            r["iterations"].to_string(),
            r["links"].to_string(),
            f(r, "solver_mb", 1),
            r["lost"].as_f64().map_or("-".into(), |v| format!("{:.1}%", v * 100.0)),
            f(r, "growth", 2),
            String::new(),
        ]);
    }
    t.print();
    println!("\nhemicube aliasing (Figure 18): relative error against the exact form factor");
    let mut t = Table::new(&["case", "resolution", "exact", "hemicube", "error"]);
    for r in &report {
        t.row(vec![
            r.case.to_string(),
            r.resolution.to_string(),
            format!("{:.5}", r.exact),
            format!("{:.5}", r.hemicube),
            format!("{:+.2}%", r.relative_error * 100.0),
        ]);
    }
    t.print();
    Ok(())
}
