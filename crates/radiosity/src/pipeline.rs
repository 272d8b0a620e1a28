//! The whole job: scene -> surfaces -> patches and elements -> form factors -> solution.

use prism_scene::Scene;
use prism_scene::tessellate::Tessellation;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::adaptive::{
    RefineReport, RefineSettings, ShadowReport, ShadowSettings, presubdivide_shadows, refine,
};
use crate::error::Result;
use crate::hierarchy::{Discrete, Hierarchy, Sizes};
use crate::solve::{self, Method, Progress, Solution, SolveSettings};
use crate::surface::{SceneSurfaces, scene_surfaces};
use crate::transport::{FormFactorSettings, Transport};

/// Everything a radiosity solution depends on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Settings {
    /// Patch and element sizes; `None` picks them from the scene (see [`default_sizes`]).
    pub sizes: Option<Sizes>,
    pub form_factors: FormFactorSettings,
    pub solve: SolveSettings,
    pub tessellation: Tessellation,
    pub adaptive: Adaptive,
}

/// Adaptive subdivision (section 8.2): shadow outlines found by rays before solving, and
/// rounds of splitting where neighbours differ after each solution. Off by default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Adaptive {
    /// Cast rays from the lights past occluder edges and split where they land.
    pub shadows: bool,
    /// Solve-and-refine rounds after the first solution.
    pub rounds: usize,
    /// Relative luminance difference between neighbours that splits them.
    pub threshold: f32,
    /// Smallest element (longest edge); 0 picks a quarter of the element size.
    pub min_size: f32,
}

/// A solved scene: the hierarchy (for output and display) and the solution.
pub struct Solved {
    pub input: SceneSurfaces,
    pub hierarchy: Hierarchy,
    pub solution: Solution,
    pub sizes: Sizes,
    pub shadow_report: Option<ShadowReport>,
    pub refine_reports: Vec<RefineReport>,
}

/// Patches a tenth of the scene's largest surface side, elements a quarter of that.
pub fn default_sizes(input: &SceneSurfaces) -> Sizes {
    let longest = input.surfaces.iter().map(|s| s.polygon.longest_edge()).fold(0.0f32, f32::max);
    let patch = (longest / 8.0).max(1e-6);
    Sizes { patch, element: patch / 4.0 }
}

/// The uniform element size that cuts surfaces of total `area` into about `count` square
/// elements (for benchmarks that ask for 1,000 or 100,000 elements).
pub fn element_size_for(area: f64, count: usize) -> f32 {
    (area / count.max(1) as f64).sqrt() as f32
}

/// A distance beyond the scene (where directional light comes from).
fn far_distance(input: &SceneSurfaces) -> f32 {
    let mut b = prism_core::Aabb::EMPTY;
    for t in &input.occluders {
        for v in t {
            b = b.union_point(*v);
        }
    }
    (b.max - b.min).length().max(1.0) * 4.0
}

pub use crate::solve::{SceneProgress, quiet};

/// The result of an `_until` solve given no flag, which nothing can stop.
fn uncancelled<T>(r: Result<Option<T>>) -> Result<T> {
    r.map(|o| o.expect("only a raised flag stops the set-up, and there is none"))
}

/// Solves `scene`, reporting progress to `progress`.
pub fn solve_scene(scene: &Scene, s: &Settings, progress: &mut SceneProgress) -> Result<Solved> {
    uncancelled(solve_scene_until(scene, s, progress, None))
}

/// [`solve_scene`] that an interactive viewer can abandon before the first shot, when
/// `progress` cannot stop it yet: `cancel`, once raised, stops the set-up between its stages
/// (surfaces, visibility, patches and elements, shadow subdivision, direct light) and
/// returns `Ok(None)`; from the first shot on it stops the solve as `progress` returning
/// false does (the solution then has `interrupted` set). A flag that stays lowered (or none)
/// gives exactly [`solve_scene`]'s solution.
pub fn solve_scene_until(
    scene: &Scene,
    s: &Settings,
    progress: &mut SceneProgress,
    cancel: Option<&AtomicBool>,
) -> Result<Option<Solved>> {
    let raised = || cancel.is_some_and(|c| c.load(Ordering::SeqCst));
    let mut progress = |p: Progress, h: &Hierarchy| !raised() && progress(p, h);
    let progress: &mut SceneProgress = &mut progress;
    let input = scene_surfaces(scene, &s.tessellation)?;
    let sizes = s.sizes.unwrap_or_else(|| default_sizes(&input));
    sizes.check()?;
    if s.solve.method == Method::Hierarchical {
        // It builds patches only (below), but refines toward the element size.
        crate::hierarchy::check_element_budget(&input, sizes)?;
    }
    if raised() {
        return Ok(None);
    }
    let transport = Transport::new(&input, s.form_factors)?;
    if raised() {
        return Ok(None);
    }
    let far = far_distance(&input);
    let mut hierarchy = if s.solve.method == Method::Hierarchical {
        // The hierarchy grows where the oracle asks: start from the patches only.
        Hierarchy::build(scene, input.clone(), Sizes { patch: sizes.patch, element: sizes.patch })?
    } else {
        Hierarchy::build(scene, input.clone(), sizes)?
    };
    if raised() {
        return Ok(None);
    }
    let a = &s.adaptive;
    let min_size = if a.min_size > 0.0 { a.min_size } else { sizes.element / 4.0 };
    let hierarchical = s.solve.method == Method::Hierarchical;
    let shadow_report = (a.shadows && !hierarchical).then(|| {
        let settings = ShadowSettings { min_size, ..Default::default() }.with_lights(&scene.lights);
        presubdivide_shadows(&mut hierarchy, &input, &settings)
    });
    if raised() {
        return Ok(None);
    }
    let Some(mut solution) =
        solve_hierarchy_until(&mut hierarchy, &transport, scene, far, sizes, &s.solve, progress, cancel)?
    else {
        return Ok(None);
    };
    let mut refine_reports = Vec::new();
    if !hierarchical && !solution.stats.interrupted {
        let rs = RefineSettings::new(if a.threshold > 0.0 { a.threshold } else { 0.25 }, min_size);
        for _ in 0..a.rounds {
            let r = refine(&mut hierarchy, &solution.discrete, &solution.radiosity, &rs);
            refine_reports.push(r);
            if r.split == 0 {
                break;
            }
            solution = solve_hierarchy(&mut hierarchy, &transport, scene, far, sizes, &s.solve, progress)?;
            if solution.stats.interrupted {
                break;
            }
        }
    }
    Ok(Some(Solved { input, hierarchy, solution, sizes, shadow_report, refine_reports }))
}

/// Solves an already built hierarchy with the chosen method.
pub fn solve_hierarchy(
    h: &mut Hierarchy,
    t: &Transport,
    scene: &Scene,
    far: f32,
    sizes: Sizes,
    s: &SolveSettings,
    progress: &mut SceneProgress,
) -> Result<Solution> {
    uncancelled(solve_hierarchy_until(h, t, scene, far, sizes, s, progress, None))
}

/// [`solve_hierarchy`], `Ok(None)` when `cancel` is raised between the direct light and the
/// first shot (shooting and matrix methods).
#[allow(clippy::too_many_arguments)]
fn solve_hierarchy_until(
    h: &mut Hierarchy,
    t: &Transport,
    scene: &Scene,
    far: f32,
    sizes: Sizes,
    s: &SolveSettings,
    progress: &mut SceneProgress,
    cancel: Option<&AtomicBool>,
) -> Result<Option<Solution>> {
    let raised = || cancel.is_some_and(|c| c.load(Ordering::SeqCst));
    Ok(Some(match s.method {
        Method::Hierarchical => {
            let mut hs = *s;
            if hs.min_area <= 0.0 {
                hs.min_area = sizes.element * sizes.element;
            }
            solve::hierarchical::solve(h, t, &scene.lights, far, &hs, progress)?
        }
        _ => {
            let d = Discrete::new(h);
            if raised() {
                return Ok(None);
            }
            let direct = solve::lights::direct_irradiance(&d, &scene.lights, t.visibility(), far);
            if raised() {
                return Ok(None);
            }
            let h: &Hierarchy = h;
            let mut report = |p: Progress| progress(p, h);
            match s.method {
                Method::Progressive => solve::progressive::solve(d, t, &direct, s, &mut report)?,
                _ => solve::matrix::solve(d, t, &direct, s, &mut report)?,
            }
        }
    }))
}
