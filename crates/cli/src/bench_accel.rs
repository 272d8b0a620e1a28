//! `prism bench accel`: build time, memory and ray throughput of each acceleration structure
//! on a mesh, for primary (coherent) and incoherent rays, in the ray and hit file formats of
//! `../shared/peers/README.md` so Embree can run on exactly the same rays.

use crate::report::{Table, median};
use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use prism_accel::{
    BruteForce, Bvh, Grid, KdTree, Octree, Primitives, SpatialIndex, SphereBvh, Triangles, WideTriangleBvh8,
};
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::{Aabb, Ray, Vec3A};
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Structure {
    Bvh,
    /// 8-wide BVH with triangles packed in its leaves (SIMD box and triangle tests).
    BvhWide,
    /// The same, tracing coherent rays in packets of 16.
    BvhPacket,
    /// The 8-wide BVH built with spatial splits (SBVH): straddling triangles in two leaves.
    BvhSpatial,
    /// Bounding-sphere hierarchy (section 11.3's first example).
    BvhSphere,
    Grid,
    Octree,
    Kdtree,
    Brute,
}

impl Structure {
    fn name(self) -> &'static str {
        match self {
            Structure::Bvh => "bvh",
            Structure::BvhWide => "bvh-wide",
            Structure::BvhPacket => "bvh-packet",
            Structure::BvhSpatial => "bvh-spatial",
            Structure::BvhSphere => "bvh-sphere",
            Structure::Grid => "grid",
            Structure::Octree => "octree",
            Structure::Kdtree => "kdtree",
            Structure::Brute => "brute",
        }
    }
}

#[derive(Args, Debug)]
pub struct BenchAccelArgs {
    /// Mesh file (default: the Stanford bunny from the data folder).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Structures to measure (repeatable; default: all but brute).
    #[arg(long, value_enum)]
    pub structure: Vec<Structure>,
    /// Trace these rays (RAYS .npy) instead of the built-in primary and incoherent sets.
    #[arg(long)]
    pub rays: Option<PathBuf>,
    /// Write the closest hits of the first structure (HITS .npy); needs --rays.
    #[arg(long)]
    pub hits_out: Option<PathBuf>,
    /// Write the built-in ray sets as RAYS files to this folder (for the Embree script).
    #[arg(long)]
    pub rays_out: Option<PathBuf>,
    /// Primary rays: an image of this many pixels on a side.
    #[arg(long, default_value_t = 1024)]
    pub res: u32,
    /// Incoherent rays.
    #[arg(long, default_value_t = 1 << 20)]
    pub count: usize,
    /// Timed passes per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    #[arg(long)]
    pub json: bool,
}

/// The camera of `embree_rays.py --make-rays primary`: at c + 3R (0, 0, 1) looking down -z,
/// vertical fov 30 degrees, one ray through each pixel centre, rows from the top.
pub fn primary_rays(tris: &Triangles, res: u32) -> Vec<Ray> {
    let b =
        tris.0.iter().fold(Aabb::EMPTY, |b, t| b.union_point(t.v[0]).union_point(t.v[1]).union_point(t.v[2]));
    let c = b.center();
    let r = tris.0.iter().flat_map(|t| t.v).map(|v| (v - c).length()).fold(0.0f32, f32::max);
    let eye = c + Vec3A::new(0.0, 0.0, 3.0 * r);
    let t = (15f32).to_radians().tan();
    let mut rays = Vec::with_capacity((res * res) as usize);
    for y in 0..res {
        for x in 0..res {
            let u = (2.0 * (x as f32 + 0.5) / res as f32 - 1.0) * t;
            let v = (1.0 - 2.0 * (y as f32 + 0.5) / res as f32) * t;
            rays.push(Ray::new(eye, Vec3A::new(u, v, -1.0)));
        }
    }
    rays
}

/// Origins uniform in the bounding box, directions uniform on the sphere.
pub fn incoherent_rays(tris: &Triangles, count: usize, seed: u64) -> Vec<Ray> {
    let b =
        tris.0.iter().fold(Aabb::EMPTY, |b, t| b.union_point(t.v[0]).union_point(t.v[1]).union_point(t.v[2]));
    (0..count)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            let o = b.min + b.extent() * Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32());
            Ray::new(o, uniform_sphere(s.next_2d()))
        })
        .collect()
}

struct Measure {
    structure: &'static str,
    build_s: f64,
    bytes: usize,
    nodes: usize,
    /// (ray set, closest Mrays/s, any Mrays/s, hit fraction)
    sets: Vec<(String, f64, f64, f64)>,
}

fn trace_closest<I: SpatialIndex + Sync>(
    index: &I,
    tris: &Triangles,
    rays: &[Ray],
) -> Vec<Option<(u32, f32)>> {
    rays.par_chunks(1024).flat_map_iter(|c| c.iter().map(|r| index.closest_hit(tris, r))).collect()
}

fn measure<I: SpatialIndex + Sync>(
    name: &'static str,
    build: impl Fn() -> I,
    tris: &Triangles,
    sets: &[(String, Vec<Ray>)],
    repeats: usize,
) -> (Measure, I) {
    let mut builds = Vec::new();
    let mut index = None;
    for _ in 0..repeats.clamp(1, 3) {
        let t = Instant::now();
        index = Some(build());
        builds.push(t.elapsed().as_secs_f64());
    }
    let index = index.expect("built at least once");
    let st = index.index_stats();
    let mut out = Vec::new();
    for (set, rays) in sets {
        let _ = trace_closest(&index, tris, rays); // warm-up
        let mut closest = Vec::new();
        let mut hits = 0;
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let h = trace_closest(&index, tris, rays);
            closest.push(t.elapsed().as_secs_f64());
            hits = h.iter().filter(|h| h.is_some()).count();
        }
        let mut any = Vec::new();
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let n: usize =
                rays.par_chunks(1024).map(|c| c.iter().filter(|r| index.any_hit(tris, r)).count()).sum();
            any.push(t.elapsed().as_secs_f64());
            std::hint::black_box(n);
        }
        let n = rays.len() as f64;
        out.push((set.clone(), n / median(closest) / 1e6, n / median(any) / 1e6, hits as f64 / n));
    }
    (Measure { structure: name, build_s: median(builds), bytes: st.bytes, nodes: st.nodes, sets: out }, index)
}

/// Like `measure`, for structures with their own ray functions (the triangle fast paths).
#[allow(clippy::too_many_arguments)]
fn measure_fast<T: Sync>(
    name: &'static str,
    build: impl Fn() -> T,
    bytes: impl Fn(&T) -> usize,
    closest: impl Fn(&T, &[Ray], &mut Vec<Option<(u32, f32)>>) + Sync,
    any: impl Fn(&T, &Ray) -> bool + Sync,
    sets: &[(String, Vec<Ray>)],
    repeats: usize,
) -> (Measure, T) {
    let mut builds = Vec::new();
    let mut index = None;
    for _ in 0..repeats.clamp(1, 3) {
        let t = Instant::now();
        index = Some(build());
        builds.push(t.elapsed().as_secs_f64());
    }
    let index = index.expect("built at least once");
    let trace = |rays: &[Ray]| -> Vec<Option<(u32, f32)>> {
        rays.par_chunks(1024)
            .flat_map_iter(|c| {
                let mut out = Vec::with_capacity(c.len());
                closest(&index, c, &mut out);
                out
            })
            .collect()
    };
    let mut out = Vec::new();
    for (set, rays) in sets {
        let _ = trace(rays);
        let (mut closest_t, mut any_t, mut hits) = (Vec::new(), Vec::new(), 0);
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let h = trace(rays);
            closest_t.push(t.elapsed().as_secs_f64());
            hits = h.iter().filter(|h| h.is_some()).count();
        }
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let n: usize = rays.par_chunks(1024).map(|c| c.iter().filter(|r| any(&index, r)).count()).sum();
            any_t.push(t.elapsed().as_secs_f64());
            std::hint::black_box(n);
        }
        let n = rays.len() as f64;
        out.push((set.clone(), n / median(closest_t) / 1e6, n / median(any_t) / 1e6, hits as f64 / n));
    }
    let b = bytes(&index);
    (Measure { structure: name, build_s: median(builds), bytes: b, nodes: 0, sets: out }, index)
}

pub fn run(args: BenchAccelArgs) -> Result<()> {
    let mesh_path = match &args.mesh {
        Some(p) => p.clone(),
        None => match prism_core::test_data::data_dir() {
            Some(d) => d.join("meshes/stanford_bunny/bun_zipper.ply"),
            None => bail!("no --mesh given and the data folder is missing (set PRISM_DATA)"),
        },
    };
    if args.hits_out.is_some() && args.rays.is_none() {
        bail!("--hits-out needs --rays (the hits are written in the order of a given RAYS file)");
    }
    let t = Instant::now();
    let mesh = prism_scene::mesh_io::load_mesh_file(&mesh_path)?.mesh;
    let load_s = t.elapsed().as_secs_f64();
    let tris = Triangles::from_mesh(&mesh);
    let sets: Vec<(String, Vec<Ray>)> = match &args.rays {
        Some(p) => vec![(
            p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
            crate::npy::read_rays(p)?,
        )],
        None => vec![
            (format!("primary {0}x{0}", args.res), primary_rays(&tris, args.res)),
            (format!("incoherent {}", args.count), incoherent_rays(&tris, args.count, 12345)),
        ],
    };
    if let Some(dir) = &args.rays_out {
        std::fs::create_dir_all(dir)?;
        crate::npy::write_rays(&dir.join("primary.rays.npy"), &sets[0].1)?;
        if let Some(s) = sets.get(1) {
            crate::npy::write_rays(&dir.join("incoherent.rays.npy"), &s.1)?;
        }
    }
    let structures = if args.structure.is_empty() {
        vec![
            Structure::Bvh,
            Structure::BvhWide,
            Structure::BvhPacket,
            Structure::BvhSpatial,
            Structure::Grid,
            Structure::Octree,
            Structure::Kdtree,
        ]
    } else {
        args.structure.clone()
    };
    let bounds = tris.bounds();
    let mut results = Vec::new();
    for (k, s) in structures.iter().enumerate() {
        let (m, hits) = match s {
            Structure::Bvh => {
                let (m, i) = measure(s.name(), || Bvh::build(&bounds), &tris, &sets, args.repeats);
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
            Structure::BvhWide | Structure::BvhPacket | Structure::BvhSpatial => {
                let spatial = *s == Structure::BvhSpatial;
                let packets = *s == Structure::BvhPacket;
                let closest = move |b: &WideTriangleBvh8, rays: &[Ray], out: &mut Vec<Option<(u32, f32)>>| {
                    if packets {
                        for c in rays.chunks(16) {
                            if let Ok(p) = <&[Ray; 16]>::try_from(c) {
                                out.extend(b.closest_hit_packet::<16>(p));
                            } else {
                                out.extend(c.iter().map(|r| b.closest_hit(r)));
                            }
                        }
                    } else {
                        out.extend(rays.iter().map(|r| b.closest_hit(r)));
                    }
                };
                let (m, i) = measure_fast(
                    s.name(),
                    || {
                        if spatial {
                            WideTriangleBvh8::build_spatial(&tris.0)
                        } else {
                            WideTriangleBvh8::build(&tris.0)
                        }
                    },
                    |b| b.bytes(),
                    closest,
                    |b, r| b.any_hit(r),
                    &sets,
                    args.repeats,
                );
                let hits = args.hits_out.as_ref().filter(|_| k == 0).map(|_| {
                    let mut out = Vec::new();
                    closest(&i, &sets[0].1, &mut out);
                    out
                });
                (m, hits)
            }
            Structure::BvhSphere => {
                let (m, i) = measure(s.name(), || SphereBvh::build(&bounds), &tris, &sets, args.repeats);
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
            Structure::Grid => {
                let (m, i) = measure(
                    s.name(),
                    || Grid::build(&tris, Grid::DEFAULT_DENSITY),
                    &tris,
                    &sets,
                    args.repeats,
                );
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
            Structure::Octree => {
                let build = || Octree::build(&tris, Octree::DEFAULT_MAX_PER_LEAF, Octree::DEFAULT_MAX_DEPTH);
                let (m, i) = measure(s.name(), build, &tris, &sets, args.repeats);
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
            Structure::Kdtree => {
                let (m, i) = measure(s.name(), || KdTree::build(&tris), &tris, &sets, args.repeats);
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
            Structure::Brute => {
                let (m, i) = measure(s.name(), || BruteForce, &tris, &sets, 1);
                (m, args.hits_out.as_ref().filter(|_| k == 0).map(|_| trace_closest(&i, &tris, &sets[0].1)))
            }
        };
        if let (Some(p), Some(h)) = (&args.hits_out, hits) {
            crate::npy::write_hits(p, &h)?;
        }
        results.push(m);
    }
    let threads = rayon::current_num_threads();
    let tri_count = tris.count();
    if args.json {
        let structs: Vec<_> = results
            .iter()
            .map(|m| {
                json!({"structure": m.structure, "build_s": m.build_s, "bytes": m.bytes,
                    "bytes_per_triangle": m.bytes as f64 / tri_count as f64, "nodes": m.nodes,
                    "rays": m.sets.iter().map(|(n, c, a, h)| json!({"set": n, "closest_mrays_per_s": c, "any_mrays_per_s": a, "hit_fraction": h})).collect::<Vec<_>>()})
            })
            .collect();
        println!(
            "{}",
            json!({"bench": "accel", "mesh": mesh_path.display().to_string(), "triangles": tri_count, "load_s": load_s,
                "threads": threads, "repeats": args.repeats, "results": structs})
        );
        return Ok(());
    }
    println!(
        "{}: {} triangles, {threads} threads, median of {} passes",
        mesh_path.display(),
        tri_count,
        args.repeats
    );
    let mut t =
        Table::new(&["structure", "build s", "bytes/tri", "rays", "closest Mr/s", "any Mr/s", "hit %"]);
    for m in &results {
        for (set, c, a, h) in &m.sets {
            t.row(vec![
                m.structure.to_string(),
                format!("{:.3}", m.build_s),
                format!("{:.1}", m.bytes as f64 / tri_count as f64),
                set.clone(),
                format!("{c:.2}"),
                format!("{a:.2}"),
                format!("{:.1}", 100.0 * h),
            ]);
        }
    }
    t.print();
    Ok(())
}
