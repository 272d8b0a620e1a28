//! Clipping a volume to a box: the page gives, per axis, the share of the grid to keep (0
//! to 1 from its first sample to its last), and every volume method then draws the cropped
//! grid where the whole one was (same spacing, orientation and world position), so what
//! lies outside the box is cut away and the inside shows. A new box crops and prepares again
//! (bricks, and gradients on the first shaded frame); a moved camera only draws again.

use prism_volume::Sample;
use prism_volume::render::PreparedVolume;
use prism_volume::volume::{AnyVolume, Volume};

/// The whole grid: nothing clipped.
pub const NONE: [f32; 6] = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0];

/// Sample index ranges (inclusive) of `clip` on a grid of `dims`, at least two samples each
/// (an axis of one sample, a slice, keeps its one: there is nothing there to clip).
pub fn ranges(dims: [usize; 3], clip: &[f32; 6]) -> [(usize, usize); 3] {
    std::array::from_fn(|a| {
        let top = dims[a].saturating_sub(1);
        if top == 0 {
            return (0, 0);
        }
        let lo = ((clip[2 * a] * top as f32).floor() as usize).min(top.saturating_sub(1));
        let hi = ((clip[2 * a + 1] * top as f32).ceil() as usize).clamp(lo + 1, top.max(lo + 1));
        (lo, hi)
    })
}

fn crop<T: Sample>(v: &Volume<T>, r: [(usize, usize); 3]) -> Volume<T> {
    let dims = r.map(|(lo, hi)| hi - lo + 1);
    let mut out = Volume::from_fn(dims, |x, y, z| v.get(x + r[0].0, y + r[1].0, z + r[2].0));
    let offset = glam::Vec3::new(r[0].0 as f32, r[1].0 as f32, r[2].0 as f32) * v.spacing;
    out.spacing = v.spacing;
    out.direction = v.direction;
    out.origin = v.origin + v.direction * offset;
    out
}

/// `pv`'s grid cropped to `clip` and prepared; `None` when the box keeps everything.
pub fn clipped(pv: &PreparedVolume, clip: &[f32; 6]) -> Option<PreparedVolume> {
    if *clip == NONE {
        return None;
    }
    let r = ranges(pv.dims(), clip);
    let any: AnyVolume = match pv.volume() {
        AnyVolume::U8(v) => crop(v, r).into(),
        AnyVolume::U16(v) => crop(v, r).into(),
        AnyVolume::I16(v) => crop(v, r).into(),
        AnyVolume::F32(v) => crop(v, r).into(),
    };
    Some(PreparedVolume::new(any))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_keep_at_least_two_samples_and_the_ends() {
        assert_eq!(ranges([11, 11, 11], &NONE), [(0, 10); 3]);
        assert_eq!(ranges([11, 5, 2], &[0.0, 0.5, 0.5, 0.5, 0.9, 1.0]), [(0, 5), (2, 3), (0, 1)]);
        let v = Volume::<u8>::from_fn([4, 4, 4], |x, y, z| (x + 4 * y + 16 * z) as u8)
            .with_spacing(glam::Vec3::splat(2.0));
        let c = crop(&v, [(1, 2), (0, 3), (2, 3)]);
        assert_eq!(c.dims(), [2, 4, 2]);
        assert_eq!(c.get(0, 0, 0), v.get(1, 0, 2));
        assert_eq!(c.origin, v.origin + glam::Vec3::new(2.0, 0.0, 4.0));
    }

    /// A volume of one slice (a one-sample axis) clips in its other two axes, and its one
    /// sample stays: before, the range ran past it and the crop read outside the grid.
    #[test]
    fn a_one_sample_axis_keeps_its_sample() {
        let clip = [0.25, 0.75, 0.5, 1.0, 0.3, 0.6];
        assert_eq!(ranges([9, 5, 1], &clip), [(2, 6), (2, 4), (0, 0)]);
        let v = Volume::<u8>::from_fn([9, 5, 1], |x, y, _| (x + 9 * y) as u8);
        let pv = clipped(&PreparedVolume::new(v.clone()), &clip).expect("a clipped grid");
        assert_eq!(pv.dims(), [5, 3, 1]);
        let AnyVolume::U8(c) = pv.volume() else { panic!("the sample type changed") };
        assert_eq!(c.get(0, 0, 0), v.get(2, 2, 0));
        assert_eq!(c.get(4, 2, 0), v.get(6, 4, 0));
    }
}
