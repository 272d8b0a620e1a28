//! Test volumes and helpers shared by the `render_*` tests.
#![allow(dead_code)]

use glam::Vec3;
use prism_volume::Volume;
use prism_volume::render::RenderOutput;

/// A smooth volume: three Gaussian blobs of different heights, values 0 to about 1.
pub fn blobs(n: usize) -> Volume<f32> {
    let c = (n - 1) as f32;
    let blobs = [
        (Vec3::new(0.40, 0.45, 0.50), 0.20, 1.0),
        (Vec3::new(0.65, 0.55, 0.40), 0.12, 0.8),
        (Vec3::new(0.45, 0.70, 0.65), 0.10, 0.6),
    ];
    Volume::from_fn([n, n, n], |x, y, z| {
        let p = Vec3::new(x as f32, y as f32, z as f32) / c;
        blobs
            .iter()
            .map(|(q, s, a)| a * (-(p - *q).length_squared() / (2.0 * s * s)).exp())
            .sum::<f32>()
            .min(1.0)
    })
}

/// The Marschner-Lobb signal sampled at n^3 points on [-1, 1]^3 (ends included), as the
/// peers' `common.marschner_lobb`: origin -1, spacing 2/(n-1), float64 then float32.
pub fn marschner_lobb(n: usize) -> Volume<f32> {
    let (alpha, fm) = (0.25f64, 6.0f64);
    let pi = std::f64::consts::PI;
    let c = |i: usize| -1.0 + 2.0 * i as f64 / (n - 1) as f64;
    Volume::from_fn([n, n, n], |x, y, z| {
        let (x, y, z) = (c(x), c(y), c(z));
        let r = (x * x + y * y).sqrt();
        let rho = (2.0 * pi * fm * (pi * r / 2.0).cos()).cos();
        ((1.0 - (pi * z / 2.0).sin() + alpha * (1.0 + rho)) / (2.0 * (1.0 + alpha))) as f32
    })
    .with_spacing(Vec3::splat(2.0 / (n - 1) as f32))
    .with_origin(Vec3::splat(-1.0))
}

/// Mean over pixels of the largest channel difference of the composited RGB images.
pub fn mean_rgb_diff(a: &RenderOutput, b: &RenderOutput) -> f32 {
    let s: f64 =
        a.image.pixels.iter().zip(&b.image.pixels).map(|(p, q)| (*p - *q).abs().max_element() as f64).sum();
    (s / a.image.pixels.len() as f64) as f32
}

/// Mean of the composited RGB over the image (all channels).
pub fn mean_rgb(a: &RenderOutput) -> f32 {
    let m = a.image.mean();
    (m.x + m.y + m.z) / 3.0
}

/// Writes `out` as `NAME.png` under `$PRISM_RENDER_PNG` when that is set (for looking at
/// what a test rendered).
pub fn dump(name: &str, out: &RenderOutput) {
    if let Some(dir) = std::env::var_os("PRISM_RENDER_PNG") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        let opts = prism_core::image_io::WriteOptions::default();
        prism_core::image_io::write_image(&dir.join(format!("{name}.png")), &out.image, &opts).unwrap();
    }
}
