//! `prism.render`: the ray tracers (raycast, Whitted, path) with `prism render`'s defaults
//! and options, so the same scene, seed and settings give the command line's image bit for
//! bit. Returns the linear (H, W, 3) float32 image and, with `aux=True`, the first-hit
//! albedo, normal and depth buffers of `prism render --aux`. Ctrl-C stops the render.

use crate::errors::value_error;
use crate::scene::PyScene;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use prism_core::sampling::SamplerKind;
use prism_core::{Filter, HdrImage, Rgb, Vec3};
use prism_scene::{SceneMethod, SceneSampler};
use prism_trace::local::{LightSampling, SpecularModel};
use prism_trace::optics::FresnelMode;
use prism_trace::path::PathOptions;
use prism_trace::whitted::WhittedOptions;
use prism_trace::{
    AccelKind, Method, PixelSampling, RenderOptions, Renderer, RendererOptions, render as trace,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::AtomicBool;

const MAX_SPP: u32 = 1 << 20;

fn image_array<'py>(py: Python<'py>, img: &HdrImage) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let flat: &[f32] = bytemuck::cast_slice(&img.pixels);
    PyArray1::from_slice(py, flat).reshape([img.height, img.width, 3])
}

fn method_of(method: Option<&str>, scene: &prism_scene::Scene) -> PyResult<Method> {
    match method {
        Some("raycast") => Ok(Method::Raycast),
        Some("whitted") => Ok(Method::Whitted),
        Some("path") => Ok(Method::Path),
        Some(m) => Err(value_error(format!(
            "method {m:?}: expected raycast, whitted or path (radiosity: prism.radiosity.solve)"
        ))),
        None => match scene.settings.integrator.as_ref().map(|i| i.method) {
            None | Some(SceneMethod::Raycast) => Ok(Method::Raycast),
            Some(SceneMethod::Whitted) => Ok(Method::Whitted),
            Some(SceneMethod::Path) => Ok(Method::Path),
            Some(other) => Err(value_error(format!(
                "scene {:?} asks for {other:?}, which prism.render does not draw: pass method=\"raycast\", \"whitted\" or \"path\"",
                scene.name
            ))),
        },
    }
}

fn sampler_of(sampler: Option<&str>, scene: &prism_scene::Scene) -> PyResult<SamplerKind> {
    Ok(match sampler {
        Some("independent") => SamplerKind::Independent,
        Some("stratified") => SamplerKind::Stratified,
        Some("halton") => SamplerKind::Halton,
        Some("sobol") => SamplerKind::Sobol,
        Some(s) => {
            return Err(value_error(format!(
                "sampler {s:?}: expected independent, stratified, halton or sobol"
            )));
        }
        None => match scene.settings.sampler {
            None | Some(SceneSampler::Independent) => SamplerKind::Independent,
            Some(SceneSampler::Stratified) => SamplerKind::Stratified,
            Some(SceneSampler::Halton) => SamplerKind::Halton,
            Some(SceneSampler::Sobol) => SamplerKind::Sobol,
        },
    })
}

/// Renders `scene`; see `prism.render`'s docstring for the options.
#[pyfunction]
#[pyo3(signature = (scene, method=None, spp=None, width=None, height=None, seed=0, max_depth=None, sampler=None, filter=None, accel="bvh", aux=false))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyScene>,
    method: Option<&str>,
    spp: Option<u32>,
    width: Option<u32>,
    height: Option<u32>,
    seed: u64,
    max_depth: Option<u32>,
    sampler: Option<&str>,
    filter: Option<&str>,
    accel: &str,
    aux: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut s = scene.borrow().scene.clone();
    let max = prism_scene::format::MAX_RESOLUTION;
    for (name, v) in [("width", width), ("height", height)] {
        if let Some(v) = v
            && (v == 0 || v > max)
        {
            return Err(value_error(format!("{name} {v}: must be between 1 and {max}")));
        }
    }
    if let Some(w) = width {
        s.camera.width = w;
    }
    if let Some(h) = height {
        s.camera.height = h;
    }
    let spp = spp.unwrap_or(s.settings.spp);
    if spp == 0 || spp > MAX_SPP {
        return Err(value_error(format!("spp {spp}: must be between 1 and {MAX_SPP}")));
    }
    if max_depth == Some(0) {
        return Err(value_error("max_depth: must be at least 1"));
    }
    let method = method_of(method, &s)?;
    let filter = match filter {
        None => s.settings.filter,
        Some("box") => Filter::Box,
        Some("tent") => Filter::Tent { radius: 1.0 },
        Some("gaussian") => Filter::default(),
        Some(f) => return Err(value_error(format!("filter {f:?}: expected box, tent or gaussian"))),
    };
    let accel = match accel {
        "bvh" => AccelKind::Bvh,
        "brute" => AccelKind::BruteForce,
        "grid" => AccelKind::Grid,
        "octree" => AccelKind::Octree,
        "kdtree" => AccelKind::KdTree,
        a => return Err(value_error(format!("accel {a:?}: expected bvh, brute, grid, octree or kdtree"))),
    };
    let depth = max_depth.unwrap_or(s.settings.max_depth).max(1);
    let opts = RendererOptions {
        method,
        render: RenderOptions {
            spp,
            seed,
            filter,
            sampling: PixelSampling::Jittered,
            tile: 16,
            total_spp: spp,
            sampler: sampler_of(sampler, &s)?,
            ..Default::default()
        },
        lights: LightSampling { samples: 1, adaptive: false },
        specular: SpecularModel::Phong,
        whitted: WhittedOptions { max_depth: depth, min_weight: 1e-3, fresnel: FresnelMode::Exact },
        media_steps: 32,
        path: PathOptions { max_depth: depth, rr_depth: 5, blinn: false },
        ..Default::default()
    };
    let s = &s;
    let (image, buffers) = crate::interrupt::run(py, |cancel| {
        let renderer = Renderer::new(s, accel);
        let out = renderer.render(&opts, cancel, &|_| {});
        let buffers = (aux && out.complete).then(|| aux_buffers(&renderer, &opts));
        (out.film.resolve(), buffers)
    })?;
    let img = image_array(py, &image)?;
    let Some((albedo, normal, depth)) = buffers else { return Ok(img.into_any()) };
    let d = PyDict::new(py);
    d.set_item("albedo", image_array(py, &albedo)?)?;
    d.set_item("normal", image_array(py, &normal)?)?;
    let z: Vec<f32> = depth.pixels.iter().map(|p| p.x).collect();
    d.set_item("depth", PyArray1::from_vec(py, z).reshape([depth.height, depth.width])?)?;
    Ok(pyo3::types::PyTuple::new(py, [img.into_any(), d.into_any()])?.into_any())
}

/// The first-hit buffers of `prism render --aux`: albedo, world shading normal facing the
/// camera, distance along the camera ray (0 where nothing is hit), each from up to 16
/// samples per pixel.
fn aux_buffers(renderer: &Renderer, opts: &RendererOptions) -> (HdrImage, HdrImage, HdrImage) {
    let world = &renderer.world;
    let camera = &renderer.scene.camera;
    let mut ro = opts.render.clone();
    ro.spp = ro.spp.clamp(1, 16);
    ro.first_sample = 0;
    ro.total_spp = ro.spp;
    let cancel = AtomicBool::new(false);
    let none = |_: usize| {};
    let width0 = camera.pixel_footprint();
    let albedo = trace(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| world.diffuse(&h, width0.0 + width0.1 * h.t))
    });
    let normal = trace(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| {
            let n = if h.ng.dot(r.dir) > 0.0 { -h.ns } else { h.ns };
            Vec3::from(n)
        })
    });
    let depth = trace(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| Rgb::splat(h.t))
    });
    (albedo.film.resolve(), normal.film.resolve(), depth.film.resolve())
}
