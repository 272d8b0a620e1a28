//! Times the ray caster on VTK's set-up (the engine, blue-white-red ramp at 0.05, step 1,
//! 512 x 512, the peers' camera), scalar against packets, frames interleaved so that a
//! busy machine slows both alike. `prism bench volume` is the benchmark of record; this
//! builds in a fraction of its time, for trying changes to the kernel.
//!
//!     cargo run --release -p prism-volume --example raycast_lanes -- [FRAMES] [THREADS] [ROW] [VOLUME]
//!
//! VOLUME is any volume file `prism volume` reads (a `.raw` named with its dimensions and
//! type, as the peers write Marschner-Lobb); the engine by default.

use std::time::Instant;

use prism_volume::render::raycast::render;
use prism_volume::render::{OrbitCamera, PreparedVolume, RayCastSettings, Shading, Simd};
use prism_volume::transfer::TransferFunction;
use prism_volume::{RawHint, load_volume};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let frames: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(10);
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let only = args.next().unwrap_or_default();
    let file = args.next().map(std::path::PathBuf::from);
    let Some(path) =
        file.or_else(|| prism_core::test_data::data_file("volumes/engine_256x256x128_uint8.raw"))
    else {
        eprintln!("the engine is not in the data folder (PRISM_DATA)");
        std::process::exit(1);
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
    let v = match load_volume(&path, &RawHint::default()) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let pv = pool.install(|| PreparedVolume::new(v));
    pool.install(|| pv.gradients().len());
    let (lo, hi) = pv.value_range();
    let ramp = TransferFunction::ramp(lo, hi, 0.05);
    let auto = TransferFunction::preset("ct", lo, hi).unwrap_or_else(|| ramp.clone());
    for (name, tf, shaded) in [("vtk-ramp", &ramp, false), ("shaded", &auto, true)] {
        if !name.contains(only.as_str()) {
            continue;
        }
        let mut times = [Vec::new(), Vec::new()];
        for f in 0..=frames {
            let cam = OrbitCamera::new(360.0 * f as f32 / frames as f32, 20.0).camera(&pv, 512, 512);
            for (k, simd) in [Simd::Off, Simd::Auto].into_iter().enumerate() {
                let mut s = RayCastSettings::default().with_step(1.0).with_simd(simd);
                if shaded {
                    s = s.with_shading(Shading::default());
                }
                let t = Instant::now();
                let out = pool.install(|| render(&pv, tf, &cam, &s));
                if f > 0 {
                    times[k].push(t.elapsed().as_secs_f64() * 1e3);
                }
                std::hint::black_box(out);
            }
        }
        let (a, b) = (median(times[0].clone()), median(times[1].clone()));
        println!("{name}: scalar {a:.1} ms, packets {b:.1} ms, {:.2}x", a / b);
    }
}
