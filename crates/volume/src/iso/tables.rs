//! The marching cubes case tables, derived in code by a topological rule (see the
//! [module documentation](super) for the method) and built once by [`tables`].
//!
//! A *configuration* is a corner sign mask (bit `c` set when corner `c` is at or above the
//! isovalue, "inside") together with a decision for each ambiguous face of that mask
//! (whether the face joins its two inside corners). It fixes the closed *loops* that the
//! isosurface draws on the cube's boundary. A configuration whose inside or outside corners
//! might also be joined through the cube's interior carries a few *interior tests*; each
//! outcome of those tests has its own triangulation ([`Resolved`]).
//!
//! Triangles use local vertex ids: `0..12` are the edges of the cube (one vertex where the
//! isosurface crosses the edge), `12 + k` is the `k`-th interior vertex of the triangulation,
//! placed at the mean of the edge vertices listed in `centers[k]` (a bit set of edges).

use std::sync::OnceLock;

use super::cube::{edge_corners, edge_midpoint, face_corners, face_edges, share_face};

/// The z-edges of the cube in cyclic order around the z axis: at (x, y) = (0, 0), (1, 0),
/// (1, 1), (0, 1). A z-slice of the cube is a square with these edges as its corners.
const SLICE_EDGES: [usize; 4] = [8, 9, 11, 10];

/// Triangulations with more than this many loop vertices get an interior vertex.
const MAX_DP_LOOP: usize = 6;

/// One resolved triangulation as stored for the extractor.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Entry {
    pub tri_start: u32,
    pub tri_len: u16,
    pub n_centers: u8,
    pub tunnels: u8,
    pub center_start: u32,
}

/// Per sign mask: ambiguous faces, crossed edges, first configuration.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MaskInfo {
    /// Bit `f` set when face `f` is ambiguous (its inside corners are diagonal).
    pub amb: u8,
    /// Bit `e` set when edge `e` is crossed.
    pub crossed: u16,
    /// True when the mask has one configuration and no interior test: `direct` is its entry.
    pub simple: bool,
    pub config_base: u32,
    pub direct: Entry,
}

/// [`Step::len`] of a mask that is not plain.
pub(crate) const NOT_PLAIN: u8 = u8::MAX;

/// What the extractor does at a cube of one sign mask, in one cache line: how the mask
/// advances the running vertex ids of the cube's edges, and, for a *plain* mask (no
/// ambiguous face, no interior test, no interior vertex, at most four triangles: the case
/// of almost every cube), its triangles.
///
/// The extractor keeps, for the twelve edges of the current cube, the id that each would
/// have if crossed, `next`; edges `4 + 2i` and `5 + 2i` (the y- and z-edges at `x` and at
/// `x + 1`) are in the same row of edges, so they share one running count. The cube's ids are
/// `next + (inc & ODD)` (an edge at `x + 1` comes after its partner at `x` when that one is
/// crossed) and the next cube's running ids are `next + inc`, with `inc` below.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(crate) struct Step {
    /// For edges 0 to 3, 1 when crossed; for edges `4 + 2i` and `5 + 2i`, both 1 when edge
    /// `4 + 2i` is crossed.
    pub inc: [u32; 12],
    /// A plain mask's triangles in local edge ids, padded to four with `[0, 0, 0]`.
    pub tris: [[u8; 3]; 4],
    /// A plain mask's number of triangles, or [`NOT_PLAIN`].
    pub len: u8,
}

/// Which of [`Step::inc`] the cube's own ids add: the edges at `x + 1`.
pub(crate) const STEP_ODD: [u32; 12] = [0, 0, 0, 0, 0, !0, 0, !0, 0, !0, 0, !0];

/// An interior test: are the corners of sign `positive` on slice edges `j` and `k`
/// (diagonal in every z-slice) joined inside some slice of the cube?
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct InteriorTest {
    pub j: u8,
    pub k: u8,
    pub l: u8,
    pub m: u8,
    pub positive: bool,
}

#[derive(Clone, Debug, Default)]
pub(crate) struct ConfigRt {
    pub tests: Vec<InteriorTest>,
    /// One entry per outcome of the tests (bit `i` set when test `i` joins its corners).
    pub outcomes: Vec<Entry>,
}

/// One outcome of a configuration: how its loops group into connected pieces of surface,
/// and the triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// Loop indices of each connected piece: one loop is a disk, two a tube (tunnel).
    pub groups: Vec<Vec<usize>>,
    /// Triangles in local vertex ids (edges `0..12`, interior vertices `12..`), wound
    /// counter-clockwise seen from the outside (below-isovalue) side.
    pub triangles: Vec<[u8; 3]>,
    /// For each interior vertex, the edges (a bit set) whose vertices it is the mean of.
    pub centers: Vec<u16>,
    /// True when a piece had to be approximated (a piece with more than two loops, or a
    /// tube with no valid triangulation): never the case for outcomes that trilinear data
    /// can produce.
    pub fallback: bool,
}

/// A configuration: a sign mask and the decisions on its ambiguous faces.
#[derive(Clone, Debug, PartialEq)]
pub struct Configuration {
    /// Corner signs: bit `c` set when corner `c` is at or above the isovalue.
    pub mask: u8,
    /// Bit `f` set when ambiguous face `f` joins its two inside corners.
    pub joined: u8,
    /// The loops on the cube's boundary, as cycles of crossed edges, oriented so that the
    /// inside corners are on the right seen from outside the cube.
    pub loops: Vec<Vec<u8>>,
    /// For each loop, one inside and one outside corner next to it on the boundary.
    pub loop_corners: Vec<(u8, u8)>,
    /// The number of interior tests (0 to 4); `outcomes` has `2^tests` entries.
    pub tests: usize,
    pub outcomes: Vec<Resolved>,
}

/// The derived tables.
pub struct Tables {
    pub(crate) masks: [MaskInfo; 256],
    pub(crate) configs: Vec<ConfigRt>,
    pub(crate) tris: Vec<[u8; 3]>,
    pub(crate) centers: Vec<u16>,
    pub(crate) face_c: [[u8; 4]; 6],
    /// [`Step`]s by mask, with the triangles as in `tris` (index 0) and with their last two
    /// vertices swapped (index 1, for transforms that flip orientation).
    pub(crate) steps: Box<[[Step; 256]; 2]>,
    info: Vec<Configuration>,
}

/// The tables, built on first use.
pub fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(build_tables)
}

/// Whether face `f` (corners `fc`) is ambiguous for `mask`: inside corners diagonal.
fn face_ambiguous(mask: u8, fc: [usize; 4]) -> bool {
    let s = fc.map(|c| mask >> c & 1);
    s[0] == s[2] && s[1] == s[3] && s[0] != s[1]
}

/// Builds all tables (the work behind [`tables`]).
pub fn build_tables() -> Tables {
    let face_c: [[usize; 4]; 6] = std::array::from_fn(face_corners);
    let mut b = Builder::default();
    let mut masks = [MaskInfo::default(); 256];
    let mut configs = Vec::new();
    let mut info = Vec::new();
    for mask in 0..=255u8 {
        let amb_faces: Vec<usize> = (0..6).filter(|&f| face_ambiguous(mask, face_c[f])).collect();
        let crossed = (0..12).fold(0u16, |acc, e| {
            let [c0, c1] = edge_corners(e);
            if (mask >> c0 & 1) != (mask >> c1 & 1) { acc | (1 << e) } else { acc }
        });
        let base = configs.len() as u32;
        for combo in 0..(1u32 << amb_faces.len()) {
            let joined = amb_faces
                .iter()
                .enumerate()
                .filter(|(i, _)| combo >> i & 1 == 1)
                .fold(0u8, |m, (_, &f)| m | 1 << f);
            let (rt, inf) = b.config(mask, joined);
            configs.push(rt);
            info.push(inf);
        }
        let amb = amb_faces.iter().fold(0u8, |m, &f| m | 1 << f);
        let simple = amb == 0 && configs[base as usize].tests.is_empty();
        let direct = configs[base as usize].outcomes[0];
        masks[mask as usize] = MaskInfo { amb, crossed, simple, config_base: base, direct };
    }
    let steps = Box::new([false, true].map(|flip| std::array::from_fn(|m| step(&masks[m], &b.tris, flip))));
    Tables {
        masks,
        configs,
        tris: b.tris,
        centers: b.centers,
        face_c: face_c.map(|f| f.map(|c| c as u8)),
        steps,
        info,
    }
}

fn step(mi: &MaskInfo, tris: &[[u8; 3]], flip: bool) -> Step {
    let bit = |e: usize| (mi.crossed >> e & 1) as u32;
    let inc = std::array::from_fn(|e| if e < 4 { bit(e) } else { bit(e & !1) });
    let d = mi.direct;
    let plain = mi.simple && d.n_centers == 0 && d.tunnels == 0 && d.tri_len <= 4;
    let mut s = Step { inc, tris: [[0; 3]; 4], len: NOT_PLAIN };
    if plain {
        for (dst, t) in s.tris.iter_mut().zip(&tris[d.tri_start as usize..][..d.tri_len as usize]) {
            *dst = if flip { [t[0], t[2], t[1]] } else { *t };
        }
        s.len = d.tri_len as u8;
    }
    s
}

impl Tables {
    /// Every configuration, ordered by mask and then by the decisions on the mask's
    /// ambiguous faces (bit `i` of the position within the mask = the `i`-th ambiguous face
    /// in increasing order joins its inside corners).
    pub fn configurations(&self) -> &[Configuration] {
        &self.info
    }

    /// The ambiguous faces of `mask` (a bit set).
    pub fn ambiguous_faces(&self, mask: u8) -> u8 {
        self.masks[mask as usize].amb
    }

    /// The crossed edges of `mask` (a bit set).
    pub fn crossed_edges(&self, mask: u8) -> u16 {
        self.masks[mask as usize].crossed
    }

    /// The configuration `mask` takes for corner values `d` (value minus isovalue, so that
    /// corner `c` is inside when `d[c] >= 0`, which must agree with `mask`), and the
    /// outcome of its interior tests: the index into [`configurations`](Self::configurations)
    /// and into that configuration's `outcomes`.
    pub fn classify(&self, mask: u8, d: &[f64; 8]) -> (usize, usize) {
        let ci = self.config_index(mask, d);
        let outcome = self.outcome(&self.configs[ci], d);
        (ci, outcome)
    }

    /// Index of the configuration of `mask` for corner values `d` (asymptotic decider on
    /// each ambiguous face).
    #[inline]
    pub(crate) fn config_index(&self, mask: u8, d: &[f64; 8]) -> usize {
        let mi = &self.masks[mask as usize];
        let mut amb = mi.amb;
        let mut combo = 0usize;
        let mut bit = 0;
        while amb != 0 {
            let f = amb.trailing_zeros() as usize;
            amb &= amb - 1;
            if face_joined(mask, self.face_c[f], d) {
                combo |= 1 << bit;
            }
            bit += 1;
        }
        mi.config_base as usize + combo
    }

    /// The outcome of a configuration's interior tests for corner values `d`.
    #[inline]
    pub(crate) fn outcome(&self, c: &ConfigRt, d: &[f64; 8]) -> usize {
        c.tests.iter().enumerate().fold(0, |o, (i, t)| if interior_joined(d, t) { o | 1 << i } else { o })
    }
}

/// The asymptotic decider on a face: true when its two inside corners are joined, that is
/// when the bilinear saddle value is at or above the isovalue. For corner values `d` (minus
/// the isovalue) around the face, that is when the product of the inside diagonal is at
/// least the product of the outside diagonal. Both cubes sharing the face compute the same
/// products from the same samples, so they always agree.
#[inline]
pub(crate) fn face_joined(mask: u8, fc: [u8; 4], d: &[f64; 8]) -> bool {
    let p02 = d[fc[0] as usize] * d[fc[2] as usize];
    let p13 = d[fc[1] as usize] * d[fc[3] as usize];
    if mask >> fc[0] & 1 == 1 { p02 >= p13 } else { p13 >= p02 }
}

/// The closed parameter interval `[lo, hi]` of `t` in `[0, 1]` where `a + (b - a) t` has
/// the given sign (`>= 0` inside, `< 0` outside, closure taken), or `None`.
#[inline]
fn sign_interval(a: f64, b: f64, positive: bool) -> Option<(f64, f64)> {
    let (pa, pb) = if positive { (a >= 0.0, b >= 0.0) } else { (a < 0.0, b < 0.0) };
    match (pa, pb) {
        (true, true) => Some((0.0, 1.0)),
        (false, false) => None,
        (true, false) => Some((0.0, a / (a - b))),
        (false, true) => Some((a / (a - b), 1.0)),
    }
}

/// The interior test. In the slice `z = t` the cube is a bilinear square whose corners lie on
/// the four z-edges and vary linearly with `t`. Two diagonal slice corners `j`, `k` of one
/// sign whose other two corners have the other sign are joined in that slice when
/// `D(t) = e_j e_k - e_l e_m` is positive (the asymptotic decider again). `D` is quadratic in
/// `t`; on the interval where both `j` and `k` have the sign, its maximum is either at an
/// end (a face, or a point where `j` or `k` changes sign: both already accounted for by the
/// connections on the cube's boundary) or at the vertex of the parabola. So the corners are
/// joined through the interior exactly when the vertex lies strictly inside that interval
/// and `D` is positive there.
#[inline]
pub(crate) fn interior_joined(d: &[f64; 8], t: &InteriorTest) -> bool {
    let ends = |e: u8| {
        let [c0, c1] = edge_corners(e as usize);
        (d[c0], d[c1])
    };
    let (aj, bj) = ends(t.j);
    let (ak, bk) = ends(t.k);
    let (al, bl) = ends(t.l);
    let (am, bm) = ends(t.m);
    let Some((lo_j, hi_j)) = sign_interval(aj, bj, t.positive) else { return false };
    let Some((lo_k, hi_k)) = sign_interval(ak, bk, t.positive) else { return false };
    let (lo, hi) = (lo_j.max(lo_k), hi_j.min(hi_k));
    if lo >= hi {
        return false;
    }
    let (dj, dk, dl, dm) = (bj - aj, bk - ak, bl - al, bm - am);
    let alpha = dj * dk - dl * dm;
    if alpha >= 0.0 {
        return false;
    }
    let beta = aj * dk + ak * dj - al * dm - am * dl;
    let s = -beta / (2.0 * alpha);
    if !(s > lo && s < hi) {
        return false;
    }
    let e = |a: f64, d: f64| a + d * s;
    let delta = e(aj, dj) * e(ak, dk) - e(al, dl) * e(am, dm);
    if t.positive { delta >= 0.0 } else { delta > 0.0 }
}

/// Union-find on the eight corners.
#[derive(Clone, Copy)]
struct Corners([u8; 8]);

impl Corners {
    fn new() -> Self {
        Corners(std::array::from_fn(|i| i as u8))
    }
    fn find(&self, mut c: usize) -> usize {
        while self.0[c] as usize != c {
            c = self.0[c] as usize;
        }
        c
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb) as u8;
        }
    }
}

#[derive(Default)]
struct Builder {
    tris: Vec<[u8; 3]>,
    centers: Vec<u16>,
}

impl Builder {
    fn config(&mut self, mask: u8, joined: u8) -> (ConfigRt, Configuration) {
        let inside = |c: usize| mask >> c & 1 == 1;
        // 1. Segments on each face (marching squares with the face's decision), directed so
        //    that the inside corners are on the right seen from outside.
        let mut next = [usize::MAX; 12];
        let mut seg_corners = [(0u8, 0u8); 12];
        let mut boundary = Corners::new();
        for f in 0..6 {
            let fc = face_corners(f);
            let fe = face_edges(f);
            let amb = face_ambiguous(mask, fc);
            let join = amb && joined >> f & 1 == 1;
            for k in 0..4 {
                let (c, n) = (fc[k], fc[(k + 1) % 4]);
                if inside(c) == inside(n) {
                    boundary.union(c, n);
                }
                if inside(c) || !inside(n) {
                    continue;
                }
                let end = if join {
                    fe[(k + 3) % 4]
                } else {
                    let mut j = k + 1;
                    while inside(fc[(j + 1) % 4]) {
                        j += 1;
                    }
                    fe[j % 4]
                };
                next[fe[k]] = end;
                seg_corners[fe[k]] = (n as u8, c as u8);
            }
            if amb {
                let (p, q) = if inside(fc[0]) {
                    ((fc[0], fc[2]), (fc[1], fc[3]))
                } else {
                    ((fc[1], fc[3]), (fc[0], fc[2]))
                };
                if join {
                    boundary.union(p.0, p.1);
                } else {
                    boundary.union(q.0, q.1);
                }
            }
        }
        // 2. Chain the segments into loops.
        let mut loops: Vec<Vec<u8>> = Vec::new();
        let mut seen = 0u16;
        for e in 0..12 {
            if next[e] == usize::MAX || seen >> e & 1 == 1 {
                continue;
            }
            let mut lp = Vec::new();
            let mut cur = e;
            while seen >> cur & 1 == 0 {
                seen |= 1 << cur;
                lp.push(cur as u8);
                cur = next[cur];
            }
            assert_eq!(cur, e, "segments chain into closed loops");
            loops.push(lp);
        }
        let loop_corners: Vec<(u8, u8)> = loops.iter().map(|l| seg_corners[l[0] as usize]).collect();
        // 3. Interior tests that could join two boundary classes.
        let mut tests = Vec::new();
        if loops.len() >= 2 {
            for (j, k, l, m) in [(0, 2, 1, 3), (1, 3, 0, 2)] {
                let (j, k, l, m) = (SLICE_EDGES[j], SLICE_EDGES[k], SLICE_EDGES[l], SLICE_EDGES[m]);
                for positive in [true, false] {
                    let corner_of = |e: usize| edge_corners(e).into_iter().find(|&c| inside(c) == positive);
                    if let (Some(cj), Some(ck)) = (corner_of(j), corner_of(k))
                        && boundary.find(cj) != boundary.find(ck)
                    {
                        tests.push(InteriorTest { j: j as u8, k: k as u8, l: l as u8, m: m as u8, positive });
                    }
                }
            }
        }
        // 4. One triangulation per outcome.
        let mut rt = ConfigRt { tests: tests.clone(), outcomes: Vec::new() };
        let mut outcomes = Vec::new();
        for o in 0..(1usize << tests.len()) {
            let mut uf = boundary;
            for (i, t) in tests.iter().enumerate() {
                if o >> i & 1 == 1 {
                    let corner_of = |e: u8| {
                        edge_corners(e as usize).into_iter().find(|&c| inside(c) == t.positive).unwrap()
                    };
                    uf.union(corner_of(t.j), corner_of(t.k));
                }
            }
            // Loops bound the same piece of surface exactly when they separate the same
            // inside region from the same outside region.
            let mut groups: Vec<Vec<usize>> = Vec::new();
            let mut keys: Vec<(usize, usize)> = Vec::new();
            for (i, &(p, n)) in loop_corners.iter().enumerate() {
                let key = (uf.find(p as usize), uf.find(n as usize));
                match keys.iter().position(|&k| k == key) {
                    Some(g) => groups[g].push(i),
                    None => {
                        keys.push(key);
                        groups.push(vec![i]);
                    }
                }
            }
            let resolved = triangulate(&loops, groups);
            let entry = Entry {
                tri_start: self.tris.len() as u32,
                tri_len: resolved.triangles.len() as u16,
                n_centers: resolved.centers.len() as u8,
                tunnels: resolved.groups.iter().filter(|g| g.len() == 2).count() as u8,
                center_start: self.centers.len() as u32,
            };
            self.tris.extend_from_slice(&resolved.triangles);
            self.centers.extend_from_slice(&resolved.centers);
            rt.outcomes.push(entry);
            outcomes.push(resolved);
        }
        let info = Configuration { mask, joined, loops, loop_corners, tests: tests.len(), outcomes };
        (rt, info)
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let (u, v) = (sub(b, a), sub(c, a));
    let x = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Positions of local vertices for choosing triangulations: edge midpoints, and interior
/// vertices at the mean of their edges' midpoints.
struct Points(Vec<[f64; 3]>);

impl Points {
    fn new(centers: &[u16]) -> Points {
        let mut p: Vec<[f64; 3]> = (0..12).map(edge_midpoint).collect();
        for &m in centers {
            let es: Vec<usize> = (0..12).filter(|e| m >> e & 1 == 1).collect();
            let mut c = [0.0; 3];
            for &e in &es {
                for i in 0..3 {
                    c[i] += p[e][i] / es.len() as f64;
                }
            }
            p.push(c);
        }
        Points(p)
    }

    /// Cost of a triangle: its area, and a little for its edge lengths, to break ties
    /// between triangulations of planar polygons towards short diagonals.
    fn cost(&self, a: u8, b: u8, c: u8) -> f64 {
        let (p, q, r) = (self.0[a as usize], self.0[b as usize], self.0[c as usize]);
        tri_area(p, q, r) + 1e-3 * (dist2(p, q) + dist2(q, r) + dist2(r, p))
    }
}

/// True when local vertices `a` and `b` may be joined by a triangle edge that is not a loop
/// segment: not both on one face of the cube (a neighbouring cube could make the same edge).
fn chord_ok(a: u8, b: u8) -> bool {
    a >= 12 || b >= 12 || !share_face(a as usize, b as usize)
}

/// Triangulates each group of loops: a disk for one loop, a tube for two.
fn triangulate(loops: &[Vec<u8>], groups: Vec<Vec<usize>>) -> Resolved {
    let mut out =
        Resolved { groups: Vec::new(), triangles: Vec::new(), centers: Vec::new(), fallback: false };
    for g in groups {
        match g.len() {
            1 => disk(&loops[g[0]], &mut out),
            2 => tube(&loops[g[0]], &loops[g[1]], &mut out),
            _ => {
                out.fallback = true;
                for &i in &g {
                    disk(&loops[i], &mut out);
                }
            }
        }
        out.groups.push(g);
    }
    out
}

/// A disk bounded by `lp`: the cheapest triangulation whose diagonals all cross the cube's
/// interior, or a fan around an interior vertex when there is none or the loop is long.
fn disk(lp: &[u8], out: &mut Resolved) {
    let n = lp.len();
    if n <= MAX_DP_LOOP
        && let Some(t) = polygon_dp(lp, &Points::new(&out.centers))
    {
        out.triangles.extend(t);
        return;
    }
    let c = (12 + out.centers.len()) as u8;
    out.centers.push(lp.iter().fold(0u16, |m, &e| m | 1 << e));
    for i in 0..n {
        out.triangles.push([lp[i], lp[(i + 1) % n], c]);
    }
}

fn polygon_dp(lp: &[u8], pts: &Points) -> Option<Vec<[u8; 3]>> {
    let n = lp.len();
    let side = |i: usize, j: usize| j == i + 1 || (i == 0 && j == n - 1);
    let ok = |i: usize, j: usize| side(i, j) || chord_ok(lp[i], lp[j]);
    let mut cost = vec![vec![f64::INFINITY; n]; n];
    let mut split = vec![vec![usize::MAX; n]; n];
    for i in 0..n - 1 {
        cost[i][i + 1] = 0.0;
    }
    for len in 2..n {
        for i in 0..n - len {
            let j = i + len;
            if !ok(i, j) {
                continue;
            }
            for k in i + 1..j {
                let c = cost[i][k] + cost[k][j] + pts.cost(lp[i], lp[k], lp[j]);
                if c < cost[i][j] {
                    cost[i][j] = c;
                    split[i][j] = k;
                }
            }
        }
    }
    if !cost[0][n - 1].is_finite() {
        return None;
    }
    let mut tris = Vec::new();
    let mut stack = vec![(0, n - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let k = split[i][j];
        tris.push([lp[i], lp[k], lp[j]]);
        stack.push((i, k));
        stack.push((k, j));
    }
    Some(tris)
}

/// A tube joining loops `a` and `b`: a band of triangles between them when one exists
/// whose rungs all cross the cube's interior; otherwise two bands through a ring of three
/// interior vertices, each the mean of an arc of `a` and the facing arc of `b`.
fn tube(a: &[u8], b: &[u8], out: &mut Resolved) {
    if let Some((_, t)) = band(a, b, &Points::new(&out.centers)) {
        out.triangles.extend(t);
        return;
    }
    let (n, m) = (a.len(), b.len());
    let arc = |len: usize, k: usize| (k * len / 3)..((k + 1) * len / 3);
    let base = out.centers.len();
    let mut best: Option<(f64, [u16; 3], Vec<[u8; 3]>)> = None;
    // Arcs of `a` from its first vertex; every start of the arcs of `b`.
    for j0 in 0..m {
        // Ring vertex k: arc k of b (forward from j0) with the facing arc of a (a runs the
        // other way round the tube). The ring is oriented like b.
        let ring: [u16; 3] = std::array::from_fn(|k| {
            let bs = arc(m, k).fold(0u16, |s, j| s | 1 << b[(j0 + j) % m]);
            arc(n, k).fold(bs, |s, j| s | 1 << a[(n - j) % n])
        });
        let mut centers = out.centers.clone();
        centers.extend_from_slice(&ring);
        let pts = Points::new(&centers);
        let r: Vec<u8> = (0..3).map(|k| (12 + base + k) as u8).collect();
        let rev: Vec<u8> = r.iter().rev().copied().collect();
        if let (Some((c1, t1)), Some((c2, t2))) = (band(a, &r, &pts), band(&rev, b, &pts))
            && best.as_ref().is_none_or(|(c, _, _)| c1 + c2 < *c)
        {
            best = Some((c1 + c2, ring, [t1, t2].concat()));
        }
    }
    let (_, ring, tris) = best.expect("a tube through an interior ring always exists");
    out.centers.extend_from_slice(&ring);
    out.triangles.extend(tris);
}

/// The cheapest band of triangles joining loops `a` and `b` with all rungs allowed by
/// [`chord_ok`], trying every start on `a`.
fn band(a: &[u8], b: &[u8], pts: &Points) -> Option<(f64, Vec<[u8; 3]>)> {
    let n = a.len();
    let mut best: Option<(f64, Vec<[u8; 3]>)> = None;
    for i0 in 0..n {
        let rot: Vec<u8> = (0..n).map(|i| a[(i0 + i) % n]).collect();
        if let Some((c, t)) = band_from(&rot, b, pts)
            && best.as_ref().is_none_or(|(bc, _)| c < *bc)
        {
            best = Some((c, t));
        }
    }
    best
}

/// A band from `a_0`. Both loops are oriented as the boundary of the tube, so walking
/// forward along `a` goes with walking backward along `b`: each triangle either takes the
/// next edge of `a` (`a_i, a_{i+1}, b_j`) or the previous edge of `b` (`b_{j-1}, b_j, a_i`).
/// The walk starts at the rung `a_0 b_{j0}` with a step along `a` and ends with a step
/// along `b`, so that no rung is used twice.
fn band_from(a: &[u8], b: &[u8], pts: &Points) -> Option<(f64, Vec<[u8; 3]>)> {
    let (n, m) = (a.len(), b.len());
    let rung_ok = |i: usize, j: usize| chord_ok(a[i % n], b[j]);
    let mut best: Option<(f64, Vec<[u8; 3]>)> = None;
    for j0 in 0..m {
        // b index after going back q steps from j0.
        let bj = |q: usize| (j0 + m * 2 - q % m) % m;
        if !rung_ok(0, j0) || !rung_ok(1, j0) {
            continue;
        }
        // cost[p][q]: a advanced p steps, b went back q steps (state (n, 0) would repeat the
        // first rung).
        let mut cost = vec![vec![f64::INFINITY; m + 1]; n + 1];
        let mut from = vec![vec![0u8; m + 1]; n + 1];
        cost[1][0] = pts.cost(a[0], a[1], b[j0]);
        from[1][0] = 1;
        for p in 1..=n {
            for q in 0..m {
                let c = cost[p][q];
                if !c.is_finite() || (p == n && q == 0) {
                    continue;
                }
                let (ai, bq) = (p % n, bj(q));
                if p < n && rung_ok(p + 1, bq) {
                    let t = c + pts.cost(a[ai], a[(p + 1) % n], b[bq]);
                    if t < cost[p + 1][q] {
                        cost[p + 1][q] = t;
                        from[p + 1][q] = 1;
                    }
                }
                if rung_ok(p, bj(q + 1)) && (q + 1 < m || p == n) {
                    let t = c + pts.cost(b[bj(q + 1)], b[bq], a[ai]);
                    if t < cost[p][q + 1] {
                        cost[p][q + 1] = t;
                        from[p][q + 1] = 2;
                    }
                }
            }
        }
        let c = cost[n][m];
        if !c.is_finite() || best.as_ref().is_some_and(|(bc, _)| *bc <= c) {
            continue;
        }
        let mut tris = Vec::new();
        let (mut p, mut q) = (n, m);
        while p > 0 || q > 0 {
            if from[p][q] == 1 {
                p -= 1;
                tris.push([a[p % n], a[(p + 1) % n], b[bj(q)]]);
            } else {
                q -= 1;
                tris.push([b[bj(q + 1)], b[bj(q)], a[p % n]]);
            }
        }
        tris.reverse();
        best = Some((c, tris));
    }
    best
}
