//! What the page can save besides a PNG: the linear image as OpenEXR (scene-linear with the
//! exposure applied, as `prism render -o x.exr --exposure E` writes it), the camera as a
//! scene-file snippet (`[camera]` and `[film]` tables a scene TOML takes), and the edited
//! transfer function as the TOML `prism volume render --tf FILE` reads.

use prism_core::{Camera, CameraKind, HdrImage};
use std::io::Cursor;

/// The image as a 32-bit float RGB EXR in memory, each value times `scale`.
pub fn exr_bytes(img: &HdrImage, scale: f32) -> Result<Vec<u8>, String> {
    use exr::prelude::{Encoding, Image, SpecificChannels, WritableImage};
    let channels = SpecificChannels::rgb(|p: exr::math::Vec2<usize>| {
        let c = img.pixels[p.y() * img.width + p.x()] * scale;
        (c.x, c.y, c.z)
    });
    let mut out = Cursor::new(Vec::new());
    Image::from_encoded_channels((img.width, img.height), Encoding::SMALL_LOSSLESS, channels)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| format!("cannot encode the EXR: {e}"))?;
    Ok(out.into_inner())
}

/// The camera as the `[camera]` and `[film]` tables of a scene file: paste them into a scene
/// TOML to render from this view.
pub fn camera_snippet(scene: &str, camera: &Camera, pose: &crate::protocol::CameraPose) -> String {
    let v = |a: [f32; 3]| format!("[{}, {}, {}]", a[0], a[1], a[2]);
    let kind = match &camera.kind {
        CameraKind::Pinhole { fov } => format!("type = \"pinhole\"\nfov = {}\n", fov.to_degrees()),
        CameraKind::Orthographic { size } => format!("type = \"orthographic\"\nsize = {size}\n"),
        CameraKind::ThinLens { fov, lens_radius, focus_distance, .. } => format!(
            "type = \"thin-lens\"\nfov = {}\nlens_radius = {lens_radius}\nfocus_distance = {focus_distance}\n",
            fov.to_degrees()
        ),
    };
    format!(
        "# The camera of prism view on {scene}.\n[camera]\n{kind}eye = {}\ntarget = {}\nup = {}\n\n[film]\nwidth = {}\nheight = {}\n",
        v(pose.eye),
        v(pose.target),
        v(pose.up),
        camera.width,
        camera.height
    )
}
