//! Sort-last volume rendering without MPI: the volume split into bricks for 1 to 5 ranks
//! (threads exchanging bytes), each brick ray cast alone and the layers composited by
//! binary swap in visibility order, against the single-process ray caster, from several
//! view directions, on a volume whose features cross every brick face.

use prism_distributed::composite::threads::connect;
use prism_distributed::sortlast::render_frame;
use prism_volume::Volume;
use prism_volume::render::{OrbitCamera, PreparedVolume, RayCastSettings, Shading, raycast};
use prism_volume::transfer::TransferFunction;

/// A 40 x 36 x 32 volume: a soft ball off the centre, a dense bar through the middle along
/// x, and a slab along y, so that every cut of a k-d split crosses something.
fn volume() -> PreparedVolume {
    let v = Volume::<u8>::from_fn([40, 36, 32], |x, y, z| {
        let p = [x as f32 - 17.0, y as f32 - 19.0, z as f32 - 15.0];
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let ball = 200.0 * (1.0 - r / 13.0).clamp(0.0, 1.0);
        let bar = if (p[1].abs() < 3.0) && (p[2].abs() < 2.5) { 240.0 } else { 0.0 };
        let slab = if (x as i32 - 30).abs() < 2 { 120.0 } else { 0.0 };
        f32::max(ball, f32::max(bar, slab)) as u8
    });
    PreparedVolume::new(v)
}

/// Largest and mean difference per channel between the distributed and one-process images.
fn compare(n: usize, settings: &RayCastSettings, azimuth: f32, elevation: f32) -> (f32, f32) {
    let pv = volume();
    let tf = TransferFunction::ramp(0.0, 255.0, 0.6);
    let camera = OrbitCamera::new(azimuth, elevation).camera(&pv, 64, 56);
    let want = raycast::render(&pv, &tf, &camera, settings);
    let ends = connect(n);
    let got = std::thread::scope(|s| {
        let hs: Vec<_> = ends
            .into_iter()
            .map(|e| {
                let (pv, tf, camera) = (&pv, &tf, &camera);
                s.spawn(move || render_frame(&e, pv, tf, camera, settings).expect("renders"))
            })
            .collect();
        hs.into_iter().map(|h| h.join().expect("rank")).next().and_then(|f| f.output).expect("rank 0's image")
    });
    let (mut max, mut sum) = (0.0f32, 0.0f64);
    for (a, b) in got.rgba.iter().zip(&want.rgba) {
        let d = (*a - *b).abs();
        max = max.max(d.max_element());
        sum += (d.x + d.y + d.z + d.w) as f64;
    }
    (max, (sum / (4 * want.rgba.len()) as f64) as f32)
}

/// One rank is the single-process caster exactly; 2 to 5 ranks are within 1/255 per
/// channel (measured: at most 0.02/255, rounding) from six view directions, unshaded and
/// shaded (the ghost layer gives the gradients at the cuts), with early termination off.
#[test]
fn sort_last_matches_the_single_process_caster() {
    let unshaded = RayCastSettings::default().with_early_termination(None);
    let shaded = unshaded.clone().with_shading(Shading::default());
    assert_eq!(compare(1, &unshaded, 30.0, 20.0), (0.0, 0.0));
    let views = [(0.0, 0.0), (90.0, 10.0), (180.0, 30.0), (270.0, -20.0), (45.0, 80.0), (135.0, -60.0)];
    for (name, s) in [("unshaded", &unshaded), ("shaded", &shaded)] {
        for n in 2..=5 {
            for (az, el) in views {
                let (max, mean) = compare(n, s, az, el);
                let (m, a) = (max * 255.0, mean * 255.0);
                eprintln!("{name}, {n} ranks, azimuth {az} elevation {el}: max {m:.3}/255, mean {a:.4}/255");
                assert!(max < 1.0 / 255.0, "{name}, {n} ranks from ({az}, {el}): max {max}, mean {mean}");
            }
        }
    }
}

/// With the default early ray termination (at opacity 0.99, decided per brick) the
/// difference grows to a few 255ths where a brick stops early, and stays bounded.
#[test]
fn sort_last_with_shading_and_early_termination_stays_close() {
    let s = RayCastSettings::default().with_shading(Shading::default());
    for n in [2, 3, 4] {
        let (max, mean) = compare(n, &s, 60.0, 25.0);
        eprintln!("{n} ranks shaded: max {:.2}/255, mean {:.3}/255", max * 255.0, mean * 255.0);
        assert!(max < 4.0 / 255.0 && mean < 0.1 / 255.0, "{n} ranks: max {max}, mean {mean}");
    }
}
