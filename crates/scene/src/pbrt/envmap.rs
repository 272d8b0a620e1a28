//! pbrt-v4's image infinite lights, turned into the equirectangular environment Prism's path
//! tracer samples: the file's map (pbrt-v4's equal-area octahedral square, or a 2:1
//! equirectangular map in pbrt's z-up light frame) is resampled once, at load, through the
//! light's transform, so that the renderer keeps one environment convention and one
//! importance sampler.

use glam::{Affine3A, Vec2, Vec3};
use prism_core::color::luminance;
use prism_core::{HdrImage, Rgb};
use std::f32::consts::{PI, TAU};

/// How the file's map is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// pbrt-v4's equal-area octahedral mapping of the sphere to a square (Clarberg 2008).
    EqualArea,
    /// Longitude around the light's z axis (u), colatitude from +z (v), as pbrt-v3 did.
    Equirect,
    /// Mitsuba 3's `envmap`: colatitude from the emitter frame's +y, u = 0.5 looking down +z
    /// and u = 0.25 down +x (Prism's convention turned half a turn about y). Columns are
    /// texels centred at (x + 0.5) / width, wrapping; rows are samples at colatitude
    /// pi y / (height - 1), row 0 exactly straight up (all measured with Mitsuba's `eval`).
    /// Never chosen by [`layout_of`].
    MitsubaLatLong,
}

/// The layout a map's shape implies, or why it has none.
pub fn layout_of(img: &HdrImage) -> Result<Layout, String> {
    match (img.width, img.height) {
        (w, h) if w == h => Ok(Layout::EqualArea),
        (w, h) if w == 2 * h => Ok(Layout::Equirect),
        (w, h) => Err(format!(
            "a {w} x {h} map is neither square (pbrt-v4's equal-area octahedral layout) nor 2:1 (equirectangular)"
        )),
    }
}

/// pbrt-v4's `EqualAreaSphereToSquare`: a unit direction to [0, 1]^2.
pub fn equal_area_sphere_to_square(d: Vec3) -> Vec2 {
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    let r = (1.0 - z).max(0.0).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    let b = if a == 0.0 { 0.0 } else { b / a };
    let mut phi = b.atan() * 2.0 / PI;
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        std::mem::swap(&mut u, &mut v);
        u = 1.0 - u;
        v = 1.0 - v;
    }
    let (u, v) = (u.copysign(d.x), v.copysign(d.y));
    Vec2::new(0.5 * (u + 1.0), 0.5 * (v + 1.0))
}

/// The inverse, [0, 1]^2 to a unit direction (for tests and for the solid angle of texels).
pub fn equal_area_square_to_sphere(p: Vec2) -> Vec3 {
    let (u, v) = (2.0 * p.x - 1.0, 2.0 * p.y - 1.0);
    let (up, vp) = (u.abs(), v.abs());
    let sd = 1.0 - (up + vp);
    let d = sd.abs();
    let r = 1.0 - d;
    let phi = if r == 0.0 { 1.0 } else { (vp - up) / r + 1.0 } * PI / 4.0;
    let z = (1.0 - r * r).copysign(sd);
    let cos_phi = phi.cos().copysign(u);
    let sin_phi = phi.sin().copysign(v);
    let s = r * (2.0 - r * r).max(0.0).sqrt();
    Vec3::new(cos_phi * s, sin_phi * s, z).normalize()
}

/// Bilinear lookup with pixel centres at half-integers, row 0 at the top, clamped at the
/// edges (the octahedral map's edges fold onto each other; clamping differs from folding by
/// at most half a texel there).
fn bilinear(img: &HdrImage, uv: Vec2, wrap_u: bool) -> Rgb {
    let x = uv.x * img.width as f32 - 0.5;
    let y = uv.y * img.height as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let cx = |i: f32| {
        if wrap_u {
            (i as i64).rem_euclid(img.width as i64) as usize
        } else {
            (i.max(0.0) as usize).min(img.width - 1)
        }
    };
    let cy = |i: f32| (i.max(0.0) as usize).min(img.height - 1);
    let top = img.get(cx(x0), cy(y0)).lerp(img.get(cx(x0 + 1.0), cy(y0)), fx);
    let bot = img.get(cx(x0), cy(y0 + 1.0)).lerp(img.get(cx(x0 + 1.0), cy(y0 + 1.0)), fx);
    top.lerp(bot, fy)
}

/// The radiance of the file's map toward a direction in the light's frame.
pub fn lookup(img: &HdrImage, layout: Layout, d: Vec3) -> Rgb {
    match layout {
        Layout::EqualArea => bilinear(img, equal_area_sphere_to_square(d), false),
        Layout::Equirect => {
            let u = (d.y.atan2(d.x) / TAU).rem_euclid(1.0);
            let v = d.z.clamp(-1.0, 1.0).acos() / PI;
            bilinear(img, Vec2::new(u, v), true)
        }
        Layout::MitsubaLatLong => {
            let u = (0.5 + (-d.x).atan2(d.z) / TAU).rem_euclid(1.0);
            let v = d.y.clamp(-1.0, 1.0).acos() / PI;
            // Rows are samples at v = row / (height - 1), the first exactly at the pole.
            let rows = img.height.saturating_sub(1) as f32;
            bilinear(img, Vec2::new(u, (v * rows + 0.5) / img.height as f32), true)
        }
    }
}

/// Resample `img` (in `layout`, in the frame `light_to_world`) into Prism's equirectangular
/// environment of `height` rows (and twice as many columns), 2 x 2 samples per texel.
pub fn to_prism_environment(
    img: &HdrImage,
    layout: Layout,
    light_to_world: Affine3A,
    height: usize,
) -> HdrImage {
    let world_to_light = light_to_world.inverse();
    let (w, h) = (2 * height, height);
    HdrImage::from_fn(w, h, |x, y| {
        let mut s = Rgb::ZERO;
        for (i, j) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            let uv = Vec2::new((x as f32 + i) / w as f32, (y as f32 + j) / h as f32);
            let d = world_to_light
                .transform_vector3(Vec3::from(prism_core::latlong::uv_to_dir(uv)))
                .normalize_or_zero();
            s += lookup(img, layout, d);
        }
        s * 0.25
    })
}

/// The illuminance (luminance-weighted) the map gives a surface facing the light frame's
/// +z, the quantity pbrt-v4's `illuminance` parameter sets: sum of L cos(theta) d(omega) over
/// the upper hemisphere, by the midpoint rule on a 256 x 256 grid of the square.
pub fn upper_illuminance(img: &HdrImage, layout: Layout) -> f64 {
    let n = 256;
    let mut e = 0.0f64;
    // Uniform in (cos theta, phi) over the upper hemisphere: each cell holds 2 pi / n^2 sr.
    for i in 0..n {
        let z = (i as f32 + 0.5) / n as f32; // upper hemisphere only: cos theta in (0, 1)
        for j in 0..n {
            let phi = TAU * (j as f32 + 0.5) / n as f32;
            let s = (1.0 - z * z).sqrt();
            let d = Vec3::new(s * phi.cos(), s * phi.sin(), z);
            e += (luminance(lookup(img, layout, d)) * z) as f64;
        }
    }
    e * (TAU as f64) / (n * n) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_area_mapping_round_trips_and_is_equal_area() {
        let mut s = prism_core::sampling::Sampler::new(5, 0, 0);
        for _ in 0..2000 {
            let d = Vec3::from(prism_core::sampling::uniform_sphere(s.next_2d()));
            let back = equal_area_square_to_sphere(equal_area_sphere_to_square(d));
            assert!((back - d).length() < 1e-4, "{d} -> {back}");
        }
        // Equal area: uniform points of the square are uniform on the sphere, so each
        // octant holds an eighth of them and the mean of z^2 is 1/3.
        let n = 200;
        let (mut octants, mut z2) = ([0u32; 8], 0.0f64);
        for i in 0..n {
            for j in 0..n {
                let d = equal_area_square_to_sphere(Vec2::new(
                    (i as f32 + 0.5) / n as f32,
                    (j as f32 + 0.5) / n as f32,
                ));
                octants[(d.x > 0.0) as usize + 2 * (d.y > 0.0) as usize + 4 * (d.z > 0.0) as usize] += 1;
                z2 += (d.z * d.z) as f64;
            }
        }
        assert!(
            octants.iter().all(|&c| (c as f64 - (n * n) as f64 / 8.0).abs() < 0.01 * (n * n) as f64),
            "{octants:?}"
        );
        assert!((z2 / (n * n) as f64 - 1.0 / 3.0).abs() < 2e-3);
    }

    /// A map bright only toward the light frame's +z, rotated so that +z is Prism's +y,
    /// lands at the top of Prism's environment; a constant map gives the illuminance pi L.
    #[test]
    fn resampling_follows_the_light_transform() {
        let img = HdrImage::from_fn(64, 64, |x, y| {
            let d = equal_area_square_to_sphere(Vec2::new((x as f32 + 0.5) / 64.0, (y as f32 + 0.5) / 64.0));
            Rgb::splat(if d.z > 0.9 { 10.0 } else { 0.0 })
        });
        let to_world = Affine3A::from_rotation_x(-std::f32::consts::FRAC_PI_2); // light z -> world y
        let env = to_prism_environment(&img, Layout::EqualArea, to_world, 32);
        assert!(env.get(10, 0).x > 5.0 && env.get(10, 31).x == 0.0 && env.get(10, 16).x == 0.0);
        let flat = HdrImage::from_fn(16, 16, |_, _| Rgb::splat(2.0));
        assert!((upper_illuminance(&flat, Layout::EqualArea) - 2.0 * PI as f64).abs() < 1e-3);
        assert!((upper_illuminance(&flat, Layout::Equirect) - 2.0 * PI as f64).abs() < 1e-3);
    }

    /// Mitsuba's layout, as measured with Mitsuba's `eval` on a map of x + 1 in red and
    /// y + 1 in green (8 x 4): +z at u = 0.5 and the equator half-way down, +x at u = 0.25,
    /// straight up exactly row 0, and 45 degrees up three quarters of a row down.
    #[test]
    fn mitsuba_lat_long_matches_mitsuba() {
        let img = HdrImage::from_fn(8, 4, |x, y| Rgb::new(x as f32 + 1.0, y as f32 + 1.0, 0.0));
        let at = |d: Vec3| lookup(&img, Layout::MitsubaLatLong, d.normalize());
        let close = |a: Rgb, r: f32, g: f32| (a.x - r).abs() < 1e-4 && (a.y - g).abs() < 1e-4;
        assert!(close(at(Vec3::Z), 4.5, 2.5), "{:?}", at(Vec3::Z));
        assert!(close(at(Vec3::X), 2.5, 2.5), "{:?}", at(Vec3::X));
        assert!(close(at(Vec3::NEG_X), 6.5, 2.5), "{:?}", at(Vec3::NEG_X));
        assert!(close(at(Vec3::Y), 4.5, 1.0) && close(at(Vec3::NEG_Y), 4.5, 4.0));
        assert!(close(at(Vec3::new(0.0, 1.0, 1.0)), 4.5, 1.75), "{:?}", at(Vec3::new(0.0, 1.0, 1.0)));
    }
}
