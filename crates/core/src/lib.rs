//! Prism's shared core: everything a renderer needs before it picks an algorithm.
//!
//! * [`Ray`], [`Aabb`] and the analytic shapes of section 7 of the notes ([`shape`]);
//! * cameras with depth of field and aperture shapes ([`camera`]);
//! * colour, sampling and a counter-based RNG so images do not depend on thread count;
//! * [`Film`] (HDR accumulation with reconstruction filters), tone mapping and image files;
//! * the indexed triangle [`Mesh`].

pub mod aabb;
pub mod camera;
pub mod color;
pub mod error;
pub mod film;
pub mod hdr_image;
pub mod image_io;
pub mod latlong;
pub mod mesh;
pub mod ray;
pub mod sampling;
pub mod shape;
pub mod test_data;
pub mod tonemap;

pub use aabb::Aabb;
pub use camera::{Aperture, Camera, CameraKind};
pub use color::Rgb;
pub use error::{CoreError, Result};
pub use film::{Film, Filter};
pub use hdr_image::HdrImage;
pub use mesh::Mesh;
pub use ray::Ray;

pub use glam::{Affine3A, Mat3, Mat4, Vec2, Vec3, Vec3A};
