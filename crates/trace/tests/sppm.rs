//! Stochastic progressive photon mapping: its error falls with iterations, toward Mitsuba
//! 3's render of a glass caustic, and its image does not depend on the thread count.

use prism_core::{Filter, HdrImage, Rgb};
use prism_trace::sppm::SppmOptions;
use prism_trace::{Method, RendererOptions};

mod common;
use common::{blocks, glass_caustic, path_opts, relmse, render};

fn sppm_opts(iterations: u32, seed: u64) -> RendererOptions {
    RendererOptions {
        method: Method::Sppm,
        sppm: SppmOptions { photons: 20_000, radius: 0.04, ..Default::default() },
        ..path_opts(iterations, seed, Filter::Box, 8)
    }
}

/// Against Mitsuba 3's path tracer at 16384 spp: the relMSE falls with every fourfold of
/// iterations (by at least a third each time; the radius shrinks, so bias falls too), and
/// at 256 iterations the mean is within 1.5% and the 8 x 8 blocks within 12%.
#[test]
fn sppm_error_falls_with_iterations_toward_mitsuba() {
    let path = prism_core::test_data::workspace_root().join("tests/peers/glass_caustic_mitsuba.exr");
    let reference = prism_core::image_io::read_image(&path).unwrap();
    let s = glass_caustic();
    let errors: Vec<f64> =
        [4, 16, 64, 256].iter().map(|&n| relmse(&render(&s, &sppm_opts(n, 1)), &reference)).collect();
    eprintln!("relMSE by iterations 4, 16, 64, 256: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < 0.67 * w[0], "relMSE by iterations 4, 16, 64, 256: {errors:?}");
    }
    let img = render(&s, &sppm_opts(256, 1));
    let (m, r) = (img.mean(), reference.mean());
    assert!(((m - r) / r).abs().max_element() < 0.015, "mean {m} vs Mitsuba {r}");
    for (i, (p, q)) in blocks(&img, 8).iter().zip(&blocks(&reference, 8)).enumerate() {
        let rel = ((*p - *q).abs() / q.max(Rgb::splat(0.05))).max_element();
        assert!(rel < 0.12, "block {i}: sppm {p} vs Mitsuba {q}");
    }
}

#[test]
fn same_sppm_image_with_1_and_2_threads() {
    let s = glass_caustic();
    let opts = sppm_opts(4, 7);
    let imgs: Vec<HdrImage> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| render(&s, &opts))
        })
        .collect();
    assert_eq!(imgs[0], imgs[1]);
}
