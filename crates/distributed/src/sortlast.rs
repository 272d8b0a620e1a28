//! Sort-last direct volume rendering: each rank ray casts its brick of the k-d split (a
//! volume of its own: the brick and its ghost layer, placed where it lies in the world)
//! into premultiplied RGBA with Prism's ray caster, and the layers are composited by binary
//! swap in the visibility order of the bricks from the eye. Rank 0 gets the image.
//!
//! The brick's rays take the whole volume's sample positions inside the brick's own box
//! ([`SampleWindow`]), and interpolation and gradients there read the same samples (the
//! ghost layer holds the neighbours'), so the composite is the one-process image to
//! rounding, but for early ray termination, which each brick does alone (a ray stops
//! inside a brick once that brick's opacity reaches the threshold). The tests bound the
//! difference.

use crate::bricks::{Brick, KdSplit};
use crate::composite::{CompositeStats, Exchange, composite};
use glam::{Vec3, Vec4};
use prism_core::Camera;
use prism_volume::render::{PreparedVolume, RayCastSettings, RenderOutput, SampleWindow, raycast};
use prism_volume::transfer::TransferFunction;
use prism_volume::{AnyVolume, Volume};

/// The samples `b.ghost_lo..=b.ghost_hi` of `v` as a volume of their own, at their place
/// in the world.
pub fn brick_volume(v: &AnyVolume, b: &Brick) -> AnyVolume {
    let lo = b.ghost_lo;
    let dims = std::array::from_fn(|a| b.ghost_hi[a] - lo[a] + 1);
    fn cut<T: prism_volume::Sample>(v: &Volume<T>, lo: [usize; 3], dims: [usize; 3]) -> Volume<T> {
        Volume::from_fn(dims, |x, y, z| v.get(lo[0] + x, lo[1] + y, lo[2] + z))
    }
    let origin = v.origin() + v.direction() * (v.spacing() * as_vec(lo));
    let mut any = match v {
        AnyVolume::U8(v) => cut(v, lo, dims).into_any(),
        AnyVolume::U16(v) => cut(v, lo, dims).into_any(),
        AnyVolume::I16(v) => cut(v, lo, dims).into_any(),
        AnyVolume::F32(v) => cut(v, lo, dims).into_any(),
    };
    any.set_geometry(v.spacing(), origin, v.direction());
    any
}

fn as_vec(p: [usize; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// Where brick `b` of a `dims` volume lies, in its [`brick_volume`]'s voxel coordinates,
/// for a ray caster stepping `dt` world units.
pub fn brick_window(dims: [usize; 3], b: &Brick, dt: f32) -> SampleWindow {
    let g = as_vec(b.ghost_lo);
    SampleWindow {
        full_lo: -g,
        full_hi: as_vec(dims.map(|d| d - 1)) - g,
        own_lo: as_vec(b.lo) - g,
        own_hi: as_vec(b.hi) - g,
        dt,
    }
}

/// What one rank did in a sort-last frame.
pub struct BrickFrame {
    /// Rank 0: the composited frame (its `image` over the settings' background).
    pub output: Option<RenderOutput>,
    pub brick: Brick,
    pub render_ms: f64,
    pub composite_ms: f64,
    pub bytes: CompositeStats,
}

/// One rank's brick, ready to ray cast frame after frame.
pub struct PreparedBrick {
    pub split: KdSplit,
    pub brick: Brick,
    pub volume: PreparedVolume,
}

/// Cut brick `rank` of the `size`-brick split of `full` (every rank holds it) for the ray
/// caster's `settings` (its step fixes the sample positions).
pub fn prepare_brick(
    rank: usize,
    size: usize,
    full: &PreparedVolume,
    settings: &RayCastSettings,
) -> Result<PreparedBrick, String> {
    let split = KdSplit::new(full.dims(), size)?;
    let brick = split.bricks[rank];
    let window = brick_window(full.dims(), &brick, settings.step * full.voxel_length());
    let volume = PreparedVolume::new(brick_volume(full.volume(), &brick)).with_sample_window(window);
    if settings.shading.is_some() {
        volume.gradients();
    }
    Ok(PreparedBrick { split, brick, volume })
}

/// One rank's brick ray cast, with what compositing needs.
pub struct BrickLayer {
    pub brick: Brick,
    pub output: RenderOutput,
    /// The bricks (ranks) front to back from the eye.
    pub order: Vec<usize>,
    pub render_ms: f64,
}

/// Ray cast a prepared brick of `full`. Runs on rayon's current pool and calls no MPI.
pub fn render_brick(
    b: &PreparedBrick,
    full: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    settings: &RayCastSettings,
) -> BrickLayer {
    let t = std::time::Instant::now();
    let output = raycast::render(&b.volume, tf, camera, settings);
    let render_ms = t.elapsed().as_secs_f64() * 1e3;
    let eye = full.to_voxel().transform_point3(camera.to_world.translation.into());
    let order = b.split.visibility_order(eye.to_array());
    BrickLayer { brick: b.brick, output, order, render_ms }
}

/// Composite every rank's layer by radix-k; rank 0's frame holds the image over
/// `background`.
pub fn composite_layers<E: Exchange>(e: &E, layer: BrickLayer, background: prism_core::Rgb) -> BrickFrame {
    let t = std::time::Instant::now();
    let px = layer.output.rgba.iter().map(|p| p.to_array()).collect();
    let (image, bytes) = composite(e, &layer.order, px);
    let composite_ms = t.elapsed().as_secs_f64() * 1e3;
    let output = image.map(|px| {
        let rgba: Vec<Vec4> = px.into_iter().map(Vec4::from_array).collect();
        let mut o = RenderOutput { rgba, ..layer.output };
        o.image = o.over(background);
        o
    });
    BrickFrame { output, brick: layer.brick, render_ms: layer.render_ms, composite_ms, bytes }
}

/// Render `full` (every rank holds it) seen by `camera` across the ranks of `e`.
pub fn render_frame<E: Exchange>(
    e: &E,
    full: &PreparedVolume,
    tf: &TransferFunction,
    camera: &Camera,
    settings: &RayCastSettings,
) -> Result<BrickFrame, String> {
    let brick = prepare_brick(e.rank(), e.size(), full, settings)?;
    let layer = render_brick(&brick, full, tf, camera, settings);
    Ok(composite_layers(e, layer, settings.background))
}
