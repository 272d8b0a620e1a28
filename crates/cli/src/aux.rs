//! `--aux`: first-hit albedo, shading normal and depth images, the auxiliary buffers that
//! denoisers take beside the noisy render.

use anyhow::Result;
use prism_core::image_io::{WriteOptions, write_image};
use prism_core::{Rgb, Vec3};
use prism_trace::{Renderer, RendererOptions, render};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn beside(output: &Path, what: &str) -> PathBuf {
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    output.with_file_name(format!("{stem}.{what}.exr"))
}

/// Write OUTPUT.albedo.exr, OUTPUT.normal.exr (world space, raw components) and
/// OUTPUT.depth.exr (distance along the camera ray; 0 where nothing is hit).
pub fn write_aux(renderer: &Renderer, output: &Path, opts: &RendererOptions) -> Result<()> {
    let world = &renderer.world;
    let camera = &renderer.scene.camera;
    let mut ro = opts.render.clone();
    ro.spp = ro.spp.clamp(1, 16);
    ro.first_sample = 0;
    ro.total_spp = ro.spp;
    let cancel = AtomicBool::new(false);
    let none = |_: usize| {};
    let width0 = camera.pixel_footprint();
    let albedo = render(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| world.diffuse(&h, width0.0 + width0.1 * h.t))
    });
    let normal = render(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| {
            let n = if h.ng.dot(r.dir) > 0.0 { -h.ns } else { h.ns };
            Vec3::from(n)
        })
    });
    let depth = render(camera, &ro, &cancel, &none, |r, _, _| {
        world.intersect(r).map_or(Rgb::ZERO, |h| Rgb::splat(h.t))
    });
    let wo = WriteOptions::default();
    write_image(&beside(output, "albedo"), &albedo.film.resolve(), &wo)?;
    write_image(&beside(output, "normal"), &normal.film.resolve(), &wo)?;
    write_image(&beside(output, "depth"), &depth.film.resolve(), &wo)?;
    Ok(())
}
