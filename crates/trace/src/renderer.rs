//! One entry point for every ray-tracing method: build the world once, pick the integrator
//! once per render (a `match`, not a virtual call per ray), run the render loop.

use crate::emitters::Emitters;
use crate::envmap::EnvMap;
use crate::local::{LightSampling, Local, SpecularModel};
use crate::media::Media;
use crate::path::{PathOptions, PathTracer};
use crate::raycast::Raycast;
use crate::render::{RenderOptions, RenderOutput, render};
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
        match opts.method {
            Method::Raycast => {
                let rc = Raycast { local, background, env: env.as_ref() };
                render(camera, &opts.render, cancel, progress, |r, s, st| rc.radiance(r, s, st))
            }
            Method::Path => {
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
                render(camera, &opts.render, cancel, progress, |r, s, st| pt.radiance(r, s, st))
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
                render(camera, &opts.render, cancel, progress, |r, s, st| wt.radiance(r, s, st))
            }
        }
    }
}
