//! The camera as the end of a light path: where a world point lands on the film, the
//! importance W_e the camera gives the direction, and the density of the camera's rays
//! (Veach 1997, section 10.2; pbrt-v3's `PerspectiveCamera::We`).
//!
//! A pinhole camera's rays have a density of 1 / (A cos^3 theta) per unit solid angle, with
//! A the area of the image plane at distance 1 and theta the angle from the view axis; its
//! importance is 1 / (A cos^4 theta). The estimate a light path splats onto a pixel is
//! then normalised by the samples per pixel (the film's splat layer), as pbrt does.
//! Other camera models render bidirectionally without light tracing (t = 1): the MIS
//! weights leave that strategy out, which keeps them a partition of unity.

use glam::{Affine3A, Vec2, Vec3A};
use prism_core::Camera;
use prism_core::camera::CameraKind;

#[derive(Clone, Copy, Debug)]
pub struct CameraImportance {
    to_camera: Affine3A,
    position: Vec3A,
    /// The unit view axis in the world.
    forward: Vec3A,
    /// Half extents of the image plane at distance 1.
    extent: Vec2,
    /// 1 / A, the image plane's area at distance 1.
    inv_area: f32,
    size: Vec2,
    /// Whether light paths can be joined to this camera (a pinhole).
    pub connectible: bool,
}

impl CameraImportance {
    pub fn new(camera: &Camera) -> Self {
        let (w, h) = (camera.width.max(1) as f32, camera.height.max(1) as f32);
        let (connectible, half) = match camera.kind {
            CameraKind::Pinhole { fov } => (true, (fov * 0.5).tan()),
            CameraKind::ThinLens { fov, .. } => (false, (fov * 0.5).tan()),
            CameraKind::Orthographic { size } => (false, size * 0.5),
        };
        let s = w.min(h);
        let extent = Vec2::new(half * w / s, half * h / s);
        let to_world = camera.to_world;
        let forward = to_world.transform_vector3a(Vec3A::NEG_Z).normalize();
        let inv_area = 1.0 / (4.0 * extent.x * extent.y);
        let connectible = connectible && inv_area.is_finite() && forward.is_finite();
        CameraImportance {
            to_camera: to_world.inverse(),
            position: to_world.translation,
            forward,
            extent,
            inv_area,
            size: Vec2::new(w, h),
            connectible,
        }
    }

    pub fn position(&self) -> Vec3A {
        self.position
    }

    pub fn forward(&self) -> Vec3A {
        self.forward
    }

    /// The film position (continuous pixels) that the ray from the camera through world
    /// point `p` crosses, or `None` when it misses the film or lies behind the camera.
    #[inline]
    pub fn raster(&self, p: Vec3A) -> Option<Vec2> {
        let q = self.to_camera.transform_point3a(p);
        if q.z >= 0.0 {
            return None;
        }
        let ndc = Vec2::new(q.x / (-q.z * self.extent.x), q.y / (-q.z * self.extent.y));
        if !(ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0) {
            return None;
        }
        let film = Vec2::new((ndc.x + 1.0) * 0.5 * self.size.x, (1.0 - ndc.y) * 0.5 * self.size.y);
        Some(film.clamp(Vec2::ZERO, self.size - Vec2::splat(1e-3)))
    }

    /// The density per unit solid angle with which the camera shoots direction `w` (unit),
    /// zero outside the film.
    #[inline]
    pub fn pdf_dir(&self, w: Vec3A) -> f32 {
        let cos = w.dot(self.forward);
        if cos <= 0.0 || self.raster(self.position + w).is_none() {
            return 0.0;
        }
        self.inv_area / (cos * cos * cos)
    }

    /// The importance W_e of direction `w` (unit, from the camera): 1 / (A cos^4).
    #[inline]
    pub fn importance(&self, w: Vec3A) -> f32 {
        let cos = w.dot(self.forward);
        if cos <= 0.0 {
            return 0.0;
        }
        self.inv_area / (cos * cos * cos * cos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use prism_core::sampling::Sampler;

    /// The film position of a point is where the camera's own ray through that position
    /// goes, and the direction density integrates to one over the film.
    #[test]
    fn raster_inverts_ray_generation_and_the_density_integrates_to_one() {
        let cam = Camera::look_at(
            CameraKind::Pinhole { fov: 0.8 },
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(0.2, 0.1, -1.0),
            Vec3::Y,
            64,
            40,
        )
        .unwrap();
        let ci = CameraImportance::new(&cam);
        let mut s = Sampler::new(3, 0, 0);
        for _ in 0..100 {
            let film = s.next_2d() * Vec2::new(64.0, 40.0);
            let ray = cam.generate_ray(film, Vec2::splat(0.5), 0.0);
            let back = ci.raster(ray.at(5.0)).unwrap();
            assert!((back - film).length() < 1e-3, "{film} -> {back}");
        }
        // Integrate the density over the sphere of directions by uniform sampling.
        let n = 400_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let w = prism_core::sampling::uniform_sphere(s.next_2d());
            sum += ci.pdf_dir(w) as f64;
        }
        let integral = sum * 4.0 * std::f64::consts::PI / n as f64;
        assert!((integral - 1.0).abs() < 0.02, "{integral}");
        // Behind the camera nothing lands on the film.
        assert!(ci.raster(ci.position() - ci.forward()).is_none());
    }
}
