//! The viewer's camera: the scene's lens at a pose the page chose.
//!
//! The page orbits about a target, so a pose is eye, target and up rather than a matrix;
//! the lens (field of view, thin-lens aperture, shutter) stays the scene's.

use crate::protocol::CameraPose;
use glam::Vec3;
use prism_core::{Aabb, Camera};

/// The scene camera's pose, with the target where the view axis passes closest to the
/// middle of `bounds` (so orbiting turns about what is in view, not a point behind it).
pub fn pose_of(camera: &Camera, bounds: &Aabb) -> CameraPose {
    let eye = Vec3::from(camera.to_world.translation);
    let forward = -Vec3::from(camera.to_world.matrix3.z_axis).normalize_or(Vec3::NEG_Z);
    let up = Vec3::from(camera.to_world.matrix3.y_axis).normalize_or(Vec3::Y);
    let centre = Vec3::from((bounds.min + bounds.max) * 0.5);
    let size = Vec3::from(bounds.max - bounds.min).length();
    let along = (centre - eye).dot(forward);
    let distance =
        if along.is_finite() && along > 1e-3 * size.max(1e-3) { along } else { (0.5 * size).max(1.0) };
    let target = eye + forward * distance;
    CameraPose { eye: eye.into(), target: target.into(), up: up.into() }
}

/// `lens` moved to `pose` at `width` x `height`; `None` when the pose is degenerate (the
/// protocol refuses those before they get here).
pub fn camera_at(lens: &Camera, pose: &CameraPose, width: u32, height: u32) -> Option<Camera> {
    let mut c = Camera::look_at(
        lens.kind.clone(),
        pose.eye.into(),
        pose.target.into(),
        pose.up.into(),
        width,
        height,
    )?;
    c.shutter = lens.shutter;
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::CameraKind;

    #[test]
    fn a_pose_round_trips_through_the_camera() {
        let lens = Camera::look_at(
            CameraKind::Pinhole { fov: 0.7 },
            Vec3::new(1.0, 2.0, 8.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            64,
            48,
        )
        .unwrap();
        let bounds = Aabb::new(glam::Vec3A::splat(-1.0), glam::Vec3A::splat(1.0));
        let pose = pose_of(&lens, &bounds);
        let back = camera_at(&lens, &pose, 64, 48).unwrap();
        assert!(back.to_world.abs_diff_eq(lens.to_world, 1e-5), "{:?} vs {:?}", back.to_world, lens.to_world);
        // The target lies on the view axis, in front of the eye, near the box.
        let t = Vec3::from(pose.target);
        assert!((t - Vec3::new(1.0, 2.0, 8.0)).length() > 5.0);
    }
}
