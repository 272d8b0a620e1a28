//! The render thread: one loop that renders what the shared state asks for, at native speed
//! on every core, and publishes each frame once for all clients.
//!
//! Sockets change [`ViewState`] under its lock, bump a generation and raise the cancel flag;
//! the loop lowers the flag under the same lock when it takes a snapshot, so a change can
//! never be missed, and a frame in flight for an old camera stops within a pixel. Frames go
//! out through a `watch` channel, which holds only the latest: a slow client skips frames
//! rather than queueing them.

use crate::camera::camera_at;
use crate::encode::encode;
use crate::frame::Frame;
use crate::god::GodView;
use crate::protocol::{CameraPose, Method};
use crate::radiosity::{RadiosityView, SolveKey, solving_message};
use crate::rasterize::{Painter, draw_culled};
use crate::settings::{Invalidates, ViewState};
use crate::solver::{Solver, SolvingView};
use crate::tracer::{Accumulation, Pass, Tracer};
use crate::volume::VolumeTarget;
use prism_core::{Camera, HdrImage};
use prism_raster::cull::Culler;
use prism_raster::worlds::World;
use serde_json::{Value, json};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// Everything the sockets and the render thread share.
pub struct Shared {
    pub state: Mutex<ViewState>,
    pub wake: Condvar,
    /// Raised with every change that makes the frame in flight useless.
    pub cancel: AtomicBool,
    /// Raised with the changes that make a marching-cubes extraction in flight useless (its
    /// level, the clip box, the method): a camera move does not, since the surface does not
    /// depend on it, and a drag would otherwise never let a long extraction finish.
    pub cancel_extraction: AtomicBool,
    pub frames: watch::Sender<Option<Arc<Frame>>>,
    /// The linear image of the latest frame, for saving.
    pub latest: Mutex<Option<Arc<HdrImage>>>,
    /// The latest frame's camera and transfer function as files, for saving.
    pub snippets: Mutex<Snippets>,
    pub default_pose: CameraPose,
    pub shutdown: AtomicBool,
}

impl Shared {
    pub fn lock(&self) -> MutexGuard<'_, ViewState> {
        // A panic elsewhere while holding the lock leaves plain data behind: keep serving.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Apply `f` to the state, which says what the change invalidates, and wake the render
    /// thread for it.
    pub fn change(&self, f: impl FnOnce(&mut ViewState) -> Invalidates) {
        let mut g = self.lock();
        let surface = extraction_inputs(&g.settings);
        match f(&mut g) {
            Invalidates::Nothing => return,
            Invalidates::Encoding => g.encode_generation += 1,
            Invalidates::Render => {
                g.render_generation += 1;
                self.cancel.store(true, Ordering::SeqCst);
                if extraction_inputs(&g.settings) != surface {
                    self.cancel_extraction.store(true, Ordering::SeqCst);
                }
            }
        }
        drop(g);
        self.wake.notify_all();
    }

    pub fn stop(&self) {
        self.shutdown.store(true, Ordering::SeqCst);
        self.cancel.store(true, Ordering::SeqCst);
        self.cancel_extraction.store(true, Ordering::SeqCst);
        self.wake.notify_all();
    }
}

/// What an isosurface extraction depends on: the method (it is thrown away when the page
/// leaves `iso`), the level and the clip box.
fn extraction_inputs(s: &crate::settings::Settings) -> (Method, u32, [u32; 6]) {
    (s.method, s.iso.to_bits(), s.clip.map(f32::to_bits))
}

/// The latest frame's camera as a scene snippet and transfer function as a `--tf` file.
#[derive(Clone, Debug, Default)]
pub struct Snippets {
    pub camera: String,
    pub transfer: Option<String>,
}

/// The renderers, each built on first use and kept.
pub struct Engine {
    shared: Arc<Shared>,
    lens: Camera,
    /// The world until the culler takes it.
    world: Option<World>,
    culler: Option<Culler>,
    tracer: Option<Tracer>,
    painter: Option<Painter>,
    radiosity: Option<RadiosityView>,
    /// The solve running for the radiosity method, what is drawn meanwhile, and the last
    /// solve that failed (not started again for the same settings).
    solver: Option<Solver>,
    solving: SolvingView,
    solve_failed: Option<(SolveKey, String)>,
    god: Option<GodView>,
    cost: Option<crate::cost::CostView>,
    volume: Option<VolumeTarget>,
    iso: Option<crate::iso::IsoView>,
    /// Extractions abandoned for a newer level, box or method (shown with the `iso` stats).
    extractions_stopped: u64,
    /// The clip box of the volume drawn and its cropped grid (`None`: the whole volume).
    clipped: ([f32; 6], Option<prism_volume::render::PreparedVolume>),
    acc: Option<Accumulation>,
    acc_generation: u64,
    preview_shown: bool,
    rendered_generation: u64,
    encoded_generation: u64,
    /// The last frame's linear image and header, encoded again for an exposure change.
    last: Option<(Arc<HdrImage>, Value)>,
    seq: u64,
}

/// A volume preview's width and height are the frame's over this.
pub const VOLUME_PREVIEW_DIVISOR: u32 = 2;

/// Methods that draw a smaller frame while the user drags: the direct volume renderers (the
/// isosurface is a rasterized mesh, fast at any size).
fn volume_previews(m: Method) -> bool {
    Method::VOLUME.contains(&m) && m != Method::Iso
}

/// What the loop does next.
enum Next {
    Work,
    Wait(Option<Duration>),
}

impl Engine {
    /// `world`, `culler` (which holds the world) or `volume` must be given.
    pub fn new(
        shared: Arc<Shared>,
        world: Option<World>,
        culler: Option<Culler>,
        volume: Option<VolumeTarget>,
    ) -> Option<Engine> {
        let lens = match (&world, &culler, &volume) {
            (Some(w), _, _) => w.scene.camera.clone(),
            (None, Some(c), _) => c.world().scene.camera.clone(),
            (None, None, Some(v)) => v.camera(512, 512),
            (None, None, None) => return None,
        };
        Some(Engine {
            shared,
            lens,
            world,
            culler,
            tracer: None,
            painter: None,
            radiosity: None,
            solver: None,
            solving: SolvingView::default(),
            solve_failed: None,
            god: None,
            cost: None,
            volume,
            iso: None,
            extractions_stopped: 0,
            clipped: (crate::clip::NONE, None),
            acc: None,
            acc_generation: u64::MAX,
            preview_shown: false,
            rendered_generation: u64::MAX,
            encoded_generation: u64::MAX,
            last: None,
            seq: 0,
        })
    }

    /// The surfaces' world (`None` for a volume).
    fn world(&self) -> Option<&World> {
        self.world.as_ref().or(self.culler.as_ref().map(|c| c.world()))
    }

    fn next(&self, st: &ViewState, now: Instant) -> Next {
        if st.render_generation != self.rendered_generation || st.encode_generation != self.encoded_generation
        {
            return Next::Work;
        }
        if !st.settings.method.progressive() {
            // A volume preview from a drag is drawn again in full once the drag is over (or
            // its deadline passes).
            if self.preview_shown && volume_previews(st.settings.method) {
                return match st.interactive(now) {
                    true => Next::Wait(st.interactive_until.map(|t| t.saturating_duration_since(now))),
                    false => Next::Work,
                };
            }
            return Next::Wait(None);
        }
        if st.interactive(now) {
            // A preview is up; refine once the drag is over (or its deadline passes).
            return Next::Wait(st.interactive_until.map(|t| t.saturating_duration_since(now)));
        }
        let passes = self.acc.as_ref().map_or(0, |a| a.passes);
        if self.preview_shown || passes < st.settings.spp { Next::Work } else { Next::Wait(None) }
    }

    /// Render until told to stop.
    pub fn run(mut self) {
        let shared = self.shared.clone();
        loop {
            let st = {
                let mut g = shared.lock();
                loop {
                    if shared.shutdown.load(Ordering::SeqCst) {
                        return;
                    }
                    match self.next(&g, Instant::now()) {
                        Next::Work => break,
                        Next::Wait(None) => g = shared.wake.wait(g).unwrap_or_else(|e| e.into_inner()),
                        Next::Wait(Some(d)) => {
                            g = shared.wake.wait_timeout(g, d).unwrap_or_else(|e| e.into_inner()).0;
                        }
                    }
                }
                shared.cancel.store(false, Ordering::SeqCst);
                shared.cancel_extraction.store(false, Ordering::SeqCst);
                g.clone()
            };
            // A renderer that panics (a bug) must not take the viewer down with it: the
            // frame is dropped with a status line, and the next change renders again.
            let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.step(&st)));
            if let Err(e) = step {
                let why = e
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| e.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic".into());
                self.rendered_generation = st.render_generation;
                self.encoded_generation = st.encode_generation;
                self.status(&format!("{} failed: {}", st.settings.method.name(), why.replace('\n', " ")));
            }
        }
    }

    fn step(&mut self, st: &ViewState) {
        let s = &st.settings;
        if s.method != Method::Radiosity {
            // A solve is of no use to another method: stop it now (its set-up does not ask
            // `keep_going`, only its shots do).
            self.solver = None;
        }
        let Some(camera) = camera_at(&self.lens, &st.pose, s.width, s.height) else {
            // (The protocol refuses degenerate poses; nothing to draw if one got here.)
            self.rendered_generation = st.render_generation;
            return;
        };
        if st.render_generation != self.acc_generation {
            self.acc = None;
            self.acc_generation = st.render_generation;
        }
        let fresh = st.render_generation != self.rendered_generation;
        let shared = self.shared.clone();
        let cancel = &shared.cancel;
        // Volume, iso, radiosity and rasterized frames: only a frame for a pose or transfer
        // function the user has stopped at (or a setting) stops when something changes.
        // Frames during a drag always finish, or a drag sending moves faster than frames
        // take would never see one.
        let stoppable = (!st.interactive(Instant::now())).then_some(cancel);
        let (image, stats, render_ms, preview) = match s.method {
            Method::Raycast | Method::Whitted | Method::Path | Method::Bdpt | Method::Sppm => {
                let passes = self.acc.as_ref().map_or(0, |a| a.passes);
                let preview = st.interactive(Instant::now());
                if (preview && !fresh) || (!preview && passes >= s.spp) {
                    return self.encode_again(st);
                }
                if self.tracer.is_none() {
                    let Some(scene) = self.world().map(|w| w.scene.clone()) else { return self.refuse(st) };
                    self.status(&format!(
                        "building the ray tracer's BVH over {} triangles",
                        scene.triangle_count()
                    ));
                    self.tracer = Some(Tracer::new(scene));
                }
                let Some(tracer) = self.tracer.as_mut() else { return };
                let result = if preview {
                    tracer.preview(&camera, s, cancel)
                } else {
                    tracer.refine(&mut self.acc, &camera, s, cancel)
                };
                let Some(Pass { image, stats, time }) = result else { return };
                self.preview_shown = preview;
                let acc = self.acc.as_ref();
                let total = acc.map_or(stats, |a| a.stats);
                let secs = time.as_secs_f64().max(1e-9);
                let stats = json!({
                    "kind": "trace",
                    "primitives": tracer.primitive_count(),
                    "spp": if preview { 1 } else { acc.map_or(0, |a| a.passes) },
                    "target_spp": s.spp,
                    "rays": {
                        "primary": total.primary, "shadow": total.shadow,
                        "reflection": total.reflection, "refraction": total.refraction,
                        "total": total.total(), "max_depth": total.max_depth,
                    },
                    "pass_rays": stats.total(),
                    "mrays_per_s": stats.total() as f64 / secs / 1e6,
                    "accumulated_ms": acc.map_or(0.0, |a| a.time.as_secs_f64() * 1e3),
                });
                (image, stats, secs * 1e3, preview)
            }
            Method::Dvr
            | Method::Mip
            | Method::ShearWarp
            | Method::Splat
            | Method::SlicesAxis
            | Method::SlicesView
            | Method::Iso => {
                // While the user drags the camera or a transfer-function point, a frame of a
                // quarter of the pixels; the full frame follows when the drag ends.
                let preview = volume_previews(s.method) && st.interactive(Instant::now());
                if !fresh && (preview || !self.preview_shown) {
                    return self.encode_again(st);
                }
                let small = (s.width / VOLUME_PREVIEW_DIVISOR).max(1);
                let small = (small, (s.height / VOLUME_PREVIEW_DIVISOR).max(1));
                let camera = match preview {
                    true => {
                        camera_at(&self.lens, &st.pose, small.0, small.1).unwrap_or_else(|| camera.clone())
                    }
                    false => camera.clone(),
                };
                let Some(v) = self.volume.as_ref() else { return self.refuse(st) };
                let tf = match (&st.opacity, &st.colors) {
                    (None, None) => v.transfer.clone(),
                    (o, c) => match v.edited(o.as_deref(), c.as_deref()) {
                        Ok(tf) => tf,
                        Err(e) => {
                            self.rendered_generation = st.render_generation;
                            return self.status(&format!("transfer function: {e}"));
                        }
                    },
                };
                if self.clipped.0 != s.clip {
                    self.clipped = (s.clip, crate::clip::clipped(&v.volume, &s.clip));
                    self.iso = None;
                }
                let pv = self.clipped.1.as_ref().unwrap_or(&v.volume);
                let (image, stats, ms) = if s.method == Method::Iso {
                    if self.iso.as_ref().is_none_or(|i| i.level() != s.iso) {
                        self.iso = None;
                        let stop = Some(&shared.cancel_extraction);
                        match crate::iso::IsoView::extract(pv, s.iso, &camera, stop) {
                            Ok(Some(i)) => self.iso = Some(i),
                            Ok(None) => {
                                // A new level (or box, or method) is already waiting.
                                self.extractions_stopped += 1;
                                return;
                            }
                            Err(e) => {
                                self.rendered_generation = st.render_generation;
                                return self.status(&format!("isosurface: {e}"));
                            }
                        }
                    }
                    let Some(iso) = self.iso.as_mut() else { return };
                    match iso.draw(&tf, &camera, stoppable) {
                        Ok(_) if stoppable.is_some_and(|c| c.load(Ordering::SeqCst)) => return,
                        Ok(mut d) => {
                            d.1["extractions_stopped"] = json!(self.extractions_stopped);
                            d
                        }
                        Err(e) => {
                            self.rendered_generation = st.render_generation;
                            return self.status(&format!("isosurface: {e}"));
                        }
                    }
                } else {
                    // `None`: stopped by a change; the next generation is already waiting.
                    let Some(d) = crate::volume::draw_prepared(pv, s.method, &tf, &camera, stoppable) else {
                        return;
                    };
                    d
                };
                self.shared.snippets.lock().unwrap_or_else(|e| e.into_inner()).transfer =
                    Some(tf.to_toml_string());
                self.preview_shown = preview;
                (image, stats, ms, preview)
            }
            Method::Cost => {
                if !fresh {
                    return self.encode_again(st);
                }
                if self.cost.is_none() {
                    self.status("building a BVH over the triangles for the traversal-cost view");
                    let scene = match (&self.culler, self.world()) {
                        (Some(c), _) => c.scene().clone(),
                        (None, Some(w)) => prism_raster::RasterScene::new(&w.scene),
                        (None, None) => return self.refuse(st),
                    };
                    self.cost = Some(crate::cost::CostView::new(&scene));
                }
                if let Some(c) = self.cost.as_ref().filter(|c| s.cells > 0 && c.builds_slowly(s.structure)) {
                    let n = c.triangle_count();
                    self.status(&format!("building the BSP tree over {n} triangles for its cells"));
                }
                let Some(cost) = self.cost.as_ref() else { return };
                match cost.draw(&camera, s.cells, s.structure) {
                    Ok((image, stats, ms)) => (image, stats, ms, false),
                    Err(e) => {
                        self.rendered_generation = st.render_generation;
                        return self.status(&format!("cost failed: {e}"));
                    }
                }
            }
            Method::Raster | Method::Bsp | Method::Radiosity => {
                if !fresh {
                    return self.encode_again(st);
                }
                let drawn = if s.method == Method::Radiosity {
                    match self.radiosity_frame(st, &camera, stoppable) {
                        Some(d) => d,
                        None => return,
                    }
                } else if s.method == Method::Raster {
                    if self.culler.is_none() {
                        let Some(world) = self.world.take() else { return };
                        self.status(&format!("preparing culling over {} objects", world.scene.objects.len()));
                        self.culler = Some(Culler::new(world));
                    }
                    let Some(culler) = self.culler.as_mut() else { return };
                    if s.god {
                        let god = self.god.get_or_insert_with(|| GodView::new(culler));
                        let pose = god.pose(&st.pose);
                        match camera_at(&self.lens, &pose, s.width, s.height) {
                            Some(gc) => god.draw(culler, &camera, &gc, s).map(|mut d| {
                                d.stats["god"]["camera"] = json!(pose);
                                d
                            }),
                            None => Err("no god camera for this pose".into()),
                        }
                    } else {
                        draw_culled(culler, &camera, s, stoppable).and_then(|mut d| {
                            if s.cells > 0 {
                                let n = crate::cells::draw_cells(&mut d.image, culler, &camera, s.cells)?;
                                d.stats["cells"] = json!({"depth": s.cells, "boxes": n});
                            }
                            Ok(d)
                        })
                    }
                } else {
                    if self.painter.is_none() {
                        self.status("building the BSP tree");
                        let Some(painter) = self.world().map(Painter::new) else { return self.refuse(st) };
                        self.painter = Some(painter);
                    }
                    let Some(painter) = self.painter.as_ref() else { return };
                    painter.draw(&camera, s, stoppable)
                };
                // A change during a stoppable frame stopped it: the next generation is
                // already waiting, and this partial frame is not shown.
                if stoppable.is_some_and(|c| c.load(Ordering::SeqCst)) {
                    return;
                }
                match drawn {
                    Ok(d) => (d.image, d.stats, d.time_ms, false),
                    Err(e) => {
                        self.status(&format!("{} failed: {e}", s.method.name()));
                        self.rendered_generation = st.render_generation;
                        return;
                    }
                }
            }
        };
        let header = json!({
            "kind": "frame",
            "method": s.method.name(),
            "width": image.width, "height": image.height,
            "preview": preview,
            "render_ms": render_ms,
            "camera": st.pose,
            "settings": s,
            "stats": stats,
        });
        let mut header = header;
        if self.volume.is_some() {
            // The points drawn with, so a page knows when its edit is on screen.
            header["opacity"] = json!(st.opacity);
            header["colors"] = json!(st.colors);
        }
        let name = match (self.world(), &self.volume) {
            (Some(w), _) => w.scene.name.clone(),
            (None, Some(v)) => v.name.clone(),
            (None, None) => String::new(),
        };
        self.shared.snippets.lock().unwrap_or_else(|e| e.into_inner()).camera =
            crate::save::camera_snippet(&name, &camera, &st.pose);
        self.rendered_generation = st.render_generation;
        self.publish(Arc::new(image), header, st);
    }

    /// The radiosity method's frame: the solution once solved, else the partly solved mesh
    /// while a solve (started here when none runs for these settings) goes on off this
    /// thread. `None`: nothing to draw now (a status line said why, or a newer input waits).
    fn radiosity_frame(
        &mut self,
        st: &ViewState,
        camera: &Camera,
        stoppable: Option<&AtomicBool>,
    ) -> Option<Result<crate::rasterize::Drawn, String>> {
        let s = &st.settings;
        let key = SolveKey::of(s);
        if self.radiosity.as_ref().is_some_and(|r| r.key != key) {
            self.radiosity = None;
        }
        if self.radiosity.is_none() {
            if self.solver.as_ref().is_some_and(|v| v.key != key) {
                self.solver = None;
            }
            if let Some((k, e)) = self.solve_failed.clone()
                && k == key
            {
                self.rendered_generation = st.render_generation;
                self.status(&format!("radiosity failed: {e}"));
                return None;
            }
            let Some(scene) = self.world().map(|w| w.scene.clone()) else {
                self.refuse(st);
                return None;
            };
            if self.solver.is_none() {
                self.status(&solving_message(&scene, key.refine));
                let shared = self.shared.clone();
                // Stop (and drop the solve) when the page leaves the method or changes what
                // the solve depends on.
                let keep_going = move || {
                    let g = shared.lock();
                    !shared.shutdown.load(Ordering::SeqCst)
                        && g.settings.method == Method::Radiosity
                        && SolveKey::of(&g.settings) == key
                };
                let shared = self.shared.clone();
                let wake = move || {
                    shared.change(|g| {
                        if g.settings.method == Method::Radiosity {
                            Invalidates::Render
                        } else {
                            Invalidates::Nothing
                        }
                    })
                };
                match Solver::start(scene.clone(), key, keep_going, wake) {
                    Ok(v) => self.solver = Some(v),
                    Err(e) => {
                        self.rendered_generation = st.render_generation;
                        self.status(&e);
                        return None;
                    }
                }
            }
            let solver = self.solver.as_ref()?;
            match solver.take_result() {
                Some(Ok(Some(v))) => {
                    self.solver = None;
                    self.solving = SolvingView::default();
                    self.radiosity = Some(v);
                }
                Some(Ok(None)) => {
                    // Stopped for a change that is already waiting.
                    self.solver = None;
                    return None;
                }
                Some(Err(e)) => {
                    self.solver = None;
                    self.solve_failed = Some((key, e.clone()));
                    self.rendered_generation = st.render_generation;
                    self.status(&format!("radiosity failed: {e}"));
                    return None;
                }
                None => {
                    let p = solver.partial();
                    return Some(self.solving.draw(&scene, &p, camera, s, stoppable));
                }
            }
        }
        let r = self.radiosity.as_mut()?;
        Some(r.draw(camera, s, stoppable))
    }

    /// A method this target cannot draw (the server refuses those; nothing to do if one
    /// got here).
    fn refuse(&mut self, st: &ViewState) {
        self.rendered_generation = st.render_generation;
        self.status(&format!("{} cannot draw this target", st.settings.method.name()));
    }

    /// The same radiance with a new exposure, tone curve or format.
    fn encode_again(&mut self, st: &ViewState) {
        self.encoded_generation = st.encode_generation;
        if let Some((image, mut header)) = self.last.clone() {
            header["settings"] = json!(st.settings);
            self.publish(image, header, st);
        }
    }

    fn publish(&mut self, image: Arc<HdrImage>, mut header: Value, st: &ViewState) {
        let s = &st.settings;
        self.encoded_generation = st.encode_generation;
        let t = Instant::now();
        let bytes = match encode(&image, &s.tone(), s.format, s.quality) {
            Ok(b) => b,
            Err(e) => return self.status(&e),
        };
        header["format"] = json!(s.format);
        header["encode_ms"] = json!(t.elapsed().as_secs_f64() * 1e3);
        header["bytes"] = json!(bytes.len());
        self.seq += 1;
        *self.shared.latest.lock().unwrap_or_else(|e| e.into_inner()) = Some(image.clone());
        self.last = Some((image, header.clone()));
        self.shared.frames.send_replace(Some(Arc::new(Frame::new(self.seq, header, &bytes))));
    }

    /// A message in place of a frame (while a structure is built, or when drawing failed).
    fn status(&mut self, text: &str) {
        self.seq += 1;
        let header = json!({"kind": "status", "message": text});
        self.shared.frames.send_replace(Some(Arc::new(Frame::new(self.seq, header, &[]))));
    }
}
