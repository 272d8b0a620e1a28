//! Cameras: pinhole, orthographic and thin lens (depth of field with a shaped aperture),
//! with a shutter interval for motion blur.
//!
//! Camera space looks down -z with +y up and +x to the right of the image; `to_world` places
//! it. Film coordinates are continuous pixels, (0, 0) at the top-left corner, y down.

use crate::hdr_image::HdrImage;
use crate::ray::Ray;
use crate::sampling::{Sampler, concentric_disc, regular_polygon};
use glam::{Affine3A, Vec2, Vec3, Vec3A};
use std::sync::Arc;

/// The shape of the lens opening: what out-of-focus highlights (bokeh) look like.
#[derive(Clone, Debug, PartialEq)]
pub enum Aperture {
    /// A round opening.
    Disc,
    /// A regular polygon of `blades` sides (a diaphragm of straight blades), turned by
    /// `rotation` radians.
    Polygon { blades: u32, rotation: f32 },
    /// Any shape, from the brightness of an image over the square [-1, 1]^2.
    Mask(Arc<ApertureMask>),
}

/// A sampled aperture image: a discrete 2D distribution over its pixels.
#[derive(Debug, PartialEq)]
pub struct ApertureMask {
    width: usize,
    height: usize,
    /// Cumulative weights over pixels in row-major order, ending at 1.
    cdf: Vec<f32>,
}

impl ApertureMask {
    /// `None` if the image is empty or entirely dark (no light could pass).
    pub fn from_image(img: &HdrImage) -> Option<Self> {
        let mut acc = 0.0f64;
        let mut cdf = Vec::with_capacity(img.pixels.len());
        for p in &img.pixels {
            let w = crate::color::luminance(*p).max(0.0);
            acc += if w.is_finite() { w as f64 } else { 0.0 };
            cdf.push(acc as f32);
        }
        if acc <= 0.0 {
            return None;
        }
        for c in &mut cdf {
            *c /= acc as f32;
        }
        Some(ApertureMask { width: img.width, height: img.height, cdf })
    }

    /// A point in [-1, 1]^2 distributed as the mask's brightness (y up).
    pub fn sample(&self, u: Vec2) -> Vec2 {
        let i = self.cdf.partition_point(|&c| c <= u.x).min(self.cdf.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let fx = ((u.x - lo) / (self.cdf[i] - lo).max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
        let (x, y) = (i % self.width, i / self.width);
        let px = (x as f32 + fx) / self.width as f32;
        let py = (y as f32 + u.y) / self.height as f32;
        Vec2::new(px * 2.0 - 1.0, 1.0 - py * 2.0)
    }
}

/// A camera's rays, with the image plane's extent worked out (see
/// [`Camera::ray_generator`]).
#[derive(Clone, Copy, Debug)]
pub struct RayGenerator<'a> {
    camera: &'a Camera,
    /// Half extents of the image plane at distance 1 (or of the orthographic window).
    extent: Vec2,
    /// 2 / width, 2 / height: film pixels to normalised device coordinates.
    scale: Vec2,
}

impl RayGenerator<'_> {
    /// The ray through film point `film` with the lens and time numbers drawn from
    /// `sampler`, only those the camera uses (a pinhole draws no lens sample, an
    /// instantaneous shutter no time), so the sampler's dimensions go where they change
    /// the image.
    #[inline]
    pub fn sample(&self, film: Vec2, sampler: &mut Sampler) -> Ray {
        let c = self.camera;
        let u_lens = if c.uses_lens() { sampler.next_2d() } else { Vec2::splat(0.5) };
        let u_time = if c.uses_time() { sampler.next_f32() } else { 0.0 };
        self.generate(film, u_lens, u_time)
    }

    /// [`Camera::generate_ray`].
    #[inline]
    pub fn generate(&self, film: Vec2, u_lens: Vec2, u_time: f32) -> Ray {
        let c = self.camera;
        let ndc = Vec2::new(film.x * self.scale.x - 1.0, 1.0 - film.y * self.scale.y);
        let e = self.extent;
        let (o, d) = match &c.kind {
            CameraKind::Pinhole { .. } => (Vec3A::ZERO, Vec3A::new(ndc.x * e.x, ndc.y * e.y, -1.0)),
            CameraKind::Orthographic { .. } => (Vec3A::new(ndc.x * e.x, ndc.y * e.y, 0.0), Vec3A::NEG_Z),
            CameraKind::ThinLens { lens_radius, focus_distance, aperture, .. } => {
                let pinhole_dir = Vec3A::new(ndc.x * e.x, ndc.y * e.y, -1.0);
                // Every ray through the pixel meets at the point of the plane of focus.
                let focus = pinhole_dir * *focus_distance;
                let lens = aperture.sample(u_lens) * *lens_radius;
                let o = Vec3A::new(lens.x, lens.y, 0.0);
                (o, focus - o)
            }
        };
        let origin = c.to_world.transform_point3a(o);
        let dir = c.to_world.transform_vector3a(d);
        let time = c.shutter.0 + (c.shutter.1 - c.shutter.0) * u_time;
        Ray::new(origin, dir).with_time(time)
    }
}

impl Aperture {
    /// A point on the unit-radius aperture.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        match self {
            Aperture::Disc => concentric_disc(u),
            Aperture::Polygon { blades, rotation } => regular_polygon(*blades, *rotation, u),
            Aperture::Mask(m) => m.sample(u),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum CameraKind {
    /// `fov`: the full field of view in radians across the smaller film side.
    Pinhole { fov: f32 },
    /// `size`: the world extent across the smaller film side.
    Orthographic { size: f32 },
    /// A thin lens of radius `lens_radius` focused at `focus_distance` (along the view axis).
    ThinLens { fov: f32, lens_radius: f32, focus_distance: f32, aperture: Aperture },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub kind: CameraKind,
    pub to_world: Affine3A,
    pub width: u32,
    pub height: u32,
    /// Shutter open and close times; each ray gets a time in between.
    pub shutter: (f32, f32),
}

impl Camera {
    /// A camera at `eye` looking at `target` with `up` roughly up. `None` when the view
    /// direction is zero or parallel to `up`.
    pub fn look_at(
        kind: CameraKind,
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        width: u32,
        height: u32,
    ) -> Option<Self> {
        let f = (target - eye).try_normalize()?;
        let r = f.cross(up).try_normalize()?;
        let u = r.cross(f);
        let to_world = Affine3A::from_cols(r.into(), u.into(), (-f).into(), eye.into());
        Some(Camera { kind, to_world, width, height, shutter: (0.0, 0.0) })
    }

    /// Whether rays depend on a lens sample (a thin lens; see [`RayGenerator::sample`]).
    #[inline]
    pub fn uses_lens(&self) -> bool {
        matches!(self.kind, CameraKind::ThinLens { .. })
    }

    /// Whether rays depend on a time sample (the shutter stays open for a while).
    #[inline]
    pub fn uses_time(&self) -> bool {
        self.shutter.1 != self.shutter.0
    }

    /// Half extents of the image plane at distance 1 (or of the orthographic window).
    fn half_extent(&self, smaller: f32) -> Vec2 {
        let (w, h) = (self.width.max(1) as f32, self.height.max(1) as f32);
        let s = w.min(h);
        Vec2::new(smaller * w / s, smaller * h / s)
    }

    /// The ray through film point `film` (continuous pixels), with lens sample `u_lens` and
    /// time sample `u_time` in [0, 1).
    #[inline]
    pub fn generate_ray(&self, film: Vec2, u_lens: Vec2, u_time: f32) -> Ray {
        self.ray_generator().generate(film, u_lens, u_time)
    }

    /// What every ray of this camera shares, computed once (a renderer makes one per
    /// render, not a tangent and two divisions per ray).
    pub fn ray_generator(&self) -> RayGenerator<'_> {
        let extent = match &self.kind {
            CameraKind::Pinhole { fov } | CameraKind::ThinLens { fov, .. } => {
                self.half_extent((fov * 0.5).tan())
            }
            CameraKind::Orthographic { size } => self.half_extent(size * 0.5),
        };
        let scale = Vec2::new(2.0 / self.width as f32, 2.0 / self.height as f32);
        RayGenerator { camera: self, extent, scale }
    }

    /// The width of one pixel's ray cone: `base + angle * distance` in world units, for
    /// texture filtering.
    pub fn pixel_footprint(&self) -> (f32, f32) {
        let s = self.width.min(self.height).max(1) as f32;
        match &self.kind {
            CameraKind::Pinhole { fov } | CameraKind::ThinLens { fov, .. } => {
                (0.0, 2.0 * (fov * 0.5).tan() / s)
            }
            CameraKind::Orthographic { size } => (size / s, 0.0),
        }
    }

    /// Camera position in the world.
    pub fn position(&self) -> Vec3A {
        self.to_world.translation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(kind: CameraKind, w: u32, h: u32) -> Camera {
        Camera::look_at(kind, Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, w, h).unwrap()
    }

    #[test]
    fn pinhole_matches_mitsuba_cornell_convention() {
        // ../shared/peers/cornell_box.md: d = normalize((2x/W - 1) T, (1 - 2y/H) T, -1), T = tan(fov/2).
        let fov = 39.3077f32.to_radians();
        let c = cam(CameraKind::Pinhole { fov }, 256, 256);
        let t = (fov / 2.0).tan();
        for (x, y) in [(0.0, 0.0), (128.0, 128.0), (10.5, 200.25), (256.0, 256.0)] {
            let r = c.generate_ray(Vec2::new(x, y), Vec2::ZERO, 0.0);
            let want = Vec3A::new((2.0 * x / 256.0 - 1.0) * t, (1.0 - 2.0 * y / 256.0) * t, -1.0).normalize();
            assert!((r.dir - want).length() < 1e-6, "{x},{y}");
            assert!((r.origin - Vec3A::new(0.0, 0.0, 3.9)).length() < 1e-6);
        }
        // Wide film: the fov spans the height (the smaller side); the width is wider.
        let c = cam(CameraKind::Pinhole { fov }, 512, 256);
        let r = c.generate_ray(Vec2::new(256.0, 0.0), Vec2::ZERO, 0.0);
        assert!((r.dir.y / -r.dir.z - t).abs() < 1e-5);
        let r = c.generate_ray(Vec2::new(512.0, 128.0), Vec2::ZERO, 0.0);
        assert!((r.dir.x / -r.dir.z - 2.0 * t).abs() < 1e-5);
    }

    #[test]
    fn orthographic_rays_are_parallel() {
        let c = cam(CameraKind::Orthographic { size: 2.0 }, 100, 100);
        let a = c.generate_ray(Vec2::new(0.0, 0.0), Vec2::ZERO, 0.0);
        let b = c.generate_ray(Vec2::new(100.0, 100.0), Vec2::ZERO, 0.0);
        assert_eq!(a.dir, b.dir);
        assert!((a.origin - Vec3A::new(-1.0, 1.0, 3.9)).length() < 1e-6);
        assert!((b.origin - Vec3A::new(1.0, -1.0, 3.9)).length() < 1e-6);
    }

    #[test]
    fn thin_lens_rays_converge_on_the_focal_plane() {
        for aperture in [Aperture::Disc, Aperture::Polygon { blades: 6, rotation: 0.3 }] {
            let kind = CameraKind::ThinLens { fov: 0.7, lens_radius: 0.2, focus_distance: 2.5, aperture };
            let c = cam(kind, 64, 64);
            let film = Vec2::new(20.3, 40.1);
            let mut s = crate::sampling::Sampler::new(0, 0, 0);
            let rays: Vec<Ray> = (0..50).map(|_| c.generate_ray(film, s.next_2d(), 0.0)).collect();
            // The focal plane is z = 3.9 - 2.5 in world space; all rays cross it at one point.
            let at_focus = |r: &Ray| r.at((1.4 - r.origin.z) / r.dir.z);
            let p0 = at_focus(&rays[0]);
            for r in &rays {
                assert!((at_focus(r) - p0).length() < 1e-4);
                assert!((r.origin - Vec3A::new(0.0, 0.0, 3.9)).length() <= 0.2 + 1e-5);
            }
            assert!(rays.iter().any(|r| (r.origin - rays[0].origin).length() > 0.01));
        }
    }

    #[test]
    fn aperture_mask_samples_only_bright_pixels_and_shutter_times() {
        // A mask lit only in its right half.
        let img = HdrImage::from_fn(8, 8, |x, _| if x >= 4 { glam::Vec3::ONE } else { glam::Vec3::ZERO });
        let m = ApertureMask::from_image(&img).unwrap();
        let mut s = crate::sampling::Sampler::new(0, 0, 0);
        for _ in 0..1000 {
            let p = m.sample(s.next_2d());
            assert!(p.x >= 0.0 && p.x <= 1.0 && p.y.abs() <= 1.0);
        }
        assert!(ApertureMask::from_image(&HdrImage::new(4, 4)).is_none());
        let mut c = cam(CameraKind::Pinhole { fov: 1.0 }, 8, 8);
        c.shutter = (0.0, 2.0);
        assert_eq!(c.generate_ray(Vec2::ZERO, Vec2::ZERO, 0.25).time, 0.5);
    }
}
