//! Form factors against closed forms from Howell's catalogue of view factors, against each other,
//! and against the identities every form factor obeys (reciprocity, rows of a closed box summing
//! to one, blockers removing what they hide).

use glam::Vec3;
use prism_radiosity::formfactor::{
    self, Hemicube, MixedPolygons, PolygonList, Visibility, aliasing_report, analytic, analytic_visible,
    polygon_area, raycast,
};
use proptest::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// Howell's closed forms (A Catalog of Radiation Heat Transfer Configuration Factors).

/// C-11: directly opposed parallel rectangles `a x b` at distance `c`.
fn howell_parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = (1.0 + x * x, 1.0 + y * y);
    2.0 / (PI * x * y)
        * ((x1 * y1 / (x1 + y * y)).sqrt().ln()
            + x * y1.sqrt() * (x / y1.sqrt()).atan()
            + y * x1.sqrt() * (y / x1.sqrt()).atan()
            - x * x.atan()
            - y * y.atan())
}

/// C-14: from a rectangle of width `w` to a perpendicular rectangle of height `h`, sharing an
/// edge of length `l`.
fn howell_perpendicular_rectangles(l: f64, w: f64, h: f64) -> f64 {
    let (hh, ww) = (h / l, w / l);
    let (h2, w2) = (hh * hh, ww * ww);
    let s = (h2 + w2).sqrt();
    let t1 = (1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2);
    let t2 = (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).powf(w2);
    let t3 = (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).powf(h2);
    (ww * (1.0 / ww).atan() + hh * (1.0 / hh).atan() - s * (1.0 / s).atan() + 0.25 * (t1 * t2 * t3).ln())
        / (PI * ww)
}

/// C-41: from a disc of radius `r1` to a coaxial parallel disc of radius `r2` at distance `h`.
fn howell_coaxial_discs(r1: f64, r2: f64, h: f64) -> f64 {
    let (a, b) = (r1 / h, r2 / h);
    let x = 1.0 + (1.0 + b * b) / (a * a);
    0.5 * (x - (x * x - 4.0 * (b / a).powi(2)).sqrt())
}

/// From a differential area to a parallel coaxial disc of radius `r` at distance `h`.
fn howell_point_to_disc(r: f64, h: f64) -> f64 {
    r * r / (h * h + r * r)
}

// ---------------------------------------------------------------------------------------------
// Geometry.

/// A rectangle: corner `o`, edges `e1`, `e2`; its front is `e1 x e2` (counter-clockwise).
fn rect(o: Vec3, e1: Vec3, e2: Vec3) -> [Vec3; 4] {
    [o, o + e1, o + e1 + e2, o + e2]
}

/// A regular `k`-gon of the same area as the disc of radius `r` (so its form factors differ
/// from the disc's only by the shape, far below the tolerances), centre `c`, in the plane
/// spanned by `x` and `y`, front `x × y`.
fn disc(c: Vec3, x: Vec3, y: Vec3, r: f64, k: usize) -> Vec<Vec3> {
    let t = 2.0 * PI / k as f64;
    let rr = r * (2.0 * PI / (k as f64 * t.sin())).sqrt();
    (0..k)
        .map(|i| {
            let a = t * i as f64;
            c + x * (rr * a.cos()) as f32 + y * (rr * a.sin()) as f32
        })
        .collect()
}

/// A polygon as the triangles fanned from its centroid (the hemicube takes at most 4 vertices).
fn fan(poly: &[Vec3]) -> Vec<[Vec3; 3]> {
    let c = poly.iter().copied().sum::<Vec3>() / poly.len() as f32;
    (0..poly.len()).map(|k| [c, poly[k], poly[(k + 1) % poly.len()]]).collect()
}

/// Gauss-Legendre nodes and weights on [0, 1].
fn gauss(n: usize) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, 0.0); n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p1, mut p2) = (1.0, 0.0);
            for j in 1..=n {
                let p3 = p2;
                p2 = p1;
                p1 = ((2 * j - 1) as f64 * z * p2 - (j - 1) as f64 * p3) / j as f64;
            }
            dp = n as f64 * (z * p1 - p2) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        let w = 1.0 / ((1.0 - z * z) * dp * dp);
        out[i] = (0.5 * (1.0 - z), w);
        out[n - 1 - i] = (0.5 * (1.0 + z), w);
    }
    out
}

/// The area average over a parallelogram `o + u e1 + v e2` of `f(point)`, by `n x n` Gauss
/// points: a polygon-to-polygon form factor from a point-to-polygon one.
fn average_over(o: Vec3, e1: Vec3, e2: Vec3, n: usize, mut f: impl FnMut(Vec3) -> f64) -> f64 {
    let g = gauss(n);
    let mut s = 0.0;
    for &(u, wu) in &g {
        for &(v, wv) in &g {
            s += wu * wv * f(o + e1 * u as f32 + e2 * v as f32);
        }
    }
    s
}

/// Print one configuration's errors (run with --nocapture to see them).
fn report(what: &str, case: &str, exact: f64, analytic: f64, raycast: f64, hemicube: f64) {
    println!(
        "{what:<14} {case:<20} Howell {exact:.6}  analytic {:+.1e}  ray cast {:+.3}%  hemicube {:+.3}%",
        analytic / exact - 1.0,
        100.0 * (raycast / exact - 1.0),
        100.0 * (hemicube / exact - 1.0)
    );
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The hemicube form factor from `p` to the union of `polys`.
fn hemicube_to<P: PolygonList + ?Sized>(hc: &Hemicube, p: Vec3, n: Vec3, polys: &P) -> f64 {
    let mut s = hc.scratch();
    let mut out = vec![0f32; polys.len()];
    hc.form_factors(&mut s, p, n, polys, &mut out)
}

// ---------------------------------------------------------------------------------------------
// Against Howell.

/// Parallel opposed rectangles: receiver at z = 0 facing up, source at z = c facing down.
fn parallel_pair(a: f32, b: f32, c: f32) -> ([Vec3; 4], [Vec3; 4]) {
    (rect(Vec3::ZERO, Vec3::X * a, Vec3::Y * b), rect(Vec3::new(0.0, 0.0, c), Vec3::Y * b, Vec3::X * a))
}

#[test]
fn parallel_rectangles_match_howell() {
    let hc = Hemicube::new(512);
    for (a, b, c) in
        [(1.0f32, 1.0f32, 1.0f32), (2.0, 1.0, 0.5), (1.0, 3.0, 2.0), (0.5, 0.5, 2.0), (4.0, 4.0, 1.0)]
    {
        let exact = howell_parallel_rectangles(a as f64, b as f64, c as f64);
        let (recv, src) = parallel_pair(a, b, c);
        let f = formfactor::polygon_to_polygon(&recv, &src, 16);
        let r = raycast::polygon_to_polygon(&recv, &src, 256, 4096, 1, &Visibility::none());
        let h = average_over(Vec3::ZERO, Vec3::X * a, Vec3::Y * b, 8, |p| {
            hemicube_to(&hc, p, Vec3::Z, &[src][..])
        });
        report("parallel", &format!("{a}x{b} at {c}"), exact, f, r, h);
        assert!(rel(f, exact) < 1e-5, "analytic {a}x{b} at {c}: {f} vs {exact}");
        assert!(rel(r, exact) < 0.01, "ray cast {a}x{b} at {c}: {r} vs {exact}");
        assert!(rel(h, exact) < 0.02, "hemicube {a}x{b} at {c}: {h} vs {exact}");
        // Swapping the pair only trades the roles of a and b / the receiver: reciprocity.
        let back = formfactor::polygon_to_polygon(&src, &recv, 16);
        assert!(rel(back, exact) < 1e-5, "equal areas: F_ji = F_ij");
    }
}

#[test]
fn perpendicular_rectangles_sharing_an_edge_match_howell() {
    let hc = Hemicube::new(512);
    // Receiver in z = 0 over x in [0, w], y in [0, l], facing up; source in x = 0 over z in
    // [0, h], facing +x. They share the edge x = z = 0.
    for (l, w, h) in [(1.0f32, 1.0f32, 1.0f32), (2.0, 1.0, 0.5), (1.0, 0.5, 2.0), (0.5, 2.0, 1.0)] {
        let exact = howell_perpendicular_rectangles(l as f64, w as f64, h as f64);
        let recv = rect(Vec3::ZERO, Vec3::X * w, Vec3::Y * l);
        let src = rect(Vec3::ZERO, Vec3::Y * l, Vec3::Z * h);
        let f = formfactor::polygon_to_polygon(&recv, &src, 32);
        // Wallace's disc approximation underestimates where the source is closer to the receiver
        // point than the sample spacing, so along the shared edge the bias falls only as
        // N^(-1/2) (as the spacing sqrt(A_src / N)): this configuration needs far more
        // samples than the others, and more for larger sources.
        let ns = 65536 * (l * h).ceil() as u32;
        let r = raycast::polygon_to_polygon(&recv, &src, 256, ns, 2, &Visibility::none());
        let hcf = average_over(Vec3::ZERO, Vec3::X * w, Vec3::Y * l, 8, |p| {
            hemicube_to(&hc, p, Vec3::Z, &[src][..])
        });
        // The Gauss points avoid the shared edge, where the integrand is singular, so this
        // needs more of them than the others: compare with the analytic at the same points.
        let same = average_over(Vec3::ZERO, Vec3::X * w, Vec3::Y * l, 8, |p| {
            formfactor::point_to_polygon(p, Vec3::Z, &src)
        });
        report("perpendicular", &format!("l {l} w {w} h {h}"), exact, f, r, hcf / same * exact);
        assert!(rel(f, exact) < 1e-3, "analytic {l} {w} {h}: {f} vs {exact}");
        assert!(rel(r, exact) < 0.01, "ray cast {l} {w} {h}: {r} vs {exact}");
        assert!(rel(hcf, same) < 0.02, "hemicube {l} {w} {h}: {hcf} vs {same}");
        assert!(rel(same, exact) < 0.02, "8x8 Gauss points: {same} vs {exact}");
    }
}

#[test]
fn coaxial_discs_match_howell() {
    let hc = Hemicube::new(512);
    for (r1, r2, h) in [(1.0f64, 1.0f64, 1.0f64), (0.5, 1.0, 1.0), (1.0, 2.0, 0.5), (1.0, 0.5, 3.0)] {
        let exact = howell_coaxial_discs(r1, r2, h);
        let recv = disc(Vec3::ZERO, Vec3::X, Vec3::Y, r1, 96);
        let src = disc(Vec3::new(0.0, 0.0, h as f32), Vec3::Y, Vec3::X, r2, 96);
        let f = formfactor::polygon_to_polygon(&recv, &src, 6);
        let r = raycast::polygon_to_polygon(&recv, &src, 128, 16384, 3, &Visibility::none());
        // By symmetry the point form factor depends on the radius only: F = 2/r1^2 ∫ F(ρ) ρ dρ.
        let src_fan = fan(&src);
        let hcf: f64 = gauss(8)
            .iter()
            .map(|&(t, w)| {
                let rho = t * r1;
                2.0 * w * t * hemicube_to(&hc, Vec3::new(rho as f32, 0.0, 0.0), Vec3::Z, &src_fan[..])
            })
            .sum();
        report("coaxial discs", &format!("r1 {r1} r2 {r2} h {h}"), exact, f, r, hcf);
        assert!(rel(f, exact) < 1e-3, "analytic {r1} {r2} {h}: {f} vs {exact}");
        assert!(rel(r, exact) < 0.01, "ray cast {r1} {r2} {h}: {r} vs {exact}");
        assert!(rel(hcf, exact) < 0.02, "hemicube {r1} {r2} {h}: {hcf} vs {exact}");
    }
}

#[test]
fn differential_area_to_a_coaxial_disc_matches_howell() {
    let hc = Hemicube::new(512);
    for (r, h) in [(1.0f64, 1.0f64), (0.2, 1.0), (3.0, 0.5), (1.0, 4.0)] {
        let exact = howell_point_to_disc(r, h);
        let src = disc(Vec3::new(0.0, 0.0, h as f32), Vec3::Y, Vec3::X, r, 512);
        let f = formfactor::point_to_polygon(Vec3::ZERO, Vec3::Z, &src);
        let rc = raycast::point_to_polygon(Vec3::ZERO, Vec3::Z, &src, 65536, 5, &Visibility::none());
        let hf = hemicube_to(&hc, Vec3::ZERO, Vec3::Z, &fan(&src)[..]);
        report("point to disc", &format!("r {r} h {h}"), exact, f, rc, hf);
        assert!(rel(f, exact) < 1e-4, "analytic r {r} h {h}: {f} vs {exact}");
        assert!(rel(rc, exact) < 0.01, "ray cast r {r} h {h}: {rc} vs {exact}");
        assert!(rel(hf, exact) < 0.02, "hemicube r {r} h {h}: {hf} vs {exact}");
        // The same from a tilted receiver normal is smaller (cosine-weighted), never larger.
        let tilted = formfactor::point_to_polygon(Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0), &src);
        assert!(tilted < f);
    }
}

// ---------------------------------------------------------------------------------------------
// Reciprocity.

fn arb_vec(s: f32) -> impl Strategy<Value = Vec3> {
    (-s..s, -s..s, -s..s).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// A triangle or parallelogram with corner `o` and edges `e1`, `e2`.
fn polygon(o: Vec3, e1: Vec3, e2: Vec3, quad: bool) -> Vec<Vec3> {
    if quad { rect(o, e1, e2).to_vec() } else { vec![o, o + e1, o + e2] }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// A_i F_ij = A_j F_ji for random pairs in random orientations. With `face` each polygon is
    /// turned (by its winding) toward the other's centre, so the pair exchanges energy, though
    /// each may still be partly behind the other's plane (clipped); without, many pairs are
    /// back to back and both sides must then be zero.
    #[test]
    fn reciprocity_holds_for_random_polygon_pairs(
        o in arb_vec(0.3), e1 in arb_vec(0.5), e2 in arb_vec(0.5), q1 in any::<bool>(),
        dir in arb_vec(1.0), dist in 2.0f32..4.0, f1 in arb_vec(0.5), f2 in arb_vec(0.5), q2 in any::<bool>(),
        face in prop::bool::weighted(0.8),
    ) {
        prop_assume!(dir.length() > 0.3);
        let mut a = polygon(o, e1, e2, q1);
        let mut b = polygon(o + dir.normalize() * dist, f1, f2, q2);
        let (aa, ab) = (polygon_area(&a), polygon_area(&b));
        prop_assume!(aa > 0.02 && ab > 0.02);
        let centre = |p: &[Vec3]| p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let (ca, cb) = (centre(&a), centre(&b));
        if face {
            if formfactor::polygon_normal(&a).dot(cb - ca) < 0.0 {
                a.reverse();
            }
            if formfactor::polygon_normal(&b).dot(ca - cb) < 0.0 {
                b.reverse();
            }
        }
        let fab = formfactor::polygon_to_polygon(&a, &b, 16);
        let fba = formfactor::polygon_to_polygon(&b, &a, 16);
        prop_assert!((0.0..=1.0).contains(&fab) && (0.0..=1.0).contains(&fba));
        if face {
            prop_assert!(fab > 0.0 && fba > 0.0, "facing pair exchanges nothing: {} {}", fab, fba);
        }
        let (x, y) = (aa * fab, ab * fba);
        // The quadrature's error, not the identity's: where one polygon is partly behind the
        // other's plane the integrand has a kink, which 16 x 16 Gauss points resolve to ~1e-3.
        prop_assert!((x - y).abs() <= 3e-3 * x.max(y) + 1e-7, "A_i F_ij {} vs A_j F_ji {}", x, y);
    }
}

// ---------------------------------------------------------------------------------------------
// Closed box: every row sums to one.

/// The inside of the unit cube, each face split into `k x k` inward-facing quads; with
/// `floor_triangles` the floor's quads are split further into triangles (the list mixes both). Corners are computed
/// from their grid indices alone, so polygons that share a corner share it bit for bit (as
/// indexed meshes do), also across the cube's edges.
fn closed_box(k: usize, floor_triangles: bool) -> (Vec<[Vec3; 4]>, Vec<u8>) {
    let (mut v, mut c) = (Vec::new(), Vec::new());
    // (origin, e1, e2) with e1 x e2 pointing into the cube.
    let faces = [
        (Vec3::ZERO, Vec3::X, Vec3::Y), // floor z = 0, up
        (Vec3::Z, Vec3::Y, Vec3::X),    // ceiling z = 1, down
        (Vec3::ZERO, Vec3::Y, Vec3::Z), // x = 0, +x
        (Vec3::X, Vec3::Z, Vec3::Y),    // x = 1, -x
        (Vec3::ZERO, Vec3::Z, Vec3::X), // y = 0, +y
        (Vec3::Y, Vec3::X, Vec3::Z),    // y = 1, -y
    ];
    for (f, (o, e1, e2)) in faces.into_iter().enumerate() {
        let at = |i: usize, j: usize| o + e1 * (i as f32 / k as f32) + e2 * (j as f32 / k as f32);
        for i in 0..k {
            for j in 0..k {
                let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                if f == 0 && floor_triangles {
                    v.push([q[0], q[1], q[2], q[2]]);
                    v.push([q[0], q[2], q[3], q[3]]);
                    c.extend([3, 3]);
                } else {
                    v.push(q);
                    c.push(4);
                }
            }
        }
    }
    (v, c)
}

#[test]
fn rows_of_a_closed_box_sum_to_one() {
    let (verts, counts) = closed_box(3, true);
    let polys = MixedPolygons { vertices: &verts, counts: &counts };
    let poly = |i: usize| &verts[i][..counts[i] as usize];
    let vis = Visibility::from_polygons(&polys);
    let hc = Hemicube::new(128);
    let mut scratch = hc.scratch();
    let mut out = vec![0f32; polys.len()];
    let fine = Hemicube::new(512);
    let mut fine_scratch = fine.scratch();
    let mut fine_out = vec![0f32; polys.len()];
    let interior = [
        (Vec3::new(0.3, 0.6, 0.45), Vec3::new(0.2, -0.5, 0.8)),
        (Vec3::new(0.8, 0.15, 0.7), Vec3::new(-1.0, 0.0, 0.0)),
    ];
    // Face centres (inward normals), and a floor point near a corner.
    let on_faces = [
        (Vec3::new(0.5, 0.5, 0.0), Vec3::Z),
        (Vec3::new(0.5, 0.5, 1.0), Vec3::NEG_Z),
        (Vec3::new(0.0, 0.5, 0.5), Vec3::X),
        (Vec3::new(1.0, 0.5, 0.5), Vec3::NEG_X),
        (Vec3::new(0.5, 0.0, 0.5), Vec3::Y),
        (Vec3::new(0.5, 1.0, 0.5), Vec3::NEG_Y),
        (Vec3::new(0.07, 0.11, 0.0), Vec3::Z),
    ];
    for (p, n) in interior.into_iter().chain(on_faces) {
        let total = hc.form_factors(&mut scratch, p, n, &polys, &mut out);
        assert!((total - 1.0).abs() < 1e-5, "hemicube row at {p} sums to {total}");
        let f32_sum: f64 = out.iter().map(|&f| f as f64).sum();
        assert!((f32_sum - 1.0).abs() < 1e-4);
        let mut exact_sum = 0.0;
        let mut ray_sum = 0.0;
        // Per polygon, the 512 hemicube against the exact value: no blockers in a convex box,
        // so only its aliasing (about a pixel along each edge) separates them.
        let fine_total = fine.form_factors(&mut fine_scratch, p, n, &polys, &mut fine_out);
        assert!((fine_total - 1.0).abs() < 1e-5);
        let mut worst = 0f64;
        for (i, &h) in fine_out.iter().enumerate() {
            let exact = formfactor::point_to_polygon(p, n, poly(i));
            exact_sum += exact;
            let err = (h as f64 - exact).abs();
            assert!(err < 0.03 * exact + 1e-4, "polygon {i} from {p}: hemicube {h} vs {exact}");
            worst = worst.max(err / exact.max(1e-3));
            // The box's own walls are the occluders: the end margins must keep them from
            // shadowing the rays that start and end on them.
            ray_sum += raycast::point_to_polygon(p, n, poly(i), 1024, i as u64, &vis);
        }
        assert!((exact_sum - 1.0).abs() < 1e-9, "analytic row at {p} sums to {exact_sum}");
        assert!((ray_sum - 1.0).abs() < 0.01, "ray-cast row at {p} sums to {ray_sum}");
        println!(
            "closed box from {p}: hemicube 128 row {total:.7}, hemicube 512 worst polygon {:.2}%, analytic row {exact_sum:.12}, ray-cast row {ray_sum:.5}",
            100.0 * worst
        );
    }
    // Element to element: a floor element's row by the analytic area average.
    let row: f64 = (0..polys.len()).map(|j| formfactor::polygon_to_polygon(poly(0), poly(j), 24)).sum();
    println!("closed box: analytic row of a floor element {row:.7}");
    assert!((row - 1.0).abs() < 1e-3, "analytic element row sums to {row}");
}

// ---------------------------------------------------------------------------------------------
// Occlusion.

/// Unit squares at z = 0 (up) and z = 1 (down), and a blocker at z = 1/2.
fn blocked_pair(blocker: [Vec3; 4]) -> ([Vec3; 4], [Vec3; 4], Visibility) {
    let (recv, src) = parallel_pair(1.0, 1.0, 1.0);
    (recv, src, Visibility::from_polygons(&[blocker][..]))
}

#[test]
fn a_blocker_covering_the_whole_view_gives_zero() {
    let blocker = rect(Vec3::new(-2.0, -2.0, 0.5), Vec3::Y * 5.0, Vec3::X * 5.0);
    let (recv, src, vis) = blocked_pair(blocker);
    let open = raycast::polygon_to_polygon(&recv, &src, 16, 64, 0, &Visibility::none());
    assert!(open > 0.19);
    assert_eq!(raycast::polygon_to_polygon(&recv, &src, 16, 64, 0, &vis), 0.0);
    let hc = Hemicube::new(64);
    let mut s = hc.scratch();
    for p in [Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.01, 0.99, 0.0)] {
        let mut out = [0f32; 2];
        hc.form_factors(&mut s, p, Vec3::Z, &[src, blocker][..], &mut out);
        assert_eq!(out[0], 0.0, "hidden source");
        assert!(out[1] > 0.9, "the blocker takes (nearly all of) the view");
        assert_eq!(analytic_visible(p, Vec3::Z, &src, &vis, 64), 0.0);
        assert!(analytic::point_to_polygon(p, Vec3::Z, &src) > 0.1);
    }
}

#[test]
fn a_half_blocker_removes_what_it_hides() {
    // A wide blocker at z = 1/2 over x < 1/2: from (px, py, 0) the source is visible exactly
    // where x > 1 - px (the segment to (x, y, 1) crosses z = 1/2 at (px + x) / 2).
    let blocker = rect(Vec3::new(-10.0, -10.0, 0.5), Vec3::Y * 20.0, Vec3::X * 10.5);
    let (recv, src, vis) = blocked_pair(blocker);
    let visible_part = |p: Vec3| {
        let x0 = (1.0 - p.x).clamp(0.0, 1.0);
        rect(Vec3::new(x0, 0.0, 1.0), Vec3::Y, Vec3::X * (1.0 - x0))
    };
    let expected_point = |p: Vec3| formfactor::point_to_polygon(p, Vec3::Z, &visible_part(p));
    let expected = average_over(Vec3::ZERO, Vec3::X, Vec3::Y, 16, expected_point);
    let open = howell_parallel_rectangles(1.0, 1.0, 1.0);
    assert!(expected > 0.2 * open && expected < 0.8 * open, "{expected} of {open}");

    let rc = raycast::polygon_to_polygon(&recv, &src, 256, 256, 7, &vis);
    println!(
        "half blocker: expected {expected:.6} (open {open:.6}), ray cast {:+.3}%",
        100.0 * (rc / expected - 1.0)
    );
    assert!(rel(rc, expected) < 0.01, "ray cast {rc} vs {expected}");

    let hc = Hemicube::new(256);
    let mut s = hc.scratch();
    let mut out = [0f32; 2];
    for p in [Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.3, 0.2, 0.0), Vec3::new(0.8, 0.6, 0.0)] {
        hc.form_factors(&mut s, p, Vec3::Z, &[src, blocker][..], &mut out);
        let e = expected_point(p);
        println!(
            "half blocker at {p}: expected {e:.6}, hemicube 256 {:+.3}%",
            100.0 * (out[0] as f64 / e - 1.0)
        );
        assert!(rel(out[0] as f64, e) < 0.02, "hemicube at {p}: {} vs {e}", out[0]);
        let r = raycast::point_to_polygon(p, Vec3::Z, &src, 4096, 9, &vis);
        assert!(rel(r, e) < 0.01, "ray cast at {p}: {r} vs {e}");
    }
    // From the centre the visible half carries exactly half of the form factor, so the
    // analytic value times the unoccluded fraction of shadow rays is exact there too.
    let c = Vec3::new(0.5, 0.5, 0.0);
    let av = analytic_visible(c, Vec3::Z, &src, &vis, 256);
    let full = formfactor::point_to_polygon(c, Vec3::Z, &src);
    println!(
        "half blocker at the centre: analytic with visibility {av:.6}, half the open value {:.6}",
        0.5 * full
    );
    assert!(rel(av, 0.5 * full) < 0.01, "analytic with visibility {av} vs {}", 0.5 * full);
    assert!(rel(av, expected_point(c)) < 0.01);
    hc.form_factors(&mut s, c, Vec3::Z, &[src, blocker][..], &mut out);
    assert!(rel(av, out[0] as f64) < 0.02, "analytic with visibility {av} vs hemicube {}", out[0]);
}

// ---------------------------------------------------------------------------------------------
// Aliasing and speed.

#[test]
fn aliasing_report_converges_away_from_the_aliasing_regime() {
    let rows = aliasing_report();
    assert_eq!(rows.len(), 4 * formfactor::ALIASING_RESOLUTIONS.len());
    for r in &rows {
        println!(
            "{:<28} {:>4}: exact {:.6} hemicube {:.6} error {:+.3}%",
            r.case,
            r.resolution,
            r.exact,
            r.hemicube,
            100.0 * r.relative_error
        );
        assert!(r.exact > 0.0 && r.hemicube >= 0.0);
        if r.case.starts_with("opposed") && r.resolution >= 128 {
            assert!(r.relative_error.abs() < 0.01, "{r:?}");
        }
        if r.resolution == 512 {
            assert!(r.relative_error.abs() < 0.05, "{r:?}");
        }
    }
    // The grazing patch is far worse at low resolution than at high.
    let grazing: Vec<f64> =
        rows.iter().filter(|r| r.case.starts_with("grazing")).map(|r| r.relative_error.abs()).collect();
    assert!(grazing[0] > 4.0 * grazing[5], "{grazing:?}");
}

#[test]
fn hemicube_over_ten_thousand_quads_timing() {
    let (quads, _) = closed_box(41, false);
    let polys = &quads[..];
    assert!(polys.len() > 10_000);
    let hc = Hemicube::new(128);
    let mut scratch = hc.scratch();
    let mut out = vec![0f32; polys.len()];
    hc.form_factors(&mut scratch, Vec3::new(0.5, 0.5, 0.0), Vec3::Z, polys, &mut out);
    let points: Vec<(Vec3, Vec3)> = (0..40)
        .map(|i| {
            let t = (i as f32 + 0.5) / 40.0;
            match i % 3 {
                0 => (Vec3::new(t, 1.0 - t * 0.7, 0.0), Vec3::Z),
                1 => (Vec3::new(0.0, t, 0.3 + 0.5 * t), Vec3::X),
                _ => (Vec3::new(1.0 - t, 0.4, 1.0), Vec3::NEG_Z),
            }
        })
        .collect();
    let start = Instant::now();
    for &(p, n) in &points {
        let total = hc.form_factors(&mut scratch, p, n, polys, &mut out);
        assert!((total - 1.0).abs() < 1e-5, "row at {p} sums to {total}");
    }
    let per = start.elapsed().as_secs_f64() / points.len() as f64;
    println!(
        "hemicube 128 over {} quads: {:.3} ms per hemicube (test profile, opt-level 2)",
        polys.len(),
        per * 1e3
    );
}
