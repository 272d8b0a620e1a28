//! The polygon-aligned BSP tree: the notes' worked example (section 11.5-11.6), painter's
//! order checked by ray casting on random polygon soups, area conservation, and the ray
//! query against brute force over the pieces.

use glam::{Vec2, Vec3, Vec3A};
use prism_accel::bsp::polygon_area;
use prism_accel::{BspConfig, BspTree, PieceId, SplitChoice};
use prism_core::Ray;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::orthonormal_basis;
use std::time::Instant;

// -----------------------------------------------------------------------------------------
// The notes' example
// -----------------------------------------------------------------------------------------

/// A line of the notes' 2D figure as a vertical wall from `a` to `b` in the xy-plane,
/// `z` in [-1, 1]. Its front (the arrow in the figure) is the left of the direction a -> b.
fn wall(a: [f32; 2], b: [f32; 2]) -> Vec<Vec3> {
    // Going b -> a along the bottom and back along the top makes the right-hand-rule normal
    // point to the left of a -> b.
    vec![
        Vec3::new(b[0], b[1], -1.0),
        Vec3::new(a[0], a[1], -1.0),
        Vec3::new(a[0], a[1], 1.0),
        Vec3::new(b[0], b[1], 1.0),
    ]
}

/// Lines A, B, C, D reconstructed from the figures: everything the worked example states
/// about them holds here (and nothing more is needed):
///
/// * A (x = 0, front +x) cuts B, C and D: B2, C2, D2 in front, B1, C1, D1 behind;
/// * B (y = 0, front +y) cuts the front part of D, D2 (in front of B) and D3 (behind), and
///   has C2 behind it; behind A, D1 is in front of B1 and C1 behind it;
/// * C (y = -1, front +y) has D3 in front of it.
///
/// No two segments touch. Seen from above:
///
/// ```text
///        y
///        3   A
///        |   A
///        1 D A            (A: x = 0, 1 <= y <= 3)
///   D1 ->  D D D          (D: from (-2, 1) to (4, -0.5))
///        0 B B B B D      (B: y = 0, -2 <= x <= 1.5; D crosses y = 0 at x = 2)
///            V     D D    (V = (1, -0.5))
///       -1 C C C C C C    (C: y = -1, -2 <= x <= 3)
/// ```
fn notes_scene() -> (Vec<Vec<Vec3>>, [&'static str; 4]) {
    let polys = vec![
        wall([0.0, 3.0], [0.0, 1.0]),    // A: front is +x
        wall([-2.0, 0.0], [1.5, 0.0]),   // B: front is +y
        wall([-2.0, -1.0], [3.0, -1.0]), // C: front is +y
        wall([-2.0, 1.0], [4.0, -0.5]),  // D: front is up and to the right
    ];
    (polys, ["A", "B", "C", "D"])
}

/// The notes' viewpoint V of Figure 45: in front of A, behind B1 and B2, in front of C2.
const NOTES_EYE: Vec3 = Vec3::new(1.0, -0.5, 0.0);

/// The distinct (x, y) points of a wall piece, sorted: its segment in the figure.
fn segment(vertices: &[Vec3]) -> Vec<[f32; 2]> {
    let mut pts: Vec<Vec2> = Vec::new();
    for v in vertices {
        let p = Vec2::new(v.x, v.y);
        if !pts.iter().any(|q| q.distance(p) < 1e-5) {
            pts.push(p);
        }
    }
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.iter().map(|p| [p.x, p.y]).collect()
}

fn names(t: &BspTree, ids: &[PieceId]) -> Vec<String> {
    ids.iter().map(|&p| t.piece(p).name.clone()).collect()
}

#[test]
fn notes_example_builds_the_figures_tree() {
    let (polys, labels) = notes_scene();
    let t = BspTree::build_named(&polys, &labels, SplitChoice::First);
    // Step 0: the arrows.
    let normal = |i: usize| t.pieces().iter().find(|p| p.source == i).unwrap().plane.normal;
    assert!((normal(0) - Vec3A::X).length() < 1e-6, "A faces +x");
    assert!((normal(1) - Vec3A::Y).length() < 1e-6, "B faces +y");
    // Steps 1-8: the final tree of Figure 45.
    assert_eq!(t.outline(), "A(B2(D2 C2(D3 .)) B1(D1 C1))");
    let s = t.stats();
    assert_eq!((s.polygons, s.pieces, s.splits, s.nodes, s.depth), (4, 8, 4, 8, 4));
    // Step 1: A's plane cuts B, C and D into the pieces of the figure.
    let seg = |name: &str| segment(&t.piece(t.find(name).unwrap()).vertices);
    assert_eq!(seg("A"), [[0.0, 1.0], [0.0, 3.0]]);
    assert_eq!(seg("B1"), [[-2.0, 0.0], [0.0, 0.0]]);
    assert_eq!(seg("B2"), [[0.0, 0.0], [1.5, 0.0]]);
    assert_eq!(seg("C1"), [[-2.0, -1.0], [0.0, -1.0]]);
    assert_eq!(seg("C2"), [[0.0, -1.0], [3.0, -1.0]]);
    assert_eq!(seg("D1"), [[-2.0, 1.0], [0.0, 0.5]]);
    // Step 2: B2's plane cuts D2 again, at y = 0; the back part is D3.
    assert_eq!(seg("D2"), [[0.0, 0.5], [2.0, 0.0]]);
    assert_eq!(seg("D3"), [[2.0, 0.0], [4.0, -0.5]]);
    for (name, source) in
        [("A", 0), ("B1", 1), ("B2", 1), ("C1", 2), ("C2", 2), ("D1", 3), ("D2", 3), ("D3", 3)]
    {
        assert_eq!(t.piece(t.find(name).unwrap()).source, source, "{name}");
    }
    // Each node's plane is its polygon's.
    for node in t.nodes() {
        let src = t.piece(node.pieces[0]).source;
        assert_eq!(node.plane, t.pieces().iter().find(|p| p.source == src).unwrap().plane);
    }
}

#[test]
fn notes_example_traversal_from_v() {
    let (polys, labels) = notes_scene();
    let t = BspTree::build_named(&polys, &labels, SplitChoice::First);
    // V's sides, as the walk-through of section 11.6 states them.
    let side = |name: &str| t.piece(t.find(name).unwrap()).plane.signed_distance(Vec3A::from(NOTES_EYE));
    assert!(side("A") > 0.0, "V is in front of A");
    assert!(side("B1") < 0.0 && side("B2") < 0.0, "V is behind B1 and B2");
    assert!(side("C2") > 0.0, "V is in front of C2");
    let order = t.back_to_front(NOTES_EYE);
    assert_eq!(names(&t, &order), ["D1", "B1", "C1", "A", "D2", "B2", "C2", "D3"]);
    let mut rev = t.front_to_back(NOTES_EYE);
    rev.reverse();
    assert_eq!(rev, order);
    // And it is a correct painter's order: rays from V in every horizontal direction (and
    // tilted ones) meet the walls nearest-last-drawn.
    let mut s = Sampler::new(45, 0, 0);
    let rays: Vec<Ray> = (0..720)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 720.0;
            let tilt = if i % 3 == 0 { 0.0 } else { s.next_f32() - 0.5 };
            Ray::new(Vec3A::from(NOTES_EYE), Vec3A::new(a.cos(), a.sin(), tilt))
        })
        .collect();
    let pairs = check_painter(&t, NOTES_EYE, &order, &rays);
    assert!(pairs > 100, "only {pairs} overlapping pairs checked");
}

// -----------------------------------------------------------------------------------------
// Random soups
// -----------------------------------------------------------------------------------------

fn vec_in(s: &mut Sampler, lo: f32, hi: f32) -> Vec3 {
    Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * (hi - lo) + Vec3::splat(lo)
}

/// Convex polygons that do not intersect: each is an ellipse-inscribed polygon in a random
/// plane, kept only if its bounding box is 0.01 clear of every kept polygon's box. Two in
/// five are axis-aligned (flat boxes pack densely), on a 0.5 grid of heights, so coplanar
/// polygons occur.
fn soup(seed: u64, n: usize) -> Vec<Vec<Vec3>> {
    let mut s = Sampler::new(seed, 0xb5b, 0);
    let mut boxes: Vec<(Vec3, Vec3)> = Vec::new();
    let mut polys = Vec::new();
    let mut tries = 0;
    while polys.len() < n && tries < 50 * n {
        tries += 1;
        let mut c = vec_in(&mut s, -3.0, 3.0);
        let normal = match polys.len() % 5 {
            0 | 1 => {
                let axis = (s.next_f32() * 3.0) as usize % 3;
                c[axis] = (c[axis] * 2.0).round() / 2.0;
                let mut n = Vec3A::ZERO;
                n[axis] = 1.0;
                n
            }
            _ => uniform_sphere(s.next_2d()),
        };
        let (u, v) = orthonormal_basis(normal);
        let (a, b) = (0.2 + 1.3 * s.next_f32(), 0.2 + 1.3 * s.next_f32());
        let k = 3 + (s.next_f32() * 6.0) as usize;
        let phase = s.next_f32() * std::f32::consts::TAU;
        // Random but well separated angles, in order.
        let angles =
            (0..k).map(|i| (i as f32 + 0.25 + 0.5 * s.next_f32()) / k as f32 * std::f32::consts::TAU + phase);
        let mut poly: Vec<Vec3> =
            angles.map(|t| c + Vec3::from(u * (a * t.cos()) + v * (b * t.sin()))).collect();
        let lo = poly.iter().copied().fold(Vec3::INFINITY, Vec3::min);
        let hi = poly.iter().copied().fold(Vec3::NEG_INFINITY, Vec3::max);
        if boxes.iter().any(|&(a, b)| lo.cmplt(b + 0.01).all() && a.cmplt(hi + 0.01).all()) {
            continue;
        }
        boxes.push((lo, hi));
        if s.next_f32() < 0.5 {
            poly.reverse();
        }
        polys.push(poly);
    }
    polys
}

/// Every piece the ray hits, `(t, piece)`, by testing all of them.
fn hits(t: &BspTree, ray: &Ray) -> Vec<(f32, u32)> {
    let mut h: Vec<(f32, u32)> = t
        .pieces()
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.polygon()?.intersect(ray).map(|h| (h.t, i as u32)))
        .collect();
    h.sort_by(|a, b| a.0.total_cmp(&b.0));
    h
}

/// Check `order` (back to front from `eye`) is a painter's order along every ray: of any
/// two pieces a ray hits at clearly different distances, the nearer is drawn later. Also
/// checks every piece is drawn exactly once. Returns how many pairs were compared.
fn check_painter(t: &BspTree, eye: Vec3, order: &[PieceId], rays: &[Ray]) -> usize {
    let mut pos = vec![usize::MAX; t.pieces().len()];
    for (i, p) in order.iter().enumerate() {
        assert_eq!(pos[p.0 as usize], usize::MAX, "{p:?} drawn twice");
        pos[p.0 as usize] = i;
    }
    assert!(pos.iter().all(|&p| p != usize::MAX), "a piece is never drawn");
    let mut pairs = 0;
    for ray in rays {
        assert_eq!(ray.origin, Vec3A::from(eye));
        let h = hits(t, ray);
        for (i, &(tn, near)) in h.iter().enumerate() {
            for &(tf, far) in &h[i + 1..] {
                if tf - tn > 1e-4 * (1.0 + tn) {
                    pairs += 1;
                    assert!(
                        pos[near as usize] > pos[far as usize],
                        "from {eye:?} along {:?}: {} at {tn} is drawn before {} at {tf}",
                        ray.dir,
                        t.piece(PieceId(near)).name,
                        t.piece(PieceId(far)).name
                    );
                }
            }
        }
    }
    pairs
}

/// Rays from `eye`: half in uniform directions, half aimed at random pieces' centroids.
fn eye_rays(t: &BspTree, eye: Vec3, n: usize, s: &mut Sampler) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let dir = if i % 2 == 0 || t.pieces().is_empty() {
                uniform_sphere(s.next_2d())
            } else {
                let p = &t.pieces()[(s.next_f32() * t.pieces().len() as f32) as usize % t.pieces().len()];
                let c = p.vertices.iter().copied().sum::<Vec3>() / p.vertices.len() as f32;
                Vec3A::from(c - eye).normalize_or(Vec3A::X)
            };
            Ray::new(Vec3A::from(eye), dir)
        })
        .collect()
}

const CHOICES: [SplitChoice; 3] =
    [SplitChoice::First, SplitChoice::BALANCED, SplitChoice::Balanced { split_weight: 3.0, candidates: 5 }];

#[test]
fn back_to_front_is_a_painters_order_on_random_soups() {
    let t0 = Instant::now();
    let mut pairs = 0;
    let mut s = Sampler::new(1234, 0, 0);
    for seed in 0..12u64 {
        let polys = soup(seed, 60 + 10 * seed as usize);
        for choice in CHOICES {
            let t = BspTree::build(&polys, choice);
            for _ in 0..6 {
                let eye = vec_in(&mut s, -5.5, 5.5);
                let order = t.back_to_front(eye);
                let rays = eye_rays(&t, eye, 300, &mut s);
                pairs += check_painter(&t, eye, &order, &rays);
                let mut rev = t.front_to_back(eye);
                rev.reverse();
                assert_eq!(rev, order);
            }
        }
    }
    eprintln!("painter's order: {pairs} ordered pairs checked in {:?}", t0.elapsed());
    assert!(pairs > 30_000, "only {pairs} pairs");
}

#[test]
fn splitting_loses_no_area_and_keeps_pieces_on_their_polygons() {
    for seed in 20..30u64 {
        let polys = soup(seed, 120);
        for choice in CHOICES {
            let t = BspTree::build(&polys, choice);
            let st = t.stats();
            assert_eq!(st.pieces, polys.len() + st.splits, "{choice:?}");
            assert_eq!(st.pieces, t.pieces().len());
            let mut by_source = vec![0f64; polys.len()];
            for p in t.pieces() {
                by_source[p.source] += p.area() as f64;
                assert!(p.vertices.len() >= 3);
                // On the source's plane, and inside the source polygon (convex: on the inner
                // side of every edge).
                let src = &polys[p.source];
                let n = Vec3::from(p.plane.normal);
                for &v in &p.vertices {
                    assert!(p.plane.signed_distance(Vec3A::from(v)).abs() < 1e-4);
                    for (i, &a) in src.iter().enumerate() {
                        let b = src[(i + 1) % src.len()];
                        assert!((b - a).cross(v - a).dot(n) > -1e-4, "piece {} leaves its polygon", p.name);
                    }
                }
            }
            for (i, poly) in polys.iter().enumerate() {
                let (a, b) = (polygon_area(poly) as f64, by_source[i]);
                assert!((a - b).abs() <= 1e-4 * a, "polygon {i}: area {a} split into {b} ({choice:?})");
            }
            let total: f64 = polys.iter().map(|p| polygon_area(p) as f64).sum();
            let pieces: f64 = t.pieces().iter().map(|p| p.area() as f64).sum();
            assert!((total - pieces).abs() <= 1e-5 * total);
            // Every piece is in exactly one node.
            let mut count = vec![0; t.pieces().len()];
            t.nodes().iter().flat_map(|n| &n.pieces).for_each(|p| count[p.0 as usize] += 1);
            assert!(count.iter().all(|&c| c == 1));
        }
    }
}

#[test]
fn balanced_choice_trades_splits_against_depth() {
    let (mut first, mut balanced) = ((0, 0), (0, 0));
    for seed in 40..50u64 {
        let polys = soup(seed, 150);
        let a = BspTree::build(&polys, SplitChoice::First).stats();
        let b = BspTree::build(&polys, SplitChoice::BALANCED).stats();
        first = (first.0 + a.splits, first.1 + a.depth);
        balanced = (balanced.0 + b.splits, balanced.1 + b.depth);
    }
    eprintln!("10 soups of 150: first (splits, depth) {first:?}, balanced {balanced:?}");
    assert!(balanced.0 < first.0, "balanced {balanced:?} vs first {first:?}");
    assert!(balanced.1 < first.1, "balanced {balanced:?} vs first {first:?}");
    // With splits not counted at all, the tree is about as shallow as possible.
    let polys = soup(40, 150);
    let even = BspTree::build(&polys, SplitChoice::Balanced { split_weight: 0.0, candidates: 0 }).stats();
    assert!(even.depth <= 16, "{even:?}");
}

#[test]
fn closest_hit_matches_brute_force_over_the_pieces() {
    let t0 = Instant::now();
    let mut s = Sampler::new(99, 0, 0);
    let (mut rays_n, mut hit_n) = (0, 0);
    for seed in 60..66u64 {
        let polys = soup(seed, 120);
        for choice in CHOICES {
            let t = BspTree::build(&polys, choice);
            for i in 0..2500 {
                let o = vec_in(&mut s, -6.0, 6.0);
                let mut ray = match i % 4 {
                    0 => Ray::new(Vec3A::from(o), uniform_sphere(s.next_2d())),
                    1 => Ray::new(Vec3A::from(o), Vec3A::from(vec_in(&mut s, -4.0, 4.0) - o)),
                    2 => {
                        // Axis-parallel.
                        let mut d = Vec3A::ZERO;
                        d[i / 4 % 3] = if s.next_f32() < 0.5 { 1.0 } else { -1.0 };
                        Ray::new(Vec3A::from(o), d)
                    }
                    _ => {
                        // Aimed at a piece's vertex or centroid: seams and edges.
                        let p = &t.pieces()[i % t.pieces().len()];
                        let target = if i % 8 == 3 {
                            p.vertices[0]
                        } else {
                            p.vertices.iter().copied().sum::<Vec3>() / p.vertices.len() as f32
                        };
                        Ray::new(Vec3A::from(o), Vec3A::from(target - o))
                    }
                };
                if i % 7 == 0 {
                    ray.t_max = s.next_f32() * 8.0;
                }
                if i % 11 == 0 {
                    ray.t_min = s.next_f32() * 2.0;
                }
                let want = brute(&t, &ray);
                let got = t.closest_hit(&ray);
                match (got, want) {
                    (None, None) => {}
                    (Some((pg, tg)), Some((pw, tw))) => {
                        assert!((tg - tw).abs() <= 1e-5 * tw.max(1.0), "{ray:?}: {tg} vs {tw}");
                        assert!(pg == pw || tg == tw, "{ray:?}: {pg:?} vs {pw:?}");
                        hit_n += 1;
                    }
                    _ => panic!("{ray:?}: tree {got:?} vs brute force {want:?}"),
                }
                rays_n += 1;
            }
        }
    }
    eprintln!("bsp closest hit: {rays_n} rays, {hit_n} hits, {:?}", t0.elapsed());
    assert!(hit_n > rays_n / 5);
}

/// Every piece in id order, the first of exact ties kept.
fn brute(t: &BspTree, ray: &Ray) -> Option<(PieceId, f32)> {
    let mut r = *ray;
    let mut best = None;
    for (i, p) in t.pieces().iter().enumerate() {
        if let Some(h) = p.polygon().and_then(|poly| poly.intersect(&r))
            && best.is_none_or(|(_, bt)| h.t < bt)
        {
            best = Some((PieceId(i as u32), h.t));
            r.t_max = h.t;
        }
    }
    best
}

#[test]
fn eyes_on_planes_and_degenerate_input() {
    let (polys, labels) = notes_scene();
    let t = BspTree::build_named(&polys, &labels, SplitChoice::First);
    // On A's plane (x = 0) and on B's (y = 0): every piece still drawn once, front to back
    // still the reverse.
    for eye in [Vec3::new(0.0, -0.5, 0.0), Vec3::new(1.0, 0.0, 0.3), Vec3::new(0.0, 0.0, 0.0)] {
        let order = t.back_to_front(eye);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..8).map(PieceId).collect::<Vec<_>>());
        let mut rev = t.front_to_back(eye);
        rev.reverse();
        assert_eq!(rev, order);
    }
    // Behind A (x < 0) the first line drawn is on A's front side.
    let order = names(&t, &t.back_to_front(Vec3::new(-1.0, 0.5, 0.0)));
    assert_eq!(order.len(), 8);
    assert!(["B2", "C2", "D2", "D3"].contains(&order[0].as_str()), "{order:?}");

    // Degenerate polygons are skipped; names of the rest are kept.
    let mut polys = polys;
    polys.insert(1, vec![Vec3::ZERO, Vec3::X]);
    polys.insert(2, vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0]);
    let labels = ["A", "bad1", "bad2", "B", "C", "D"];
    let t =
        BspTree::build_named(&polys, &labels, BspConfig { choice: SplitChoice::First, epsilon: Some(1e-5) });
    assert_eq!(t.stats().skipped, 2);
    assert_eq!(t.outline(), "A(B2(D2 C2(D3 .)) B1(D1 C1))");
    assert_eq!(names(&t, &t.back_to_front(NOTES_EYE)), ["D1", "B1", "C1", "A", "D2", "B2", "C2", "D3"]);
}
