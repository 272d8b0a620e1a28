//! Textures: images loaded from files, and procedural patterns.

use prism_core::{HdrImage, Rgb};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// An image file, decoded to linear RGB (8-bit files are taken as sRGB).
    Image { path: PathBuf, image: Arc<HdrImage> },
    /// A checkerboard of `scale` squares per unit of uv.
    Checker { a: Rgb, b: Rgb, scale: f32 },
}

impl Texture {
    /// The colour at texture coordinates `uv` (wrapping), bilinearly filtered for images.
    pub fn eval(&self, uv: glam::Vec2) -> Rgb {
        match self {
            Texture::Checker { a, b, scale } => {
                let s = (uv * *scale).floor();
                if (s.x as i64 + s.y as i64).rem_euclid(2) == 0 { *a } else { *b }
            }
            Texture::Image { image, .. } => bilinear(image, uv),
        }
    }
}

/// Bilinear lookup with wrapping; v = 0 is the bottom row (OBJ and glTF flip differently:
/// loaders convert to this convention).
fn bilinear(img: &HdrImage, uv: glam::Vec2) -> Rgb {
    if img.width == 0 || img.height == 0 {
        return Rgb::ZERO;
    }
    let x = uv.x.rem_euclid(1.0) * img.width as f32 - 0.5;
    let y = (1.0 - uv.y.rem_euclid(1.0)) * img.height as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let w = |i: f32, n: usize| (i as i64).rem_euclid(n as i64) as usize;
    let (xa, xb) = (w(x0, img.width), w(x0 + 1.0, img.width));
    let (ya, yb) = (w(y0, img.height), w(y0 + 1.0, img.height));
    let top = img.get(xa, ya).lerp(img.get(xb, ya), fx);
    let bot = img.get(xa, yb).lerp(img.get(xb, yb), fx);
    top.lerp(bot, fy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn checker_alternates() {
        let t = Texture::Checker { a: Rgb::ONE, b: Rgb::ZERO, scale: 2.0 };
        assert_eq!(t.eval(Vec2::new(0.1, 0.1)), Rgb::ONE);
        assert_eq!(t.eval(Vec2::new(0.6, 0.1)), Rgb::ZERO);
        assert_eq!(t.eval(Vec2::new(0.6, 0.6)), Rgb::ONE);
        assert_eq!(t.eval(Vec2::new(-0.1, 0.1)), Rgb::ZERO);
    }

    #[test]
    fn bilinear_interpolates_between_texel_centres() {
        let img = HdrImage::from_fn(2, 1, |x, _| Rgb::splat(x as f32));
        let t = Texture::Image { path: "x".into(), image: Arc::new(img) };
        assert!((t.eval(Vec2::new(0.25, 0.5)).x - 0.0).abs() < 1e-6);
        assert!((t.eval(Vec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert!((t.eval(Vec2::new(0.75, 0.5)).x - 1.0).abs() < 1e-6);
    }
}
