//! The packet ray caster (eight rays in SIMD lanes) against the scalar one, its reference:
//! every pixel's premultiplied RGBA within 1/255 on each sample type, camera, transfer
//! function and setting (early termination and empty-space skipping on and off, shading,
//! brick sizes that do not divide the volume, images whose sides are not multiples of the
//! packet), on the AVX2 kernel (where the CPU has it) and the baseline one; and the same
//! image at any thread count.

mod render_common;

use glam::Vec3;
use prism_core::test_data::data_file;
use prism_volume::render::raycast::render;
use prism_volume::render::{Mode, OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, Shading, Simd};
use prism_volume::transfer::TransferFunction;
use prism_volume::{RawHint, Volume, load_volume};

/// Largest channel difference allowed between the packet and scalar images.
const TOLERANCE: f32 = 1.0 / 255.0;

fn sharp_tf(lo: f32, hi: f32) -> TransferFunction {
    let at = |f: f32| lo + (hi - lo) * f;
    TransferFunction::from_tables(
        vec![(at(0.0), [0.2, 0.3, 0.9]), (at(0.5), [1.0, 1.0, 1.0]), (at(1.0), [1.0, 0.2, 0.1])],
        vec![(at(0.0), 0.0), (at(0.3), 0.0), (at(0.35), 0.8), (at(0.4), 0.0), (at(0.6), 0.3), (at(1.0), 0.9)],
    )
    .unwrap()
}

/// The volumes: smooth blobs as f32 and quantised to u8, u16 and i16, a non-cubic one, and
/// the engine when the data folder is there.
fn volumes() -> Vec<(String, PreparedVolume)> {
    let b = render_common::blobs(40);
    let q = |f: &dyn Fn(f32) -> f32| b.as_slice().iter().map(|&x| f(x)).collect::<Vec<f32>>();
    let u8v = Volume::new(b.dims(), q(&|x| (x * 255.0).round()).iter().map(|&x| x as u8).collect()).unwrap();
    let u16v =
        Volume::new(b.dims(), q(&|x| (x * 4000.0).round()).iter().map(|&x| x as u16).collect()).unwrap();
    let i16v =
        Volume::new(b.dims(), q(&|x| (x * 3000.0 - 1000.0).round()).iter().map(|&x| x as i16).collect())
            .unwrap();
    let odd = Volume::from_fn([23, 31, 17], |x, y, z| ((x * 7 + y * 3 + z * 5) % 40) as u8 * (x > 4) as u8)
        .with_spacing(Vec3::new(1.0, 0.8, 1.7));
    let thin = Volume::from_fn([17, 2, 33], |x, y, z| ((x * 131 + y * 977 + z * 37) % 1500) as u16);
    let mut out = vec![
        ("f32 blobs".to_string(), PreparedVolume::new(b.clone())),
        ("u8 blobs".to_string(), PreparedVolume::new(u8v)),
        ("u16 blobs".to_string(), PreparedVolume::new(u16v)),
        ("i16 blobs, bricks of 5".to_string(), PreparedVolume::with_brick_size(i16v, 5)),
        ("u8 odd, bricks of 3".to_string(), PreparedVolume::with_brick_size(odd, 3)),
        // Two samples along y (a single cell), and sides one past a multiple of the 8-cell
        // bricks: corners read on every top face, last bricks one cell deep.
        ("u16 thin".to_string(), PreparedVolume::new(thin)),
    ];
    if let Some(p) = data_file("volumes/engine_256x256x128_uint8.raw") {
        out.push(("engine".to_string(), PreparedVolume::new(load_volume(&p, &RawHint::default()).unwrap())));
    }
    out
}

fn compare(
    name: &str,
    pv: &PreparedVolume,
    tf: &TransferFunction,
    cams: &[prism_core::Camera],
    s: &RayCastSettings,
) {
    for (c, cam) in cams.iter().enumerate() {
        let scalar = render(pv, tf, cam, &s.clone().with_simd(Simd::Off));
        for simd in [Simd::Auto, Simd::Portable] {
            let packets = render(pv, tf, cam, &s.clone().with_simd(simd));
            let d = packets.max_abs_diff(&scalar);
            assert!(d <= TOLERANCE, "{name}, camera {c}, {simd:?}: max difference {d} over {TOLERANCE}");
            assert_eq!(packets.stats.rays, scalar.stats.rays, "{name}, camera {c}");
            if s.shading.is_none() {
                // Same samples taken, early terminations and positions skipped.
                assert_eq!(
                    packets.stats.terminated_early, scalar.stats.terminated_early,
                    "{name}, camera {c}"
                );
            }
        }
    }
}

fn cameras(pv: &PreparedVolume) -> Vec<prism_core::Camera> {
    vec![
        OrbitCamera::vtk().camera(pv, 37, 29),
        OrbitCamera::new(123.0, -35.0).camera(pv, 40, 40),
        OrbitCamera::new(90.0, 0.0).orthographic().camera(pv, 33, 18),
        // Straight down an axis: direction components of zero.
        OrbitCamera::new(0.0, 0.0).orthographic().camera(pv, 24, 24),
    ]
}

#[test]
fn packets_equal_the_scalar_ray_caster_in_composite_mip_and_average_modes() {
    for (name, pv) in volumes() {
        let (lo, hi) = pv.value_range();
        let cams = cameras(&pv);
        for (tf_name, tf) in [("ramp", TransferFunction::ramp(lo, hi, 0.05)), ("sharp", sharp_tf(lo, hi))] {
            for step in [1.0, 0.37] {
                let base = RayCastSettings::default().with_step(step);
                let label = format!("{name}, {tf_name}, step {step}");
                compare(&label, &pv, &tf, &cams, &base);
                compare(
                    &format!("{label}, no skipping"),
                    &pv,
                    &tf,
                    &cams,
                    &base.clone().with_empty_space_skipping(false),
                );
                compare(
                    &format!("{label}, no termination"),
                    &pv,
                    &tf,
                    &cams,
                    &base.clone().with_early_termination(None),
                );
                compare(
                    &format!("{label}, threshold 0.5"),
                    &pv,
                    &tf,
                    &cams,
                    &base.clone().with_early_termination(Some(0.5)),
                );
                compare(
                    &format!("{label}, shaded"),
                    &pv,
                    &tf,
                    &cams,
                    &base.clone().with_shading(Shading::default()),
                );
                let mip = base.clone().with_mode(Mode::Mip);
                compare(&format!("{label}, MIP"), &pv, &tf, &cams, &mip);
                let mip_all = mip.with_empty_space_skipping(false);
                compare(&format!("{label}, MIP, no skipping"), &pv, &tf, &cams, &mip_all);
                let average = base.clone().with_mode(Mode::Average);
                compare(&format!("{label}, average"), &pv, &tf, &cams, &average);
            }
        }
    }
}

#[test]
fn packets_take_the_same_samples_as_single_rays() {
    let pv = PreparedVolume::new(render_common::blobs(40));
    let tf = sharp_tf(0.0, 1.0);
    let cam = OrbitCamera::new(30.0, 10.0).camera(&pv, 64, 48);
    let s = RayCastSettings::default().with_mode(Mode::Composite);
    let a = render(&pv, &tf, &cam, &s.clone().with_simd(Simd::Off));
    let b = render(&pv, &tf, &cam, &s.with_simd(Simd::Auto));
    // Every sample position is taken or skipped once. A packet lane takes the sample that
    // finds it in an empty brick (the brick walk of single rays skips that one too), so it
    // takes a few more.
    assert_eq!(a.stats.positions(), b.stats.positions());
    assert_eq!(a.stats.skipped_early, b.stats.skipped_early);
    assert!(
        b.stats.samples >= a.stats.samples && b.stats.samples < a.stats.samples * 5 / 4,
        "{:?} vs {:?}",
        b.stats,
        a.stats
    );
    assert!(a.stats.skipped_empty > 0 && a.stats.terminated_early > 0, "{:?}", a.stats);
}

#[test]
fn packet_images_do_not_depend_on_the_thread_count() {
    let pv = PreparedVolume::new(render_common::blobs(40));
    let tf = sharp_tf(0.0, 1.0);
    let cam = OrbitCamera::vtk().camera(&pv, 70, 50);
    let s = RayCastSettings::default().with_shading(Shading::default());
    let with = |threads: usize| -> RenderOutput {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| render(&pv, &tf, &cam, &s))
    };
    let one = with(1);
    for t in [2, 3, 8] {
        let other = with(t);
        assert_eq!(one.rgba, other.rgba, "{t} threads");
        assert_eq!(one.stats.samples, other.stats.samples);
    }
}
