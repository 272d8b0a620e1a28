//! Renders that an interactive viewer can abandon: each direct volume renderer with a flag
//! that, once raised (the camera moved, the transfer function was edited), stops the frame
//! within a tile, a row, a band or a slab of slices instead of at its end. They return
//! `None` when the flag was raised while they ran, since the partial image is of no use; a
//! flag that stays lowered (or none) gives exactly the plain renderer's output.

use prism_core::Camera;
use std::sync::atomic::AtomicBool;

use super::{
    PreparedVolume, RayCastSettings, RenderOutput, ShearWarpSettings, SliceSettings, SplatSettings, Stop,
    raycast, shear_warp, slices, splat, stopped,
};
use crate::transfer::TransferFunction;

fn unless_raised(out: RenderOutput, cancel: Stop) -> Option<RenderOutput> {
    (!stopped(cancel)).then_some(out)
}

/// [`raycast::render`], checked per tile of the image.
pub fn raycast(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &RayCastSettings,
    cancel: Option<&AtomicBool>,
) -> Option<RenderOutput> {
    unless_raised(raycast::render_until(pv, tf, camera, s, cancel), cancel)
}

/// [`shear_warp::render`], checked per row of the intermediate image and per tile of the
/// warp.
pub fn shear_warp(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &ShearWarpSettings,
    cancel: Option<&AtomicBool>,
) -> Option<RenderOutput> {
    unless_raised(shear_warp::render_until(pv, tf, camera, s, cancel), cancel)
}

/// [`splat::render`], checked per slab of eight slices.
pub fn splat(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SplatSettings,
    cancel: Option<&AtomicBool>,
) -> Option<RenderOutput> {
    unless_raised(splat::render_until(pv, tf, camera, s, cancel), cancel)
}

/// [`slices::render`], checked per band of eight image rows.
pub fn slices(
    pv: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    s: &SliceSettings,
    cancel: Option<&AtomicBool>,
) -> Option<RenderOutput> {
    unless_raised(slices::render_until(pv, tf, camera, s, cancel), cancel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{OrbitCamera, Shading, SliceOrientation};
    use crate::transfer::ControlPoint;
    use crate::volume::Volume;

    /// A lowered flag changes nothing; a raised one gives no frame and does (almost) no
    /// work: no samples taken, for every method.
    #[test]
    fn a_lowered_flag_changes_nothing_and_a_raised_one_stops() {
        let n = 24usize;
        let c = (n as f32 - 1.0) / 2.0;
        let v = Volume::<u8>::from_fn([n, n, n], |x, y, z| {
            let r = ((x as f32 - c).powi(2) + (y as f32 - c).powi(2) + (z as f32 - c).powi(2)).sqrt();
            (255.0 * (1.0 - r / c).clamp(0.0, 1.0)) as u8
        });
        let pv = PreparedVolume::new(v);
        let tf = TransferFunction::from_points(&[
            ControlPoint::new(0.0, [0.0, 0.0, 0.0], 0.0),
            ControlPoint::new(120.0, [1.0, 0.5, 0.1], 0.3),
            ControlPoint::new(255.0, [1.0, 1.0, 1.0], 0.8),
        ])
        .unwrap();
        let camera = OrbitCamera::new(30.0, 20.0).camera(&pv, 48, 40);
        let shaded = RayCastSettings { shading: Some(Shading::default()), ..Default::default() };
        let (sw, sp) = (ShearWarpSettings::default(), SplatSettings::default());
        let axis = SliceSettings::default().with_orientation(SliceOrientation::Axis);
        let until = |name: &str, stop: Option<&AtomicBool>| match name {
            "raycast" => raycast::render_until(&pv, &tf, &camera, &shaded, stop),
            "shear-warp" => shear_warp::render_until(&pv, &tf, &camera, &sw, stop),
            "splat" => splat::render_until(&pv, &tf, &camera, &sp, stop),
            _ => slices::render_until(&pv, &tf, &camera, &axis, stop),
        };
        let entry = |name: &str, flag: Option<&AtomicBool>| match name {
            "raycast" => super::raycast(&pv, &tf, &camera, &shaded, flag),
            "shear-warp" => super::shear_warp(&pv, &tf, &camera, &sw, flag),
            "splat" => super::splat(&pv, &tf, &camera, &sp, flag),
            _ => super::slices(&pv, &tf, &camera, &axis, flag),
        };
        let plain = [
            raycast::render(&pv, &tf, &camera, &shaded),
            shear_warp::render(&pv, &tf, &camera, &sw),
            splat::render(&pv, &tf, &camera, &sp),
            slices::render(&pv, &tf, &camera, &axis),
        ];
        for (name, plain) in ["raycast", "shear-warp", "splat", "slices"].into_iter().zip(plain) {
            assert!(plain.stats.samples > 0, "{name}: nothing drawn");
            let lowered = AtomicBool::new(false);
            let got = entry(name, Some(&lowered)).expect("a frame when the flag stays lowered");
            assert_eq!(got.rgba, plain.rgba, "{name}");
            let raised = AtomicBool::new(true);
            assert!(entry(name, Some(&raised)).is_none(), "{name}");
            assert_eq!(until(name, Some(&raised)).stats.samples, 0, "{name}: a raised flag still sampled");
        }
    }
}
