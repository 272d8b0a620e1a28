//! Point lights whose intensity follows a picture over directions:
//! * pbrt-v4's `goniometric` light: a measured distribution of relative intensity, stored
//!   as a square equal-area octahedral map (one channel: the mean of R, G and B);
//! * pbrt-v4's `projection` light: a picture thrown through a pinhole, as a slide
//!   projector does, each texel's colour the intensity toward it;
//! * Mitsuba 3's `projector`, the same with the picture's values as irradiance on a plane
//!   at unit distance (so the intensity grows by 1 / cos^3 toward the picture's edges),
//!   read bilinearly.
//!
//! The renderers see a point light with an intensity that depends on direction: [`value`]
//! for next-event estimation, and [`sample`] / [`pdf`] for light paths (BDPT and photon
//! mapping), drawn in proportion to each texel's power so that a projector's dark parts
//! cost nothing. The maps are looked up the way their renderers look them up (nearest
//! texel in pbrt-v4; bilinear in Mitsuba), so the images match theirs texel for texel.
//!
//! [`value`]: LightProfile::value
//! [`sample`]: LightProfile::sample
//! [`pdf`]: LightProfile::pdf

use crate::pbrt::envmap::{equal_area_sphere_to_square, equal_area_square_to_sphere};
use crate::texture::bilinear;
use glam::{Mat3, Vec2, Vec3};
use prism_core::color::luminance;
use prism_core::{HdrImage, Rgb};
use std::f32::consts::PI;

/// How a profile's picture covers directions.
#[derive(Clone, Debug, PartialEq)]
enum ProfileShape {
    /// pbrt-v4's equal-area octahedral square over the whole sphere (`size` x `size`),
    /// row 0 at the top; the light frame's +y (pbrt swaps y and z) is the map's pole.
    Goniometric { size: usize, values: Vec<f32> },
    /// A picture on the plane z = 1 of the profile's frame, spanning `[-half.x, half.x]` x
    /// `[-half.y, half.y]` (in units of that plane), row 0 and column 0 toward -y and -x
    /// (each convention's frame turns the picture its way).
    Projection { picture: HdrImage, half: Vec2, convention: Convention },
}

/// Whose projection light: each defines the field of view, the orientation, the lookup and
/// the meaning of a texel differently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convention {
    /// pbrt-v4's `projection`: `fov` across the picture's shorter side, row 0 toward the
    /// light frame's +y (pbrt flips y), column 0 toward -x; the nearest texel, whose value
    /// is the intensity.
    Pbrt,
    /// Mitsuba 3's `projector`: `fov` across the picture's width, row 0 toward +y and
    /// column 0 toward +x (Mitsuba's cameras look down +z with +x to the left); bilinear
    /// between texel centres, wrapping round at the edges (its bitmaps' default `repeat`);
    /// the value is irradiance on the plane z = 1, so the intensity is the value over
    /// cos^3 (times pi, Mitsuba's scale for it, applied by the reader).
    Mitsuba,
}

/// A direction-dependent intensity with its sampling distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct LightProfile {
    /// World directions to the profile's frame (pbrt's axis swaps folded in; not
    /// necessarily orthonormal when the light's transform scales, so results are
    /// normalised).
    from_world: Mat3,
    /// The inverse: the profile's frame to world directions, and its determinant (for the
    /// densities of a frame that scales).
    to_world: Mat3,
    det: f32,
    shape: ProfileShape,
    /// Cumulative distribution over texels (row-major) in proportion to the luminance each
    /// sends out, ending at 1; empty when the picture is black.
    cdf: Vec<f32>,
    /// The integral over the frame's directions of the luminance of
    /// [`LightProfile::value`] (W of a light of unit intensity scale), for choosing lights
    /// by power: over world directions too when the frame is a rotation, as lights' frames
    /// are (pbrt warns about any other).
    power: f32,
}

impl LightProfile {
    /// A goniometric profile from an equal-area square map (the mean of each texel's R, G
    /// and B is its relative intensity), placed by `to_world` (the light's frame; pbrt's
    /// swap of y and z is applied here).
    pub fn goniometric(map: &HdrImage, to_world: Mat3) -> Result<Self, String> {
        if map.width != map.height || map.width == 0 {
            return Err(format!(
                "a goniometric map must be square (pbrt-v4's equal-area layout), not {} x {}",
                map.width, map.height
            ));
        }
        check_finite(map)?;
        let values: Vec<f32> = map.pixels.iter().map(|c| ((c.x + c.y + c.z) / 3.0).max(0.0)).collect();
        let n = values.len() as f32;
        // Every texel covers 4 pi / n steradians.
        let weights: Vec<f32> = values.iter().map(|&v| v * 4.0 * PI / n).collect();
        let swap = Mat3::from_cols(Vec3::X, Vec3::Z, Vec3::Y);
        let power = weights.iter().map(|&w| w as f64).sum::<f64>() as f32;
        let shape = ProfileShape::Goniometric { size: map.width, values };
        Ok(Self::build(to_world * swap, shape, &weights, power))
    }

    /// A projection profile: `picture` thrown through a pinhole along the light frame's +z,
    /// `fov` degrees wide as `convention` measures it.
    pub fn projection(
        picture: &HdrImage,
        fov: f32,
        to_world: Mat3,
        convention: Convention,
    ) -> Result<Self, String> {
        if picture.width == 0 || picture.height == 0 {
            return Err("the picture is empty".into());
        }
        if !(fov > 0.0 && fov < 180.0) {
            return Err(format!("fov must be in (0, 180) degrees, not {fov}"));
        }
        check_finite(picture)?;
        let (w, h) = (picture.width, picture.height);
        let t = (fov.to_radians() * 0.5).tan();
        let aspect = w as f32 / h as f32;
        let half = match convention {
            Convention::Pbrt if aspect > 1.0 => Vec2::new(aspect * t, t),
            Convention::Pbrt => Vec2::new(t, t / aspect),
            Convention::Mitsuba => Vec2::new(t, t / aspect),
        };
        let picture = HdrImage {
            width: w,
            height: h,
            pixels: picture.pixels.iter().map(|c| c.max(Rgb::ZERO)).collect(),
        };
        // A texel of the plane z = 1 covers `da` of it, and da cos^3 steradians.
        let da = 4.0 * half.x * half.y / (w * h) as f32;
        let lum = |x: usize, y: usize| luminance(picture.get(x, y));
        let (mut weights, mut power) = (Vec::with_capacity(w * h), 0.0f64);
        for y in 0..h {
            for x in 0..w {
                let p =
                    plane_point(half, Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32));
                let cos3 = (1.0 / (1.0 + p.length_squared())).powf(1.5);
                let weight = match convention {
                    // The intensity is the texel's over its solid angle.
                    Convention::Pbrt => lum(x, y) * da * cos3,
                    // The intensity over cos^3 d(omega) = dA: the bilinear surface's
                    // integral, which is the texels' sum (each span is a trapezoid). The
                    // samples take the brightest neighbour, which the bilinear lookup
                    // blends into this texel (round the edges too), so that no lit
                    // direction has density 0.
                    Convention::Mitsuba => {
                        power += (lum(x, y) * da) as f64;
                        let mut m = 0.0f32;
                        for j in [y + h - 1, y, y + 1] {
                            for i in [x + w - 1, x, x + 1] {
                                m = m.max(lum(i % w, j % h));
                            }
                        }
                        m * da
                    }
                };
                if convention == Convention::Pbrt {
                    power += weight as f64;
                }
                weights.push(weight);
            }
        }
        let flip = match convention {
            Convention::Pbrt => Vec3::new(1.0, -1.0, 1.0),
            Convention::Mitsuba => Vec3::new(-1.0, -1.0, 1.0),
        };
        let frame = to_world * Mat3::from_diagonal(flip);
        let shape = ProfileShape::Projection { picture, half, convention };
        Ok(Self::build(frame, shape, &weights, power as f32))
    }

    /// `weights`: each texel's share of the samples; `power`: see [`LightProfile::power`].
    fn build(to_world: Mat3, shape: ProfileShape, weights: &[f32], power: f32) -> Self {
        let total: f64 = weights.iter().map(|&w| w as f64).sum();
        let cdf = if total > 0.0 {
            let mut acc = 0.0f64;
            weights
                .iter()
                .map(|&w| {
                    acc += w as f64;
                    (acc / total) as f32
                })
                .collect()
        } else {
            Vec::new()
        };
        let det = to_world.determinant().abs();
        LightProfile { from_world: to_world.inverse(), to_world, det, shape, cdf, power }
    }

    /// The integral of the luminance of [`LightProfile::value`] over the sphere: the power
    /// of the light when its intensity scale is 1 (4 pi for a uniform map of ones).
    pub fn power(&self) -> f32 {
        self.power
    }

    /// The relative intensity toward world direction `w` (unit or not), by channel.
    #[inline]
    pub fn value(&self, w: Vec3) -> Rgb {
        let Some((d, st)) = self.picture_coords(w) else { return Rgb::ZERO };
        match &self.shape {
            ProfileShape::Goniometric { values, .. } => Rgb::splat(values[self.texel(st)]),
            ProfileShape::Projection { picture, convention: Convention::Pbrt, .. } => {
                picture.pixels[self.texel(st)]
            }
            // (The texture lookup counts rows from the bottom.)
            ProfileShape::Projection { picture, convention: Convention::Mitsuba, .. } => {
                bilinear(picture, Vec2::new(st.x, 1.0 - st.y)) / (d.z * d.z * d.z)
            }
        }
    }

    /// The frame direction toward world direction `w`, and where it lands on the picture
    /// (`[0, 1]^2`, row 0 at `st.y = 0`); `None` outside a projection's picture.
    #[inline]
    fn picture_coords(&self, w: Vec3) -> Option<(Vec3, Vec2)> {
        let d = (self.from_world * w).try_normalize()?;
        match &self.shape {
            ProfileShape::Goniometric { .. } => Some((d, equal_area_sphere_to_square(d))),
            ProfileShape::Projection { half, .. } => {
                if d.z < 1e-3 {
                    return None;
                }
                let p = Vec2::new(d.x, d.y) / (d.z * *half);
                (p.x.abs() <= 1.0 && p.y.abs() <= 1.0).then(|| (d, 0.5 + 0.5 * p))
            }
        }
    }

    /// The texel (row-major index) under picture coordinates `st`.
    #[inline]
    fn texel(&self, st: Vec2) -> usize {
        let (cols, rows) = self.grid();
        let x = ((st.x * cols as f32) as usize).min(cols - 1);
        let y = ((st.y * rows as f32) as usize).min(rows - 1);
        y * cols + x
    }

    /// A direction drawn in proportion to the emitted luminance: (world direction, relative
    /// intensity toward it, solid-angle density). `None` for a black picture.
    pub fn sample(&self, u_pick: f32, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
        let last = self.cdf.len().checked_sub(1)?;
        let i = self.cdf.partition_point(|&c| c <= u_pick).min(last);
        let (cols, rows) = self.grid();
        let st = Vec2::new(((i % cols) as f32 + u.x) / cols as f32, ((i / cols) as f32 + u.y) / rows as f32);
        let d = match &self.shape {
            ProfileShape::Goniometric { .. } => equal_area_square_to_sphere(st),
            ProfileShape::Projection { half, .. } => plane_point(*half, st).extend(1.0).normalize(),
        };
        let w = (self.to_world * d).try_normalize()?;
        let pdf = self.pdf(w);
        (pdf > 0.0).then(|| (w, self.value(w), pdf))
    }

    /// The solid-angle density with which [`LightProfile::sample`] returns world direction
    /// `w`.
    pub fn pdf(&self, w: Vec3) -> f32 {
        if self.cdf.is_empty() {
            return 0.0;
        }
        let Some((d, st)) = self.picture_coords(w) else { return 0.0 };
        let (cols, rows) = self.grid();
        let n = (cols * rows) as f32;
        let per_sr = match &self.shape {
            ProfileShape::Goniometric { .. } => n / (4.0 * PI),
            // Uniform over a texel of the plane z = 1: a texel of area da, and
            // d(omega) = cos^3 dA on that plane.
            ProfileShape::Projection { half, .. } => n / (4.0 * half.x * half.y * d.z * d.z * d.z),
        };
        let i = self.texel(st);
        let p = self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] };
        // The profile's frame may scale: convert the density of the frame's unit
        // directions to that of world unit directions.
        p * per_sr * self.jacobian(d)
    }

    /// d(omega_frame) / d(omega_world) at frame direction `d` (1 for a rotation).
    fn jacobian(&self, d: Vec3) -> f32 {
        let len = (self.to_world * d).length();
        if self.det > 0.0 { len * len * len / self.det } else { 0.0 }
    }

    fn grid(&self) -> (usize, usize) {
        match &self.shape {
            ProfileShape::Goniometric { size, .. } => (*size, *size),
            ProfileShape::Projection { picture, .. } => (picture.width, picture.height),
        }
    }
}

/// The point of the plane z = 1 at picture coordinates `st` (row 0 of the picture at
/// `-half.y`: the frame's flip, or Mitsuba's convention, decides where that lands).
fn plane_point(half: Vec2, st: Vec2) -> Vec2 {
    Vec2::new((2.0 * st.x - 1.0) * half.x, (2.0 * st.y - 1.0) * half.y)
}

fn check_finite(img: &HdrImage) -> Result<(), String> {
    if img.pixels.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err("the picture has infinite or not-a-number values, which no light can emit".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::sampling::{Sampler, uniform_sphere};

    fn check_sampling(profile: &LightProfile, rotation: bool) {
        // The density integrates to one over the sphere, and the importance-sampled power
        // equals the uniform estimate and the stored power.
        let mut s = Sampler::new(7, 0, 0);
        let n = 400_000;
        let (mut integral, mut uniform, mut sampled) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let w = Vec3::from(uniform_sphere(s.next_2d()));
            integral += profile.pdf(w) as f64;
            uniform += luminance(profile.value(w)) as f64;
            if let Some((w2, v, pdf)) = profile.sample(s.next_f32(), s.next_2d()) {
                assert!((profile.pdf(w2) - pdf).abs() <= 1e-4 * pdf, "pdf of a sample");
                sampled += (luminance(v) / pdf) as f64;
            }
        }
        let four_pi = 4.0 * std::f64::consts::PI;
        let (integral, uniform, sampled) =
            (integral * four_pi / n as f64, uniform * four_pi / n as f64, sampled / n as f64);
        assert!((integral - 1.0).abs() < 0.02, "pdf integrates to {integral}");
        assert!((sampled / uniform - 1.0).abs() < 0.02, "sampled {sampled} vs uniform {uniform}");
        if rotation {
            assert!(
                (profile.power() as f64 / uniform - 1.0).abs() < 0.02,
                "power {} vs {uniform}",
                profile.power()
            );
        }
    }

    fn gradient(w: usize, h: usize) -> HdrImage {
        HdrImage::from_fn(w, h, |x, y| {
            if (x + y) % 7 == 0 { Rgb::ZERO } else { Rgb::new(1.0 + x as f32, 0.5, 2.0 + y as f32) }
        })
    }

    #[test]
    fn goniometric_samples_its_own_distribution() {
        let rot = Mat3::from_rotation_x(0.4) * Mat3::from_rotation_z(1.1);
        check_sampling(&LightProfile::goniometric(&gradient(16, 16), rot).unwrap(), true);
        // A uniform map of ones is an isotropic point light of intensity 1.
        let ones =
            LightProfile::goniometric(&HdrImage::from_fn(8, 8, |_, _| Rgb::ONE), Mat3::IDENTITY).unwrap();
        assert!((ones.power() - 4.0 * PI).abs() < 1e-4);
        assert_eq!(ones.value(Vec3::new(0.3, -0.2, 0.9)), Rgb::ONE);
    }

    #[test]
    fn projections_sample_their_own_distribution() {
        let rot = Mat3::from_rotation_y(-0.7);
        for (w, h) in [(12, 8), (8, 12)] {
            check_sampling(
                &LightProfile::projection(&gradient(w, h), 70.0, rot, Convention::Pbrt).unwrap(),
                true,
            );
            check_sampling(
                &LightProfile::projection(&gradient(w, h), 50.0, rot, Convention::Mitsuba).unwrap(),
                true,
            );
        }
        // A scaled frame: densities are of world directions all the same.
        let squash = Mat3::from_diagonal(Vec3::new(2.0, 1.0, 0.5));
        check_sampling(
            &LightProfile::projection(&gradient(12, 8), 60.0, squash, Convention::Pbrt).unwrap(),
            false,
        );
    }

    #[test]
    fn goniometric_pole_is_the_frame_y_axis_and_texels_are_nearest() {
        // pbrt swaps y and z: the map's +z pole (its centre) is the light frame's +y.
        let mut map = HdrImage::from_fn(4, 4, |_, _| Rgb::ONE);
        map.pixels[4 + 1] = Rgb::splat(9.0);
        map.pixels[4 + 2] = Rgb::splat(9.0);
        map.pixels[2 * 4 + 1] = Rgb::splat(9.0);
        map.pixels[2 * 4 + 2] = Rgb::splat(9.0);
        let g = LightProfile::goniometric(&map, Mat3::IDENTITY).unwrap();
        assert_eq!(g.value(Vec3::Y), Rgb::splat(9.0));
        assert_eq!(g.value(Vec3::NEG_Y), Rgb::ONE);
        assert_eq!(g.value(Vec3::Z), Rgb::ONE);
    }

    #[test]
    fn projection_lands_the_picture_upright_and_refuses_bad_pictures() {
        // pbrt: row 0 (the top) toward +y after its flip, column 0 toward -x.
        let mut pic = HdrImage::from_fn(2, 2, |_, _| Rgb::ZERO);
        pic.pixels[0] = Rgb::new(1.0, 0.0, 0.0); // top left
        let p = LightProfile::projection(&pic, 90.0, Mat3::IDENTITY, Convention::Pbrt).unwrap();
        assert_eq!(p.value(Vec3::new(-0.5, 0.5, 1.0)), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(p.value(Vec3::new(0.5, 0.5, 1.0)), Rgb::ZERO);
        assert_eq!(p.value(Vec3::new(-0.5, 0.5, -1.0)), Rgb::ZERO, "behind");
        assert_eq!(p.value(Vec3::new(-1.5, 0.5, 1.0)), Rgb::ZERO, "outside the 90 degrees");
        // The intensity is the texel's value at any angle (no cos^3 in pbrt's definition),
        // and Mitsuba's irradiance on the plane z = 1 grows by 1 / cos^3.
        let white = HdrImage::from_fn(3, 3, |_, _| Rgb::ONE);
        let nearest = LightProfile::projection(&white, 90.0, Mat3::IDENTITY, Convention::Pbrt).unwrap();
        let w = Vec3::new(0.9, 0.0, 1.0);
        assert_eq!(nearest.value(w), Rgb::ONE);
        let mitsuba = LightProfile::projection(&white, 90.0, Mat3::IDENTITY, Convention::Mitsuba).unwrap();
        let cos = w.normalize().z;
        assert!((mitsuba.value(w).x - 1.0 / (cos * cos * cos)).abs() < 1e-4);
        // Mitsuba, as its `projector` answers `sample_direction` (scalar_rgb, a 4 x 2
        // picture, fov 90 across its width): the top-right texel toward (-0.75, 0.25, 1),
        // the top-left toward (0.75, 0.25, 1), the bottom-left toward (0.75, -0.25, 1).
        let mut pic = HdrImage::from_fn(4, 2, |_, _| Rgb::ZERO);
        pic.pixels[0] = Rgb::new(1.0, 0.0, 0.0);
        pic.pixels[3] = Rgb::new(0.0, 1.0, 0.0);
        pic.pixels[4] = Rgb::new(0.0, 0.0, 1.0);
        let m = LightProfile::projection(&pic, 90.0, Mat3::IDENTITY, Convention::Mitsuba).unwrap();
        let k = |v: Vec3| v.normalize().z.powi(3);
        for (w, c) in [
            (Vec3::new(-0.75, 0.25, 1.0), Rgb::new(0.0, 1.0, 0.0)),
            (Vec3::new(0.75, 0.25, 1.0), Rgb::new(1.0, 0.0, 0.0)),
            (Vec3::new(0.75, -0.25, 1.0), Rgb::new(0.0, 0.0, 1.0)),
        ] {
            assert!((m.value(w) * k(w) - c).abs().max_element() < 1e-5, "{w}: {}", m.value(w) * k(w));
        }
        assert!(LightProfile::goniometric(&gradient(4, 3), Mat3::IDENTITY).is_err());
        let mut nan = white.clone();
        nan.pixels[4] = Rgb::splat(f32::NAN);
        assert!(LightProfile::projection(&nan, 90.0, Mat3::IDENTITY, Convention::Pbrt).is_err());
        assert!(LightProfile::projection(&white, 180.0, Mat3::IDENTITY, Convention::Pbrt).is_err());
    }
}
