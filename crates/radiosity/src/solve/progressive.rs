//! Progressive refinement (the notes' "shooting radiosity", Figures 11 and 12): repeatedly
//! take the patch with the most unshot power and shoot it to every element; each element
//! keeps `rho` of what arrives, which becomes unshot power of its patch. After the first shot
//! only what the light sees is lit; each later shot adds a little more of a bounce.
//!
//! Form factors are computed one column at a time (never stored), so memory is linear in the
//! number of elements.

use std::time::Instant;

use glam::DVec3;
use prism_core::Rgb;
use prism_core::color::luminance;

use super::{Energy, Progress, Solution, SolveSettings, SolveStats};
use crate::error::Result;
use crate::hierarchy::Discrete;
use crate::transport::{ColumnScratch, Transport};

/// Solves by shooting until `settings.shoot_fraction` of the energy is shot.
pub fn solve(
    d: Discrete,
    t: &Transport,
    direct: &[Rgb],
    settings: &SolveSettings,
    progress: &mut dyn FnMut(Progress) -> bool,
) -> Result<Solution> {
    let t0 = Instant::now();
    let sources = super::lights::sources(&d, direct);
    let np = d.patch_count();
    let mut b = sources.clone();
    let mut unshot: Vec<Rgb> = (0..np).map(|p| d.patch_mean(p, &sources)).collect();
    // f64: thousands of shots of thousands of small terms.
    let (mut emitted, mut absorbed, mut lost) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    for (e, direct) in direct.iter().enumerate() {
        emitted += ((d.emission[e] + *direct) * d.area[e]).as_dvec3();
        absorbed += ((Rgb::ONE - d.rho[e]) * *direct * d.area[e]).as_dvec3();
    }
    let power = |p: usize, u: &[Rgb]| luminance(u[p]) * d.patch_area(p);
    let mut shot_total = 0.0f64;
    let mut column = vec![0.0f32; d.len()];
    let mut scratch = ColumnScratch::default();
    let mut stats =
        SolveStats { elements: d.len(), patches: np, memory_bytes: d.len() * 4, ..Default::default() };
    let mut shown = Vec::new();
    let (mean_rho, total_area) = mean_reflectance(&d);
    let mut ff_time = 0.0;
    loop {
        let unshot_total: f64 = (0..np).map(|p| power(p, &unshot) as f64).sum();
        let fraction =
            if shot_total + unshot_total > 0.0 { shot_total / (shot_total + unshot_total) } else { 1.0 };
        stats.residual = 1.0 - fraction as f32;
        if fraction >= settings.shoot_fraction as f64 || stats.iterations >= settings.max_shots {
            break;
        }
        // The brightest shooter (ties to the lowest index: deterministic).
        let (p, _) = (0..np).fold((0, f32::MIN), |best, p| {
            let w = power(p, &unshot);
            if w > best.1 { (p, w) } else { best }
        });
        let db = unshot[p];
        unshot[p] = Rgb::ZERO;
        let tf = Instant::now();
        t.column(&d, p, &mut scratch, &mut column);
        ff_time += tf.elapsed().as_secs_f64();
        stats.form_factors += d.len() as u64;
        let shot_power = db * d.patch_area(p);
        let mut arrived = DVec3::ZERO;
        for (e, &f) in column.iter().enumerate() {
            if f <= 0.0 {
                continue;
            }
            let h = db * f; // irradiance arriving at e
            arrived += (h * d.area[e]).as_dvec3();
            let reflected = d.rho[e] * h;
            b[e] += reflected;
            absorbed += ((Rgb::ONE - d.rho[e]) * h * d.area[e]).as_dvec3();
            let q = d.patch_of[e] as usize;
            unshot[q] += reflected * (d.area[e] / d.patch_area(q));
        }
        // Unclipped: a slightly negative share is the discretisation's error, shown as it is.
        lost += shot_power.as_dvec3() - arrived;
        shot_total += luminance(shot_power) as f64;
        stats.iterations += 1;
        let show = with_ambient(&d, &b, &unshot, settings.ambient, mean_rho, total_area, &mut shown);
        if !progress(Progress::Shot {
            shot: stats.iterations,
            shot_fraction: fraction as f32,
            radiosity: show,
        }) {
            stats.interrupted = true;
            break;
        }
    }
    let unshot_power: DVec3 = (0..np).map(|p| (unshot[p] * d.patch_area(p)).as_dvec3()).sum();
    let energy = Energy {
        emitted: emitted.as_vec3(),
        absorbed: absorbed.as_vec3(),
        unshot: unshot_power.as_vec3(),
        lost: lost.as_vec3(),
    };
    if settings.ambient {
        with_ambient(&d, &b, &unshot, true, mean_rho, total_area, &mut shown);
        b = shown;
    }
    stats.form_factor_ms = ff_time * 1e3;
    stats.solve_ms = t0.elapsed().as_secs_f64() * 1e3 - stats.form_factor_ms;
    Ok(Solution { discrete: d, radiosity: b, stats, energy })
}

/// Area-weighted mean reflectance and the total area.
fn mean_reflectance(d: &Discrete) -> (Rgb, f32) {
    let area: f32 = d.area.iter().sum();
    let rho = d.rho.iter().zip(&d.area).map(|(r, a)| *r * *a).sum::<Rgb>() / area.max(1e-30);
    (rho, area)
}

/// The radiosity to display: with the ambient term, Cohen et al.'s estimate of the light
/// not yet shot, `rho_e * R * (sum unshot A) / (sum A)` with the interreflection factor
/// `R = 1 / (1 - mean rho)`.
fn with_ambient<'a>(
    d: &Discrete,
    b: &'a [Rgb],
    unshot: &[Rgb],
    ambient: bool,
    mean_rho: Rgb,
    total_area: f32,
    out: &'a mut Vec<Rgb>,
) -> &'a [Rgb] {
    if !ambient {
        return b;
    }
    let mean_unshot: Rgb =
        (0..d.patch_count()).map(|p| unshot[p] * d.patch_area(p)).sum::<Rgb>() / total_area.max(1e-30);
    let r = Rgb::ONE / (Rgb::ONE - mean_rho).max(Rgb::splat(1e-3));
    let amb = mean_unshot * r;
    out.clear();
    out.extend(b.iter().zip(&d.rho).map(|(b, rho)| *b + *rho * amb));
    out
}
