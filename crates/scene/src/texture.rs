//! Textures: images loaded from files, and procedural patterns.
//!
//! Every texture has a point lookup, [`Texture::eval`], and a filtered one,
//! [`Texture::eval_filtered`], that averages over a footprint: trilinear mip-mapping for images
//! (see [`MipMap`]), a box-filtered checkerboard, and noise with the octaves finer than the
//! footprint left out.

mod mipmap;
pub mod noise;

pub use mipmap::MipMap;

use glam::Vec2;
use prism_core::{HdrImage, Rgb};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// An image file, decoded to linear RGB (8-bit files are taken as sRGB). Build it with
    /// [`Texture::image`], which also builds `mips`, the mip-map pyramid of `image` (whose level
    /// 0 is `image` itself, shared).
    Image { path: PathBuf, image: Arc<HdrImage>, mips: Arc<MipMap> },
    /// A checkerboard of `scale` squares per unit of uv.
    Checker { a: Rgb, b: Rgb, scale: f32 },
    /// Fractal gradient noise: fBm of `octaves` octaves of 2D Perlin noise on uv (at least one,
    /// at most [`noise::MAX_OCTAVES`]) with `scale` base cells per unit of uv, mapped to [0, 1]
    /// (0.5 on average), blending from `a` (0) to `b` (1). Not periodic in uv. See [`noise::fbm`].
    Noise { a: Rgb, b: Rgb, scale: f32, octaves: u32 },
}

impl Texture {
    /// An image texture with its mip-map pyramid (built here, once).
    pub fn image(path: impl Into<PathBuf>, image: impl Into<Arc<HdrImage>>) -> Texture {
        let image = image.into();
        let mips = Arc::new(MipMap::new(image.clone()));
        Texture::Image { path: path.into(), image, mips }
    }

    /// The colour at texture coordinates `uv` (wrapping), bilinearly filtered for images.
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Checker { a, b, scale } => {
                let s = (uv * *scale).floor();
                if (s.x as i64 + s.y as i64).rem_euclid(2) == 0 { *a } else { *b }
            }
            Texture::Image { image, .. } => bilinear(image, uv),
            Texture::Noise { a, b, scale, octaves } => a.lerp(*b, noise::fbm(uv * *scale, *octaves, 0.0)),
        }
    }

    /// The colour averaged over a lookup footprint `footprint` uv units wide around `uv`
    /// (e.g. 1 / width is one texel of an image's level 0). A zero, negative or NaN footprint is
    /// a point lookup, exactly [`Texture::eval`].
    ///
    /// - Images: trilinear mip-mapping at level log2(footprint * max(width, height)), clamped to
    ///   the pyramid ([`MipMap::lookup`]).
    /// - Checker: the exact box-filtered average over a footprint-wide square, its contrast fading
    ///   out linearly as the footprint grows from half a checker square to a whole one; from one
    ///   square on it is the average colour (a + b) / 2.
    /// - Noise: octaves whose cells are less than twice the footprint fade out (see
    ///   [`noise::fbm`]); from a footprint of one base cell (1 / scale) on, (a + b) / 2.
    pub fn eval_filtered(&self, uv: Vec2, footprint: f32) -> Rgb {
        if footprint.is_nan() || footprint <= 0.0 {
            return self.eval(uv);
        }
        match self {
            Texture::Image { mips, .. } => mips.lookup(uv, footprint),
            Texture::Checker { a, b, scale } => {
                let w = footprint * scale.abs();
                if w >= 1.0 {
                    return (*a + *b) * 0.5;
                }
                let p = uv * *scale;
                let (x, y) = (square_wave_mean(p.x, w), square_wave_mean(p.y, w));
                let fade = (2.0 - 2.0 * w).min(1.0);
                if x.is_none() && y.is_none() && fade == 1.0 {
                    return self.eval(uv);
                }
                let x = x.unwrap_or_else(|| square_wave(p.x));
                let y = y.unwrap_or_else(|| square_wave(p.y));
                (*a + *b) * 0.5 + (*a - *b) * (0.5 * x * y * fade)
            }
            Texture::Noise { a, b, scale, octaves } => {
                a.lerp(*b, noise::fbm(uv * *scale, *octaves, footprint * scale.abs()))
            }
        }
    }
}

/// +1 on squares with an even index (floor(x) even), -1 on odd ones: the checkerboard is
/// a where square_wave(x) * square_wave(y) = +1, b where it is -1.
fn square_wave(x: f32) -> f32 {
    if (x.floor() as i64).rem_euclid(2) == 0 { 1.0 } else { -1.0 }
}

/// The mean of [`square_wave`] over [x - w/2, x + w/2], or None when that lies inside one square
/// (the mean is then just the point value). Its integral from 0 is the triangle wave
/// 1 - |(x mod 2) - 1|.
fn square_wave_mean(x: f32, w: f32) -> Option<f32> {
    let (lo, hi) = (x - 0.5 * w, x + 0.5 * w);
    if lo.floor() == hi.floor() {
        return None;
    }
    let integral = |t: f32| 1.0 - (t.rem_euclid(2.0) - 1.0).abs();
    Some(((integral(hi) - integral(lo)) / w).clamp(-1.0, 1.0))
}

/// Bilinear lookup with wrapping; v = 0 is the bottom row (OBJ and glTF flip differently:
/// loaders convert to this convention).
pub(crate) fn bilinear(img: &HdrImage, uv: Vec2) -> Rgb {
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
        let t = Texture::image("x", img);
        assert!((t.eval(Vec2::new(0.25, 0.5)).x - 0.0).abs() < 1e-6);
        assert!((t.eval(Vec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert!((t.eval(Vec2::new(0.75, 0.5)).x - 1.0).abs() < 1e-6);
    }

    fn close(a: Rgb, b: Rgb, tol: f32) -> bool {
        (a - b).abs().max_element() <= tol
    }

    /// A deterministic, non-constant test image.
    fn pattern(w: usize, h: usize) -> HdrImage {
        HdrImage::from_fn(w, h, |x, y| {
            let k = (x * 7 + y * 13 + x * y * 3) % 17;
            Rgb::new(k as f32 / 16.0, ((x + 2 * y) % 5) as f32, (x * x + y) as f32 * 0.1)
        })
    }

    fn uvs() -> impl Iterator<Item = Vec2> {
        (0..400)
            .map(|i| Vec2::new((i as f32 * 0.618_034).fract() * 3.0 - 1.0, (i as f32 * 0.414_214).fract()))
    }

    #[test]
    fn image_constructor_shares_the_image_with_level_zero() {
        let img = Arc::new(pattern(6, 3));
        let Texture::Image { path, image, mips } = Texture::image("a/b.png", img.clone()) else { panic!() };
        assert_eq!(path, PathBuf::from("a/b.png"));
        assert!(Arc::ptr_eq(&image, &img));
        assert!(std::ptr::eq(mips.level(0), &*img));
        assert_eq!(mips.levels(), 3);
    }

    #[test]
    fn no_footprint_is_eval() {
        let textures = [
            Texture::image("x", pattern(7, 5)),
            Texture::image("x", pattern(16, 16)),
            Texture::Checker { a: Rgb::new(1.0, 0.5, 0.0), b: Rgb::new(0.0, 0.2, 0.9), scale: 3.0 },
            Texture::Noise { a: Rgb::ZERO, b: Rgb::new(1.0, 2.0, 3.0), scale: 5.0, octaves: 6 },
        ];
        for t in &textures {
            for uv in uvs() {
                for fp in [0.0, -1.0, f32::NAN] {
                    assert_eq!(t.eval_filtered(uv, fp), t.eval(uv), "{fp} at {uv}");
                }
                // A tiny footprint too, except for the checker exactly on an edge between squares
                // (where the filtered value is rightly the mean of both sides).
                let on_edge = (uv * 3.0).fract_gl().cmpeq(Vec2::ZERO).any();
                if !(matches!(t, Texture::Checker { .. }) && on_edge) {
                    assert_eq!(t.eval_filtered(uv, 1e-9), t.eval(uv), "at {uv}");
                }
            }
        }
    }

    #[test]
    fn top_level_is_the_image_mean() {
        for (w, h) in [(8, 8), (16, 2), (5, 3), (13, 7), (1, 9)] {
            let img = pattern(w, h);
            let t = Texture::image("x", img.clone());
            let Texture::Image { mips, .. } = &t else { panic!() };
            let top = mips.level(mips.levels() - 1);
            assert_eq!((top.width, top.height), (1, 1));
            assert!(close(top.get(0, 0), img.mean(), 1e-5), "{w}x{h}: {} vs {}", top.get(0, 0), img.mean());
            // And a footprint of the whole texture reads it everywhere.
            for uv in uvs() {
                assert!(close(t.eval_filtered(uv, 1.0), img.mean(), 1e-5));
                assert!(close(t.eval_filtered(uv, f32::INFINITY), img.mean(), 1e-5));
            }
        }
    }

    #[test]
    fn constant_image_is_constant_at_every_footprint() {
        let c = Rgb::new(0.25, 3.0, 0.01);
        let t = Texture::image("x", HdrImage::from_fn(9, 4, |_, _| c));
        for uv in uvs() {
            for fp in [0.0, 0.01, 1.0 / 9.0, 0.2, 0.5, 1.0, 10.0] {
                assert!(close(t.eval_filtered(uv, fp), c, 1e-6));
            }
        }
    }

    #[test]
    fn level_choice_follows_the_footprint() {
        // One-texel checkerboard: level 0 alternates 0 / 1, every coarser level is grey.
        let n = 8;
        let t = Texture::image("x", HdrImage::from_fn(n, n, |x, y| Rgb::splat(((x + y) % 2) as f32)));
        let texel =
            |x: usize, y: usize| Vec2::new((x as f32 + 0.5) / n as f32, 1.0 - (y as f32 + 0.5) / n as f32);
        let w = n as f32;
        for y in 0..n {
            for x in 0..n {
                let (uv, v0) = (texel(x, y), ((x + y) % 2) as f32);
                assert_eq!(t.eval_filtered(uv, 1.0 / w), Rgb::splat(v0));
                assert!(close(t.eval_filtered(uv, 2.0 / w), Rgb::splat(0.5), 1e-6));
                assert!(close(t.eval_filtered(uv, 4.0 / w), Rgb::splat(0.5), 1e-6));
                // In between levels 0 and 1: trilinear, log2(1.5) of the way to grey.
                let f = 1.5f32.log2();
                assert!(close(t.eval_filtered(uv, 1.5 / w), Rgb::splat(v0 + (0.5 - v0) * f), 1e-5));
            }
        }

        // An image whose levels all differ: footprints of 1, 2, 4 texels read levels 0, 1, 2.
        let t = Texture::image("x", pattern(16, 16));
        let Texture::Image { mips, .. } = &t else { panic!() };
        let mut differs = [false; 2];
        for uv in uvs() {
            for (k, fp) in [(0, 1.0), (1, 2.0), (2, 4.0), (4, 16.0)] {
                assert!(close(t.eval_filtered(uv, fp / 16.0), bilinear(mips.level(k), uv), 1e-6));
            }
            let l2 = bilinear(mips.level(2), uv);
            differs[0] |= !close(l2, bilinear(mips.level(1), uv), 1e-3);
            differs[1] |= !close(l2, bilinear(mips.level(3), uv), 1e-3);
        }
        assert_eq!(differs, [true, true], "the test image's levels should differ");
    }

    #[test]
    fn filtered_checker() {
        let (a, b) = (Rgb::new(1.0, 0.5, 0.0), Rgb::new(0.0, 0.1, 0.8));
        let mean = (a + b) * 0.5;
        let t = Texture::Checker { a, b, scale: 2.0 }; // squares of 0.5 uv
        for uv in uvs() {
            // A huge footprint, or any of a square or more: the average colour.
            assert_eq!(t.eval_filtered(uv, 1e6), mean);
            assert_eq!(t.eval_filtered(uv, 0.5), mean);
            // Small footprints well inside a square: the point value.
            let c = (uv * 2.0).floor() / 2.0 + 0.25; // centre of uv's square
            assert_eq!(t.eval_filtered(c, 0.1), t.eval(c));
            let v = t.eval_filtered(uv, 0.2);
            assert!(v.cmpge(a.min(b) - 1e-6).all() && v.cmple(a.max(b) + 1e-6).all(), "{v}");
        }
        // Box integral: a box half a square wide, centred an eighth of a square to the right of
        // the edge at u = 0.5 (a is on its left for v < 0.5): a quarter of it on a, 3/4 on b.
        let (u, v) = (0.5 + 0.125 / 2.0, 0.25);
        let half_square = 0.25; // footprint of half a square: no contrast fade yet
        let got = t.eval_filtered(Vec2::new(u, v), half_square);
        assert!(close(got, a * 0.25 + b * 0.75, 1e-6), "{got}");
        // Centred on the edge: half and half.
        assert!(close(t.eval_filtered(Vec2::new(0.5, 0.25), half_square), mean, 1e-6));
        // At a corner of four squares: the mean.
        assert!(close(t.eval_filtered(Vec2::new(0.5, 0.5), 0.1), mean, 1e-6));
        // The contrast fades out between half a square and a whole one, continuously.
        let centre = Vec2::new(0.25, 0.25);
        let mut last = t.eval_filtered(centre, 0.05).x;
        assert_eq!(last, a.x);
        for i in 1..=100 {
            let v = t.eval_filtered(centre, 0.05 + 0.45 * i as f32 / 100.0).x;
            assert!(v <= last + 1e-6 && last - v < 0.05, "not smooth and decreasing at step {i}");
            last = v;
        }
        assert!((last - mean.x).abs() < 1e-6);
        // A zero scale is a constant a, filtered or not.
        let flat = Texture::Checker { a, b, scale: 0.0 };
        assert_eq!(flat.eval_filtered(Vec2::new(0.3, 0.3), 0.5), a);
    }

    #[test]
    fn noise_texture() {
        let (a, b) = (Rgb::new(0.1, 0.2, 0.3), Rgb::new(0.9, 0.4, 0.3));
        let t = Texture::Noise { a, b, scale: 10.0, octaves: 5 };
        let g = Texture::Noise { a: Rgb::ZERO, b: Rgb::ONE, scale: 10.0, octaves: 5 };
        let mut values = vec![];
        for i in 0..4000 {
            let uv = Vec2::new((i as f32 * 0.754_877_7).fract(), (i as f32 * 0.569_840_3).fract()) * 20.0;
            let s = g.eval(uv);
            assert!((0.0..=1.0).contains(&s.x) && s.x == s.y && s.y == s.z);
            let again = Texture::Noise { a, b, scale: 10.0, octaves: 5 };
            assert_eq!(again.eval(uv), t.eval(uv)); // deterministic...
            assert!(close(t.eval(uv), a.lerp(b, s.x), 1e-6)); // ...and blends a -> b
            values.push(s.x);
            // Filtered: a footprint of a base cell (1 / scale) or more gives the average colour.
            assert!(close(t.eval_filtered(uv, 0.1), (a + b) * 0.5, 1e-6));
            assert!(close(t.eval_filtered(uv, 1e3), (a + b) * 0.5, 1e-6));
        }
        let mean = values.iter().sum::<f32>() / values.len() as f32;
        let (lo, hi) = values.iter().fold((1f32, 0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
        assert!(hi - lo > 0.3, "range [{lo}, {hi}]");
    }
}
