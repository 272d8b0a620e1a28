//! Shear-warp, splatting and slice stacks on their own: exact answers on constant slabs,
//! the choice and switching of the principal axis / slice stack, Nyquist slice counts and
//! plane-box polygons.

mod render_common;

use glam::Vec3;
use prism_volume::Volume;
use prism_volume::render::{
    OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, ShearWarpSettings, SliceOrientation,
    SliceSettings, SliceStack, SplatSettings, factorize, raycast, shear_warp, slices, splat,
};
use prism_volume::transfer::TransferFunction;

fn constant_slab() -> (PreparedVolume, TransferFunction, f32) {
    let pv = PreparedVolume::new(Volume::from_fn([24, 24, 24], |_, _, _| 0.5f32));
    let alpha = 0.08f32;
    let tf = TransferFunction::from_tables(vec![(0.0, [1.0, 1.0, 1.0])], vec![(0.0, alpha), (1.0, alpha)])
        .unwrap();
    (pv, tf, -(1.0 - alpha).ln())
}

/// The largest opacity error over the central pixels (at least `margin` of the image from
/// each edge), against `want`.
fn central_error(out: &RenderOutput, margin: f32, want: f32) -> f32 {
    let (w, h) = (out.width, out.height);
    let (mx, my) = ((w as f32 * margin) as usize, (h as f32 * margin) as usize);
    let mut worst = 0.0f32;
    for y in my..h - my {
        for x in mx..w - mx {
            worst = worst.max((out.alpha(x, y) - want).abs());
        }
    }
    worst
}

#[test]
fn constant_slab_through_every_method() {
    // Looking straight down z (orthographic) through 24 samples, 23 voxels deep: ray
    // casting, shear-warp and axis-aligned slices (end slices count half) see exactly 23
    // voxel lengths; splats stand for whole voxels, 24 of them; view-aligned slices cover
    // the depth in slabs half a voxel thick.
    let (pv, tf, sigma) = constant_slab();
    let cam = OrbitCamera::new(0.0, 90.0).orthographic().camera(&pv, 64, 64);
    let a23 = 1.0 - (-23.0 * sigma).exp();
    let a24 = 1.0 - (-24.0 * sigma).exp();
    let rc = raycast::render(&pv, &tf, &cam, &RayCastSettings::default().with_early_termination(None));
    let sw = shear_warp::render(&pv, &tf, &cam, &ShearWarpSettings::default());
    let ax =
        slices::render(&pv, &tf, &cam, &SliceSettings::default().with_orientation(SliceOrientation::Axis));
    let vw =
        slices::render(&pv, &tf, &cam, &SliceSettings::default().with_orientation(SliceOrientation::View));
    let sp = splat::render(&pv, &tf, &cam, &SplatSettings::default());
    // The volume spans the middle 23/(23 sqrt 3) = 58% of the window: look at the middle 30%.
    let m = 0.35;
    let errs = [
        ("raycast", central_error(&rc, m, a23), 1e-4),
        ("shear-warp", central_error(&sw, m, a23), 1e-4),
        ("slices axis", central_error(&ax, m, a23), 1e-4),
        ("slices view", central_error(&vw, m, a23), 1e-4),
        ("splat", central_error(&sp, m, a24), 5e-3),
    ];
    for (name, e, limit) in errs {
        eprintln!("{name}: largest opacity error {e:.6} (limit {limit})");
        assert!(e <= limit, "{name}: opacity off by {e}");
    }
}

#[test]
fn principal_axis_and_axis_stack_follow_the_view() {
    let pv = PreparedVolume::new(render_common::blobs(20));
    let s = SliceSettings::default().with_orientation(SliceOrientation::Axis);
    for (az, el, axis) in [(0.0, 10.0, 1), (80.0, 10.0, 0), (30.0, 70.0, 2), (44.0, 0.0, 1), (46.0, 0.0, 0)] {
        let cam = OrbitCamera::new(az, el).camera(&pv, 32, 32);
        let f = factorize(&pv, &cam, 1.0).unwrap();
        assert_eq!(f.axes[2], axis, "shear-warp principal axis at azimuth {az}, elevation {el}");
        let stack = SliceStack::new(&pv, &cam, &s);
        assert_eq!(stack.axis, Some(axis), "slice stack at azimuth {az}, elevation {el}");
        // Front to back for shear-warp, back to front for the slices: opposite ends.
        let first = stack.planes[0].offset;
        let front = f.k_front as f32;
        assert!((first - front).abs() > 1.0, "slices start at the front slice {front}");
    }
}

#[test]
fn slice_counts_follow_the_nyquist_rate() {
    let pv = PreparedVolume::new(
        Volume::from_fn([33, 17, 9], |x, _, _| x as f32).with_spacing(Vec3::new(1.0, 1.0, 2.0)),
    );
    // Straight down z: 8 cells of 2 (the smallest spacing is 1), so 16 voxel lengths: 33
    // slices at 2 per voxel length, 0.5 apart in world units.
    let cam = OrbitCamera::new(0.0, 90.0).orthographic().camera(&pv, 16, 16);
    let axis = SliceStack::new(&pv, &cam, &SliceSettings::default().with_orientation(SliceOrientation::Axis));
    assert_eq!((axis.axis, axis.len()), (Some(2), 33));
    assert!((axis.spacing - 0.5).abs() < 1e-5);
    let view = SliceStack::new(&pv, &cam, &SliceSettings::default());
    assert_eq!(view.len(), 32);
    assert!((view.spacing - 0.5).abs() < 1e-5);
    let fixed = SliceStack::new(&pv, &cam, &SliceSettings::default().with_count(10));
    assert_eq!(fixed.len(), 10);
    // Polygons: 4 corners each when the planes are parallel to a face.
    assert!(view.polygons(&pv).iter().all(|p| p.len() == 4));
    // An oblique view cuts hexagons through the middle, triangles near the corners.
    let cam = OrbitCamera::new(35.0, 35.0).camera(&pv, 16, 16);
    let sizes: Vec<usize> =
        SliceStack::new(&pv, &cam, &SliceSettings::default()).polygons(&pv).iter().map(Vec::len).collect();
    assert!(sizes.iter().all(|n| (3..=6).contains(n)), "{sizes:?}");
    assert!(sizes.contains(&3) && sizes.iter().any(|&n| n >= 5), "{sizes:?}");
}

#[test]
fn finer_intermediate_image_brings_shear_warp_closer() {
    let pv = PreparedVolume::new(render_common::marschner_lobb(41));
    let tf = TransferFunction::ramp(0.0, 1.0, 0.25);
    let cam = OrbitCamera::new(15.0, 20.0).camera(&pv, 128, 128);
    let reference = raycast::render(&pv, &tf, &cam, &RayCastSettings::default().with_step(0.25));
    let coarse = shear_warp::render(&pv, &tf, &cam, &ShearWarpSettings::default());
    let fine = shear_warp::render(
        &pv,
        &tf,
        &cam,
        &ShearWarpSettings { intermediate_scale: 2.0, ..ShearWarpSettings::default() },
    );
    let (ec, ef) = (coarse.mean_abs_diff(&reference), fine.mean_abs_diff(&reference));
    eprintln!("shear-warp |diff| from ray casting: 1 intermediate pixel per voxel {ec}, 2 per voxel {ef}");
    assert!(ef < ec);
}
