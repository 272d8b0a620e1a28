//! Free flights and transmittance through density grids, exactly (regular tracking).
//!
//! Along a ray, a trilinear grid's density is a cubic polynomial inside each cell of the
//! lattice of its samples. So the walk visits those cells in order (a 3D DDA), and in each
//! the density integral is exact by Simpson's 3/8 rule (exact for cubics), from four
//! densities along the segment. Where a flight's optical depth reaches its target inside a
//! cell, the distance solves the cell's quartic by safeguarded Newton steps.
//!
//! Why not delta tracking, as pbrt-v4 and Mitsuba 3 do: their majorant walk estimates
//! transmittance, and the path tracer's colour-channel MIS (see [`crate::media`]) needs the
//! transmittance of every channel in closed form. Here a grid scales one set of coefficients,
//! so one density integral gives all three channels, and the homogeneous model carries over
//! unchanged: no null collisions, no extra noise, and the same estimator as homogeneous media.

use glam::{Vec3, Vec3A};
use prism_core::Ray;
use prism_scene::DensityGrid;

/// Where a flight ends in [`find`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tracked {
    /// The optical depth reached its target at distance `t`; `depth` is the density's
    /// integral up to there, `density` the density at `t`.
    Collision { t: f32, depth: f32, density: f32 },
    /// It did not before the end; `depth` is the integral over the whole stretch.
    Passed { depth: f32 },
}

/// Visit the segments of `ray` from `t0` to `t1` in order, each with four densities at
/// 0, 1/3, 2/3 and 1 of its length, between which the density is one cubic. Parts outside
/// the grid come as segments of zero density. `visit` returns true to stop the walk.
fn walk(grid: &DensityGrid, ray: &Ray, t0: f32, t1: f32, mut visit: impl FnMut(f32, f32, [f32; 4]) -> bool) {
    if t1 <= t0 {
        return;
    }
    let o = grid.to_grid.transform_point3a(ray.origin);
    let d = grid.to_grid.transform_vector3a(ray.dir);
    // The ray's stretch inside the unit cube.
    let inv = d.recip();
    let (a, b) = (-o * inv, (Vec3A::ONE - o) * inv);
    let (lo, hi) = (a.min(b), a.max(b));
    let (ta, tb) = (lo.max_element().max(t0), hi.min_element().min(t1));
    if ta.is_nan() || tb.is_nan() || ta >= tb {
        visit(t0, t1, [0.0; 4]);
        return;
    }
    if ta > t0 && visit(t0, ta, [0.0; 4]) {
        return;
    }
    // Sample space: sample i sits at q = i.
    let n = Vec3::new(grid.dims[0] as f32, grid.dims[1] as f32, grid.dims[2] as f32);
    let q0 = Vec3::from(o) * n - Vec3::splat(0.5);
    let dq = Vec3::from(d) * n;
    let qa = q0 + dq * ta;
    let mut cell = [0i32; 3];
    let mut next = [f32::INFINITY; 3];
    let mut delta = [f32::INFINITY; 3];
    let mut step = [0i32; 3];
    for k in 0..3 {
        let mut c = qa[k].floor();
        if dq[k] < 0.0 && c == qa[k] {
            c -= 1.0;
        }
        let c = (c as i32).clamp(-1, n[k] as i32 - 1);
        cell[k] = c;
        if dq[k] > 0.0 {
            step[k] = 1;
            next[k] = (c as f32 + 1.0 - q0[k]) / dq[k];
            delta[k] = 1.0 / dq[k];
        } else if dq[k] < 0.0 {
            step[k] = -1;
            next[k] = (c as f32 - q0[k]) / dq[k];
            delta[k] = -1.0 / dq[k];
        }
    }
    let density = |cell: [i32; 3], t: f32| {
        let q = q0 + dq * t;
        let w = (q - Vec3::new(cell[0] as f32, cell[1] as f32, cell[2] as f32)).clamp(Vec3::ZERO, Vec3::ONE);
        grid.in_cell(cell, w)
    };
    let mut t = ta;
    // The density where the last segment ended: trilinear interpolation is continuous
    // across cell faces, so it is where the next one starts (3 lookups per cell, not 4).
    let mut start = density(cell, t);
    loop {
        let k = if next[0] <= next[1] && next[0] <= next[2] {
            0
        } else if next[1] <= next[2] {
            1
        } else {
            2
        };
        let te = next[k].min(tb);
        if te > t {
            let h = (te - t) / 3.0;
            let f = [start, density(cell, t + h), density(cell, t + 2.0 * h), density(cell, te)];
            if visit(t, te, f) {
                return;
            }
            (t, start) = (te, f[3]);
        }
        if te >= tb {
            break;
        }
        cell[k] += step[k];
        next[k] += delta[k];
        if cell[k] < -1 || cell[k] >= n[k] as i32 {
            break;
        }
    }
    if t < t1 {
        visit(t, t1, [0.0; 4]);
    }
}

/// The integral of a cubic over its segment of length `len`, from its values at 0, 1/3, 2/3
/// and 1 of the way (Simpson's 3/8 rule, exact for cubics).
#[inline]
fn integral(len: f32, f: [f32; 4]) -> f32 {
    // (Zero over an endless stretch outside the grid is zero, not NaN.)
    if f == [0.0; 4] { 0.0 } else { len * (f[0] + 3.0 * f[1] + 3.0 * f[2] + f[3]) / 8.0 }
}

/// The integral of the density along `ray` from `t0` to `t1`.
pub fn depth(grid: &DensityGrid, ray: &Ray, t0: f32, t1: f32) -> f32 {
    let mut sum = 0.0;
    walk(grid, ray, t0, t1, |a, b, f| {
        sum += integral(b - a, f);
        false
    });
    sum
}

/// Follow a flight from `t0` to `t1` through coefficient `hom` (constant) plus `sig` times
/// the density, until its optical depth reaches `target`.
pub fn find(grid: &DensityGrid, ray: &Ray, t0: f32, t1: f32, hom: f32, sig: f32, target: f32) -> Tracked {
    let (mut tau, mut sum) = (0.0f32, 0.0f32);
    let mut hit = None;
    walk(grid, ray, t0, t1, |a, b, f| {
        let len = b - a;
        let seg = integral(len, f);
        let step = if hom > 0.0 { hom * len } else { 0.0 } + sig * seg;
        if tau + step >= target && step > 0.0 {
            let (u, part, density) = solve(hom * len, sig * len, f, target - tau);
            let t = (a + u * len).min(b);
            hit = Some(Tracked::Collision { t, depth: sum + len * part, density });
            return true;
        }
        tau += step;
        sum += seg;
        false
    });
    hit.unwrap_or(Tracked::Passed { depth: sum })
}

/// The power-basis coefficients of the cubic through `f` at u = 0, 1/3, 2/3, 1.
#[inline]
fn coefficients(f: [f32; 4]) -> [f32; 4] {
    [
        f[0],
        (-11.0 * f[0] + 18.0 * f[1] - 9.0 * f[2] + 2.0 * f[3]) / 2.0,
        9.0 * (2.0 * f[0] - 5.0 * f[1] + 4.0 * f[2] - f[3]) / 2.0,
        9.0 * (-f[0] + 3.0 * f[1] - 3.0 * f[2] + f[3]) / 2.0,
    ]
}

/// The fraction u of a segment where `a u + b F(u)` reaches `r`, F the integral of the
/// cubic f through `f` (a, b >= 0 and the whole segment reaching at least `r`), with F(u)
/// and f(u) there: Newton steps kept inside a shrinking bracket, which the function's
/// monotonicity guarantees.
fn solve(a: f32, b: f32, f: [f32; 4], r: f32) -> (f32, f32, f32) {
    let c = coefficients(f);
    let big_f = |u: f32| u * (c[0] + u * (c[1] / 2.0 + u * (c[2] / 3.0 + u * c[3] / 4.0)));
    let small_f = |u: f32| c[0] + u * (c[1] + u * (c[2] + u * c[3]));
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    let total = a + b * integral(1.0, f);
    let mut u = if total > 0.0 { (r / total).clamp(0.0, 1.0) } else { 0.5 };
    for _ in 0..32 {
        let g = a * u + b * big_f(u) - r;
        if g > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let slope = a + b * small_f(u);
        let mut next = if slope > 0.0 { u - g / slope } else { 0.5 * (lo + hi) };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - u).abs() < 1e-7 {
            u = next;
            break;
        }
        u = next;
    }
    (u, big_f(u), small_f(u).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Affine3A;
    use prism_scene::GridEdge;

    fn ramp(edge: GridEdge) -> DensityGrid {
        // Density x * 8 at the sample centres of 8 cells along x (so linear from 0.5 at
        // x = 1/16 to 7.5 at x = 15/16), constant in y and z.
        let values: Vec<f32> = (0..8 * 2 * 2).map(|i| (i % 8) as f32 + 0.5).collect();
        DensityGrid::new([8, 2, 2], values, Affine3A::IDENTITY, edge).unwrap()
    }

    /// Numerically integrate the density at many points along the ray.
    fn brute(grid: &DensityGrid, ray: &Ray, t0: f32, t1: f32) -> f32 {
        let n = 200_000;
        let h = (t1 - t0) / n as f32;
        (0..n).map(|i| grid.at(ray.at(t0 + (i as f32 + 0.5) * h)) as f64).sum::<f64>() as f32 * h
    }

    #[test]
    fn depth_along_an_axis_is_the_ramps_integral() {
        let g = ramp(GridEdge::Clamp);
        let ray = Ray::new(Vec3A::new(-1.0, 0.5, 0.5), Vec3A::X);
        // Clamped: 0.5 over [0, 1/16], linear to 7.5 at 15/16, 7.5 to 1; outside zero.
        let want = 0.5 / 16.0 + (0.5 + 7.5) / 2.0 * (14.0 / 16.0) + 7.5 / 16.0;
        let d = depth(&g, &ray, 0.0, 10.0);
        assert!((d - want).abs() < 1e-4, "{d} vs {want}");
    }

    #[test]
    fn depth_along_oblique_rays_matches_brute_force() {
        for edge in [GridEdge::Zero, GridEdge::Clamp] {
            let mut values = Vec::new();
            for i in 0..5 * 4 * 3 {
                values.push(((i * 37) % 11) as f32 * 0.3);
            }
            let xf = Affine3A::from_rotation_y(0.4) * Affine3A::from_scale(Vec3::new(0.5, 0.8, 0.6));
            let g = DensityGrid::new([5, 4, 3], values, xf, edge).unwrap();
            for (o, d) in [
                (Vec3A::new(-1.0, 0.2, 0.1), Vec3A::new(1.0, 0.3, 0.2)),
                (Vec3A::new(2.0, 1.5, 1.0), Vec3A::new(-1.0, -0.7, -0.5)),
                (Vec3A::new(0.5, -1.0, 0.5), Vec3A::new(0.0, 1.0, 0.0)),
            ] {
                let ray = Ray::new(o, d.normalize());
                let (want, got) = (brute(&g, &ray, 0.0, 5.0), depth(&g, &ray, 0.0, 5.0));
                assert!((want - got).abs() < 1e-3 * (1.0 + want), "{edge:?} {o}: {got} vs {want}");
                // Split anywhere, the parts add up.
                let part = depth(&g, &ray, 0.0, 1.7) + depth(&g, &ray, 1.7, 5.0);
                assert!((part - got).abs() < 1e-4 * (1.0 + got));
            }
        }
    }

    #[test]
    fn flights_stop_where_the_optical_depth_reaches_the_target() {
        let g = ramp(GridEdge::Zero);
        let ray = Ray::new(Vec3A::new(-1.0, 0.4, 0.6), Vec3A::new(1.0, 0.1, -0.05).normalize());
        let (hom, sig) = (0.3, 2.0);
        let total = hom * 4.0 + sig * depth(&g, &ray, 0.0, 4.0);
        for target in [0.01, 0.5, 1.0, 3.0, total * 0.999] {
            match find(&g, &ray, 0.0, 4.0, hom, sig, target) {
                Tracked::Collision { t, depth: dd, density } => {
                    let at = g.at(ray.at(t));
                    assert!((density - at).abs() < 1e-3 * (1.0 + at), "density {density} vs {at} at {t}");
                    let reached = hom * t + sig * depth(&g, &ray, 0.0, t);
                    assert!((reached - target).abs() < 1e-3, "target {target}: reached {reached} at {t}");
                    assert!((dd - depth(&g, &ray, 0.0, t)).abs() < 1e-4);
                }
                Tracked::Passed { .. } => panic!("target {target} below the total {total}"),
            }
        }
        match find(&g, &ray, 0.0, 4.0, hom, sig, total * 1.01) {
            Tracked::Passed { depth: dd } => assert!((dd - depth(&g, &ray, 0.0, 4.0)).abs() < 1e-4),
            other => panic!("passed expected, got {other:?}"),
        }
    }
}
