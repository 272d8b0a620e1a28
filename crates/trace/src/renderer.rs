//! One entry point for every ray-tracing method: build the world once, pick the integrator
//! once per render (a `match`, not a virtual call per ray), run the render loop.

use crate::bdpt::camera::CameraImportance;
use crate::bdpt::lights::LightSet;
use crate::bdpt::splat::SplatBuffer;
use crate::bdpt::strategies::StrategyImages;
use crate::bdpt::{Bdpt, BdptOptions};
use crate::emitters::Emitters;
use crate::envmap::EnvMap;
use crate::local::{LightSampling, Local, SpecularModel};
use crate::media::Media;
use crate::path::PathTracer as Tracer;
use crate::path::{PathOptions, PathTracer};
use crate::raycast::Raycast;
use crate::render::PixelSampling;
use crate::render::{RenderOptions, RenderOutput, render_selected};
use crate::tiles::TileSelection;
use crate::whitted::{Whitted, WhittedOptions};
use crate::world::{AccelKind, World};
use prism_scene::Scene;
use std::sync::atomic::AtomicBool;

/// The rendering methods of `prism render --method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Primary rays and local illumination.
    #[default]
    Raycast,
    /// Recursive reflection and refraction (Whitted 1980).
    Whitted,
    /// Monte Carlo path tracing of the rendering equation (Kajiya 1986).
    Path,
    /// Bidirectional path tracing (Veach 1997): light and camera subpaths joined at every
    /// pair of vertices, weighted by multiple importance sampling.
    Bdpt,
    /// Stochastic progressive photon mapping (Hachisuka and Jensen 2009): `spp` iterations.
    Sppm,
}

#[derive(Clone, Debug, Default)]
pub struct RendererOptions {
    pub method: Method,
    pub render: RenderOptions,
    pub lights: LightSampling,
    pub specular: SpecularModel,
    pub whitted: WhittedOptions,
    pub path: PathOptions,
    /// Ray-marching steps through participating media.
    pub media_steps: u32,
    /// `bdpt`: also keep each strategy (s, t) of paths up to this many segments as its own
    /// image (0: none).
    pub strategy_images: usize,
    /// `sppm`: photons per iteration and the initial radius (its depth is `path.max_depth`).
    pub sppm: crate::sppm::SppmOptions,
    /// `path`: trace with the wavefront core (paths in batches, SIMD shading) where it
    /// supports the scene (see [`Renderer::wavefront_fallback`]), else the scalar core.
    pub wavefront: bool,
}

/// A scene made ready for ray tracing.
pub struct Renderer<'a> {
    pub scene: &'a Scene,
    pub world: World,
    pub emitters: Emitters,
}

impl<'a> Renderer<'a> {
    pub fn new(scene: &'a Scene, accel: AccelKind) -> Self {
        let world = World::with_accel(scene, accel);
        let emitters = Emitters::new(&world);
        Renderer { scene, world, emitters }
    }

    pub fn render(
        &self,
        opts: &RendererOptions,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> RenderOutput {
        self.render_selected(opts, None, cancel, progress)
    }

    /// [`Renderer::render`] of only the tiles a [`TileSelection`] lists, their films (and the
    /// bidirectional methods' splat sums) left in it; see
    /// [`render_selected`](crate::render::render_selected). `sppm` is not tiled: it always
    /// renders the whole frame and ignores the selection.
    pub fn render_selected(
        &self,
        opts: &RendererOptions,
        selection: Option<&TileSelection>,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> RenderOutput {
        let media = Media::new(&self.scene.media, if opts.media_steps == 0 { 32 } else { opts.media_steps })
            .with_interfaces(&self.scene.materials);
        let local = Local {
            world: &self.world,
            emitters: &self.emitters,
            lights: &self.scene.lights,
            media: &media,
            ambient: self.scene.settings.ambient,
            sampling: opts.lights,
            specular: opts.specular,
            footprint: self.scene.camera.pixel_footprint(),
        };
        let background = self.scene.settings.background;
        let env =
            self.scene.settings.environment.as_ref().map(|(img, scale)| EnvMap::new(img.clone(), *scale));
        let camera = &self.scene.camera;
        // The path tracer's view of the scene, which the bidirectional methods share (its
        // shadow feelers through media and interfaces among them).
        let pt = PathTracer {
            world: &self.world,
            emitters: &self.emitters,
            lights: &self.scene.lights,
            media: &media,
            background,
            env: env.as_ref(),
            footprint: camera.pixel_footprint(),
            opts: opts.path,
        };
        match opts.method {
            Method::Raycast => {
                let rc = Raycast { local, background, env: env.as_ref() };
                render_selected(camera, &opts.render, selection, cancel, progress, |r, s, st| {
                    rc.radiance(r, s, st)
                })
            }
            Method::Path if opts.wavefront && self.wavefront_fallback(&opts.render).is_none() => {
                let wf = crate::wavefront::Wavefront::new(
                    pt.world,
                    pt.emitters,
                    pt.lights,
                    background,
                    pt.env,
                    pt.footprint,
                    pt.opts,
                );
                wf.render(camera, &opts.render, selection, cancel, progress)
            }
            Method::Path => render_selected(camera, &opts.render, selection, cancel, progress, |r, s, st| {
                pt.radiance(r, s, st)
            }),
            Method::Bdpt => self.render_bdpt(pt, opts, selection, cancel, progress),
            Method::Sppm => {
                let lights = self.light_set(pt.env);
                let sppm = crate::sppm::Sppm {
                    pt,
                    lights,
                    camera,
                    opts: crate::sppm::SppmOptions {
                        max_depth: opts.path.max_depth,
                        blinn: opts.path.blinn,
                        ..opts.sppm
                    },
                    seed: opts.render.seed ^ opts.render.first_sample as u64,
                };
                let t = opts.render.tile.max(1);
                let ticks = (camera.width as usize).div_ceil(t) * (camera.height as usize).div_ceil(t);
                sppm.render(opts.render.spp, cancel, progress, ticks)
            }
            Method::Whitted => {
                let wt = Whitted {
                    local,
                    world: &self.world,
                    media: &media,
                    background,
                    env: env.as_ref(),
                    opts: opts.whitted,
                };
                render_selected(camera, &opts.render, selection, cancel, progress, |r, s, st| {
                    wt.radiance(r, s, st)
                })
            }
        }
    }
}

impl Renderer<'_> {
    /// Why `--method path` with `wavefront` set runs the scalar core on this scene (what
    /// the wavefront core does not trace), or `None` when the wavefront core runs.
    pub fn wavefront_fallback(&self, render: &RenderOptions) -> Option<&'static str> {
        let media = Media::new(&self.scene.media, 1).with_interfaces(&self.scene.materials);
        crate::wavefront::Wavefront::unsupported(&media, render)
    }

    /// Every light as a place where light paths start, over the world's bounds.
    fn light_set<'e>(&'e self, env: Option<&'e EnvMap>) -> LightSet<'e> {
        let b = self.world.bounds;
        LightSet::new(&self.emitters, env, &self.scene.lights, (b.min, b.max))
    }

    /// Bidirectional path tracing: the camera strategies go through the tiled render loop,
    /// light tracing's splats into one buffer that joins the film at the end.
    fn render_bdpt(
        &self,
        pt: Tracer<'_>,
        opts: &RendererOptions,
        selection: Option<&TileSelection>,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> RenderOutput {
        let camera = &self.scene.camera;
        let (w, h) = (camera.width as usize, camera.height as usize);
        let splats = SplatBuffer::new(w, h, opts.render.filter);
        let images = (opts.strategy_images > 0).then(|| StrategyImages::new(w, h, opts.strategy_images));
        let lights = self.light_set(pt.env);
        let bdpt = Bdpt {
            pt,
            lights,
            camera: CameraImportance::new(camera),
            splats: &splats,
            strategies: images.as_ref(),
            opts: BdptOptions {
                max_depth: opts.path.max_depth,
                blinn: opts.path.blinn,
                rr_depth: opts.path.rr_depth,
            },
        };
        // Splats are normalised by the samples per pixel, which adaptive sampling lacks.
        let mut render_opts = opts.render.clone();
        if matches!(render_opts.sampling, PixelSampling::Adaptive { .. }) {
            render_opts.sampling = PixelSampling::Jittered;
        }
        let mut out = render_selected(camera, &render_opts, selection, cancel, progress, |r, s, st| {
            bdpt.radiance(r, s, st)
        });
        if let Some(sel) = selection {
            // The exact sums, for adding to other selections' before they become colours.
            sel.set_splats(splats.raw_sums());
        }
        // A cancelled pass traced light paths from the finished tiles only.
        let share = out.tiles_done as f64 / out.tiles_total.max(1) as f64;
        if share > 0.0 {
            let mut layer = splats.to_rgb();
            if !out.complete {
                let k = (1.0 / share) as f32;
                for c in layer.iter_mut().flatten() {
                    *c *= k;
                }
            }
            out.film.add_splats(&layer, render_opts.spp);
        }
        if let Some(images) = images {
            out.strategies = images.images(render_opts.spp);
        }
        out
    }
}
