//! View and projection matrices that reproduce the ray tracer's image geometry.
//!
//! `prism_core::Camera::generate_ray` sends the ray through film point (x, y) along
//! `to_world * (ndc.x * e.x, ndc.y * e.y, -1)` (pinhole) or from `to_world * (ndc.x * e.x,
//! ndc.y * e.y, 0)` along `-z` (orthographic), where `ndc = (2x / W - 1, 1 - 2y / H)` and `e`
//! is the half extent of the image plane. The projection here is exactly its inverse, so a
//! point drawn at film position (x, y) is a point the ray through (x, y) passes through, and
//! rasterized silhouettes land where ray-traced ones do. A thin lens is drawn as the pinhole
//! at its centre (everything in focus).
//!
//! Depth is stored reversed (1 at the near plane, 0 at the far plane): with floats this keeps
//! nearly constant relative precision over the whole range, so a near plane very close to the
//! eye costs no precision far away.

use crate::error::{RasterError, Result};
use glam::{Affine3A, Mat4, Vec3, Vec3A, Vec4};
use prism_accel::Frustum;
use prism_core::{Aabb, Camera, CameraKind};

/// Perspective (pinhole, thin lens) or parallel projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    Perspective,
    Orthographic,
}

/// A camera ready for rasterization: world -> camera -> clip -> film.
#[derive(Clone, Debug, PartialEq)]
pub struct RasterCamera {
    pub width: u32,
    pub height: u32,
    /// Distances along the view axis (camera-space -z) of the near and far planes.
    pub near: f32,
    pub far: f32,
    pub projection: Projection,
    view: Affine3A,
    proj: Mat4,
    view_proj: Mat4,
    eye: Vec3A,
    /// Unit direction of orthographic rays (and the view axis of perspective ones).
    forward: Vec3A,
    /// Half extents of the image plane at distance 1 (or of the parallel window).
    half: (f32, f32),
    to_world: Affine3A,
}

impl RasterCamera {
    /// The camera with explicit near and far planes (perspective: 0 < near < far; parallel:
    /// near < far, near 0 being the camera plane, where the ray tracer's rays start).
    pub fn new(camera: &Camera, near: f32, far: f32) -> Result<RasterCamera> {
        let bad = |m: String| Err(RasterError::Camera(m));
        if camera.width == 0 || camera.height == 0 {
            return bad(format!("image size {}x{} is empty", camera.width, camera.height));
        }
        let det = camera.to_world.matrix3.determinant();
        if det == 0.0 || !det.is_finite() || !camera.to_world.translation.is_finite() {
            return bad("camera transform is not invertible".into());
        }
        if !(near.is_finite() && far.is_finite() && near < far) {
            return bad(format!("near {near} and far {far} planes must be finite with near < far"));
        }
        let (w, h) = (camera.width as f32, camera.height as f32);
        let s = w.min(h);
        let half = |t: f32| (t * w / s, t * h / s);
        let (projection, (ex, ey)) = match &camera.kind {
            CameraKind::Pinhole { fov } | CameraKind::ThinLens { fov, .. } => {
                let t = (fov * 0.5).tan();
                if !(t.is_finite() && t > 0.0 && *fov < std::f32::consts::PI) {
                    return bad(format!("field of view {fov} rad is not in (0, pi)"));
                }
                if near <= 0.0 {
                    return bad(format!(
                        "a perspective near plane must be in front of the eye, not at {near}"
                    ));
                }
                (Projection::Perspective, half(t))
            }
            CameraKind::Orthographic { size } => {
                if !(size.is_finite() && *size > 0.0) {
                    return bad(format!("orthographic size {size} must be positive"));
                }
                (Projection::Orthographic, half(size * 0.5))
            }
        };
        let (n, f) = (near, far);
        let proj = match projection {
            // clip = (x / ex, y / ey, A z + B, -z): z_ndc = 1 at z = -n, 0 at z = -f.
            Projection::Perspective => Mat4::from_cols(
                Vec4::new(1.0 / ex, 0.0, 0.0, 0.0),
                Vec4::new(0.0, 1.0 / ey, 0.0, 0.0),
                Vec4::new(0.0, 0.0, n / (f - n), -1.0),
                Vec4::new(0.0, 0.0, n * f / (f - n), 0.0),
            ),
            // clip = (x / ex, y / ey, (f + z) / (f - n), 1).
            Projection::Orthographic => Mat4::from_cols(
                Vec4::new(1.0 / ex, 0.0, 0.0, 0.0),
                Vec4::new(0.0, 1.0 / ey, 0.0, 0.0),
                Vec4::new(0.0, 0.0, 1.0 / (f - n), 0.0),
                Vec4::new(0.0, 0.0, f / (f - n), 1.0),
            ),
        };
        let view = camera.to_world.inverse();
        Ok(RasterCamera {
            width: camera.width,
            height: camera.height,
            near,
            far,
            projection,
            view,
            proj,
            view_proj: proj * Mat4::from(view),
            eye: camera.to_world.translation,
            forward: camera.to_world.transform_vector3a(Vec3A::NEG_Z).normalize(),
            half: (ex, ey),
            to_world: camera.to_world,
        })
    }

    /// The camera with near and far planes fitted around `bounds` (what is to be drawn):
    /// far just beyond its farthest corner; near just before its nearest corner when the
    /// box is wholly in front of the eye, else a millionth of far (perspective) or the camera
    /// plane (parallel). `near` and `far` override either choice.
    pub fn fitted(
        camera: &Camera,
        bounds: &Aabb,
        near: Option<f32>,
        far: Option<f32>,
    ) -> Result<RasterCamera> {
        let view = camera.to_world.inverse();
        let (mut dmin, mut dmax) = (f32::INFINITY, f32::NEG_INFINITY);
        if !bounds.is_empty() {
            for c in bounds.corners() {
                let d = -view.transform_point3(c).z;
                dmin = dmin.min(d);
                dmax = dmax.max(d);
            }
        }
        let perspective = !matches!(camera.kind, CameraKind::Orthographic { .. });
        let fit_far = if dmax.is_finite() && dmax > 0.0 { dmax * 1.01 + 1e-6 } else { 1.0 };
        let far = far.unwrap_or(fit_far);
        let fit_near = if perspective {
            let n = far * 1e-6;
            if dmin.is_finite() && dmin > 0.0 { n.max(0.9 * dmin) } else { n }
        } else {
            0.0
        };
        let near = near.unwrap_or(if fit_near < far { fit_near } else { far * 0.5 });
        RasterCamera::new(camera, near, far)
    }

    /// World to camera space (camera space looks down -z).
    pub fn view(&self) -> Affine3A {
        self.view
    }

    /// Camera to clip space.
    pub fn projection(&self) -> Mat4 {
        self.proj
    }

    /// World to clip space.
    pub fn view_projection(&self) -> Mat4 {
        self.view_proj
    }

    #[inline]
    pub fn to_clip(&self, p: Vec3A) -> Vec4 {
        self.view_proj * p.extend(1.0)
    }

    /// Clip space to (film x, film y, reversed depth), film in continuous pixels, (0, 0) at
    /// the top-left corner (the convention of `Camera::generate_ray`). Needs w > 0.
    #[inline]
    pub fn clip_to_film(&self, c: Vec4) -> Vec3 {
        let inv = 1.0 / c.w;
        Vec3::new(
            (c.x * inv + 1.0) * 0.5 * self.width as f32,
            (1.0 - c.y * inv) * 0.5 * self.height as f32,
            c.z * inv,
        )
    }

    /// Where `p` appears on the film, with its reversed depth; `None` outside the near and
    /// far planes (but anywhere sideways, on or off the image).
    pub fn project(&self, p: Vec3) -> Option<Vec3> {
        let c = self.to_clip(p.into());
        (c.w > 0.0 && c.z <= c.w && c.z >= 0.0).then(|| self.clip_to_film(c))
    }

    /// Distance of `p` along the view axis (camera-space -z).
    #[inline]
    pub fn depth(&self, p: Vec3A) -> f32 {
        -self.view.transform_point3a(p).z
    }

    pub fn eye(&self) -> Vec3A {
        self.eye
    }

    /// Unit view direction (of every ray, for a parallel projection).
    pub fn forward(&self) -> Vec3A {
        self.forward
    }

    /// Unit vector from `p` toward the viewer (V in the shading model).
    #[inline]
    pub fn toward_viewer(&self, p: Vec3A) -> Vec3A {
        match self.projection {
            Projection::Perspective => (self.eye - p).normalize_or(-self.forward),
            Projection::Orthographic => -self.forward,
        }
    }

    /// Unit direction of the ray through film point `film` (the pinhole's, for a thin lens):
    /// what the background shows there.
    pub fn ray_direction(&self, film: glam::Vec2) -> Vec3A {
        match self.projection {
            Projection::Perspective => {
                let ndc = glam::Vec2::new(
                    2.0 * film.x / self.width as f32 - 1.0,
                    1.0 - 2.0 * film.y / self.height as f32,
                );
                let d = Vec3A::new(ndc.x * self.half.0, ndc.y * self.half.1, -1.0);
                self.to_world.transform_vector3a(d).normalize()
            }
            Projection::Orthographic => self.forward,
        }
    }

    /// The view volume as six world-space planes with inward normals (near, far, left, right,
    /// bottom, top), for culling (Gribb and Hartmann: rows of the view-projection matrix).
    pub fn frustum(&self) -> Frustum {
        let m = self.view_proj;
        let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
        let plane = |v: Vec4| {
            let n = Vec3A::from(v.truncate());
            let len = n.length().max(f32::MIN_POSITIVE);
            (n / len, v.w / len)
        };
        Frustum {
            planes: [
                plane(r3 - r2),
                plane(r2),
                plane(r3 + r0),
                plane(r3 - r0),
                plane(r3 + r1),
                plane(r3 - r1),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;
    use prism_core::Aperture;

    #[test]
    fn film_centre_and_corners_match_generate_ray() {
        let cam = Camera::look_at(
            CameraKind::Pinhole { fov: 0.9 },
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(-1.0, 0.5, -2.0),
            Vec3::Y,
            320,
            200,
        )
        .unwrap();
        let rc = RasterCamera::new(&cam, 0.01, 100.0).unwrap();
        for film in
            [Vec2::new(0.5, 0.5), Vec2::new(160.0, 100.0), Vec2::new(319.5, 10.25), Vec2::new(3.0, 199.0)]
        {
            let r = cam.generate_ray(film, Vec2::ZERO, 0.0);
            for t in [0.5f32, 7.0, 60.0] {
                let p = rc.project(r.at(t).into()).unwrap();
                assert!((p.truncate() - film).length() < 2e-3, "{film} at {t}: {p}");
            }
        }
        for film in [Vec2::new(3.0, 7.0), Vec2::new(300.0, 150.0)] {
            let want = cam.generate_ray(film, Vec2::ZERO, 0.0).dir;
            assert!((rc.ray_direction(film) - want).length() < 1e-6);
        }
        // Reversed depth: 1 at near, 0 at far, decreasing.
        let r = cam.generate_ray(Vec2::new(160.0, 100.0), Vec2::ZERO, 0.0);
        let d = |t: f32| rc.project(r.at(t / r.dir.dot(rc.forward())).into()).map(|p| p.z);
        assert!((d(0.0101).unwrap() - 1.0).abs() < 0.02);
        assert!(d(99.9).unwrap() < 1e-5);
        assert!(d(1.0).unwrap() > d(2.0).unwrap());
        assert!(d(0.005).is_none() && d(101.0).is_none());
    }

    #[test]
    fn frustum_planes_contain_exactly_the_visible_points() {
        for kind in [
            CameraKind::Pinhole { fov: 1.1 },
            CameraKind::Orthographic { size: 3.0 },
            CameraKind::ThinLens {
                fov: 0.5,
                lens_radius: 0.1,
                focus_distance: 3.0,
                aperture: Aperture::Disc,
            },
        ] {
            let cam = Camera::look_at(kind, Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, Vec3::Y, 64, 48).unwrap();
            let rc = RasterCamera::new(&cam, 0.5, 20.0).unwrap();
            let f = rc.frustum();
            let mut s = prism_core::sampling::Sampler::new(1, 2, 3);
            for _ in 0..2000 {
                let p = Vec3::new(s.next_f32() - 0.5, s.next_f32() - 0.5, s.next_f32() - 0.5) * 30.0;
                let inside =
                    rc.project(p).is_some_and(|q| q.x >= 0.0 && q.y >= 0.0 && q.x <= 64.0 && q.y <= 48.0);
                let margin =
                    f.planes.iter().map(|&(n, d)| (n.dot(p.into()) + d).abs()).fold(f32::INFINITY, f32::min);
                if margin > 1e-3 {
                    assert_eq!(f.contains(p.into()), inside, "{p}");
                }
            }
        }
    }

    #[test]
    fn fitted_planes_enclose_the_bounds_and_bad_cameras_are_refused() {
        let cam = Camera::look_at(
            CameraKind::Pinhole { fov: 1.0 },
            Vec3::new(0.0, 0.0, 10.0),
            Vec3::ZERO,
            Vec3::Y,
            8,
            8,
        )
        .unwrap();
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        let rc = RasterCamera::fitted(&cam, &b, None, None).unwrap();
        assert!(rc.near <= 9.0 && rc.near > 8.0 && rc.far >= 11.0 && rc.far < 11.5);
        // The eye inside the box: a tiny near plane.
        let rc = RasterCamera::fitted(&cam, &Aabb::new(Vec3::splat(-20.0), Vec3::splat(20.0)), None, None)
            .unwrap();
        assert!(rc.near > 0.0 && rc.near < 1e-3 && rc.far > 30.0);
        let mut c = cam.clone();
        c.width = 0;
        assert!(RasterCamera::new(&c, 0.1, 1.0).is_err());
        let mut c = cam.clone();
        c.to_world = Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0));
        assert!(RasterCamera::new(&c, 0.1, 1.0).is_err());
        assert!(RasterCamera::new(&cam, 0.0, 1.0).is_err());
        assert!(RasterCamera::new(&cam, 2.0, 1.0).is_err());
        let mut c = cam.clone();
        c.kind = CameraKind::Pinhole { fov: 4.0 };
        assert!(RasterCamera::new(&c, 0.1, 1.0).is_err());
    }
}
