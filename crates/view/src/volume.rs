//! Volumes in the viewer: every direct volume renderer of `prism volume render`, with the
//! transfer function's opacity edited on the page over the histogram.
//!
//! The volume is prepared once (bricks, and gradients on the first shaded frame); an edited
//! transfer function or a moved camera only renders again.

use crate::protocol::Method;
use prism_core::{Aabb, Camera, HdrImage};
use prism_volume::Histogram;
use prism_volume::render::{
    Mode, OrbitCamera, PreparedVolume, RayCastSettings, Shading, ShearWarpSettings, SliceOrientation,
    SliceSettings, SplatSettings, cancel,
};
use prism_volume::transfer::TransferFunction;
use serde_json::{Value, json};
use std::sync::atomic::AtomicBool;

/// Histogram bins sent to the page.
pub const HISTOGRAM_BINS: usize = 256;

/// A volume ready to render, with the transfer function it started with.
pub struct VolumeTarget {
    pub name: String,
    pub volume: PreparedVolume,
    pub transfer: TransferFunction,
}

impl VolumeTarget {
    /// `prism volume render`'s default view: azimuth 0, elevation 20, the volume in view.
    pub fn camera(&self, width: u32, height: u32) -> Camera {
        OrbitCamera::new(0.0, 20.0).camera(&self.volume, width, height)
    }

    pub fn bounds(&self) -> Aabb {
        self.volume.world_bounds()
    }

    /// What the page's editor draws: the histogram, the value range and the transfer
    /// function's control points.
    pub fn describe(&self) -> Value {
        let h = Histogram::new(self.volume.volume(), HISTOGRAM_BINS);
        let (lo, hi) = self.volume.value_range();
        json!({
            "dims": self.volume.dims(),
            "range": [lo, hi],
            "histogram": h.counts(),
            "opacity": self.transfer.opacity_points(),
            "colors": self.transfer.color_points(),
            "transfer_name": self.transfer.name,
        })
    }

    /// The transfer function with the page's opacity and colour points (each kept from the
    /// volume's own when not given).
    pub fn edited(
        &self,
        opacity: Option<&[(f32, f32)]>,
        colors: Option<&[(f32, [f32; 3])]>,
    ) -> Result<TransferFunction, String> {
        let colors = colors.unwrap_or(self.transfer.color_points()).to_vec();
        let opacity = opacity.unwrap_or(self.transfer.opacity_points()).to_vec();
        TransferFunction::from_tables(colors, opacity)
            .map(|t| t.named("edited").with_reference_step(self.transfer.reference_step))
            .map_err(|e| e.to_string())
    }

    /// One frame with `method`; the statistics as the header's `stats`.
    pub fn draw(&self, method: Method, tf: &TransferFunction, camera: &Camera) -> (HdrImage, Value, f64) {
        draw_prepared(&self.volume, method, tf, camera, None).expect("no flag, so a frame")
    }
}

/// One frame of `pv` (the volume, or a clipped part of it) with `method`; `None` when
/// `cancel` (if any) was raised while it rendered (each renderer stops within a tile, row
/// or slab).
pub fn draw_prepared(
    pv: &PreparedVolume,
    method: Method,
    tf: &TransferFunction,
    camera: &Camera,
    cancel: Option<&AtomicBool>,
) -> Option<(HdrImage, Value, f64)> {
    let shaded = RayCastSettings { shading: Some(Shading::default()), ..Default::default() };
    let slicing = |o| SliceSettings::default().with_orientation(o);
    let out = match method {
        Method::Mip => cancel::raycast(
            pv,
            tf,
            camera,
            &RayCastSettings { mode: Mode::Mip, ..Default::default() },
            cancel,
        ),
        Method::ShearWarp => cancel::shear_warp(pv, tf, camera, &ShearWarpSettings::default(), cancel),
        Method::Splat => cancel::splat(pv, tf, camera, &SplatSettings::default(), cancel),
        Method::SlicesAxis => cancel::slices(pv, tf, camera, &slicing(SliceOrientation::Axis), cancel),
        Method::SlicesView => cancel::slices(pv, tf, camera, &slicing(SliceOrientation::View), cancel),
        _ => cancel::raycast(pv, tf, camera, &shaded, cancel),
    }?;
    let s = &out.stats;
    let stats = json!({
        "kind": "volume",
        "rays": s.rays,
        "samples": s.samples,
        "skipped_empty": s.skipped_empty,
        "skipped_early": s.skipped_early,
        "terminated_early": s.terminated_early,
        "transfer": tf.name,
    });
    Some((out.image, stats, s.millis))
}
