//! Ray-casting speed of Prism's accelerators on triangle meshes.
//!
//! ```text
//! cargo run --release -p prism-accel --example accel_speed -- [--threads N] [--runs N] [--only TEXT] [SCENE...]
//! ```
//! SCENE is `bunny` (the Stanford bunny from the shared data folder), `icoN` (Prism's
//! icosphere with N subdivisions) or a path to a `.ply` file; the default is
//! `bunny ico8`. Prints build times and Mrays/s (best of `--runs`, default 3) for 1024x1024
//! primary rays (camera on +z at three bounding radii from the centre, 30 degree field of
//! view, looking at the centre) and 2^20 incoherent rays (origins uniform in the bounding
//! box, directions uniform on the sphere), on a rayon pool of `--threads` (default 2).
//! Each rate is given twice: by wall-clock time, and per CPU-second of the pool's threads
//! (from `/proc/self/task/*/schedstat`), which stays meaningful when other work shares the
//! cores. `--only` runs just the methods whose name contains TEXT. Every method must give
//! the same answers; a mismatch is flagged in the table.

use prism_accel::sphere_bvh::box_node_tests;
use prism_accel::{Bvh, SphereBvh, WideBvh, WideBvh8, WideTriangleBvh, WideTriangleBvh8, WideTriangleBvhN};
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray, Vec3A};
use rayon::prelude::*;
use std::time::Instant;

/// A throwaway PLY reader: ascii or binary little-endian, float vertex properties (x, y, z
/// first), faces as a `uchar` count and `int`/`uint` indices (polygons fanned).
fn read_ply(path: &str) -> Vec<Triangle> {
    let data = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let end = data.windows(11).position(|w| w == b"end_header\n").expect("PLY header") + 11;
    let header = std::str::from_utf8(&data[..end]).expect("header");
    let (mut nv, mut nf, mut vprops, mut binary, mut in_vertex) = (0, 0, 0, false, false);
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, ..] => binary = *f == "binary_little_endian",
            ["element", "vertex", n] => (nv, in_vertex) = (n.parse().unwrap(), true),
            ["element", "face", n] => (nf, in_vertex) = (n.parse().unwrap(), false),
            ["property", t, _] if in_vertex => {
                assert!(matches!(*t, "float" | "float32"), "vertex property type {t}");
                vprops += 1;
            }
            _ => {}
        }
    }
    let mut verts = Vec::with_capacity(nv);
    let mut tris = Vec::with_capacity(nf);
    let mut fan = |idx: &[usize], verts: &[Vec3A]| {
        for k in 1..idx.len().saturating_sub(1) {
            tris.push(Triangle::new(verts[idx[0]], verts[idx[k]], verts[idx[k + 1]]));
        }
    };
    if binary {
        let mut at = end;
        let f32_at = |i: usize| f32::from_le_bytes(data[i..i + 4].try_into().unwrap());
        for _ in 0..nv {
            verts.push(Vec3A::new(f32_at(at), f32_at(at + 4), f32_at(at + 8)));
            at += 4 * vprops;
        }
        for _ in 0..nf {
            let n = data[at] as usize;
            let idx: Vec<usize> = (0..n)
                .map(|k| {
                    u32::from_le_bytes(data[at + 1 + 4 * k..at + 5 + 4 * k].try_into().unwrap()) as usize
                })
                .collect();
            at += 1 + 4 * n;
            fan(&idx, &verts);
        }
    } else {
        let body = std::str::from_utf8(&data[end..]).expect("ascii body");
        let mut lines = body.lines();
        for _ in 0..nv {
            let c: Vec<f32> =
                lines.next().unwrap().split_whitespace().take(3).map(|x| x.parse().unwrap()).collect();
            verts.push(Vec3A::new(c[0], c[1], c[2]));
        }
        for _ in 0..nf {
            let idx: Vec<usize> =
                lines.next().unwrap().split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
            fan(&idx, &verts);
        }
    }
    tris
}

fn scene(name: &str) -> (String, Vec<Triangle>) {
    if let Some(n) = name.strip_prefix("ico") {
        let m = prism_core::mesh::icosphere(n.parse().expect("icoN"));
        let tris = (0..m.triangle_count()).map(|i| Triangle::from_array(m.triangle(i))).collect();
        return (format!("icosphere({n})"), tris);
    }
    let path = if name == "bunny" {
        prism_core::test_data::data_file("meshes/stanford_bunny/bun_zipper.ply")
            .expect("bunny not found")
            .to_string_lossy()
            .into_owned()
    } else {
        name.to_string()
    };
    (name.to_string(), read_ply(&path))
}

/// Morton order within 8x8 tiles, so consecutive groups of 4 rays are 2x2 pixel quads and of
/// 8 are 4x2 blocks.
fn primary_rays(b: &Aabb, res: usize) -> Vec<Ray> {
    let c = b.center();
    let radius = b.extent().length() * 0.5;
    let eye = c + Vec3A::Z * 3.0 * radius;
    let tan = (30f32.to_radians() * 0.5).tan();
    let mut rays = Vec::with_capacity(res * res);
    for ty in (0..res).step_by(8) {
        for tx in (0..res).step_by(8) {
            for m in 0..64usize {
                let x = (m & 1) | (m >> 1 & 2) | (m >> 2 & 4);
                let y = (m >> 1 & 1) | (m >> 2 & 2) | (m >> 3 & 4);
                let (px, py) = (tx + x, ty + y);
                let u = ((px as f32 + 0.5) / res as f32 * 2.0 - 1.0) * tan;
                let v = (1.0 - (py as f32 + 0.5) / res as f32 * 2.0) * tan;
                rays.push(Ray::new(eye, Vec3A::new(u, v, -1.0)));
            }
        }
    }
    rays
}

fn incoherent_rays(b: &Aabb, n: usize) -> Vec<Ray> {
    let mut s = Sampler::new(1234, 0, 0);
    (0..n)
        .map(|_| {
            let o = b.min + b.extent() * Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32());
            Ray::new(o, uniform_sphere(s.next_2d()))
        })
        .collect()
}

/// CPU time of this process's threads so far (Linux `/proc/self/task/*/schedstat`, in
/// ns): unlike wall time it does not count time spent descheduled, so it stays meaningful
/// on a machine busy with other work.
fn cpu_ns() -> Option<u64> {
    let mut total = 0;
    for t in std::fs::read_dir("/proc/self/task").ok()? {
        let s = std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok()?;
        total += s.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// Timing of one method on one ray set.
struct Timing {
    /// Best wall-clock Mrays/s over the runs.
    wall: f64,
    /// Best Mrays per CPU-second (per thread) over the runs.
    per_cpu: f64,
    /// Hit count and sum of hit ids, to compare methods.
    sum: (usize, u64),
}

/// Run `trace` over all rays in parallel `runs` times.
fn time_rays(
    rays: &[Ray],
    runs: usize,
    trace: impl Fn(&[Ray], &mut Vec<Option<(u32, f32)>>) + Sync,
) -> Timing {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    let mut sum = (0, 0);
    for _ in 0..runs {
        let (t, c) = (Instant::now(), cpu_ns());
        sum = rays
            .par_chunks(4096)
            .map(|chunk| {
                let mut out = Vec::with_capacity(chunk.len());
                trace(chunk, &mut out);
                out.iter().flatten().fold((0usize, 0u64), |(n, s), h| (n + 1, s + h.0 as u64))
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        wall = wall.min(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (c, cpu_ns()) {
            cpu = cpu.min((b - a) as f64 * 1e-9);
        }
    }
    let n = rays.len() as f64 / 1e6;
    Timing { wall: n / wall, per_cpu: n / cpu, sum }
}

/// Trace consecutive groups of `N` rays as packets (the last, short group one by one).
fn packets<const N: usize, const W: usize>(
    bvh: &WideTriangleBvhN<W>,
    rays: &[Ray],
    out: &mut Vec<Option<(u32, f32)>>,
) {
    for chunk in rays.chunks(N) {
        match <&[Ray; N]>::try_from(chunk) {
            Ok(p) => out.extend(bvh.closest_hit_packet(p)),
            Err(_) => out.extend(chunk.iter().map(|r| bvh.closest_hit(r))),
        }
    }
}

fn secs<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let v = f();
    (v, t.elapsed().as_secs_f64())
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut threads, mut runs, mut scenes) = (2, 3, Vec::new());
    let mut only = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--threads" => threads = args.next().unwrap().parse().unwrap(),
            "--runs" => runs = args.next().unwrap().parse().unwrap(),
            "--only" => only = args.next(),
            _ => scenes.push(a),
        }
    }
    if scenes.is_empty() {
        scenes = vec!["bunny".into(), "ico8".into()];
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    println!("threads: {threads}, best of {runs} runs");
    for name in &scenes {
        let (label, tris) = scene(name);
        pool.install(|| run(&label, &tris, runs, only.as_deref()));
    }
}

/// `only`: run just the methods whose name contains it (for profiling).
fn run(label: &str, tris: &[Triangle], runs: usize, only: Option<&str>) {
    println!("\n== {label}: {} triangles", tris.len());
    let (bounds, t_bounds) =
        secs(|| tris.par_iter().map(prism_accel::wide::triangle_bounds).collect::<Vec<_>>());
    let (bvh, t_bvh) = secs(|| Bvh::build(&bounds));
    let (_, t_from4) = secs(|| WideBvh::from_bvh(&bvh));
    let (_, t_from8) = secs(|| WideBvh8::from_bvh(&bvh));
    let (spheres, t_spheres) = secs(|| SphereBvh::from_bvh(&bvh, &bounds));
    let (wide, t_wide) = secs(|| WideBvh::build(&bounds));
    let (wide8, t_wide8) = secs(|| WideBvh8::build(&bounds));
    let (packed, t_packed) = secs(|| WideTriangleBvh::build(tris));
    let (packed8, t_packed8) = secs(|| WideTriangleBvh8::build(tris));
    let packed8_sse = packed8.clone().with_avx2(false);
    println!("build (s): triangle boxes {t_bounds:.3}");
    println!("  Bvh::build (binary SAH)                  {t_bvh:.3}   {} nodes", bvh.nodes().len());
    println!("  + WideBvh::from_bvh / WideBvh8::from_bvh  {t_from4:.3} / {t_from8:.3} (SAH collapse)");
    println!("  + SphereBvh::from_bvh                     {t_spheres:.3}");
    println!(
        "  WideBvh::build / WideBvh8::build          {t_wide:.3} / {t_wide8:.3} (fast binary builder + collapse)"
    );
    println!(
        "  WideTriangleBvh::build / 8::build         {t_packed:.3} / {t_packed8:.3} (from triangles, packed leaves)"
    );
    for (w, st) in [(4, packed.stats()), (8, packed8.stats())] {
        println!(
            "  {w}-wide triangle tree: {} nodes, {:.2} children per node, {} leaves of {:.2} triangles, depth {}, {} MB",
            st.nodes,
            st.mean_children,
            st.leaves,
            st.mean_leaf_size,
            st.max_depth,
            st.bytes >> 20
        );
    }
    let b = bvh.bounds();
    let primary = primary_rays(&b, 1024);
    let incoherent = incoherent_rays(&b, 1 << 20);
    let closure_test = |t: &[Triangle], wr: &WatertightRay, p: u32, r: &Ray| {
        let mut w = *wr;
        w.t_max = r.t_max;
        t[p as usize].intersect_watertight(&w).map(|h| h.t)
    };
    type Method<'a> = (&'a str, Box<dyn Fn(&[Ray], &mut Vec<Option<(u32, f32)>>) + Sync + 'a>);
    let methods: Vec<Method> = vec![
        (
            "binary BVH, closure",
            Box::new(|rs, out| {
                out.extend(rs.iter().map(|r| {
                    let wr = WatertightRay::new(r);
                    bvh.closest_hit(r, |p, r| closure_test(tris, &wr, p, r))
                }))
            }),
        ),
        (
            "sphere BVH, closure",
            Box::new(|rs, out| {
                out.extend(rs.iter().map(|r| {
                    let wr = WatertightRay::new(r);
                    spheres.closest_hit(r, |p, r| closure_test(tris, &wr, p, r))
                }))
            }),
        ),
        (
            "4-wide BVH, closure",
            Box::new(|rs, out| out.extend(rs.iter().map(|r| wide.closest_hit_triangles(tris, r)))),
        ),
        (
            "4-wide BVH, packed triangles",
            Box::new(|rs, out| out.extend(rs.iter().map(|r| packed.closest_hit(r)))),
        ),
        (
            "8-wide BVH, closure",
            Box::new(|rs, out| out.extend(rs.iter().map(|r| wide8.closest_hit_triangles(tris, r)))),
        ),
        (
            "8-wide BVH, packed triangles",
            Box::new(|rs, out| out.extend(rs.iter().map(|r| packed8.closest_hit(r)))),
        ),
        (
            "8-wide BVH, packed triangles, SSE",
            Box::new(|rs, out| out.extend(rs.iter().map(|r| packed8_sse.closest_hit(r)))),
        ),
        ("8-wide packed, packets of 4", Box::new(|rs, out| packets::<4, 8>(&packed8, rs, out))),
        ("8-wide packed, packets of 8", Box::new(|rs, out| packets::<8, 8>(&packed8, rs, out))),
        ("8-wide packed, packets of 16", Box::new(|rs, out| packets::<16, 8>(&packed8, rs, out))),
        ("8-wide packed, packets of 64", Box::new(|rs, out| packets::<64, 8>(&packed8, rs, out))),
        ("4-wide packed, packets of 16", Box::new(|rs, out| packets::<16, 4>(&packed, rs, out))),
    ];
    println!(
        "{:<36} {:>9} {:>9}   {:>9} {:>9}",
        "Mrays/s (wall; per CPU-second)", "primary", "(per cpu)", "incoher.", "(per cpu)"
    );
    let mut reference = None;
    for (name, m) in &methods {
        if only.is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let p = time_rays(&primary, runs, m);
        let i = time_rays(&incoherent, runs, m);
        let same = *reference.get_or_insert((p.sum, i.sum)) == (p.sum, i.sum);
        println!(
            "{name:<36} {:>9.2} {:>9.2}   {:>9.2} {:>9.2}{}",
            p.wall,
            p.per_cpu,
            i.wall,
            i.per_cpu,
            if same { "" } else { "   (answers differ!)" }
        );
    }
    if only.is_some() {
        return;
    }
    // Node tests per ray, box vs sphere, on the same topology.
    for (what, rays) in [("primary", &primary), ("incoherent", &incoherent)] {
        let (mut bx, mut sp) =
            (prism_accel::TraversalCounts::default(), prism_accel::TraversalCounts::default());
        for r in rays.iter().step_by(16) {
            let wr = WatertightRay::new(r);
            bx += box_node_tests(&bvh, r, |p, r| closure_test(tris, &wr, p, r)).1;
            sp += spheres.closest_hit_counted(r, |p, r| closure_test(tris, &wr, p, r)).1;
        }
        let n = rays.len().div_ceil(16) as f64;
        println!(
            "{what:>10} rays, per ray: box BVH {:.1} node / {:.1} triangle tests, sphere BVH {:.1} / {:.1}",
            bx.node_tests as f64 / n,
            bx.prim_tests as f64 / n,
            sp.node_tests as f64 / n,
            sp.prim_tests as f64 / n
        );
    }
}
