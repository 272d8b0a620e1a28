//! The multiple-importance weight of strategy (s, t) by the power heuristic, from Veach's
//! recursive ratios (Veach 1997, section 10.2; pbrt's `MISWeight`).
//!
//! Every vertex keeps the density with which its own subpath produced it (`pdf_fwd`) and
//! the density with which the other end would have (`pdf_rev`). Moving the join one vertex
//! toward the camera multiplies the path's density by `pdf_rev / pdf_fwd` of that vertex;
//! the weight is 1 / (1 + the sum of the squared ratios of every other strategy). The
//! densities of the four vertices around the join are only known once it is made, so they
//! are computed here and used in place of the stored ones. A strategy is left out when a
//! vertex it would join is a delta lobe, a delta light or a camera that cannot be joined.

use super::Bdpt;
use super::vertex::{Vertex, to_area};
use glam::Vec3A;

/// A density of 0 stands for a delta (its ratio cancels).
#[inline]
fn remap0(x: f32) -> f32 {
    if x != 0.0 { x } else { 1.0 }
}

/// The weight of the path made by strategy (s, t) from `cam` and `light`; `sampled` is the
/// light vertex drawn for s = 1 (in place of `light[0]`).
pub fn weight(
    b: &Bdpt,
    cam: &[Vertex],
    light: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
) -> f32 {
    let light_at = |i: usize| -> &Vertex {
        match sampled {
            Some(v) if i == 0 && s == 1 => v,
            _ => &light[i],
        }
    };
    let qs = (s > 0).then(|| light_at(s - 1));
    let pt = &cam[t - 1];
    let qs_minus = (s > 1).then(|| light_at(s - 2));
    let pt_minus = (t > 1).then(|| &cam[t - 2]);
    // A glowing surface that is not sampled as a light: only camera paths find it.
    if s == 0 && b.lights.pdf_origin(pt) <= 0.0 {
        return 1.0;
    }
    let inf = |v: &Vertex| b.infinite(v);
    let dir = |from: &Vertex, to: &Vertex| if inf(to) { to.ng } else { (to.p - from.p).normalize() };
    // The density at `next` of scattering at `v` toward it, having arrived from `prev_dir`.
    let scatter = |v: &Vertex, prev_dir: Vec3A, next: &Vertex| -> f32 {
        let pdf = v.pdf_dir(prev_dir, dir(v, next));
        to_area(pdf, v.p, next, inf(next))
    };
    // The reverse densities around the join.
    let pt_rev = match qs {
        Some(q) if s == 1 => b.lights.pdf_next(q, pt),
        Some(q) => scatter(q, q.wo, pt),
        None => b.lights.pdf_origin(pt),
    };
    let pt_minus_rev = match (pt_minus, qs) {
        (Some(pm), Some(q)) => scatter(pt, dir(pt, q), pm),
        (Some(pm), None) => b.lights.pdf_next(pt, pm),
        (None, _) => 0.0,
    };
    let qs_rev = match qs {
        Some(q) if t == 1 => to_area(b.camera.pdf_dir((q.p - pt.p).normalize()), pt.p, q, false),
        Some(q) => match pt_minus {
            Some(_) => scatter(pt, pt.wo, q),
            None => 0.0,
        },
        None => 0.0,
    };
    let qs_minus_rev = match (qs, qs_minus) {
        (Some(q), Some(qm)) => scatter(q, dir(q, pt), qm),
        _ => 0.0,
    };
    let mut sum = 0.0f32;
    // Strategies with fewer camera vertices.
    let mut ri = 1.0f32;
    for i in (1..t).rev() {
        let v = &cam[i];
        let rev = if i == t - 1 {
            pt_rev
        } else if i + 2 == t {
            pt_minus_rev
        } else {
            v.pdf_rev
        };
        ri *= remap0(rev) / remap0(v.pdf_fwd);
        let delta = v.delta && i != t - 1;
        // Joining to the camera itself (t' = 1) needs a vertex at a finite place.
        let reachable = i > 1 || !inf(v);
        if !delta && !cam[i - 1].delta && reachable {
            sum += ri * ri;
        }
    }
    // Strategies with fewer light vertices.
    let mut ri = 1.0f32;
    for i in (0..s).rev() {
        let v = light_at(i);
        let rev = if i == s - 1 {
            qs_rev
        } else if i + 2 == s {
            qs_minus_rev
        } else {
            v.pdf_rev
        };
        ri *= remap0(rev) / remap0(v.pdf_fwd);
        let delta = v.delta && i != s - 1;
        let before_delta = if i > 0 { light_at(i - 1).delta } else { b.lights.is_delta_light(v) };
        if !delta && !before_delta {
            sum += ri * ri;
        }
    }
    let w = 1.0 / (1.0 + sum);
    if w.is_finite() { w } else { 0.0 }
}
