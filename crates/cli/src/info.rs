//! `prism info FILE`: what is in a scene, mesh or image.

use crate::scene_arg::{MESH_EXTENSIONS, extension, load};
use anyhow::Result;
use std::path::Path;

const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "exr", "hdr", "pfm"];

pub fn run(arg: &str) -> Result<()> {
    let path = Path::new(arg);
    let ext = extension(path);
    if path.exists() && MESH_EXTENSIONS.contains(&ext.as_str()) {
        let t = std::time::Instant::now();
        // A model whose material files are missing is still worth inspecting: show its
        // geometry and say what is missing.
        let (imp, warning) = match prism_scene::mesh_io::load_mesh_file(path) {
            Ok(imp) => (imp, None),
            Err(e) => match prism_scene::mesh_io::load_mesh_geometry(path) {
                Ok(imp) => (imp, Some(e)),
                Err(_) => return Err(e.into()),
            },
        };
        let m = &imp.mesh;
        let b = m.bounds();
        println!("mesh {arg}");
        println!("  triangles: {}  vertices: {}", m.triangle_count(), m.vertex_count());
        println!(
            "  attributes: normals {}, uvs {}, colours {}",
            yes(!m.normals.is_empty()),
            yes(!m.uvs.is_empty()),
            yes(!m.colors.is_empty())
        );
        if m.vertex_count() == 0 {
            println!("  bounds: none (no vertices)");
        } else {
            println!("  bounds: {:?} .. {:?}", b.min.to_array(), b.max.to_array());
        }
        println!("  surface area: {:.6}", m.area().max(0.0));
        println!(
            "  materials: {}  textures: {}  lights: {}",
            imp.materials.len(),
            imp.textures.len(),
            imp.lights.len()
        );
        println!("  loaded in {:.3} s", t.elapsed().as_secs_f64());
        if let Some(w) = warning {
            println!("  warning: materials not loaded: {w}");
        }
        return Ok(());
    }
    if path.exists() && IMAGE_EXTENSIONS.contains(&ext.as_str()) {
        let img = prism_core::image_io::read_image(path)?;
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut non_finite = 0usize;
        for p in &img.pixels {
            for c in p.to_array() {
                if c.is_finite() {
                    lo = lo.min(c);
                    hi = hi.max(c);
                } else {
                    non_finite += 1;
                }
            }
        }
        println!("image {arg}");
        println!("  size: {} x {}", img.width, img.height);
        println!("  mean linear RGB: {:?}", img.mean().to_array());
        println!("  range: {lo} .. {hi}  non-finite values: {non_finite}");
        return Ok(());
    }
    let scene = load(arg)?;
    println!("{}", scene.summary());
    Ok(())
}

fn yes(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}
