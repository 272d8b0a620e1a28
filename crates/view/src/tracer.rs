//! The ray tracers (raycast, Whitted, path, bidirectional) as progressive renders: passes of
//! one sample per pixel merged into one film until the target is reached, restarted from
//! nothing when the camera or a setting moves, and a cheap preview while the user drags.
//!
//! SPPM cannot be merged pass by pass: its radius shrinks from one iteration to the next, so
//! independent one-iteration renders averaged together would never sharpen. Each of its
//! passes is instead a whole SPPM render with twice the iterations of the one before (1, 2,
//! 4, ... up to the target), replacing the image: the same image `prism render --method
//! sppm --spp N` makes, for twice the work in total.
//!
//! The world (BVH) is built once; a new camera only changes the scene's camera, so moving
//! costs nothing but the first pass.

use crate::protocol::Method;
use crate::settings::Settings;
use prism_core::{Camera, Film, HdrImage};
use prism_scene::Scene;
use prism_trace::path::PathOptions;
use prism_trace::whitted::WhittedOptions;
use prism_trace::{AccelKind, Emitters, RayStats, RenderOptions, Renderer, RendererOptions, World};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// A preview is this many times smaller along each side than the frame.
pub const PREVIEW_DIVISOR: u32 = 4;

/// The scene made ready for ray tracing, kept between frames.
pub struct Tracer {
    scene: Scene,
    /// Always `Some` between passes: taken while a [`Renderer`] borrows the scene.
    parts: Option<(World, Emitters)>,
}

/// What has been accumulated for one camera and one set of settings.
pub struct Accumulation {
    pub film: Film,
    pub passes: u32,
    pub stats: RayStats,
    pub time: Duration,
}

/// One pass's result: the image so far and what the pass itself did.
pub struct Pass {
    pub image: HdrImage,
    pub stats: RayStats,
    pub time: Duration,
}

impl Tracer {
    /// Build the acceleration structure (seconds for a million triangles).
    pub fn new(scene: Scene) -> Tracer {
        let world = World::with_accel(&scene, AccelKind::Bvh);
        let emitters = Emitters::new(&world);
        Tracer { scene, parts: Some((world, emitters)) }
    }

    pub fn primitive_count(&self) -> usize {
        self.parts.as_ref().map_or(0, |(w, _)| w.primitive_count())
    }

    fn options(&self, s: &Settings, method: Method, pass: u32, total: u32, spp: u32) -> RendererOptions {
        let method = match method {
            Method::Whitted => prism_trace::Method::Whitted,
            Method::Path => prism_trace::Method::Path,
            Method::Bdpt => prism_trace::Method::Bdpt,
            Method::Sppm => prism_trace::Method::Sppm,
            _ => prism_trace::Method::Raycast,
        };
        RendererOptions {
            method,
            render: RenderOptions {
                spp,
                first_sample: pass,
                total_spp: total,
                filter: self.scene.settings.filter,
                ..Default::default()
            },
            whitted: WhittedOptions { max_depth: s.max_depth, ..Default::default() },
            path: PathOptions { max_depth: s.max_depth, ..Default::default() },
            media_steps: 32,
            ..Default::default()
        }
    }

    /// Render one pass from `camera`; `None` when `cancel` stopped it.
    fn pass(
        &mut self,
        camera: Camera,
        opts: &RendererOptions,
        cancel: &AtomicBool,
    ) -> Option<prism_trace::RenderOutput> {
        self.scene.camera = camera;
        // `Renderer` borrows the scene; the world and emitters move in and back out so that
        // neither is rebuilt for a new camera.
        let (world, emitters) = self.parts.take()?;
        let r = Renderer { scene: &self.scene, world, emitters };
        let out = r.render(opts, cancel, &|_| {});
        self.parts = Some((r.world, r.emitters));
        out.complete.then_some(out)
    }

    /// One more sample per pixel into `acc` (a new accumulation when `acc` is `None`).
    pub fn refine(
        &mut self,
        acc: &mut Option<Accumulation>,
        camera: &Camera,
        s: &Settings,
        cancel: &AtomicBool,
    ) -> Option<Pass> {
        let pass = acc.as_ref().map_or(0, |a| a.passes);
        let sppm = s.method == Method::Sppm;
        // SPPM: the next whole render's iterations (see the module documentation).
        let iterations = (2 * pass).clamp(1, s.spp.max(1));
        let opts = if sppm {
            self.options(s, s.method, 0, iterations, iterations)
        } else {
            self.options(s, s.method, pass, s.spp, 1)
        };
        let t = Instant::now();
        let out = self.pass(camera.clone(), &opts, cancel)?;
        let time = t.elapsed();
        if sppm {
            let (mut stats, before) =
                acc.as_ref().map_or((RayStats::default(), Duration::ZERO), |a| (a.stats, a.time));
            stats += out.stats;
            let a =
                acc.insert(Accumulation { stats, time: before + time, film: out.film, passes: iterations });
            return Some(Pass { image: a.film.resolve(), stats: out.stats, time });
        }
        let a = acc.get_or_insert_with(|| Accumulation {
            film: Film::new(camera.width as usize, camera.height as usize, opts.render.filter),
            passes: 0,
            stats: RayStats::default(),
            time: Duration::ZERO,
        });
        a.film.merge(&out.film);
        a.passes += 1;
        a.stats += out.stats;
        a.time += time;
        Some(Pass { image: a.film.resolve(), stats: out.stats, time })
    }

    /// One sample per pixel at a quarter of each side: what a drag shows.
    pub fn preview(&mut self, camera: &Camera, s: &Settings, cancel: &AtomicBool) -> Option<Pass> {
        let mut small = camera.clone();
        small.width = (camera.width / PREVIEW_DIVISOR).max(1);
        small.height = (camera.height / PREVIEW_DIVISOR).max(1);
        let opts = self.options(s, s.method, 0, 1, 1);
        let t = Instant::now();
        let out = self.pass(small, &opts, cancel)?;
        Some(Pass { image: out.film.resolve(), stats: out.stats, time: t.elapsed() })
    }
}
