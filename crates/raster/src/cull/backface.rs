//! Backface culling (section 12.2), two ways.
//!
//! In object space, before any transform: a triangle faces away when the eye is behind its
//! plane, `n . eye + d < 0` with the face plane stored per triangle (the notes' normal-dot-
//! view test, one 4-wide dot product). The triangles that survive are the only ones whose
//! vertices are transformed, clipped and set up.
//!
//! In screen space, after the transform: a triangle faces away when its projection winds
//! clockwise on the film ([`crate::pipeline`] tests the signed area of the clipped polygon
//! in the fixed-point coordinates setup uses). By then its vertices have been transformed
//! and it has been clipped, which is most of the front end's work: the saving is setup,
//! binning and rasterization only, which is why the notes find it of little value.
//!
//! Both are conservative for closed meshes seen from outside: the nearest surface along any
//! ray entering a closed surface is a front face.

use crate::scene::RasterScene;
use glam::{Vec3A, Vec4};
use rayon::prelude::*;
use std::ops::Range;

/// Where the viewer is, for the facing test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Viewer {
    /// A perspective eye.
    Eye(Vec3A),
    /// A parallel projection: the unit direction toward the viewer.
    Toward(Vec3A),
}

/// Every triangle's plane `(n, d)`, unit `n` along the right-hand-rule normal of its winding.
#[derive(Clone, Debug, Default)]
pub struct FacePlanes {
    planes: Vec<Vec4>,
}

impl FacePlanes {
    pub fn new(rs: &RasterScene) -> FacePlanes {
        let planes = (0..rs.triangles.len())
            .into_par_iter()
            .map(|t| {
                let [a, b, c] = rs.positions(t);
                let n = (b - a).cross(c - a).normalize_or_zero();
                n.extend(-n.dot(a))
            })
            .collect();
        FacePlanes { planes }
    }

    /// Whether triangle `t` may face the viewer. Triangles within a relative 1e-5 of
    /// edge-on are kept, so rounding never drops one that covers a pixel.
    #[inline]
    pub fn front(&self, t: usize, viewer: Viewer) -> bool {
        let p = self.planes[t];
        match viewer {
            Viewer::Eye(e) => {
                let e = e.extend(1.0);
                p.dot(e) >= -1e-5 * p.abs().dot(e.abs())
            }
            Viewer::Toward(v) => p.truncate().dot(v.into()) >= -1e-6,
        }
    }

    /// Append the runs of front-facing triangles of `tris` to `runs`; returns how many.
    pub fn front_runs(&self, tris: Range<u32>, viewer: Viewer, runs: &mut Vec<Range<u32>>) -> u32 {
        let mut kept = 0;
        let mut open: Option<u32> = None;
        for t in tris.clone() {
            if self.front(t as usize, viewer) {
                kept += 1;
                open.get_or_insert(t);
            } else if let Some(s) = open.take() {
                runs.push(s..t);
            }
        }
        if let Some(s) = open {
            runs.push(s..tris.end);
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Affine3A, Vec3};
    use prism_core::{Camera, CameraKind};
    use prism_scene::{Material, Scene, Shape};

    #[test]
    fn from_outside_a_box_shows_at_most_three_faces() {
        let camera = Camera::look_at(
            CameraKind::Pinhole { fov: 1.0 },
            Vec3::new(3.0, 2.5, 4.0),
            Vec3::ZERO,
            Vec3::Y,
            8,
            8,
        )
        .unwrap();
        let mut s = Scene { materials: vec![Material::default()], ..Scene::new("box", camera.clone()) };
        s.add_object("b", Shape::Box { min: Vec3::splat(-1.0), max: Vec3::ONE }, 0, Affine3A::IDENTITY);
        let rs = RasterScene::new(&s);
        let planes = FacePlanes::new(&rs);
        let mut runs = Vec::new();
        let kept = planes.front_runs(0..12, Viewer::Eye(camera.position()), &mut runs);
        assert_eq!(kept, 6, "three faces of two triangles");
        assert_eq!(runs.iter().map(|r| r.len() as u32).sum::<u32>(), kept);
        // Inside the box every face faces away. A parallel view along an axis sees one face
        // and keeps the four edge-on ones (kept when in doubt); only the far face goes.
        assert_eq!(planes.front_runs(0..12, Viewer::Eye(Vec3A::ZERO), &mut runs), 0);
        runs.clear();
        assert_eq!(planes.front_runs(0..12, Viewer::Toward(Vec3A::Z), &mut runs), 10);
    }
}
