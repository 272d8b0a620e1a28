//! The derived marching cubes tables: cube numbering, the 15 classes of the notes' Figure 34,
//! and for every configuration and interior outcome that the triangulation is a surface
//! whose boundary is the configuration's loops, that separates inside from outside corners,
//! that is consistent under the cube's 48 symmetries and complement, and that matches the
//! trilinear interpolant's topology (checked by flood fill on a fine sampling).

use prism_core::sampling::Sampler;
use std::collections::{HashMap, HashSet};

use prism_volume::iso::cube::{
    Symmetry, corner_coords, edge_corners, edge_faces, face_corners, face_edges, share_face,
};
use prism_volume::iso::{Configuration, tables};

/// The workspace's random numbers (one stream per seed).
struct Rng(Sampler);
impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(Sampler::new(seed, 0, 0))
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn f64(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
fn faces_are_counter_clockwise_from_outside_and_edges_are_numbered_as_documented() {
    for f in 0..6 {
        let c = face_corners(f).map(|c| corner_coords(c).map(|v| v as f64));
        let n = cross(sub(c[1], c[0]), sub(c[2], c[1]));
        let mut out = [0.0; 3];
        out[f / 2] = if f % 2 == 1 { 1.0 } else { -1.0 };
        assert!(dot(n, out) > 0.0, "face {f}");
        for e in face_edges(f) {
            assert_ne!(edge_faces(e) >> f & 1, 0);
        }
    }
    for e in 0..12 {
        let [a, b] = edge_corners(e);
        assert_eq!(b - a, 1 << (e / 4), "edge {e} runs along axis {}", e / 4);
        assert_eq!(edge_faces(e).count_ones(), 2);
    }
}

#[test]
fn the_cube_has_48_symmetries_24_of_them_rotations() {
    let all = Symmetry::all();
    assert_eq!(all.len(), 48);
    let images: HashSet<Vec<usize>> = all.iter().map(|s| (0..8).map(|c| s.corner(c)).collect()).collect();
    assert_eq!(images.len(), 48);
    assert_eq!(all.iter().filter(|s| s.is_rotation()).count(), 24);
    for s in &all {
        for e in 0..12 {
            let [a, b] = edge_corners(e);
            let [c, d] = edge_corners(s.edge(e));
            assert!((c, d) == (s.corner(a), s.corner(b)) || (c, d) == (s.corner(b), s.corner(a)));
        }
    }
}

fn class_of(mask: u8, with_complement: bool, syms: &[Symmetry]) -> u8 {
    let mut best = u8::MAX;
    for s in syms {
        best = best.min(s.mask(mask));
        if with_complement {
            best = best.min(s.mask(!mask));
        }
    }
    best
}

#[test]
fn the_256_masks_fall_into_the_14_cases_and_the_empty_cube() {
    let syms = Symmetry::all();
    let rot: Vec<Symmetry> = syms.iter().copied().filter(|s| s.is_rotation()).collect();
    let count =
        |comp: bool, s: &[Symmetry]| (0..=255).map(|m| class_of(m, comp, s)).collect::<HashSet<_>>().len();
    // Rotations and complement: Lorensen's 15 (the 14 cases and the empty cube).
    assert_eq!(count(true, &rot), 15);
    // Reflections also merge the mirror images (cases 11 and 14).
    assert_eq!(count(true, &syms), 14);
    // Without complement: 23 classes under rotations, 22 under all 48 symmetries.
    assert_eq!(count(false, &rot), 23);
    assert_eq!(count(false, &syms), 22);
    // The ambiguous masks are those with an ambiguous face, plus case 4 (two opposite
    // corners), whose ambiguity is only in the interior.
    let t = tables();
    let amb_classes: HashSet<u8> =
        (0..=255).filter(|&m| t.ambiguous_faces(m) != 0).map(|m| class_of(m, true, &syms)).collect();
    assert_eq!(amb_classes.len(), 6, "cases 3, 6, 7, 10, 12 and 13: {amb_classes:?}");
}

/// Directed edges of a configuration's loops: (from, to) along each loop.
fn loop_segments(c: &Configuration) -> Vec<(u8, u8)> {
    c.loops.iter().flat_map(|l| (0..l.len()).map(move |i| (l[i], l[(i + 1) % l.len()]))).collect()
}

#[test]
fn every_triangulation_is_a_surface_bounded_by_its_loops() {
    let t = tables();
    let configs = t.configurations();
    // 256 masks, one configuration per combination of decisions on their ambiguous faces.
    assert_eq!(
        configs.len(),
        (0..=255u8).map(|m| 1usize << t.ambiguous_faces(m).count_ones()).sum::<usize>()
    );
    assert_eq!(configs.len(), 656);
    for c in configs {
        let crossed = t.crossed_edges(c.mask);
        let mut used = 0u16;
        for l in &c.loops {
            assert!(l.len() >= 3);
            for &e in l {
                assert_eq!(used >> e & 1, 0, "edge {e} in two loops");
                used |= 1 << e;
            }
        }
        assert_eq!(used, crossed, "mask {:08b}: loops use exactly the crossed edges", c.mask);
        let segs = loop_segments(c);
        for (a, b) in &segs {
            assert!(share_face(*a as usize, *b as usize));
        }
        assert_eq!(c.outcomes.len(), 1 << c.tests);
        for o in c.outcomes.iter().filter(|o| !o.fallback) {
            let n_local = 12 + o.centers.len() as u8;
            let mut dir: HashMap<(u8, u8), usize> = HashMap::new();
            let mut tris = HashSet::new();
            for tri in &o.triangles {
                for &v in tri {
                    assert!(v < n_local && (v >= 12 || crossed >> v & 1 == 1), "{c:?}");
                }
                assert!(tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2]);
                let mut s = *tri;
                s.sort_unstable();
                assert!(tris.insert(s), "duplicate triangle in {c:?}");
                for k in 0..3 {
                    *dir.entry((tri[k], tri[(k + 1) % 3])).or_default() += 1;
                }
            }
            // Loop segments appear once, forward; every other edge once each way.
            for &(a, b) in &segs {
                assert_eq!(dir.get(&(a, b)), Some(&1), "segment {a}->{b} of {c:?}");
                assert_eq!(dir.get(&(b, a)), None);
            }
            for (&(a, b), &n) in &dir {
                assert_eq!(n, 1);
                if segs.contains(&(a, b)) {
                    continue;
                }
                assert_eq!(dir.get(&(b, a)), Some(&1), "edge {a}-{b} of {c:?} {o:?}");
                if a < 12 && b < 12 {
                    assert!(!share_face(a as usize, b as usize), "diagonal {a}-{b} lies in a face: {c:?}");
                }
            }
            // Each group is one connected piece: a disk (chi 1) or a tube (chi 0).
            for g in &o.groups {
                let verts: HashSet<u8> = g.iter().flat_map(|&i| c.loops[i].iter().copied()).collect();
                let piece: Vec<&[u8; 3]> =
                    o.triangles.iter().filter(|tri| tri.iter().any(|v| verts.contains(v))).collect();
                let vs: HashSet<u8> = piece.iter().flat_map(|t| t.iter().copied()).collect();
                let es: HashSet<(u8, u8)> = piece
                    .iter()
                    .flat_map(|t| (0..3).map(|k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
                    .collect();
                let chi = vs.len() as i64 - es.len() as i64 + piece.len() as i64;
                assert_eq!(chi, 2 - g.len() as i64, "group {g:?} of {c:?}");
            }
        }
    }
}

/// Möller-Trumbore, counting only proper crossings.
fn segment_hits(p: [f64; 3], q: [f64; 3], tri: [[f64; 3]; 3]) -> bool {
    let d = sub(q, p);
    let e1 = sub(tri[1], tri[0]);
    let e2 = sub(tri[2], tri[0]);
    let h = cross(d, e2);
    let a = dot(e1, h);
    if a.abs() < 1e-14 {
        return false;
    }
    let s = sub(p, tri[0]);
    let u = dot(s, h) / a;
    let qv = cross(s, e1);
    let v = dot(d, qv) / a;
    let t = dot(e2, qv) / a;
    u > 0.0 && v > 0.0 && u + v < 1.0 && t > 0.0 && t < 1.0
}

#[test]
fn every_triangulation_separates_inside_from_outside_corners() {
    // Place each crossed edge's vertex at a random point of the edge and the interior
    // vertices at their means; then a path between two corners crosses the surface an odd
    // number of times exactly when their signs differ (whatever the geometry: this is a
    // mod-2 intersection number).
    let t = tables();
    let mut rng = Rng::new(7);
    for c in t.configurations() {
        for o in &c.outcomes {
            for _ in 0..3 {
                let pos: Vec<[f64; 3]> = (0..12)
                    .map(|e| {
                        let [a, b] = edge_corners(e);
                        let (pa, pb) = (corner_coords(a), corner_coords(b));
                        let s = 0.1 + 0.8 * rng.f64();
                        std::array::from_fn(|i| pa[i] as f64 + s * (pb[i] as f64 - pa[i] as f64))
                    })
                    .collect();
                let mut all = pos.clone();
                for &m in &o.centers {
                    let es: Vec<usize> = (0..12).filter(|e| m >> e & 1 == 1).collect();
                    let mut p = [0.0; 3];
                    for &e in &es {
                        for i in 0..3 {
                            p[i] += pos[e][i] / es.len() as f64;
                        }
                    }
                    all.push(p);
                }
                let tris: Vec<[[f64; 3]; 3]> =
                    o.triangles.iter().map(|tri| tri.map(|v| all[v as usize])).collect();
                for a in 0..8 {
                    for b in a + 1..8 {
                        // A bent path through a random interior point, from just inside each corner.
                        let shrink = |c: usize| corner_coords(c).map(|v| 0.02 + 0.96 * v as f64);
                        let mid = [0.2 + 0.6 * rng.f64(), 0.2 + 0.6 * rng.f64(), 0.2 + 0.6 * rng.f64()];
                        let (pa, pb) = (shrink(a), shrink(b));
                        let hits = tris.iter().filter(|&&tr| segment_hits(pa, mid, tr)).count()
                            + tris.iter().filter(|&&tr| segment_hits(mid, pb, tr)).count();
                        let differ = (c.mask >> a & 1) != (c.mask >> b & 1);
                        assert_eq!(hits % 2 == 1, differ, "corners {a} {b} of {c:?}");
                    }
                }
            }
        }
    }
}

/// Classifies corner values `d` and returns the pieces as sets of loops, each loop as its
/// set of edges, and the triangle count.
fn pieces(d: &[f64; 8]) -> (Vec<Vec<u16>>, usize) {
    let t = tables();
    let mask = (0..8).fold(0u8, |m, c| if d[c] >= 0.0 { m | 1 << c } else { m });
    let (ci, o) = t.classify(mask, d);
    let c = &t.configurations()[ci];
    let r = &c.outcomes[o];
    let edge_set = |l: &Vec<u8>| l.iter().fold(0u16, |m, &e| m | 1 << e);
    let mut groups: Vec<Vec<u16>> = r
        .groups
        .iter()
        .map(|g| {
            let mut v: Vec<u16> = g.iter().map(|&i| edge_set(&c.loops[i])).collect();
            v.sort_unstable();
            v
        })
        .collect();
    groups.sort();
    assert!(!r.fallback, "values {d:?} reached a fallback triangulation");
    (groups, r.triangles.len())
}

fn random_cube(rng: &mut Rng) -> [f64; 8] {
    // Random signs with random magnitudes: every mask equally likely.
    std::array::from_fn(|_| {
        let m = 0.05 + rng.f64();
        if rng.next() & 1 == 1 { m } else { -m }
    })
}

#[test]
fn resolution_is_consistent_under_the_48_symmetries_and_complement() {
    let syms = Symmetry::all();
    let mut rng = Rng::new(11);
    for _ in 0..4000 {
        let d = random_cube(&mut rng);
        let (groups, ntri) = pieces(&d);
        for s in &syms {
            let mut e = [0.0; 8];
            for c in 0..8 {
                e[s.corner(c)] = d[c];
            }
            let map_set = |m: u16| (0..12).filter(|&x| m >> x & 1 == 1).fold(0u16, |a, x| a | 1 << s.edge(x));
            let mut want: Vec<Vec<u16>> = groups
                .iter()
                .map(|g| {
                    let mut v: Vec<u16> = g.iter().map(|&m| map_set(m)).collect();
                    v.sort_unstable();
                    v
                })
                .collect();
            want.sort();
            let (got, ntri2) = pieces(&e);
            assert_eq!(got, want, "values {d:?} under {s:?}");
            assert_eq!(ntri, ntri2, "triangle count under {s:?} for {d:?}");
            // Complement: same loops (reversed), same pieces.
            let neg = e.map(|v| -v);
            let (got, ntri3) = pieces(&neg);
            assert_eq!(got, want, "complement of {d:?} under {s:?}");
            assert_eq!(ntri, ntri3);
        }
    }
}

/// Inside and outside regions of the trilinear interpolant by flood fill on an `n^3` grid:
/// the region label of each corner.
fn flood_regions(d: &[f64; 8], n: usize) -> [usize; 8] {
    let f = |x: f64, y: f64, z: f64| {
        let mut v = 0.0;
        for (c, dc) in d.iter().enumerate() {
            let p = corner_coords(c);
            let w = |t: f64, b: usize| if b == 1 { t } else { 1.0 - t };
            v += dc * w(x, p[0]) * w(y, p[1]) * w(z, p[2]);
        }
        v
    };
    let idx = |x: usize, y: usize, z: usize| x + n * (y + n * z);
    let s = |i: usize| i as f64 / (n - 1) as f64;
    let inside: Vec<bool> =
        (0..n * n * n).map(|i| f(s(i % n), s(i / n % n), s(i / (n * n))) >= 0.0).collect();
    let mut label = vec![usize::MAX; n * n * n];
    let mut next = 0;
    for start in 0..n * n * n {
        if label[start] != usize::MAX {
            continue;
        }
        label[start] = next;
        let mut stack = vec![start];
        while let Some(i) = stack.pop() {
            let (x, y, z) = (i % n, i / n % n, i / (n * n));
            let mut nb = Vec::with_capacity(6);
            if x > 0 {
                nb.push(idx(x - 1, y, z));
            }
            if x + 1 < n {
                nb.push(idx(x + 1, y, z));
            }
            if y > 0 {
                nb.push(idx(x, y - 1, z));
            }
            if y + 1 < n {
                nb.push(idx(x, y + 1, z));
            }
            if z > 0 {
                nb.push(idx(x, y, z - 1));
            }
            if z + 1 < n {
                nb.push(idx(x, y, z + 1));
            }
            for j in nb {
                if label[j] == usize::MAX && inside[j] == inside[i] {
                    label[j] = next;
                    stack.push(j);
                }
            }
        }
        next += 1;
    }
    std::array::from_fn(|c| {
        let p = corner_coords(c);
        label[idx(p[0] * (n - 1), p[1] * (n - 1), p[2] * (n - 1))]
    })
}

#[test]
fn interior_resolution_matches_the_trilinear_topology() {
    let t = tables();
    let mut rng = Rng::new(3);
    let (mut checked, mut tunnels, mut with_tests) = (0, 0, 0);
    for _ in 0..6000 {
        let d = random_cube(&mut rng);
        let mask = (0..8).fold(0u8, |m, c| if d[c] >= 0.0 { m | 1 << c } else { m });
        let (ci, o) = t.classify(mask, &d);
        let c = &t.configurations()[ci];
        if c.loops.len() < 2 {
            continue;
        }
        with_tests += (c.tests > 0) as usize;
        let r = &c.outcomes[o];
        tunnels += r.groups.iter().filter(|g| g.len() == 2).count();
        let expected = |n: usize| {
            let lab = flood_regions(&d, n);
            let mut groups: Vec<Vec<usize>> = Vec::new();
            let mut keys: Vec<(usize, usize)> = Vec::new();
            for (i, &(p, q)) in c.loop_corners.iter().enumerate() {
                let key = (lab[p as usize], lab[q as usize]);
                match keys.iter().position(|&k| k == key) {
                    Some(g) => groups[g].push(i),
                    None => {
                        keys.push(key);
                        groups.push(vec![i]);
                    }
                }
            }
            groups
        };
        let mut ok = expected(24) == r.groups;
        if !ok {
            ok = expected(97) == r.groups;
        }
        assert!(ok, "values {d:?}: tables say {:?}, flood fill says {:?}", r.groups, expected(97));
        checked += 1;
    }
    assert!(checked > 500 && tunnels > 5 && with_tests > 50, "{checked} {tunnels} {with_tests}");
}
