//! "Classic" radiosity: every form factor up front, then the whole linear system solved by
//! iteration. The unknowns are the patches' radiosities; each element gathers from the
//! patches, `B_e = S_e + rho_e sum_p F_ep B_p`, and a patch's radiosity is the area-weighted
//! mean of its elements' (Cohen et al.'s substructuring: an elements x patches matrix rather
//! than elements x elements).
//!
//! * **Jacobi**: every element from the previous iterate (parallel).
//! * **Gauss-Seidel**: patch by patch, each using the newest values of those before it; about
//!   half the iterations of Jacobi on radiosity systems (diagonally dominant, `rho < 1`).

use std::time::Instant;

use prism_core::Rgb;
use rayon::prelude::*;

use super::{Energy, Method, Progress, Solution, SolveSettings, SolveStats, relative_change};
use crate::error::{RadiosityError, Result};
use crate::hierarchy::Discrete;
use crate::transport::Transport;

/// The largest matrix built (bytes of f32 entries); beyond it the method is refused and the
/// progressive or hierarchical solvers are the way.
pub const MAX_MATRIX_BYTES: usize = 4 << 30;

/// The element x patch form-factor matrix.
pub struct FormFactorMatrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f32>,
}

impl FormFactorMatrix {
    pub fn compute(d: &Discrete, t: &Transport) -> Result<FormFactorMatrix> {
        let (rows, cols) = (d.len(), d.patch_count());
        let bytes = rows.saturating_mul(cols).saturating_mul(4);
        if bytes > MAX_MATRIX_BYTES {
            return Err(RadiosityError::TooLarge(format!(
                "a full matrix of {rows} elements x {cols} patches needs {:.1} GB (limit {:.0} GB); use progressive or hierarchical",
                bytes as f64 / 1e9,
                MAX_MATRIX_BYTES as f64 / 1e9
            )));
        }
        let mut data = vec![0.0f32; rows * cols];
        t.matrix(d, &mut data);
        Ok(FormFactorMatrix { rows, cols, data })
    }

    pub fn row(&self, e: usize) -> &[f32] {
        &self.data[e * self.cols..(e + 1) * self.cols]
    }

    /// Irradiance of element `e` from patch radiosities `b`.
    #[inline]
    fn gather(&self, e: usize, b: &[Rgb]) -> Rgb {
        let mut h = Rgb::ZERO;
        for (f, bp) in self.row(e).iter().zip(b) {
            h += *bp * *f;
        }
        h
    }
}

/// Solves with the full matrix, by Jacobi or Gauss-Seidel (`settings.method`).
pub fn solve(
    d: Discrete,
    t: &Transport,
    direct: &[Rgb],
    settings: &SolveSettings,
    progress: &mut dyn FnMut(Progress) -> bool,
) -> Result<Solution> {
    let t0 = Instant::now();
    let m = FormFactorMatrix::compute(&d, t)?;
    let form_factor_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    let sources = super::lights::sources(&d, direct);
    let np = d.patch_count();
    let mut bp: Vec<Rgb> = (0..np).map(|p| d.patch_mean(p, &sources)).collect();
    let mut be = sources.clone();
    let mut stats = SolveStats {
        elements: d.len(),
        patches: np,
        form_factors: (m.rows * m.cols) as u64,
        form_factor_ms,
        memory_bytes: m.data.len() * 4,
        ..Default::default()
    };
    let gauss_seidel = settings.method == Method::MatrixGaussSeidel;
    for it in 1..=settings.max_iterations.max(1) {
        let old = be.clone();
        if gauss_seidel {
            for p in 0..np {
                let r = d.patch_elements(p);
                let (mut sum, mut area) = (Rgb::ZERO, 0.0);
                for e in r {
                    be[e] = sources[e] + d.rho[e] * m.gather(e, &bp);
                    sum += be[e] * d.area[e];
                    area += d.area[e];
                }
                bp[p] = if area > 0.0 { sum / area } else { Rgb::ZERO };
            }
        } else {
            be.par_iter_mut().enumerate().for_each(|(e, b)| *b = sources[e] + d.rho[e] * m.gather(e, &bp));
            bp = (0..np).map(|p| d.patch_mean(p, &be)).collect();
        }
        stats.iterations = it;
        stats.residual = relative_change(&old, &be);
        if !progress(Progress::Iteration { iteration: it, residual: stats.residual, radiosity: &be }) {
            stats.interrupted = true;
            break;
        }
        if stats.residual < settings.tolerance {
            break;
        }
    }
    let irradiance: Vec<Rgb> = (0..d.len()).into_par_iter().map(|e| m.gather(e, &bp)).collect();
    stats.solve_ms = t1.elapsed().as_secs_f64() * 1e3;
    let energy = Energy::equilibrium(&d, direct, &be, &irradiance);
    Ok(Solution { discrete: d, radiosity: be, stats, energy })
}
