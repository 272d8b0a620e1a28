//! Cohen and Greenberg's hemicube (1985; section 8.1, Figures 17 and 18): form factors from one
//! point to every polygon at once, with occlusion, by z-buffering the scene onto the five faces
//! of a half cube around the point and adding up precomputed per-pixel form factors.
//!
//! The top face is `res x res` pixels at height 1 over `[-1, 1]^2`; each side face is
//! `res x res/2`, from the horizon up to height 1. A pixel's delta form factor is computed
//! exactly (the pixel as a polygon, by the contour integral) rather than by the usual
//! centre-point formula, then all are normalised to sum to 1, so a scene that covers the whole
//! hemisphere sums to 1 to rounding and a polygon that covers a whole face is exact.
//!
//! Polygons are clipped against each face's frustum (a near plane at a small positive depth,
//! the four side planes, and the tangent plane for the side faces) before projection, so
//! projected coordinates stay in the face and shared edges clip identically (intersections are
//! always computed from the inside vertex). They are filled by the pixel-centre rule: a pixel
//! belongs to a polygon when its centre lies in it, with left and bottom edges inclusive and
//! right and top edges exclusive, so polygons that share an edge never both take a pixel and
//! never both miss one. The z-buffer keeps reciprocal depth (affine in screen space, and
//! computed from the polygon's plane directly, not interpolated), the item buffer polygon ids.
//!
//! Back faces are drawn as occluders that receive no form factor (the source's back does not
//! emit), unless [`Hemicube::with_back_face_culling`] says the scene is closed and they can be
//! skipped.

use super::analytic::point_to_polygon;
use super::polygon::PolygonList;
use glam::Vec3;

/// Item-buffer value of a pixel nothing covers.
const EMPTY: u32 = u32::MAX;
/// Item-buffer value of a pixel covered by a polygon's back face.
const BACK: u32 = u32::MAX - 1;
/// Clipped polygons have at most 4 + 5 vertices (one more per clip plane).
const MAX_CLIPPED: usize = 12;

/// A hemicube of a given resolution: the delta form factors, shared by all threads. Each
/// thread renders with its own [`HemicubeScratch`].
#[derive(Clone, Debug)]
pub struct Hemicube {
    res: usize,
    /// Top face, row-major `res x res`.
    top: Vec<f32>,
    /// One side face, row-major `res x res/2`, row 0 at the horizon (the four are the same).
    side: Vec<f32>,
    cull_back_faces: bool,
}

/// The z-buffer, item buffer and per-polygon accumulators of one hemicube rendering. Reused
/// across calls, so rendering allocates nothing once it has grown to the scene's size.
#[derive(Clone, Debug, Default)]
pub struct HemicubeScratch {
    inv_depth: Vec<f32>,
    ids: Vec<u32>,
    acc: Vec<f64>,
}

/// The hemicube's frame at normal `n` (unit): `(u, v)` with `u × v = n`. Deterministic and
/// continuous except where `n.z = -1` flips sign (Duff et al. 2017, "Building an orthonormal
/// basis, revisited"); axis-aligned normals give axis-aligned frames, so hemicubes on box walls
/// line up with the walls.
#[inline]
pub fn hemicube_frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// Face `face`'s coordinates `(a, b, depth)` of a point in the hemicube frame: the screen
/// position is `(a, b) / depth`. Signed permutations, so they apply to normals unchanged.
#[inline(always)]
fn face_coords(face: usize, l: Vec3) -> Vec3 {
    match face {
        0 => l,
        1 => Vec3::new(l.y, l.z, l.x),
        2 => Vec3::new(-l.y, l.z, -l.x),
        3 => Vec3::new(l.x, l.z, l.y),
        _ => Vec3::new(-l.x, l.z, -l.y),
    }
}

/// Clip plane `k` of face `face`, positive inside: near, right, left, top, and bottom (the
/// top face's lower edge, or the tangent plane for the side faces).
#[inline(always)]
fn plane(face: usize, k: usize, v: Vec3, near: f32) -> f32 {
    match k {
        0 => v.z - near,
        1 => v.z - v.x,
        2 => v.z + v.x,
        3 => v.z - v.y,
        _ => {
            if face == 0 {
                v.z + v.y
            } else {
                v.y
            }
        }
    }
}

#[inline(always)]
fn outcode(face: usize, v: Vec3, near: f32) -> u32 {
    let mut c = 0;
    for k in 0..5 {
        c |= ((plane(face, k, v, near) < 0.0) as u32) << k;
    }
    c
}

/// `ceil(v)` clamped to `0..=max`: a pixel index from a pixel-centre-shifted coordinate
/// (`f32::ceil` is a libm call without SSE4.1, and this runs twice per span).
#[inline(always)]
fn ceil_index(v: f32, max: usize) -> usize {
    if v.is_nan() || v <= 0.0 {
        return 0;
    }
    let v = v.min(max as f32);
    let t = v as usize;
    t + ((t as f32) < v) as usize
}

/// One polygon edge in pixel space, lower end first.
#[derive(Clone, Copy, Default)]
struct Edge {
    y0: f32,
    y1: f32,
    x0: f32,
    dxdy: f32,
}

impl Hemicube {
    /// A hemicube with `res x res` pixels on the top face (rounded up to an even number, at
    /// least 2) and `res x res/2` on each side face.
    pub fn new(res: usize) -> Self {
        let res = res.max(2).next_multiple_of(2);
        let half = res / 2;
        let h = 2.0 / res as f32;
        let edge = |i: usize| i as f32 * h - 1.0;
        let mut top = vec![0f64; res * res];
        let mut side = vec![0f64; res * half];
        // The exact form factor of each pixel from the centre; one quadrant of the top face and
        // half of a side face, mirrored.
        for j in 0..half {
            for i in 0..half {
                let (s0, s1, t0, t1) = (edge(i), edge(i + 1), edge(j), edge(j + 1));
                let f = point_to_polygon(
                    Vec3::ZERO,
                    Vec3::Z,
                    &[
                        Vec3::new(s0, t0, 1.0),
                        Vec3::new(s0, t1, 1.0),
                        Vec3::new(s1, t1, 1.0),
                        Vec3::new(s1, t0, 1.0),
                    ],
                );
                for (jj, ii) in [(j, i), (j, res - 1 - i), (res - 1 - j, i), (res - 1 - j, res - 1 - i)] {
                    top[jj * res + ii] = f;
                }
                // Side face x = 1: columns over y in [-1, 1], rows over z in [0, 1].
                let (z0, z1) = (j as f32 * h, (j + 1) as f32 * h);
                let f = point_to_polygon(
                    Vec3::ZERO,
                    Vec3::Z,
                    &[
                        Vec3::new(1.0, s0, z0),
                        Vec3::new(1.0, s0, z1),
                        Vec3::new(1.0, s1, z1),
                        Vec3::new(1.0, s1, z0),
                    ],
                );
                side[j * res + i] = f;
                side[j * res + res - 1 - i] = f;
            }
        }
        let total: f64 = top.iter().sum::<f64>() + 4.0 * side.iter().sum::<f64>();
        let norm = |v: Vec<f64>| v.into_iter().map(|f| (f / total) as f32).collect();
        Hemicube { res, top: norm(top), side: norm(side), cull_back_faces: false }
    }

    /// Skip back-facing polygons entirely instead of drawing them as occluders: faster, and
    /// right when every back face is hidden behind some front face (closed scenes).
    pub fn with_back_face_culling(mut self, cull: bool) -> Self {
        self.cull_back_faces = cull;
        self
    }

    pub fn resolution(&self) -> usize {
        self.res
    }

    /// The top face's delta form factors, row-major `res x res`.
    pub fn top_delta_form_factors(&self) -> &[f32] {
        &self.top
    }

    /// One side face's delta form factors, row-major `res x res/2`, row 0 at the horizon.
    pub fn side_delta_form_factors(&self) -> &[f32] {
        &self.side
    }

    /// Buffers for this resolution (grown further on first use with a scene).
    pub fn scratch(&self) -> HemicubeScratch {
        let n = 3 * self.res * self.res;
        HemicubeScratch { inv_depth: vec![0.0; n], ids: vec![EMPTY; n], acc: Vec::new() }
    }

    /// The form factors from a differential area at `p` (unit normal `n`) to every polygon of
    /// `polys`, with occlusion among them: `out[i]` is F(p → polygon i) (`out` is overwritten;
    /// it needs at least `polys.len()` entries). Returns their sum, the fraction of the
    /// hemisphere covered by front faces.
    ///
    /// Polygons are convex, counter-clockwise from the front; those through or behind the
    /// tangent plane at `p` (such as the element `p` lies on) fall out by clipping.
    pub fn form_factors<P: PolygonList + ?Sized>(
        &self,
        scratch: &mut HemicubeScratch,
        p: Vec3,
        n: Vec3,
        polys: &P,
        out: &mut [f32],
    ) -> f64 {
        let count = polys.len();
        assert!(out.len() >= count, "output has {} entries for {count} polygons", out.len());
        assert!(count < BACK as usize, "too many polygons for the item buffer");
        let res = self.res;
        let pixels = 3 * res * res;
        scratch.inv_depth.clear();
        scratch.inv_depth.resize(pixels, 0.0);
        scratch.ids.clear();
        scratch.ids.resize(pixels, EMPTY);

        let n = n.normalize();
        let (u, v) = hemicube_frame(n);
        // A near plane a hair in front of p, relative to the coordinates' magnitude (below it
        // the local coordinates are rounding noise anyway).
        let near = (p.abs().max_element() * 1e-6).max(1e-12);
        for i in 0..count {
            let (verts, m) = polys.polygon(i);
            let m = m.clamp(3, 4);
            let mut l = [Vec3::ZERO; 4];
            let mut max_z = f32::NEG_INFINITY;
            for k in 0..m {
                let q = verts[k] - p;
                l[k] = Vec3::new(q.dot(u), q.dot(v), q.dot(n));
                max_z = max_z.max(l[k].z);
            }
            if max_z <= 0.0 {
                continue;
            }
            // The plane nl . x = c in the hemicube frame (Newell's normal, through the centroid).
            let (nl, c) = if m == 4 {
                let nl = (l[2] - l[0]).cross(l[3] - l[1]);
                (nl, nl.dot(l[0] + l[1] + l[2] + l[3]) * 0.25)
            } else {
                let nl = (l[1] - l[0]).cross(l[2] - l[0]);
                (nl, nl.dot(l[0]))
            };
            let reach = l[..m].iter().fold(0f32, |r, x| r.max(x.abs().max_element()));
            if c.is_nan() || c.abs() <= 1e-6 * nl.length() * reach {
                // Seen edge-on (or degenerate): it covers no area on the hemicube.
                continue;
            }
            let front = c < 0.0;
            if !front && self.cull_back_faces {
                continue;
            }
            let id = if front { i as u32 } else { BACK };
            for face in 0..5 {
                let mut fv = [Vec3::ZERO; 4];
                let (mut all_out, mut any_out) = (u32::MAX, 0u32);
                for k in 0..m {
                    fv[k] = face_coords(face, l[k]);
                    let oc = outcode(face, fv[k], near);
                    all_out &= oc;
                    any_out |= oc;
                }
                if all_out != 0 {
                    continue;
                }
                self.draw(scratch, face, &fv[..m], any_out, near, face_coords(face, nl), c, id);
            }
        }

        // Sum delta form factors per id, in f64, a run of equal ids at a time.
        scratch.acc.clear();
        scratch.acc.resize(count, 0.0);
        let acc = &mut scratch.acc;
        let face_px = res * res / 2;
        let mut faces = [(0usize, &self.top[..]); 5];
        for (f, face) in faces.iter_mut().enumerate().skip(1) {
            *face = (res * res + (f - 1) * face_px, &self.side[..]);
        }
        for (base, dff) in faces {
            let ids = &scratch.ids[base..base + dff.len()];
            let (mut cur, mut run) = (EMPTY, 0f64);
            for (&id, &w) in ids.iter().zip(dff) {
                if id != cur {
                    if (cur as usize) < count {
                        acc[cur as usize] += run;
                    }
                    (cur, run) = (id, 0.0);
                }
                run += w as f64;
            }
            if (cur as usize) < count {
                acc[cur as usize] += run;
            }
        }
        let mut total = 0.0;
        for (o, &a) in out.iter_mut().zip(acc.iter()) {
            *o = a as f32;
            total += a;
        }
        total
    }

    /// Clip one polygon (face coordinates) to the face's frustum, project it and z-buffer it.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn draw(
        &self,
        scratch: &mut HemicubeScratch,
        face: usize,
        verts: &[Vec3],
        planes: u32,
        near: f32,
        normal: Vec3,
        c: f32,
        id: u32,
    ) {
        let mut a = [Vec3::ZERO; MAX_CLIPPED];
        let mut b = [Vec3::ZERO; MAX_CLIPPED];
        a[..verts.len()].copy_from_slice(verts);
        let mut m = verts.len();
        for k in 0..5 {
            if planes & (1 << k) == 0 {
                continue;
            }
            // Sutherland-Hodgman; intersections from the inside vertex, so an edge shared by
            // two polygons (in either direction) clips to the same point.
            let mut out = 0;
            let mut prev = a[m - 1];
            let mut dp = plane(face, k, prev, near);
            for &cur in &a[..m] {
                let dc = plane(face, k, cur, near);
                if dp >= 0.0 {
                    if dc >= 0.0 {
                        b[out] = cur;
                        out += 1;
                    } else {
                        b[out] = prev + (cur - prev) * (dp / (dp - dc));
                        out += 1;
                    }
                } else if dc >= 0.0 {
                    b[out] = cur + (prev - cur) * (dc / (dc - dp));
                    b[out + 1] = cur;
                    out += 2;
                }
                (prev, dp) = (cur, dc);
            }
            if out < 3 {
                return;
            }
            std::mem::swap(&mut a, &mut b);
            m = out;
        }

        // Pixel coordinates: x = (s + 1) res/2, y = (t + 1) res/2 on the top face and
        // t res/2 on a side face (t from the horizon).
        let res = self.res;
        let hr = res as f32 * 0.5;
        let oy = if face == 0 { 1.0 } else { 0.0 };
        let (w, h) = (res, if face == 0 { res } else { res / 2 });
        let base = if face == 0 { 0 } else { res * res + (face - 1) * (res * res / 2) };
        let mut px = [(0f32, 0f32); MAX_CLIPPED];
        let (mut ymin, mut ymax) = (f32::INFINITY, f32::NEG_INFINITY);
        for k in 0..m {
            let inv = 1.0 / a[k].z;
            let q = ((a[k].x * inv + 1.0) * hr, (a[k].y * inv + oy) * hr);
            ymin = ymin.min(q.1);
            ymax = ymax.max(q.1);
            px[k] = q;
        }
        let mut edges = [Edge::default(); MAX_CLIPPED];
        let mut ne = 0;
        for k in 0..m {
            let (mut p0, mut p1) = (px[k], px[(k + 1) % m]);
            // Canonical direction (lower end first, ties by x): a shared edge gives both of
            // its polygons bit-identical crossings.
            if (p1.1, p1.0) < (p0.1, p0.0) {
                std::mem::swap(&mut p0, &mut p1);
            }
            if p1.1 > p0.1 {
                edges[ne] = Edge { y0: p0.1, y1: p1.1, x0: p0.0, dxdy: (p1.0 - p0.0) / (p1.1 - p0.1) };
                ne += 1;
            }
        }
        let edges = &edges[..ne];
        // Reciprocal depth at pixel centre (i + 1/2, j + 1/2): from the plane n . x = c with
        // x = depth (s, t, 1), 1/depth = (n.x s + n.y t + n.z) / c.
        let ax = normal.x / (c * hr);
        let by = normal.y / (c * hr);
        let c0 = (normal.z - normal.x - normal.y * oy) / c;
        let j0 = ceil_index(ymin - 0.5, h);
        let j1 = ceil_index(ymax - 0.5, h);
        let depth = &mut scratch.inv_depth[base..base + w * h];
        let ids = &mut scratch.ids[base..base + w * h];
        for j in j0..j1 {
            let yc = j as f32 + 0.5;
            let (mut xl, mut xr) = (f32::INFINITY, f32::NEG_INFINITY);
            for e in edges {
                if e.y0 <= yc && yc < e.y1 {
                    let x = e.x0 + (yc - e.y0) * e.dxdy;
                    if x < xl {
                        xl = x;
                    }
                    if x > xr {
                        xr = x;
                    }
                }
            }
            if xl >= xr {
                continue;
            }
            let i0 = ceil_index(xl - 0.5, w);
            let i1 = ceil_index(xr - 0.5, w);
            let row = by * yc + c0;
            let (drow, irow) = (&mut depth[j * w..(j + 1) * w], &mut ids[j * w..(j + 1) * w]);
            for i in i0..i1 {
                let z = ax * (i as f32 + 0.5) + row;
                if z > drow[i] {
                    drow[i] = z;
                    irow[i] = id;
                }
            }
        }
    }
}

/// One line of [`aliasing_report`]: the hemicube's form factor for one configuration at one
/// resolution against the exact value.
#[derive(Clone, Debug, PartialEq)]
pub struct AliasingRow {
    pub case: &'static str,
    pub resolution: usize,
    pub exact: f64,
    pub hemicube: f64,
    /// `(hemicube - exact) / exact`.
    pub relative_error: f64,
}

/// The resolutions [`aliasing_report`] measures.
pub const ALIASING_RESOLUTIONS: [usize; 6] = [16, 32, 64, 128, 256, 512];

/// The configurations of [`aliasing_report`]: name, receiver point, normal, source polygon.
pub fn aliasing_cases() -> [(&'static str, Vec3, Vec3, [Vec3; 4]); 4] {
    let (s10, c10) = 10f32.to_radians().sin_cos();
    // A 0.2-wide patch 0.4 away and 0.04 up, tilted 10 degrees toward p: seen at grazing
    // angles from both sides, it lands on a few rows just above a side face's horizon, where
    // pixels are stretched most (Figure 18).
    let (cx, cz, hw) = (0.4f32, 0.04f32, 0.1f32);
    let grazing = [
        Vec3::new(cx - hw * c10, -hw, cz - hw * s10),
        Vec3::new(cx + hw * c10, -hw, cz + hw * s10),
        Vec3::new(cx + hw * c10, hw, cz + hw * s10),
        Vec3::new(cx - hw * c10, hw, cz - hw * s10),
    ];
    // A patch 0.05 wide at distance 1: a pixel or less at low resolution.
    let small = [
        Vec3::new(0.3, 0.2, 1.0),
        Vec3::new(0.3, 0.25, 1.0),
        Vec3::new(0.35, 0.25, 1.0),
        Vec3::new(0.35, 0.2, 1.0),
    ];
    // Directly opposed unit squares at distance 1, from the centre and from near a corner.
    let opposed = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
    ];
    [
        ("grazing patch (Figure 18)", Vec3::ZERO, Vec3::Z, grazing),
        ("small distant patch", Vec3::ZERO, Vec3::Z, small),
        ("opposed squares, centre", Vec3::new(0.5, 0.5, 0.0), Vec3::Z, opposed),
        ("opposed squares, corner", Vec3::new(0.05, 0.05, 0.0), Vec3::Z, opposed),
    ]
}

/// Hemicube error against the contour integral for each of [`aliasing_cases`] at each of
/// [`ALIASING_RESOLUTIONS`]: what the regular pixel grid costs, and how slowly resolution buys
/// it back for small and grazing patches.
pub fn aliasing_report() -> Vec<AliasingRow> {
    let cases = aliasing_cases();
    let mut rows = Vec::new();
    for res in ALIASING_RESOLUTIONS {
        let hc = Hemicube::new(res);
        let mut scratch = hc.scratch();
        for (case, p, n, poly) in &cases {
            let exact = point_to_polygon(*p, *n, poly);
            let mut out = [0f32];
            hc.form_factors(&mut scratch, *p, *n, &[*poly][..], &mut out);
            let hemicube = out[0] as f64;
            rows.push(AliasingRow {
                case,
                resolution: res,
                exact,
                hemicube,
                relative_error: (hemicube - exact) / exact,
            });
        }
    }
    rows.sort_by_key(|r| cases.iter().position(|c| c.0 == r.case));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_form_factors_sum_to_one_and_match_the_centre_formula() {
        for res in [2usize, 16, 64, 128] {
            let hc = Hemicube::new(res);
            let sum: f64 = hc.top.iter().map(|&f| f as f64).sum::<f64>()
                + 4.0 * hc.side.iter().map(|&f| f as f64).sum::<f64>();
            assert!((sum - 1.0).abs() < 1e-6, "res {res}: {sum}");
            // The top face alone is the form factor of the [-1, 1]^2 square at height 1:
            // 4 F_corner(1, 1) = (4 / pi) atan(1 / sqrt 2) / sqrt 2.
            let top: f64 = hc.top.iter().map(|&f| f as f64).sum();
            let exact = 4.0 / std::f64::consts::PI * (0.5f64.sqrt()).atan() * 0.5f64.sqrt();
            assert!((top - exact).abs() < 1e-6, "res {res}: top {top} vs {exact}");
        }
        // At fine resolution each pixel is close to the classic centre-point delta form factor
        // dA / (pi (x^2 + y^2 + 1)^2) (top) and z dA / (pi (y^2 + z^2 + 1)^2) (side).
        let res = 128;
        let hc = Hemicube::new(res);
        let h = 2.0 / res as f64;
        let da = h * h;
        for (i, j) in [(0usize, 0usize), (10, 70), (64, 64), (127, 3)] {
            let (x, y) = (-1.0 + (i as f64 + 0.5) * h, -1.0 + (j as f64 + 0.5) * h);
            let f = da / (std::f64::consts::PI * (x * x + y * y + 1.0).powi(2));
            assert!((hc.top[j * res + i] as f64 / f - 1.0).abs() < 1e-3, "top ({i}, {j})");
            if j < res / 2 {
                let z = (j as f64 + 0.5) * h;
                let f = z * da / (std::f64::consts::PI * (x * x + z * z + 1.0).powi(2));
                assert!((hc.side[j * res + i] as f64 / f - 1.0).abs() < 2e-3, "side ({i}, {j})");
            }
        }
    }

    #[test]
    fn frames_are_orthonormal_right_handed_and_deterministic() {
        for n in [
            Vec3::Z,
            Vec3::NEG_Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(-0.6, 0.0, -0.8),
        ] {
            let (u, v) = hemicube_frame(n);
            assert!(u.dot(v).abs() < 1e-6 && u.dot(n).abs() < 1e-6 && v.dot(n).abs() < 1e-6);
            assert!((u.length() - 1.0).abs() < 1e-6 && (v.length() - 1.0).abs() < 1e-6);
            assert!((u.cross(v) - n).length() < 1e-5, "{n}");
            assert_eq!(hemicube_frame(n), (u, v));
        }
        assert_eq!(hemicube_frame(Vec3::Z), (Vec3::X, Vec3::Y));
    }

    #[test]
    fn adjacent_polygons_share_pixels_exactly() {
        // A quad over the top face, split into two triangles along its diagonal and into a
        // fan of slivers: every split covers exactly the pixels the quad does.
        let hc = Hemicube::new(64);
        let mut s = hc.scratch();
        let quad = [
            Vec3::new(-0.7, -0.3, 1.0),
            Vec3::new(0.2, 0.9, 1.3),
            Vec3::new(0.9, 0.4, 0.8),
            Vec3::new(0.4, -0.8, 1.1),
        ];
        let mut one = [0f32];
        hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &[quad][..], &mut one);
        assert!(one[0] > 0.1);
        let tris = [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]];
        let mut two = [0f32; 2];
        let t2 = hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &tris[..], &mut two);
        assert!((t2 - one[0] as f64).abs() < 1e-6, "{t2} vs {}", one[0]);
        let centre = (quad[0] + quad[1] + quad[2] + quad[3]) * 0.25;
        let fan: Vec<[Vec3; 3]> = (0..4).map(|k| [centre, quad[k], quad[(k + 1) % 4]]).collect();
        let mut four = [0f32; 4];
        let t4 = hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &fan[..], &mut four);
        assert!((t4 - one[0] as f64).abs() < 1e-6, "{t4} vs {}", one[0]);
        // The winding is clockwise seen from p: p sees the front.
        let back = [[quad[3], quad[2], quad[1], quad[0]]];
        assert_eq!(hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &back[..], &mut one), 0.0);
    }

    #[test]
    fn nearer_polygons_hide_farther_ones_even_back_faces() {
        let hc = Hemicube::new(32);
        let mut s = hc.scratch();
        let sq = |z: f32, r: f32| {
            [Vec3::new(-r, -r, z), Vec3::new(-r, r, z), Vec3::new(r, r, z), Vec3::new(r, -r, z)]
        };
        let far = sq(2.0, 1.0);
        let near = sq(1.0, 5.0);
        let mut out = [0f32; 2];
        hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &[far, near][..], &mut out);
        assert_eq!(out[0], 0.0);
        assert!(out[1] > 0.9);
        // The blocker turned around still hides the far square, and receives nothing.
        let near_back = [near[3], near[2], near[1], near[0]];
        hc.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &[far, near_back][..], &mut out);
        assert_eq!(out, [0.0, 0.0]);
        let culling = hc.clone().with_back_face_culling(true);
        culling.form_factors(&mut s, Vec3::ZERO, Vec3::Z, &[far, near_back][..], &mut out);
        assert!(out[0] > 0.05 && out[1] == 0.0);
    }
}
