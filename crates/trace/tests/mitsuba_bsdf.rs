//! Prism's BSDFs against Mitsuba 3's, pointwise: `tests/peers/mitsuba_bsdf.json` holds
//! Mitsuba's `eval` and `pdf` at 2000 (wo, wi) pairs per material and parameter set, dumped by
//! `bench/mitsuba_bsdf_dump.py` (Mitsuba 3.9.1, `scalar_rgb`). Where both define the same
//! BSDF, Prism's f and pdf must agree within 1e-3 relative.

use glam::Vec3A;
use prism_core::Rgb;
use prism_trace::bsdf::{Bsdf, Ggx, Lobe, Plastic, PlasticTable};
use serde_json::Value;

fn rgb(v: &Value) -> Rgb {
    let a: Vec<f32> = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
    Rgb::new(a[0], a[1], a[2])
}

/// Prism's BSDF for a case, or `None` for models Prism has no exact counterpart of.
fn prism_bsdf(p: &Value) -> Option<Bsdf> {
    let f = |k: &str| p[k].as_f64().unwrap() as f32;
    let lobe = match p["model"].as_str().unwrap() {
        "diffuse" => Lobe::Diffuse { albedo: rgb(&p["reflectance"]) },
        "roughconductor" => Lobe::Conductor {
            eta: rgb(&p["eta"]),
            k: rgb(&p["k"]),
            ggx: Ggx::new(f("alpha_u"), f("alpha_v"), true),
            scale: rgb(&p["specular_reflectance"]),
        },
        "roughdielectric" => {
            assert_eq!(f("alpha_u"), f("alpha_v"));
            Lobe::RoughDielectric { eta: f("int_ior") / f("ext_ior"), alpha: f("alpha_u"), tint: Rgb::ONE }
        }
        model @ ("roughplastic" | "plastic") => {
            let eta = f("int_ior") / f("ext_ior");
            let alpha = (model == "roughplastic").then(|| {
                assert_eq!(f("alpha_u"), f("alpha_v"));
                f("alpha_u")
            });
            let ks =
                if p["specular_reflectance"].is_null() { Rgb::ONE } else { rgb(&p["specular_reflectance"]) };
            let nonlinear = p["nonlinear"].as_bool().unwrap();
            Lobe::Plastic(Plastic::new(rgb(&p["diffuse_reflectance"]), ks, eta, alpha, nonlinear))
        }
        _ => return None,
    };
    Some(Bsdf::new(&[lobe]))
}

/// Relative difference, against a floor of 1e-3 of the case's largest value (values that
/// small are float32 noise in Mitsuba's own sums).
fn rel(a: f32, b: f32, scale: f32) -> f32 {
    (a - b).abs() / b.abs().max(1e-3 * scale)
}

#[test]
fn bsdfs_match_mitsuba_3_pointwise() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers/mitsuba_bsdf.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut checked = 0;
    for case in doc["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let Some(bsdf) = prism_bsdf(&case["params"]) else {
            eprintln!("{name}: no Prism counterpart yet");
            continue;
        };
        let pairs: Vec<Vec<f32>> = case["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect())
            .collect();
        let f_scale = pairs.iter().map(|r| r[6].max(r[7]).max(r[8])).fold(0.0f32, f32::max);
        let p_scale = pairs.iter().map(|r| r[12]).fold(0.0f32, f32::max);
        let (mut worst_f, mut worst_p, mut over) = (0.0f32, 0.0f32, 0);
        for r in &pairs {
            let wo = Vec3A::new(r[0], r[1], r[2]);
            let wi = Vec3A::new(r[3], r[4], r[5]);
            let f = bsdf.eval(wo, wi);
            let pdf = bsdf.pdf(wo, wi);
            let ef = (0..3).map(|c| rel(f[c], r[6 + c], f_scale)).fold(0.0f32, f32::max);
            let ep = rel(pdf, r[12], p_scale);
            if ef > 1e-3 || ep > 1e-3 {
                over += 1;
                if over <= 3 {
                    eprintln!("{name}: wo {wo} wi {wi}: f {f} vs {:?}, pdf {pdf} vs {}", &r[6..9], r[12]);
                }
            }
            worst_f = worst_f.max(ef);
            worst_p = worst_p.max(ep);
        }
        eprintln!(
            "{name}: {} pairs, worst relative error f {worst_f:.2e}, pdf {worst_p:.2e}, {over} over 1e-3",
            pairs.len()
        );
        checked += 1;
        assert_eq!(over, 0, "{name}: {over} pairs differ by more than 1e-3");
    }
    assert!(checked >= 11, "only {checked} cases checked");
}

/// Prism's own tables for a rough plastic (computed by quadrature when the material is
/// built) against the constants recovered from Mitsuba's eval (T is the interface's
/// transmission albedo, (1 - F) G1 of the refracted direction over visible normals: Mitsuba
/// 3.9.1 tabulates that, not one minus the reflection albedo).
#[test]
fn rough_plastic_tables_match_mitsuba_3() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers/mitsuba_bsdf.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut checked = 0;
    for case in doc["cases"].as_array().unwrap() {
        let (p, mi) = (&case["params"], &case["mitsuba_internals"]);
        if p["model"] != "roughplastic" {
            continue;
        }
        let eta = (p["int_ior"].as_f64().unwrap() / p["ext_ior"].as_f64().unwrap()) as f32;
        let table = PlasticTable::new(p["alpha_u"].as_f64().unwrap() as f32, eta);
        let want: Vec<f32> = mi["external_transmittance"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let worst = (0..want.len()).map(|j| (table.t[j] - want[j]).abs()).fold(0.0f32, f32::max);
        let fdr = mi["internal_reflectance"].as_f64().unwrap() as f32;
        eprintln!(
            "{}: worst T error {worst:.2e}, internal reflectance {} vs {fdr}",
            case["name"], table.fdr_int
        );
        assert!(worst < 1e-4, "{}: T differs by {worst}", case["name"]);
        assert!((table.fdr_int - fdr).abs() < 1e-4, "{}: F_int {} vs {fdr}", case["name"], table.fdr_int);
        checked += 1;
    }
    assert_eq!(checked, 2);
}
