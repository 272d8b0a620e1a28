//! Times isosurface extraction ([`prism_volume::iso::extract`]) on the Marschner-Lobb volume
//! and on the engine CT scan, like `../shared/peers/marching_cubes.py` does for VTK and
//! scikit-image: one untimed warm-up, then the median of `--repeats` runs on `--threads`
//! threads, with and without vertex normals (the VTK figures are without).
//!
//! ```text
//! cargo run --release -p prism-volume --example iso_bench -- [--ml 256] [--engine PATH]
//!     [--threads 2] [--repeats 5] [--mesh-out DIR] [--only ml|engine]
//! ```
//!
//! `--mesh-out DIR` writes each mesh as binary PLY (`DIR/ml.ply`, `DIR/engine.ply`) and the
//! isolines of the middle z-slice of each volume (at the level and two others) as
//! `DIR/<name>_lines.svg` and `DIR/<name>_lines.png`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use prism_core::Mesh;
use prism_volume::iso::{
    Field2, IsoOptions, IsoStats, PlotOptions, extract_any, isolines, write_png, write_svg,
};
use prism_volume::{AnyVolume, RawHint, Volume, load_volume};

/// The Marschner-Lobb signal exactly as the peer script samples it: `n` points per axis on
/// [-1, 1] with both ends included, computed in f64 and stored as f32.
fn marschner_lobb(n: usize) -> Volume<f32> {
    use std::f64::consts::PI;
    let (alpha, fm) = (0.25f64, 6.0f64);
    let c = |i: usize| -1.0 + 2.0 * i as f64 / (n - 1) as f64;
    Volume::from_fn([n, n, n], |x, y, z| {
        let (x, y, z) = (c(x), c(y), c(z));
        let r = (x * x + y * y).sqrt();
        let v = (1.0 - (PI * z / 2.0).sin() + alpha * (1.0 + (2.0 * PI * fm * (PI * r / 2.0).cos()).cos()))
            / (2.0 * (1.0 + alpha));
        v as f32
    })
    .with_spacing(Vec3::splat(2.0 / (n - 1) as f32))
    .with_origin(Vec3::splat(-1.0))
}

fn write_ply(path: &Path, m: &Mesh) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        f,
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertex_count(),
        m.triangle_count()
    )?;
    for p in &m.positions {
        for c in p.to_array() {
            f.write_all(&c.to_le_bytes())?;
        }
    }
    for t in &m.indices {
        f.write_all(&[3])?;
        for &i in t {
            f.write_all(&(i as i32).to_le_bytes())?;
        }
    }
    f.flush()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

struct Run {
    median_ms: f64,
    min_ms: f64,
    mesh: Mesh,
    stats: IsoStats,
}

fn time(vol: &AnyVolume, level: f32, normals: bool, repeats: usize) -> Run {
    let opts = IsoOptions { normals, color: None };
    let mut last = extract_any(vol, &[level], &opts).expect("extract");
    let mut runs = Vec::new();
    for _ in 0..repeats {
        let t = Instant::now();
        last = extract_any(vol, &[level], &opts).expect("extract");
        runs.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let min_ms = runs.iter().copied().fold(f64::INFINITY, f64::min);
    Run { median_ms: median(runs), min_ms, mesh: last.mesh, stats: last.stats }
}

struct Peer {
    name: &'static str,
    triangles: f64,
    area: f64,
    fe2_s: f64,
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut ml = 256usize;
    let mut engine = PathBuf::from("../shared/data/volumes/engine_256x256x128_uint8.raw");
    if !engine.exists() {
        engine = PathBuf::from("/work/shared/data/volumes/engine_256x256x128_uint8.raw");
    }
    let (mut threads, mut repeats) = (2usize, 5usize);
    let mut mesh_out: Option<PathBuf> = None;
    let mut only: Option<String> = None;
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--ml" => ml = val().parse().expect("--ml N"),
            "--engine" => engine = PathBuf::from(val()),
            "--threads" => threads = val().parse().expect("--threads N"),
            "--repeats" => repeats = val().parse().expect("--repeats N"),
            "--mesh-out" => mesh_out = Some(PathBuf::from(val())),
            "--only" => only = Some(val()),
            "-h" | "--help" => {
                println!(
                    "iso_bench [--ml N] [--engine PATH] [--threads N] [--repeats N] [--mesh-out DIR] [--only ml|engine]"
                );
                return;
            }
            _ => panic!("unknown argument {a}"),
        }
    }
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().expect("thread pool");
    let t = Instant::now();
    let _ = prism_volume::iso::tables();
    println!(
        "tables built in {:.2} ms ({} configurations)",
        t.elapsed().as_secs_f64() * 1e3,
        prism_volume::iso::tables().configurations().len()
    );

    let mut cases: Vec<(&str, AnyVolume, f32, Option<Peer>)> = Vec::new();
    if only.as_deref().is_none_or(|o| o == "ml") {
        let peer = (ml == 256).then_some(Peer {
            name: "VTK FlyingEdges3D",
            triangles: 983_434.0,
            area: 21.0457,
            fe2_s: 0.040,
        });
        cases.push(("ml", marschner_lobb(ml).into_any(), 0.5, peer));
    }
    if only.as_deref().is_none_or(|o| o == "engine") {
        match load_volume(&engine, &RawHint::default()) {
            Ok(v) => cases.push((
                "engine",
                v,
                71.22,
                Some(Peer { name: "VTK FlyingEdges3D", triangles: 590_984.0, area: 222_829.4, fe2_s: 0.027 }),
            )),
            Err(e) => eprintln!("engine: {e}"),
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("threads {threads}, repeats {repeats}, loadavg {}", load.trim());
    for (name, vol, level, peer) in cases {
        let with = time(&vol, level, true, repeats);
        let without = time(&vol, level, false, repeats);
        let m = &with.mesh;
        let area = m.area();
        println!(
            "{name} {:?} {} level {level}: {:.1} ms median ({:.1} min) with normals, {:.1} ms ({:.1} min) without; \
             {} triangles, {} vertices ({} interior), area {area:.4}",
            vol.dims(),
            vol.scalar_type(),
            with.median_ms,
            with.min_ms,
            without.median_ms,
            without.min_ms,
            m.triangle_count(),
            m.vertex_count(),
            with.stats.interior_vertices,
        );
        println!(
            "    active cubes {}, with an ambiguous face {}, interior tests {}, tunnels {}",
            with.stats.active_cubes,
            with.stats.ambiguous_cubes,
            with.stats.interior_tests,
            with.stats.tunnels
        );
        if let Some(p) = peer {
            println!(
                "    vs {} (README figures): triangles {:+.3} %, area {:+.3} %; its 2-thread time {:.0} ms",
                p.name,
                100.0 * (m.triangle_count() as f64 / p.triangles - 1.0),
                100.0 * (area / p.area - 1.0),
                p.fe2_s * 1e3
            );
        }
        println!(
            "{{\"bench\":\"iso\",\"volume\":\"{name}\",\"level\":{level},\"threads\":{threads},\"median_ms\":{:.2},\
             \"median_ms_no_normals\":{:.2},\"triangles\":{},\"vertices\":{},\"area\":{area:.4}}}",
            with.median_ms,
            without.median_ms,
            m.triangle_count(),
            m.vertex_count()
        );
        if let Some(dir) = &mesh_out {
            std::fs::create_dir_all(dir).expect("mesh-out folder");
            let p = dir.join(format!("{name}.ply"));
            write_ply(&p, m).expect("write PLY");
            println!("    wrote {}", p.display());
            let slice = Field2::z_slice_any(&vol, vol.dims()[2] / 2).expect("slice");
            let (lo, hi) = slice.value_range();
            let values = [level, lo + 0.5 * (hi - lo), lo + 0.85 * (hi - lo)];
            let t = Instant::now();
            let lines = isolines(&slice, &values);
            let dt = t.elapsed().as_secs_f64() * 1e3;
            let opts = PlotOptions { scale: 3, ..PlotOptions::default() };
            write_svg(&dir.join(format!("{name}_lines.svg")), &slice, &lines, &opts).expect("SVG");
            write_png(&dir.join(format!("{name}_lines.png")), &slice, &lines, &opts).expect("PNG");
            let counts: Vec<String> = lines
                .iter()
                .map(|l| {
                    let closed = l.polylines.iter().filter(|p| p.closed).count();
                    format!("{}: {} loops, {} open", l.value, closed, l.polylines.len() - closed)
                })
                .collect();
            println!(
                "    isolines of slice z = {} in {dt:.2} ms ({}), wrote {name}_lines.svg/.png",
                vol.dims()[2] / 2,
                counts.join("; ")
            );
        }
    }
}
