//! Solutions of the discrete radiosity equation `B_i = E_i + rho_i sum_j F_ij B_j` (the notes'
//! equation 12), per RGB channel so colour bleeds:
//!
//! * [`matrix`]: the full system over elements and patches, by Jacobi or Gauss-Seidel
//!   iteration to a stated residual ("classic" radiosity);
//! * [`progressive`]: shooting from the patch with the most unshot energy (Cohen, Chen,
//!   Wallace and Greenberg 1988), with the ambient term for previews;
//! * [`hierarchical`]: Hanrahan, Salzman and Aupperle's links between nodes of the quadtrees
//!   at whatever level the form-factor error allows, so large scenes do not pay n^2.
//!
//! All report the energy bookkeeping of [`Energy`], so a leak through holes in the mesh
//! (section 8.2) shows as power lost.

pub mod energy;
pub mod hierarchical;
pub mod lights;
pub mod matrix;
pub mod progressive;

use std::fmt;
use std::str::FromStr;

use prism_core::Rgb;

pub use energy::Energy;

use crate::hierarchy::Discrete;

/// Which solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    MatrixJacobi,
    MatrixGaussSeidel,
    Progressive,
    Hierarchical,
}

impl Method {
    pub const ALL: [Method; 4] =
        [Method::MatrixJacobi, Method::MatrixGaussSeidel, Method::Progressive, Method::Hierarchical];

    pub fn name(self) -> &'static str {
        match self {
            Method::MatrixJacobi => "matrix-jacobi",
            Method::MatrixGaussSeidel => "matrix-gs",
            Method::Progressive => "progressive",
            Method::Hierarchical => "hierarchical",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            format!("unknown radiosity method {s:?} (matrix-jacobi, matrix-gs, progressive, hierarchical)")
        })
    }
}

/// What the solvers stop at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    pub method: Method,
    /// Matrix and hierarchical methods: stop when the largest change of an element's
    /// radiosity in an iteration, relative to the largest radiosity, is below this.
    pub tolerance: f32,
    pub max_iterations: usize,
    /// Progressive: stop when this fraction of all the energy shot so far plus the energy
    /// still unshot has been shot (the notes' "a high percentage of the initial energy").
    pub shoot_fraction: f32,
    pub max_shots: usize,
    /// Progressive: add the ambient term to the result (Cohen et al. 1988's estimate of the
    /// light still to come), for previews.
    pub ambient: bool,
    /// Hierarchical: link two nodes when both form-factor estimates are below this.
    pub f_eps: f32,
    /// Hierarchical: never split a node with less area than this; 0 picks the element size
    /// squared (through the pipeline) or a ten-thousandth of the scene's area.
    pub min_area: f32,
    /// Hierarchical: after a solution, refine links carrying more radiosity than this
    /// fraction of the mean emitted radiosity (BF refinement); 0 turns it off.
    pub bf_eps: f32,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings {
            method: Method::Progressive,
            tolerance: 1e-4,
            max_iterations: 500,
            shoot_fraction: 0.99,
            max_shots: 1_000_000,
            ambient: false,
            f_eps: 0.02,
            min_area: 0.0,
            bf_eps: 0.0,
        }
    }
}

/// What a solver did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveStats {
    pub elements: usize,
    pub patches: usize,
    /// Form factors computed (matrix entries, shot receivers or links).
    pub form_factors: u64,
    pub form_factor_ms: f64,
    pub solve_ms: f64,
    /// Iterations (matrix, hierarchical) or shots (progressive).
    pub iterations: usize,
    /// The final relative change (matrix, hierarchical) or unshot fraction (progressive).
    pub residual: f32,
    /// Hierarchical: links between nodes.
    pub links: usize,
    /// Bytes of the largest solver structure (the matrix, or the links).
    pub memory_bytes: usize,
    /// Stopped by the caller's progress callback before converging.
    pub interrupted: bool,
}

/// A solution: the radiosity of each element of `discrete`, in its order.
#[derive(Clone, Debug)]
pub struct Solution {
    pub discrete: Discrete,
    pub radiosity: Vec<Rgb>,
    pub stats: SolveStats,
    pub energy: Energy,
}

/// What a solver tells its caller as it goes; returning `false` from the callback stops the
/// solver with what it has.
pub enum Progress<'a> {
    /// One iteration of a matrix or hierarchical solver.
    Iteration { iteration: usize, residual: f32, radiosity: &'a [Rgb] },
    /// One shot of progressive refinement; `radiosity` includes the ambient term if on.
    Shot { shot: usize, shot_fraction: f32, radiosity: &'a [Rgb] },
}

/// A scene solve's progress callback: the solver's report, and the hierarchy its
/// radiosities belong to (one per element of [`Discrete::new`](crate::Discrete::new) of
/// it; hierarchical radiosity and adaptive subdivision grow it as they go). Return false to
/// stop early and keep what has been computed.
pub type SceneProgress<'a> = dyn FnMut(Progress, &crate::Hierarchy) -> bool + 'a;

/// A [`SceneProgress`] that ignores progress.
pub fn quiet(_: Progress, _: &crate::Hierarchy) -> bool {
    true
}

/// Relative largest change between two radiosity vectors (per channel, over the largest
/// value of the new one).
pub(crate) fn relative_change(old: &[Rgb], new: &[Rgb]) -> f32 {
    let top = new.iter().fold(0.0f32, |m, b| m.max(b.max_element()));
    if top <= 0.0 {
        return 0.0;
    }
    old.iter().zip(new).fold(0.0f32, |m, (a, b)| m.max((*a - *b).abs().max_element())) / top
}
