//! An orbit camera around a volume, set up like VTK's `ResetCamera()`.

use glam::{Quat, Vec3};
use prism_core::{Aabb, Camera, CameraKind};

use super::PreparedVolume;

/// Perspective or parallel projection.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Projection {
    #[default]
    Perspective,
    Orthographic,
}

/// A camera orbiting a target (by default the volume centre).
///
/// With azimuth and elevation 0 the camera looks along +y (it stands on the -y side) with
/// `up` (+z) up; elevation raises it toward `up`, azimuth turns it about `up` (positive
/// azimuth moves it toward +x). Without a `distance` it stands where VTK's `ResetCamera()`
/// puts it: `radius / sin(fov / 2)` from the target, `radius` being half the diagonal of the
/// volume's bounding box, so the whole volume is in view. An orthographic camera shows a
/// window `2 radius` across the smaller image side (VTK's parallel scale = radius).
///
/// [`OrbitCamera::vtk`] is the view of the peers' `vtk_volume.py`: from -y, +z up, 20° of
/// elevation, a 30° field of view.
#[derive(Clone, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Degrees.
    pub azimuth: f32,
    /// Degrees.
    pub elevation: f32,
    /// World distance from the target; `None` fits the volume.
    pub distance: Option<f32>,
    /// Full vertical field of view in degrees (across the smaller image side).
    pub fov: f32,
    /// The point looked at; `None` is the volume centre.
    pub target: Option<Vec3>,
    pub up: Vec3,
    pub projection: Projection,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera::vtk()
    }
}

impl OrbitCamera {
    /// The view of `vtk_volume.py`'s first frame.
    pub fn vtk() -> OrbitCamera {
        OrbitCamera {
            azimuth: 0.0,
            elevation: 20.0,
            distance: None,
            fov: 30.0,
            target: None,
            up: Vec3::Z,
            projection: Projection::Perspective,
        }
    }

    /// A camera at the given azimuth and elevation (degrees), otherwise as [`vtk`](Self::vtk).
    pub fn new(azimuth: f32, elevation: f32) -> OrbitCamera {
        OrbitCamera { azimuth, elevation, ..OrbitCamera::vtk() }
    }

    pub fn orthographic(mut self) -> Self {
        self.projection = Projection::Orthographic;
        self
    }

    pub fn with_distance(mut self, d: f32) -> Self {
        self.distance = Some(d);
        self
    }

    pub fn with_fov(mut self, degrees: f32) -> Self {
        self.fov = degrees;
        self
    }

    /// The unit vector from the target to the eye.
    pub fn eye_direction(&self) -> Vec3 {
        let (az, el) = (self.azimuth.to_radians(), self.elevation.to_radians());
        let local = Vec3::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin());
        let up = self.up.normalize_or(Vec3::Z);
        Quat::from_rotation_arc(Vec3::Z, up) * local
    }

    /// The camera for a world bounding box and an image size.
    pub fn camera_for_bounds(&self, bounds: Aabb, width: u32, height: u32) -> Camera {
        let target = self.target.unwrap_or(Vec3::from(bounds.center()));
        let radius = (0.5 * Vec3::from(bounds.extent()).length()).max(1e-6);
        let fov = self.fov.clamp(0.1, 179.0).to_radians();
        let distance = self.distance.unwrap_or(radius / (0.5 * fov).sin());
        let dir = self.eye_direction();
        let eye = target + dir * distance;
        let up = self.up.normalize_or(Vec3::Z);
        // Looking straight along `up`: pick another up so the basis exists.
        let up = if dir.cross(up).length_squared() < 1e-10 { up.any_orthonormal_vector() } else { up };
        let kind = match self.projection {
            Projection::Perspective => CameraKind::Pinhole { fov },
            Projection::Orthographic => CameraKind::Orthographic { size: 2.0 * radius },
        };
        Camera::look_at(kind, eye, target, up, width, height).expect("a valid orbit basis")
    }

    /// The camera for a prepared volume and an image size.
    pub fn camera(&self, volume: &PreparedVolume, width: u32, height: u32) -> Camera {
        let mut c = self.clone();
        if c.target.is_none() {
            c.target = Some(volume.center());
        }
        c.camera_for_bounds(volume.world_bounds(), width, height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vtk_view_matches_reset_camera() {
        let b = Aabb::new(Vec3::ZERO, Vec3::new(255.0, 255.0, 127.0));
        let cam = OrbitCamera::vtk().camera_for_bounds(b, 512, 512);
        let c = Vec3::new(127.5, 127.5, 63.5);
        let r = 0.5 * (255.0f32 * 255.0 * 2.0 + 127.0 * 127.0).sqrt();
        let d = r / 15f32.to_radians().sin();
        let el = 20f32.to_radians();
        let want = c + d * Vec3::new(0.0, -el.cos(), el.sin());
        assert!((Vec3::from(cam.position()) - want).length() < 1e-2, "{:?} vs {want}", cam.position());
        // The image centre looks at the volume centre.
        let ray = super::super::pixel_ray(&cam, 256, 256);
        let to_c = (c - Vec3::from(ray.origin)).normalize();
        assert!(Vec3::from(ray.dir).dot(to_c) > 0.9999);
    }
}
