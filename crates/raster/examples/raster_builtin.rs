//! Rasterize a built-in scene: `cargo run -p prism-raster --example raster_builtin -- cornell
//! phong out.png [SIZE] [--painter]`. Prints the frame's statistics (the median of `FRAMES` frames, default 5).

use prism_core::image_io::{WriteOptions, write_image};
use prism_raster::{BspPainter, RasterOptions, RasterScene, Shading, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("cornell", |s| s.as_str());
    let shading = match args.get(1).map(|s| s.as_str()) {
        Some("flat") => Shading::Flat,
        Some("gouraud") => Shading::Gouraud,
        _ => Shading::Phong,
    };
    let out = args.get(2).map_or("raster.png", |s| s.as_str());
    let painter = args.iter().any(|a| a == "--painter");
    let mut scene = prism_scene::builtin::builtin(name).expect("a built-in scene");
    if let Some(size) = args.get(3).and_then(|s| s.parse::<u32>().ok()) {
        let aspect = scene.camera.height as f32 / scene.camera.width as f32;
        scene.camera.width = size;
        scene.camera.height = (size as f32 * aspect).round() as u32;
    }
    let rs = RasterScene::new(&scene);
    let options = RasterOptions::with_shading(shading);
    let bsp = painter.then(|| BspPainter::new(&rs, prism_accel::SplitChoice::First));
    let mut frames = Vec::new();
    let n: usize = std::env::var("FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    for _ in 0..n {
        let f = match &bsp {
            Some(p) => p.render(&rs, &scene.camera, &options),
            None => render(&rs, &scene.camera, &options),
        };
        frames.push(f.expect("a valid camera"));
    }
    frames.sort_by_key(|f| f.stats.time);
    let f = &frames[n / 2];
    println!("{name}: {} triangles, {}", rs.triangle_count(), f.stats);
    write_image(out.as_ref(), &f.image, &WriteOptions::default()).expect("writable output");
}
