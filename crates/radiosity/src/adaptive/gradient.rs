//! Gradient refinement after a solve: split elements whose radiosity differs sharply from a
//! neighbour's, where one constant value per element cannot follow the solution.

use prism_core::Rgb;
use prism_core::color::luminance;

use super::geom::SIZE_SLACK;
use super::neighbours::Neighbours;
use crate::hierarchy::{Discrete, Hierarchy};

/// When [`refine`] splits an element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineSettings {
    /// Split where the luminance of two neighbours differs by more than this fraction of the
    /// brighter one.
    pub threshold: f32,
    /// ... but never count the brighter one as less than this fraction of the scene's mean
    /// (area-weighted) luminance: in dark corners tiny absolute differences are large
    /// relative ones, and they would refine forever for nothing visible.
    pub floor: f32,
    /// Elements whose longest edge is at most this are not split.
    pub min_size: f32,
    /// At most this many splits per call, the highest contrasts first (`None`: no limit).
    pub max_splits: Option<usize>,
}

impl Default for RefineSettings {
    /// Suits a scene a few units across, such as the Cornell box with its 2-unit walls.
    fn default() -> Self {
        RefineSettings { threshold: 0.25, floor: 0.05, min_size: 0.05, max_splits: None }
    }
}

impl RefineSettings {
    pub fn new(threshold: f32, min_size: f32) -> Self {
        RefineSettings { threshold, min_size, ..Default::default() }
    }
}

/// What one [`refine`] call found and did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefineReport {
    pub elements_before: usize,
    /// Neighbour pairs compared.
    pub pairs: usize,
    /// Elements over the threshold against some neighbour.
    pub over_threshold: usize,
    /// Of those, the ones already at the minimum size (left alone).
    pub at_min_size: usize,
    /// Elements split (each into 2 or 4).
    pub split: usize,
    /// Leaves after splitting: what the next [`Discrete::new`] will hold.
    pub elements_after: usize,
    /// The largest neighbour contrast seen.
    pub max_contrast: f32,
}

/// Splits every element of `d` (a discretisation of `h`) whose radiosity differs from a
/// neighbour's by more than `settings.threshold` and which is larger than the minimum size.
/// The comparison uses reflected radiosity (`radiosity - emission`), so the edge of a light
/// set into a ceiling is not taken for a shadow. Rebuild [`Discrete::new`] and solve again
/// afterwards; [`adapt`] does that in a loop.
///
/// # Panics
/// If `radiosity` does not have one value per element of `d`.
pub fn refine(h: &mut Hierarchy, d: &Discrete, radiosity: &[Rgb], settings: &RefineSettings) -> RefineReport {
    assert_eq!(radiosity.len(), d.len(), "refine needs one radiosity per element");
    let mut report = RefineReport { elements_before: d.len(), elements_after: d.len(), ..Default::default() };
    if d.is_empty() {
        return report;
    }
    let nb = Neighbours::of_discrete(d);
    report.pairs = nb.pairs();
    let y: Vec<f32> =
        (0..d.len()).map(|e| luminance((radiosity[e] - d.emission[e]).max(Rgb::ZERO)).max(0.0)).collect();
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for (&y, &a) in y.iter().zip(&d.area) {
        sum += (y * a) as f64;
        area += a as f64;
    }
    let mean = if area > 0.0 { (sum / area) as f32 } else { 0.0 };
    let floor = (settings.floor * mean).max(f32::MIN_POSITIVE);
    let contrast: Vec<f32> = (0..d.len())
        .map(|e| {
            nb.of(e).iter().fold(0.0f32, |c, &f| {
                let (a, b) = (y[e], y[f as usize]);
                c.max((a - b).abs() / a.max(b).max(floor))
            })
        })
        .collect();
    report.max_contrast = contrast.iter().copied().fold(0.0, f32::max);
    let mut chosen: Vec<usize> = Vec::new();
    for (e, &c) in contrast.iter().enumerate() {
        let over = c > settings.threshold; // false for NaN, from a broken solution
        if !over {
            continue;
        }
        report.over_threshold += 1;
        let node = &h.nodes[d.elements[e] as usize];
        if !node.is_leaf() {
            continue; // `d` is older than `h`: this element has been split already
        }
        if d.polygon[e].longest_edge() <= settings.min_size * SIZE_SLACK {
            report.at_min_size += 1;
        } else {
            chosen.push(e);
        }
    }
    if let Some(max) = settings.max_splits {
        chosen.sort_by(|&a, &b| contrast[b].total_cmp(&contrast[a]).then(a.cmp(&b)));
        chosen.truncate(max);
    }
    for &e in &chosen {
        let kids = h.subdivide(d.elements[e]);
        if !kids.is_empty() {
            report.split += 1;
            report.elements_after += kids.len() - 1;
        }
    }
    report
}

/// The result of [`adapt`]: the final discretisation, its solution, and one report per
/// refinement round.
#[derive(Clone, Debug, Default)]
pub struct Adapted {
    pub discrete: Discrete,
    pub radiosity: Vec<Rgb>,
    pub rounds: Vec<RefineReport>,
}

/// Solve, refine, and solve again, until nothing more splits or after `max_rounds`
/// refinements. `solve` gets each discretisation and returns one radiosity per element.
pub fn adapt<E>(
    h: &mut Hierarchy,
    settings: &RefineSettings,
    max_rounds: usize,
    mut solve: impl FnMut(&Discrete) -> Result<Vec<Rgb>, E>,
) -> Result<Adapted, E> {
    let mut discrete = Discrete::new(h);
    let mut radiosity = solve(&discrete)?;
    let mut rounds = Vec::new();
    for _ in 0..max_rounds {
        let r = refine(h, &discrete, &radiosity, settings);
        rounds.push(r);
        if r.split == 0 {
            break;
        }
        discrete = Discrete::new(h);
        radiosity = solve(&discrete)?;
    }
    Ok(Adapted { discrete, radiosity, rounds })
}
