//! An equirectangular environment map: light arriving from every direction, importance
//! sampled in proportion to its brightness (times sin theta, the area of a pixel's cone).

use glam::{Vec2, Vec3A};
use prism_core::color::luminance;
use prism_core::{HdrImage, Rgb};
use std::f32::consts::PI;
use std::sync::Arc;

pub struct EnvMap {
    image: Arc<HdrImage>,
    scale: f32,
    /// Cumulative distribution over pixels (row-major), ending at 1.
    cdf: Vec<f32>,
    /// The integral of luminance over the sphere: how bright the map is as a light, for
    /// choosing between it and other lights by power.
    power: f32,
}

pub use prism_core::latlong::{dir_to_uv, uv_to_dir};

impl EnvMap {
    pub fn new(image: Arc<HdrImage>, scale: f32) -> Self {
        let (w, h) = (image.width, image.height);
        let mut cdf = Vec::with_capacity(w * h);
        let mut acc = 0.0f64;
        for y in 0..h {
            let sin = (PI * (y as f32 + 0.5) / h as f32).sin();
            for x in 0..w {
                let l = luminance(image.get(x, y)).max(0.0);
                acc += if l.is_finite() { (l * sin) as f64 } else { 0.0 };
                cdf.push(acc as f32);
            }
        }
        let total = acc.max(1e-30) as f32;
        for c in &mut cdf {
            *c /= total;
        }
        // Each pixel subtends (2 pi / w) (pi / h) sin theta steradians.
        let power = (acc * 2.0 * (PI as f64).powi(2) / (w * h).max(1) as f64) as f32 * scale;
        EnvMap { image, scale, cdf, power }
    }

    /// The integral of the map's luminance over all directions (W / m^2 of a surface
    /// facing every way, for choosing lights by power).
    pub fn power(&self) -> f32 {
        self.power
    }

    /// Radiance arriving from direction `d` (nearest pixel).
    #[inline]
    pub fn radiance(&self, d: Vec3A) -> Rgb {
        let uv = dir_to_uv(d);
        let (w, h) = (self.image.width, self.image.height);
        let x = ((uv.x * w as f32) as usize).min(w - 1);
        let y = ((uv.y * h as f32) as usize).min(h - 1);
        self.image.get(x, y) * self.scale
    }

    /// Solid-angle density with which `sample` returns direction `d`.
    pub fn pdf(&self, d: Vec3A) -> f32 {
        let uv = dir_to_uv(d);
        let (w, h) = (self.image.width, self.image.height);
        let x = ((uv.x * w as f32) as usize).min(w - 1);
        let y = ((uv.y * h as f32) as usize).min(h - 1);
        let i = y * w + x;
        let p = self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let sin = (PI * (y as f32 + 0.5) / h as f32).sin().max(1e-6);
        p * (w * h) as f32 / (2.0 * PI * PI * sin)
    }

    /// A direction toward the bright parts: (direction, radiance, solid-angle pdf).
    pub fn sample(&self, u_pick: f32, u: Vec2) -> Option<(Vec3A, Rgb, f32)> {
        let i = self.cdf.partition_point(|&c| c <= u_pick).min(self.cdf.len() - 1);
        let w = self.image.width;
        let (x, y) = (i % w, i / w);
        let uv = Vec2::new((x as f32 + u.x) / w as f32, (y as f32 + u.y) / self.image.height as f32);
        let d = uv_to_dir(uv);
        let pdf = self.pdf(d);
        (pdf > 0.0).then(|| (d, self.radiance(d), pdf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::{Sampler, uniform_sphere};

    #[test]
    fn directions_round_trip_and_pdf_integrates_to_one() {
        for d in [Vec3A::Y, Vec3A::NEG_Z, Vec3A::X, Vec3A::new(0.3, -0.5, 0.8).normalize()] {
            let back = uv_to_dir(dir_to_uv(d));
            assert!((back - d).length() < 1e-4 || d == Vec3A::Y, "{d:?} -> {back:?}");
        }
        // A map with one bright region: sampling concentrates there and the pdf integrates to 1.
        let img = HdrImage::from_fn(32, 16, |x, y| {
            if (10..14).contains(&x) && (4..7).contains(&y) { Rgb::splat(50.0) } else { Rgb::splat(0.5) }
        });
        let env = EnvMap::new(Arc::new(img), 1.0);
        let mut s = Sampler::new(1, 0, 0);
        let n = 200_000;
        let mut integral = 0.0f64;
        let mut estimate = Rgb::ZERO;
        for _ in 0..n {
            let d = uniform_sphere(s.next_2d());
            integral += env.pdf(d) as f64 * 4.0 * std::f64::consts::PI / n as f64;
            if let Some((_, l, pdf)) = env.sample(s.next_f32(), s.next_2d()) {
                estimate += l / pdf / n as f32;
            }
        }
        assert!((integral - 1.0).abs() < 0.02, "pdf integrates to {integral}");
        // Importance-sampled and uniform estimates of the total incident power agree.
        let mut uniform = Rgb::ZERO;
        for _ in 0..n {
            uniform += env.radiance(uniform_sphere(s.next_2d())) * (4.0 * PI) / n as f32;
        }
        assert!(((estimate - uniform) / uniform).abs().max_element() < 0.02, "{estimate} vs {uniform}");
    }
}
