//! Hierarchical radiosity (Hanrahan, Salzman and Aupperle 1991): instead of a form factor
//! between every pair of elements, energy flows along **links** between nodes of the
//! surfaces' quadtrees, each link at the coarsest level where its form factor is small
//! enough to treat as constant (the oracle: both estimates below `f_eps`, or the nodes too
//! small to split). Far or small exchanges link high in the trees, near and large ones low,
//! so the number of links grows about linearly with the number of elements instead of as
//! its square.
//!
//! Solving alternates **gathering** (each node collects `F B` over its links) and
//! **push-pull** (irradiance gathered at a node is pushed down to its leaves, where
//! `B = S + rho H`; radiosity is pulled back up as area-weighted means). Optionally, links
//! whose transport `rho F B` is large are refined after a first solution (BF refinement).

use std::time::Instant;

use glam::Vec3;
use prism_core::Rgb;
use prism_core::sampling::{Sampler, SamplerKind};
use prism_scene::Light;
use rayon::prelude::*;

use super::{Energy, Progress, SceneProgress, Solution, SolveSettings, SolveStats, relative_change};
use crate::error::{RadiosityError, Result};
use crate::hierarchy::{Discrete, Hierarchy, NONE};
use crate::transport::{Transport, pair_seed};

/// One link: the receiver node gathers `f * B[source]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    pub receiver: u32,
    pub source: u32,
    pub f: f32,
}

/// Solves `h` hierarchically; its leaves under the patches become the elements of the
/// solution. `lights` are the scene's point, spot and directional lights.
pub fn solve(
    h: &mut Hierarchy,
    t: &Transport,
    lights: &[Light],
    far: f32,
    settings: &SolveSettings,
    progress: &mut SceneProgress,
) -> Result<Solution> {
    if !(settings.f_eps > 0.0 && settings.min_area >= 0.0) {
        return Err(RadiosityError::Settings(format!(
            "hierarchical radiosity needs a positive form-factor threshold and minimum area (got {} and {})",
            settings.f_eps, settings.min_area
        )));
    }
    let mut own = *settings;
    if own.min_area <= 0.0 {
        own.min_area = (h.total_area() * 1e-4) as f32;
    }
    let settings = &own;
    let t0 = Instant::now();
    let roots: Vec<u32> = (0..h.nodes.len() as u32).filter(|&n| h.nodes[n as usize].parent == NONE).collect();
    let mut pairs = Vec::new();
    for &p in &roots {
        for &q in &roots {
            if p != q && may_exchange(h, p, q) {
                pairs.push((p, q));
            }
        }
    }
    let mut links = refine(h, pairs, settings, None);
    compute_link_factors(h, t, &mut links);
    let mut stats = SolveStats { patches: h.patches.len(), ..Default::default() };
    stats.form_factor_ms = t0.elapsed().as_secs_f64() * 1e3;

    let t1 = Instant::now();
    let mut state = State::new(h, t, lights, far);
    let mut rounds = 0;
    loop {
        let interrupted = state.iterate(h, &links, settings, &mut stats, progress);
        rounds += 1;
        if interrupted || settings.bf_eps <= 0.0 || rounds > 4 {
            stats.interrupted = interrupted;
            break;
        }
        // BF refinement: links that carry much radiosity go one level down.
        let mean_emitted = state.mean_source(h);
        let threshold = settings.bf_eps * mean_emitted;
        let (keep, redo): (Vec<Link>, Vec<Link>) = links.iter().partition(|l| {
            let rho = h.nodes[l.receiver as usize].rho.max_element();
            rho * l.f * state.b[l.source as usize].max_element() <= threshold || !can_split(h, l, settings)
        });
        if redo.is_empty() {
            break;
        }
        let tr = Instant::now();
        let pairs: Vec<(u32, u32)> = redo.iter().flat_map(|l| split_pair(h, l)).collect();
        let mut new = refine(h, pairs, settings, Some((&state.b, threshold)));
        compute_link_factors(h, t, &mut new);
        stats.form_factor_ms += tr.elapsed().as_secs_f64() * 1e3;
        links = keep;
        links.extend(new);
        // The gather walks links grouped by receiver.
        links.sort_unstable_by_key(|l| (l.receiver, l.source));
        state.grow(h, t, lights, far);
    }
    stats.links = links.len();
    stats.form_factors = links.len() as u64;
    stats.memory_bytes = links.len() * std::mem::size_of::<Link>();
    stats.solve_ms = t1.elapsed().as_secs_f64() * 1e3;

    let d = Discrete::new(h);
    stats.elements = d.len();
    let radiosity: Vec<Rgb> = d.elements.iter().map(|&n| state.b[n as usize]).collect();
    let irradiance: Vec<Rgb> = d.elements.iter().map(|&n| state.h_total[n as usize]).collect();
    let direct: Vec<Rgb> = d.elements.iter().map(|&n| state.direct[n as usize]).collect();
    let energy = Energy::equilibrium(&d, &direct, &radiosity, &irradiance);
    Ok(Solution { discrete: d, radiosity, stats, energy })
}

/// Whether any light can pass from `q` to `p`: some corner of each in front of the other.
fn may_exchange(h: &Hierarchy, p: u32, q: u32) -> bool {
    let (np, nq) = (&h.nodes[p as usize], &h.nodes[q as usize]);
    if np.surface == nq.surface {
        return false;
    }
    let (sp, sq) = (&h.surfaces[np.surface as usize], &h.surfaces[nq.surface as usize]);
    let front = |poly: &crate::surface::Polygon, o: Vec3, n: Vec3| {
        let eps = 1e-5 * poly.diameter();
        poly.vertices().iter().any(|v| (*v - o).dot(n) > eps)
    };
    front(&nq.polygon, np.centre, sp.normal) && front(&np.polygon, nq.centre, sq.normal)
}

/// The unoccluded form factor from node `p`'s centre to node `q` (the oracle's estimate).
#[inline]
fn estimate(h: &Hierarchy, p: u32, q: u32) -> f32 {
    let (np, nq) = (&h.nodes[p as usize], &h.nodes[q as usize]);
    Transport::unoccluded(np.centre, h.surfaces[np.surface as usize].normal, nq.polygon.vertices())
}

fn splittable(h: &Hierarchy, n: u32, settings: &SolveSettings) -> bool {
    let nd = &h.nodes[n as usize];
    !nd.is_leaf() || (nd.area > settings.min_area && nd.depth < crate::hierarchy::MAX_DEPTH)
}

fn can_split(h: &Hierarchy, l: &Link, settings: &SolveSettings) -> bool {
    splittable(h, l.receiver, settings) || splittable(h, l.source, settings)
}

/// The pairs replacing a link in BF refinement: the larger node's children against the other.
fn split_pair(h: &mut Hierarchy, l: &Link) -> Vec<(u32, u32)> {
    let (p, q) = (l.receiver, l.source);
    if h.nodes[q as usize].area > h.nodes[p as usize].area {
        h.subdivide(q).map(|c| (p, c)).collect()
    } else {
        h.subdivide(p).map(|c| (c, q)).collect()
    }
}

/// Hanrahan et al.'s Refine over a work list of (receiver, source) pairs: link when both
/// estimates are small (or a BF oracle is met), else split the node that looks larger from
/// the other and refine its children.
fn refine(
    h: &mut Hierarchy,
    mut work: Vec<(u32, u32)>,
    s: &SolveSettings,
    bf: Option<(&[Rgb], f32)>,
) -> Vec<Link> {
    let mut links = Vec::new();
    while let Some((p, q)) = work.pop() {
        if !may_exchange(h, p, q) {
            continue;
        }
        let (fpq, fqp) = (estimate(h, p, q), estimate(h, q, p));
        let small = match bf {
            None => fpq < s.f_eps && fqp < s.f_eps,
            Some((b, threshold)) => {
                // Nodes made during this refinement take their nearest solved ancestor's value.
                let mut a = q;
                while a as usize >= b.len() && h.nodes[a as usize].parent != NONE {
                    a = h.nodes[a as usize].parent;
                }
                let bq = b.get(a as usize).map_or(0.0, |b| b.max_element());
                h.nodes[p as usize].rho.max_element() * fpq * bq <= threshold
                    && fpq < s.f_eps
                    && fqp < s.f_eps
            }
        };
        let link = Link { receiver: p, source: q, f: 0.0 };
        if small {
            links.push(link);
        } else if fpq > fqp {
            if splittable(h, q, s) {
                let kids = h.subdivide(q);
                work.extend(kids.map(|c| (p, c)));
            } else if splittable(h, p, s) {
                let kids = h.subdivide(p);
                work.extend(kids.map(|c| (c, q)));
            } else {
                links.push(link);
            }
        } else if splittable(h, p, s) {
            let kids = h.subdivide(p);
            work.extend(kids.map(|c| (c, q)));
        } else if splittable(h, q, s) {
            let kids = h.subdivide(q);
            work.extend(kids.map(|c| (p, c)));
        } else {
            links.push(link);
        }
    }
    // A deterministic order whatever the work list did.
    links.sort_unstable_by_key(|l| (l.receiver, l.source));
    links
}

/// Each link's form factor: the mean over stratified points `a` of the receiver of the
/// exact point-to-polygon form factor from `a` to the source, each times the visibility of a
/// stratified point of the source from `a`. (The receiver's centre alone would be biased low
/// for large receivers: the kernel is convex in distance.)
fn compute_link_factors(h: &Hierarchy, t: &Transport, links: &mut [Link]) {
    let rays = t.settings.samples.max(1);
    let vis = t.visibility();
    links.par_iter_mut().for_each(|l| {
        let (np, nq) = (&h.nodes[l.receiver as usize], &h.nodes[l.source as usize]);
        let n = h.surfaces[np.surface as usize].normal;
        let nq_normal = h.surfaces[nq.surface as usize].normal;
        let seed = pair_seed(l.receiver as usize, l.source as usize);
        // The exact unoccluded factor averaged over the receiver, times the visible share of
        // the source weighted by the kernel cos cos / r^2: large sources are seen partly, and
        // an unweighted share of their area would over-count their far, dim parts.
        let (mut f, mut k_all, mut k_seen) = (0.0f32, 0.0f32, 0.0f32);
        for i in 0..rays {
            let mut sp = Sampler::with_kind(SamplerKind::Stratified, seed, 0, i, rays);
            let mut sq = Sampler::with_kind(SamplerKind::Stratified, seed, 1, i, rays);
            let a = point_in(&np.polygon, sp.next_2d());
            let fa = Transport::unoccluded(a, n, nq.polygon.vertices());
            if fa <= 0.0 {
                continue;
            }
            f += fa;
            let b = point_in(&nq.polygon, sq.next_2d());
            let d = b - a;
            let r2 = d.length_squared().max(1e-12);
            let k = (n.dot(d).max(0.0) * (-nq_normal.dot(d)).max(0.0) / (r2 * r2)).max(1e-30);
            k_all += k;
            if vis.visible(a, b) {
                k_seen += k;
            }
        }
        l.f = if k_all > 0.0 { f / rays as f32 * (k_seen / k_all) } else { 0.0 };
    });
}

/// A point of a tri or quad from a unit-square sample (bilinear for quads, folded square
/// for triangles).
fn point_in(p: &crate::surface::Polygon, u: glam::Vec2) -> Vec3 {
    let c = &p.corners;
    if p.count == 3 {
        let (a, b) = if u.x + u.y > 1.0 { (1.0 - u.x, 1.0 - u.y) } else { (u.x, u.y) };
        c[0] + (c[1] - c[0]) * a + (c[2] - c[0]) * b
    } else {
        (c[0] * (1.0 - u.x) + c[1] * u.x) * (1.0 - u.y) + (c[3] * (1.0 - u.x) + c[2] * u.x) * u.y
    }
}

/// Per-node values of the iteration.
struct State {
    /// Radiosity of every node.
    b: Vec<Rgb>,
    /// Irradiance gathered over a node's own links.
    gathered: Vec<Rgb>,
    /// At leaves: the total irradiance (own and inherited), for the energy bookkeeping.
    h_total: Vec<Rgb>,
    /// Direct irradiance of point lights, at leaves.
    direct: Vec<Rgb>,
    roots: Vec<u32>,
}

impl State {
    fn new(h: &Hierarchy, t: &Transport, lights: &[Light], far: f32) -> State {
        let mut s = State {
            b: Vec::new(),
            gathered: Vec::new(),
            h_total: Vec::new(),
            direct: Vec::new(),
            roots: Vec::new(),
        };
        s.grow(h, t, lights, far);
        s
    }

    /// Sizes the arrays to the hierarchy (after refinement added nodes); new leaves get the
    /// parent's radiosity and their own direct light.
    fn grow(&mut self, h: &Hierarchy, t: &Transport, lights: &[Light], far: f32) {
        let n = h.nodes.len();
        let old = self.b.len();
        self.roots = (0..n as u32).filter(|&i| h.nodes[i as usize].parent == NONE).collect();
        for i in old..n {
            let parent = h.nodes[i].parent;
            let b = if parent == NONE { h.nodes[i].emission } else { self.b[parent as usize] };
            self.b.push(b);
        }
        self.gathered.resize(n, Rgb::ZERO);
        self.h_total.resize(n, Rgb::ZERO);
        let new_direct: Vec<Rgb> = (old..n)
            .into_par_iter()
            .map(|i| {
                let nd = &h.nodes[i];
                let normal = h.surfaces[nd.surface as usize].normal;
                super::lights::irradiance_at(nd.centre, normal, lights, t.visibility(), far)
            })
            .collect();
        self.direct.extend(new_direct);
    }

    fn source(&self, h: &Hierarchy, n: usize) -> Rgb {
        h.nodes[n].emission + h.nodes[n].rho * self.direct[n]
    }

    /// The area-weighted mean source radiosity of the leaves.
    fn mean_source(&self, h: &Hierarchy) -> f32 {
        let (mut s, mut a) = (0.0f64, 0.0f64);
        for (i, nd) in h.nodes.iter().enumerate() {
            if nd.is_leaf() {
                s += (self.source(h, i).max_element() * nd.area) as f64;
                a += nd.area as f64;
            }
        }
        (s / a.max(1e-30)) as f32
    }

    /// Gather and push-pull until converged; true if the callback stopped it.
    fn iterate(
        &mut self,
        h: &Hierarchy,
        links: &[Link],
        settings: &SolveSettings,
        stats: &mut SolveStats,
        progress: &mut SceneProgress,
    ) -> bool {
        // Links grouped by receiver (they are sorted) for a parallel gather.
        let mut starts = vec![0u32; h.nodes.len() + 1];
        for l in links {
            starts[l.receiver as usize + 1] += 1;
        }
        for i in 0..h.nodes.len() {
            starts[i + 1] += starts[i];
        }
        debug_assert!(links.is_sorted_by_key(|l| (l.receiver, l.source)), "links grouped by receiver");
        let mut leaves_old = Vec::new();
        // Reported per element in the order of the discretisation (as the solution is).
        let elements = Discrete::new(h).elements;
        for it in 1..=settings.max_iterations.max(1) {
            let b = &self.b;
            self.gathered.par_iter_mut().enumerate().for_each(|(n, g)| {
                let r = starts[n] as usize..starts[n + 1] as usize;
                *g = links[r].iter().map(|l| b[l.source as usize] * l.f).sum();
            });
            for r in 0..self.roots.len() {
                let root = self.roots[r];
                self.push_pull(h, root, Rgb::ZERO);
            }
            let leaves: Vec<Rgb> = elements.iter().map(|&n| self.b[n as usize]).collect();
            stats.iterations += 1;
            stats.residual =
                if leaves_old.len() == leaves.len() { relative_change(&leaves_old, &leaves) } else { 1.0 };
            if !progress(
                Progress::Iteration { iteration: it, residual: stats.residual, radiosity: &leaves },
                h,
            ) {
                return true;
            }
            if stats.residual < settings.tolerance {
                break;
            }
            leaves_old = leaves;
        }
        false
    }

    /// Pushes `down` (irradiance gathered by ancestors) to the leaves, returns the node's
    /// area-weighted radiosity.
    fn push_pull(&mut self, h: &Hierarchy, n: u32, down: Rgb) -> Rgb {
        let nd = h.nodes[n as usize];
        let down = down + self.gathered[n as usize];
        let b = if nd.is_leaf() {
            self.h_total[n as usize] = down;
            self.source(h, n as usize) + nd.rho * down
        } else {
            let mut sum = Rgb::ZERO;
            let mut area = 0.0;
            for c in nd.children() {
                let a = h.nodes[c as usize].area;
                sum += self.push_pull(h, c, down) * a;
                area += a;
            }
            if area > 0.0 { sum / area } else { Rgb::ZERO }
        };
        self.b[n as usize] = b;
        b
    }
}
