//! Isosurface extraction: closed, consistently oriented 2-manifolds on noise and analytic
//! volumes, the right topology (Euler characteristic and genus), convergence of area and
//! enclosed volume, world space, sample types, normals, colours and several levels.

use prism_core::sampling::Sampler;
use std::collections::{HashMap, HashSet};

use glam::{Mat3, Vec3};
use prism_core::Mesh;
use prism_volume::Volume;
use prism_volume::iso::{ColorBy, IsoOptions, extract, isosurface};

/// The workspace's random numbers (one stream per seed).
struct Rng(Sampler);
impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(Sampler::new(seed, 0, 0))
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn f32(&mut self) -> f32 {
        self.0.next_f32()
    }
}

/// Topology of a mesh that must be a closed, consistently oriented 2-manifold without
/// degenerate or duplicate triangles: Euler characteristic of each connected component.
#[derive(Debug)]
struct Topology {
    components: Vec<i64>,
}

impl Topology {
    fn chi(&self) -> i64 {
        self.components.iter().sum()
    }
    fn genera(&self) -> Vec<i64> {
        self.components.iter().map(|c| (2 - c) / 2).collect()
    }
}

fn closed_manifold(m: &Mesh, what: &str) -> Topology {
    m.validate(what).unwrap();
    assert!(!m.indices.is_empty(), "{what}: empty mesh");
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    let mut seen = HashSet::new();
    for (t, tri) in m.indices.iter().enumerate() {
        let [a, b, c] = *tri;
        assert!(a != b && b != c && a != c, "{what}: degenerate triangle {t} {tri:?}");
        let mut s = *tri;
        s.sort_unstable();
        assert!(seen.insert(s), "{what}: duplicate triangle {tri:?}");
        for (u, v) in [(a, b), (b, c), (c, a)] {
            assert!(directed.insert((u, v), t as u32).is_none(), "{what}: directed edge {u}->{v} used twice");
        }
    }
    for &(u, v) in directed.keys() {
        assert!(directed.contains_key(&(v, u)), "{what}: edge {u}-{v} has one triangle (a hole)");
    }
    // Vertex links are single cycles (no pinched vertices), and every vertex is used.
    let mut link: HashMap<u32, HashMap<u32, u32>> = HashMap::new();
    for &[a, b, c] in &m.indices {
        link.entry(a).or_default().insert(b, c);
        link.entry(b).or_default().insert(c, a);
        link.entry(c).or_default().insert(a, b);
    }
    assert_eq!(link.len(), m.positions.len(), "{what}: unused vertices");
    for (v, l) in &link {
        let start = *l.keys().next().unwrap();
        let mut cur = start;
        let mut n = 0;
        loop {
            cur = l[&cur];
            n += 1;
            if cur == start {
                break;
            }
            assert!(n <= l.len(), "{what}: link of {v} is not a cycle");
        }
        assert_eq!(n, l.len(), "{what}: vertex {v} is pinched (its link has several cycles)");
    }
    // Components by union-find over vertices.
    let mut parent: Vec<u32> = (0..m.positions.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for &[a, b, c] in &m.indices {
        for (u, v) in [(a, b), (b, c)] {
            let (ru, rv) = (find(&mut parent, u), find(&mut parent, v));
            parent[ru as usize] = rv;
        }
    }
    let mut comp: HashMap<u32, (i64, i64, i64)> = HashMap::new();
    for v in 0..m.positions.len() as u32 {
        comp.entry(find(&mut parent, v)).or_default().0 += 1;
    }
    for &(u, v) in directed.keys() {
        if u < v {
            comp.entry(find(&mut parent, u)).or_default().1 += 1;
        }
    }
    for &[a, ..] in &m.indices {
        comp.entry(find(&mut parent, a)).or_default().2 += 1;
    }
    let mut components: Vec<i64> = comp.values().map(|&(v, e, f)| v - e + f).collect();
    components.sort_unstable();
    Topology { components }
}

fn signed_volume(m: &Mesh) -> f64 {
    (0..m.triangle_count())
        .map(|i| {
            let [a, b, c] = m.triangle(i).map(|p| p.as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

fn noise(n: usize, seed: u64) -> Volume<f32> {
    let mut rng = Rng::new(seed);
    Volume::from_fn([n, n, n], |x, y, z| {
        let v = rng.f32();
        if x == 0 || y == 0 || z == 0 || x == n - 1 || y == n - 1 || z == n - 1 { 0.0 } else { v }
    })
}

#[test]
fn random_noise_gives_closed_oriented_manifolds() {
    let (mut tunnels, mut interior_tests, mut ambiguous, mut centers) = (0, 0, 0, 0);
    for seed in 0..6u64 {
        let vol = noise(20 + seed as usize, seed);
        for level in [0.3f32, 0.5, 0.62] {
            let s = extract(&vol, &[level], &IsoOptions::default()).unwrap();
            let what = format!("noise seed {seed} level {level}");
            let topo = closed_manifold(&s.mesh, &what);
            // Euler characteristic of a closed orientable surface is even.
            assert!(topo.components.iter().all(|c| c % 2 == 0 && *c <= 2), "{what}: {topo:?}");
            for i in 0..s.mesh.triangle_count() {
                let [a, b, c] = s.mesh.triangle(i);
                assert!((b - a).cross(c - a).length() > 0.0, "{what}: zero-area triangle {i}");
            }
            tunnels += s.stats.tunnels;
            interior_tests += s.stats.interior_tests;
            ambiguous += s.stats.ambiguous_cubes;
            centers += s.stats.interior_vertices;
            assert_eq!(s.stats.triangles, s.mesh.triangle_count());
            assert_eq!(s.stats.vertices, s.mesh.vertex_count());
        }
    }
    // Noise exercises the ambiguous cases heavily.
    assert!(
        ambiguous > 10_000 && interior_tests > 1000 && tunnels > 100 && centers > 10,
        "{ambiguous} {interior_tests} {tunnels} {centers}"
    );
}

#[test]
fn integer_noise_with_ties_at_the_level_is_still_a_closed_manifold() {
    let mut rng = Rng::new(99);
    let n = 18;
    let vol = Volume::from_fn([n, n, n], |x, y, z| {
        let v = (rng.next() % 5) as u8;
        if x == 0 || y == 0 || z == 0 || x == n - 1 || y == n - 1 || z == n - 1 { 0 } else { v }
    });
    for level in [1.0f32, 2.0, 2.5, 3.0] {
        let m = isosurface(&vol, level);
        closed_manifold(&m, &format!("integer noise level {level}"));
    }
}

/// A volume sampling `f` at `n` points per axis on `[-1, 1]` (world coordinates).
fn analytic(n: usize, f: impl Fn(Vec3) -> f32) -> Volume<f32> {
    let h = 2.0 / (n - 1) as f32;
    Volume::from_fn([n, n, n], |x, y, z| f(Vec3::new(x as f32, y as f32, z as f32) * h - Vec3::ONE))
        .with_spacing(Vec3::splat(h))
        .with_origin(Vec3::splat(-1.0))
}

fn torus(p: Vec3, c: Vec3, axis: usize, big: f32, small: f32) -> f32 {
    let q = p - c;
    let (u, v, w) = match axis {
        2 => (q.x, q.y, q.z),
        1 => (q.x, q.z, q.y),
        _ => (q.y, q.z, q.x),
    };
    small - (((u * u + v * v).sqrt() - big).powi(2) + w * w).sqrt()
}

#[test]
fn sphere_torus_and_linked_tori_have_the_right_topology() {
    for n in [12, 23, 40] {
        let sphere = isosurface(&analytic(n, |p| 0.71 - p.length()), 0.0);
        let t = closed_manifold(&sphere, "sphere");
        assert_eq!(t.components, vec![2], "sphere n={n}");
        let tor = isosurface(&analytic(n, |p| torus(p, Vec3::ZERO, 2, 0.55, 0.25)), 0.0);
        let t = closed_manifold(&tor, "torus");
        assert_eq!((t.chi(), t.genera()), (0, vec![1]), "torus n={n}");
    }
    for n in [29, 48] {
        // Two tori of radius 0.45 whose centre circles link, 0.45 apart everywhere.
        let f = |p: Vec3| {
            let a = torus(p, Vec3::new(-0.22, 0.0, 0.0), 2, 0.45, 0.14);
            let b = torus(p, Vec3::new(0.23, 0.0, 0.0), 1, 0.45, 0.14);
            a.max(b)
        };
        let m = isosurface(&analytic(n, f), 0.0);
        let t = closed_manifold(&m, "linked tori");
        assert_eq!(t.components, vec![0, 0], "linked tori n={n}");
        assert_eq!(t.chi(), 0);
    }
}

#[test]
fn sphere_area_and_volume_converge() {
    let r = 0.7f64;
    let (area, vol) = (4.0 * std::f64::consts::PI * r * r, 4.0 / 3.0 * std::f64::consts::PI * r.powi(3));
    let mut prev = (f64::INFINITY, f64::INFINITY);
    for n in [12, 24, 48, 96] {
        let m = isosurface(&analytic(n, |p| r as f32 - p.length()), 0.0);
        let ea = (m.area() - area).abs() / area;
        let ev = (signed_volume(&m) - vol).abs() / vol;
        assert!(signed_volume(&m) > 0.0, "outward orientation");
        assert!(ea < prev.0 && ev < prev.1, "n={n}: area error {ea}, volume error {ev}, before {prev:?}");
        prev = (ea, ev);
    }
    assert!(prev.0 < 0.002 && prev.1 < 0.001, "{prev:?}");
}

#[test]
fn normals_follow_the_gradient_towards_lower_values_and_match_the_winding() {
    let m = isosurface(&analytic(33, |p| 0.6 - p.length()), 0.0);
    assert_eq!(m.normals.len(), m.positions.len());
    for (p, n) in m.positions.iter().zip(&m.normals) {
        assert!((n.length() - 1.0).abs() < 1e-4);
        assert!(n.dot(p.normalize()) > 0.99, "normal {n} at {p}");
    }
    for i in 0..m.triangle_count() {
        let [a, b, c] = m.indices[i].map(|v| v as usize);
        let face = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
        assert!(face.dot(m.normals[a] + m.normals[b] + m.normals[c]) > 0.0, "triangle {i}");
    }
    // A hollow: inside is where values are high, so a ball of low values has inward faces.
    let hollow = isosurface(&analytic(25, |p| p.length() - 0.6), 0.0);
    assert!(signed_volume(&hollow) < 0.0);
}

#[test]
fn world_space_and_sample_types() {
    let f = |x: usize, y: usize, z: usize| {
        let d = Vec3::new(x as f32 - 7.3, y as f32 - 6.1, z as f32 - 8.0).length();
        (200.0 - 25.0 * d).clamp(0.0, 255.0).round()
    };
    let dims = [15, 13, 17];
    let vf = Volume::from_fn(dims, f);
    let base = isosurface(&vf, 99.5);
    closed_manifold(&base, "f32 ball");
    let u8v = Volume::from_fn(dims, |x, y, z| f(x, y, z) as u8);
    let u16v = Volume::from_fn(dims, |x, y, z| f(x, y, z) as u16);
    let i16v = Volume::from_fn(dims, |x, y, z| f(x, y, z) as i16 - 100);
    assert_eq!(isosurface(&u8v, 99.5), base);
    assert_eq!(isosurface(&u16v, 99.5), base);
    let shifted = isosurface(&i16v, -0.5);
    assert_eq!(shifted.indices, base.indices);
    assert_eq!(shifted.positions, base.positions);

    let spacing = Vec3::new(0.5, 2.0, 1.25);
    let origin = Vec3::new(10.0, -3.0, 4.0);
    let w = isosurface(&vf.clone().with_spacing(spacing).with_origin(origin), 99.5);
    assert_eq!(w.indices, base.indices);
    for (p, q) in w.positions.iter().zip(&base.positions) {
        assert!((*p - (origin + *q * spacing)).length() < 1e-4);
    }
    // A mirrored grid keeps the outward orientation.
    let mirrored = vf.with_direction(Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0)));
    let mm = isosurface(&mirrored, 99.5);
    assert!(signed_volume(&mm) > 0.0 && signed_volume(&base) > 0.0);
    assert!((signed_volume(&mm) - signed_volume(&base)).abs() < 1e-3 * signed_volume(&base));
}

#[test]
fn several_levels_in_one_call_and_colours_from_a_second_field() {
    let vol = analytic(30, |p| 1.0 - p.length());
    let levels = [0.2f32, 0.5, 0.8];
    let field = analytic(30, |p| p.x).into_any();
    let map = |v: f32| Vec3::new(0.5 + 0.5 * v, 0.0, 0.0);
    let opts = IsoOptions { normals: true, color: Some(ColorBy { field: &field, map: &map }) };
    let s = extract(&vol, &levels, &opts).unwrap();
    let parts: Vec<Mesh> = levels.iter().map(|&l| isosurface(&vol, l)).collect();
    assert_eq!(s.mesh.triangle_count(), parts.iter().map(Mesh::triangle_count).sum::<usize>());
    assert_eq!(s.mesh.material_ids.len(), s.mesh.triangle_count());
    let mut start = 0;
    for (li, p) in parts.iter().enumerate() {
        let ids = &s.mesh.material_ids[start..start + p.triangle_count()];
        assert!(ids.iter().all(|&i| i == li as u32));
        start += p.triangle_count();
    }
    let topo = closed_manifold(&s.mesh, "three spheres");
    assert_eq!(topo.components, vec![2, 2, 2]);
    assert_eq!(s.mesh.colors.len(), s.mesh.vertex_count());
    for (p, c) in s.mesh.positions.iter().zip(&s.mesh.colors) {
        assert!((c.x - (0.5 + 0.5 * p.x)).abs() < 1e-4, "colour {c} at {p}");
    }
    let bad = Volume::from_fn([3, 3, 3], |_, _, _| 0.0f32).into_any();
    let opts = IsoOptions { normals: false, color: Some(ColorBy { field: &bad, map: &map }) };
    assert!(extract(&vol, &[0.5], &opts).is_err());
    let plain = extract(&vol, &[0.5], &IsoOptions { normals: false, color: None }).unwrap();
    assert!(
        plain.mesh.normals.is_empty() && plain.mesh.colors.is_empty() && plain.mesh.material_ids.is_empty()
    );
}

#[test]
fn surfaces_leaving_the_volume_are_open_but_still_manifold_inside() {
    let vol = analytic(21, |p| p.x + 0.3 * p.y * p.y - 0.2 * p.z);
    let m = isosurface(&vol, 0.1);
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for &[a, b, c] in &m.indices {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            *count.entry((u.min(v), u.max(v))).or_default() += 1;
        }
    }
    assert!(count.values().all(|&n| n <= 2));
    let boundary = count.values().filter(|&&n| n == 1).count();
    assert!(boundary > 0);
    // NaN samples count as below the level and give no NaN vertices.
    let mut holes = vol.clone();
    for (i, v) in holes.as_mut_slice().iter_mut().enumerate() {
        if i % 7 == 3 {
            *v = f32::NAN;
        }
    }
    let m = isosurface(&holes, 0.1);
    m.validate("volume with NaN samples").unwrap();
    assert!(m.triangle_count() > 0);
    // Degenerate inputs give empty meshes.
    assert_eq!(isosurface(&Volume::from_fn([1, 5, 5], |_, y, _| y as f32), 2.5).triangle_count(), 0);
    assert_eq!(isosurface(&vol, f32::NAN).triangle_count(), 0);
    assert_eq!(isosurface(&vol, 100.0).triangle_count(), 0);
}

#[test]
fn one_vertex_per_crossed_edge() {
    let vol = noise(16, 42);
    let s = extract(&vol, &[0.5], &IsoOptions::default()).unwrap();
    let [nx, ny, nz] = vol.dims();
    let inside = |x: usize, y: usize, z: usize| vol.get(x, y, z) >= 0.5;
    let mut crossed = 0;
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let a = inside(x, y, z);
                crossed += (x + 1 < nx && a != inside(x + 1, y, z)) as usize;
                crossed += (y + 1 < ny && a != inside(x, y + 1, z)) as usize;
                crossed += (z + 1 < nz && a != inside(x, y, z + 1)) as usize;
            }
        }
    }
    assert_eq!(s.mesh.vertex_count(), crossed + s.stats.interior_vertices);
    // Each edge vertex lies on its edge at the linear crossing.
    let mut on_edge = 0;
    for p in &s.mesh.positions {
        let f = p.fract();
        let off = [f.x, f.y, f.z].iter().filter(|&&c| c > 1e-5 && c < 1.0 - 1e-5).count();
        on_edge += (off <= 1) as usize;
    }
    assert!(on_edge >= crossed);
}

/// The Marschner-Lobb volume as the peer script makes it.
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

#[test]
fn marschner_lobb_64_is_a_manifold_with_boundary() {
    let m = isosurface(&marschner_lobb(64), 0.5);
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for &[a, b, c] in &m.indices {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            *count.entry((u.min(v), u.max(v))).or_default() += 1;
        }
    }
    assert!(count.values().all(|&n| n <= 2));
}

/// Against the peers' counts on ML 256^3 at 0.5 (VTK flying edges: 983,434 triangles,
/// area 21.0457; scikit-image lewiner: 983,466, 21.0455).
#[test]
#[ignore = "builds a 256^3 volume; run with --ignored"]
fn marschner_lobb_256_matches_the_peers() {
    let s = extract(&marschner_lobb(256), &[0.5], &IsoOptions::default()).unwrap();
    let (t, a) = (s.mesh.triangle_count() as f64, s.mesh.area());
    println!("ML 256: {} triangles, {} vertices, area {a:.4}, {:?}", t, s.mesh.vertex_count(), s.stats);
    assert!((t / 983_434.0 - 1.0).abs() < 0.01, "{t}");
    assert!((a / 21.0457 - 1.0).abs() < 0.01, "{a}");
}
