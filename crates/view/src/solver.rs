//! The radiosity solve on a thread of its own, so that the render thread stays free: while
//! it solves, the camera moves over the partly solved mesh (a coloured mesh of the latest
//! shot, rebuilt a few times a second) and the page's status line counts shots and the
//! energy still unshot. Dropping a [`Solver`] (the page left the method, or a setting the
//! solve depends on changed) stops the solve at its next shot, or before the first one
//! between the stages of its set-up.

use crate::radiosity::{RadiosityView, SolveKey, raster_scene};
use crate::rasterize::Drawn;
use crate::settings::Settings;
use prism_core::{Aabb, Camera, Mesh};
use prism_radiosity::output::coloured_mesh;
use prism_radiosity::solve::Progress;
use prism_radiosity::{Discrete, Hierarchy};
use prism_raster::{RasterOptions, RasterScene, Shading};
use prism_scene::Scene;
use serde_json::json;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// How often the partly solved mesh is rebuilt for display (a rebuild walks every element).
const MESH_EVERY: Duration = Duration::from_millis(250);

/// How far a solve has come.
#[derive(Clone, Debug, Default)]
pub struct Partial {
    /// Shots done (of the current adaptive round).
    pub shots: usize,
    /// Share of the energy not yet shot (1 before the first shot).
    pub unshot: f32,
    pub elements: usize,
    /// The radiosities after `mesh_shots` shots as a coloured mesh (`None` before the first).
    pub mesh: Option<Arc<Mesh>>,
    pub mesh_shots: usize,
    pub elapsed: Duration,
}

type Outcome = Result<Option<RadiosityView>, String>;

#[derive(Default)]
struct Slots {
    partial: Mutex<Partial>,
    result: Mutex<Option<Outcome>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A solve running (or finished) on its own thread.
pub struct Solver {
    pub key: SolveKey,
    stop: Arc<AtomicBool>,
    slots: Arc<Slots>,
}

impl Solver {
    /// Solve `scene` with `key`. The solve asks `keep_going` after every shot (false stops
    /// it), and calls `wake` when there is a new partial mesh or the outcome.
    pub fn start(
        scene: Scene,
        key: SolveKey,
        keep_going: impl Fn() -> bool + Send + 'static,
        wake: impl Fn() + Send + 'static,
    ) -> Result<Solver, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let slots = Arc::new(Slots {
            partial: Mutex::new(Partial { unshot: 1.0, ..Default::default() }),
            ..Default::default()
        });
        let (thread_stop, thread_slots) = (stop.clone(), slots.clone());
        std::thread::Builder::new()
            .name("prism-view-radiosity".into())
            .spawn(move || {
                let start = Instant::now();
                let mut shown: Option<Instant> = None;
                let mut report = |p: &Progress, h: &Hierarchy| {
                    // (The solve itself stops on `thread_stop`, passed below.)
                    if !keep_going() {
                        return false;
                    }
                    if let Progress::Shot { shot, shot_fraction, radiosity } = p {
                        let mut g = lock(&thread_slots.partial);
                        (g.shots, g.unshot, g.elements) = (*shot, 1.0 - *shot_fraction, radiosity.len());
                        g.elapsed = start.elapsed();
                        drop(g);
                        if shown.is_none_or(|t| t.elapsed() >= MESH_EVERY) {
                            shown = Some(Instant::now());
                            let d = Discrete::new(h);
                            if d.len() == radiosity.len() {
                                let mesh = Arc::new(coloured_mesh(h, &d, radiosity).mesh);
                                let mut g = lock(&thread_slots.partial);
                                (g.mesh, g.mesh_shots) = (Some(mesh), *shot);
                            }
                            wake();
                        }
                    }
                    true
                };
                // A panic in the solver (a bug) ends this solve with a message, not silence.
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    RadiosityView::solve(&scene, key, &mut report, Some(&thread_stop))
                }))
                .unwrap_or_else(|_| Err("the solver panicked".into()));
                *lock(&thread_slots.result) = Some(outcome);
                wake();
            })
            .map_err(|e| format!("cannot start the radiosity thread: {e}"))?;
        Ok(Solver { key, stop, slots })
    }

    pub fn partial(&self) -> Partial {
        lock(&self.slots.partial).clone()
    }

    /// The solution (`Ok(None)`: it was stopped), once the solve has ended.
    pub fn take_result(&self) -> Option<Outcome> {
        lock(&self.slots.result).take()
    }
}

impl Drop for Solver {
    fn drop(&mut self) {
        // The thread sees this at its next shot and ends; nobody waits for it.
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// What the camera sees while a solve runs: the latest partly solved mesh (as
/// [`RadiosityView`] draws a solution), or before the first shot the scene rasterized with
/// its own lights.
#[derive(Default)]
pub struct SolvingView {
    mesh: Option<(Arc<Mesh>, RasterScene)>,
    plain: Option<RasterScene>,
}

impl SolvingView {
    /// One frame of `p`; raising `cancel` stops it (its image is then partial: throw it away).
    pub fn draw(
        &mut self,
        scene: &Scene,
        p: &Partial,
        camera: &Camera,
        s: &Settings,
        cancel: Option<&AtomicBool>,
    ) -> Result<Drawn, String> {
        let t = Instant::now();
        let (rs, o) = match &p.mesh {
            Some(m) => {
                if self.mesh.as_ref().is_none_or(|(k, _)| !Arc::ptr_eq(k, m)) {
                    let rs = raster_scene(m, camera, scene.settings.background, Aabb::EMPTY);
                    self.mesh = Some((m.clone(), rs));
                }
                let o = RasterOptions {
                    shading: Shading::Gouraud,
                    emitters_as_lights: false,
                    ..Default::default()
                };
                (self.mesh.as_ref().map(|(_, rs)| rs), o)
            }
            None => {
                let rs = self.plain.get_or_insert_with(|| RasterScene::new(scene));
                (Some(&*rs), RasterOptions { shading: s.raster_shading(), ..Default::default() })
            }
        };
        let Some(rs) = rs else { return Err("no mesh to draw".into()) };
        let out = crate::rasterize::render(rs, camera, &o, cancel)?;
        let stats = json!({
            "kind": "radiosity_solving",
            "shots": p.shots,
            "unshot": p.unshot,
            "elements": p.elements,
            "mesh_shots": p.mesh.as_ref().map(|_| p.mesh_shots),
            "elapsed_ms": p.elapsed.as_secs_f64() * 1e3,
            "refine": s.refine,
            "triangles_drawn": out.stats.triangles_drawn,
        });
        Ok(Drawn { image: out.image, stats, time_ms: t.elapsed().as_secs_f64() * 1e3 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cornell() -> Scene {
        prism_scene::builtin::builtin("cornell").expect("the Cornell box")
    }

    fn wait_for<T>(what: &str, f: impl Fn() -> Option<T>) -> T {
        let t = Instant::now();
        loop {
            if let Some(x) = f() {
                return x;
            }
            assert!(t.elapsed() < Duration::from_secs(120), "no {what} within two minutes");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// A solve reports shots and a partly solved mesh as it goes, and dropping its solver
    /// stops it at the next shot, with nothing solved.
    #[test]
    fn a_solve_reports_progress_and_stops_when_dropped() {
        let key = SolveKey { refine: 0, patch_size: 0.0, element_size: 0.0 };
        let woken = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let w = woken.clone();
        let solver = Solver::start(
            cornell(),
            key,
            || true,
            move || {
                w.fetch_add(1, Ordering::SeqCst);
            },
        )
        .expect("started");
        let p = wait_for("partly solved mesh", || {
            let p = solver.partial();
            (p.mesh.is_some() && p.shots >= 2).then_some(p)
        });
        let (shots, unshot, elements) = (p.shots, p.unshot, p.elements);
        assert!(unshot < 1.0 && elements > 1000, "{shots} shots, {unshot} unshot, {elements} elements");
        assert!(woken.load(Ordering::SeqCst) >= 1, "the render thread was not woken");
        let slots = solver.slots.clone();
        drop(solver);
        let outcome = wait_for("outcome", || lock(&slots.result).take());
        assert!(matches!(outcome, Ok(None)), "a dropped solve still solved");
        let last = lock(&slots.partial).shots;
        assert!(last < shots + 50, "{last} shots after the drop at {shots}");
    }

    /// A solve dropped before its first shot stops in its set-up: it never reaches a shot
    /// (where `keep_going` is asked), and ends with nothing solved. (Elements of 0.02, 69,560
    /// of them, take about 0.1 s to set up and shoot once: the drop comes long before.)
    #[test]
    fn a_solve_dropped_before_its_first_shot_stops_in_its_set_up() {
        let key = SolveKey { refine: 0, patch_size: 0.25, element_size: 0.02 };
        let asked = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let a = asked.clone();
        let keep_going = move || {
            a.fetch_add(1, Ordering::SeqCst);
            true
        };
        let solver = Solver::start(cornell(), key, keep_going, || {}).expect("started");
        let slots = solver.slots.clone();
        drop(solver);
        let outcome = wait_for("outcome", || lock(&slots.result).take());
        assert!(matches!(outcome, Ok(None)), "a dropped solve still solved");
        assert_eq!(asked.load(Ordering::SeqCst), 0, "the dropped solve shot");
    }
}
