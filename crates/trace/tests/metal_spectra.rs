//! The residual error of rendering measured metals in RGB. pbrt-v4 renders its named metal
//! spectra (`metal-Au-eta`, ...) spectrally; Prism (like Tungsten, the renderer of Bitterli's
//! references) takes RGB indices of refraction and evaluates the complex Fresnel equations
//! per channel. Under white light, what a spectral renderer shows is the spectral Fresnel
//! reflectance projected to RGB. `tests/peers/metal_spectra.json` holds that reflectance
//! (Mitsuba 3's `scalar_spectral` conductors, `bench/metal_spectra.py`) at 0, 60 and 80
//! degrees; Prism's own white-balanced CIE projection turns it into RGB here, against
//! Prism's RGB Fresnel of the same metal. The test pins the measured residual per metal
//! (the README's table) so that a change to the tables or the Fresnel code shows.

use prism_core::Rgb;
use prism_scene::pbrt::spectrum::{metal_eta_k, reflectance_to_rgb};
use prism_trace::bsdf::conductor::fresnel_complex_rgb;

#[test]
fn rgb_metals_against_their_measured_spectra() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers/metal_spectra.json");
    let data: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let angles = nums(&data["angles_deg"]);
    let lambda = nums(&data["lambda_nm"]);
    let metals = data["metals"].as_object().unwrap();
    assert!(metals.len() >= 12, "{} metals", metals.len());
    let mut worst_all = 0.0f32;
    let mut au = 0.0f32;
    for (sym, rows) in metals {
        let (eta, k) = metal_eta_k(sym).unwrap_or_else(|| panic!("{sym} has no RGB index"));
        let mut worst = 0.0f32;
        let mut line = String::new();
        for (a, row) in angles.iter().zip(rows.as_array().unwrap()) {
            let r = nums(row);
            // Linear between the 10 nm samples, held beyond them.
            let s = |l: f64| {
                let t = ((l - lambda[0]) / 10.0).clamp(0.0, (lambda.len() - 1) as f64);
                let i = (t as usize).min(lambda.len() - 2);
                r[i] + (r[i + 1] - r[i]) * (t - i as f64)
            };
            let spectral = reflectance_to_rgb(s);
            let rgb = fresnel_complex_rgb(a.to_radians().cos() as f32, eta, k);
            let d: Rgb = rgb - spectral;
            worst = worst.max(d.abs().max_element());
            line += &format!("  {a:.0} deg: spectral {spectral:.3}, rgb {rgb:.3}");
        }
        eprintln!("{sym}: worst {worst:.3}{line}");
        worst_all = worst_all.max(worst);
        if sym == "Au" {
            au = worst;
        }
    }
    eprintln!("worst channel difference over all metals and angles: {worst_all:.3}");
    // Measured: gold 0.027, the worst of all 0.061 (tungsten, W, in red at normal
    // incidence: RGB indices make the grey metals redder than their spectra; at 80 degrees
    // every metal is within 0.013).
    assert!(au < 0.04, "gold {au}");
    assert!(worst_all < 0.08, "worst {worst_all}");
}
