//! DICOM: the real CT slice, and synthetic series made from its header by the test-only
//! writer (in a scratch folder under `target/`).

mod common;

use std::path::{Path, PathBuf};

use common::*;
use glam::Vec3;
use prism_core::test_data::data_file;
use prism_volume::formats::dicom::{read_dicom_series, read_dicom_slice};
use prism_volume::{AnyVolume, Classification, Histogram, RawHint, ScalarType, load_volume};

const CT: &str = "volumes/dicom/CT_small.dcm";

/// Slice `k`'s stored pixel `i`: distinct per slice and pixel, within 12 bits.
fn stored(k: usize, i: usize) -> i16 {
    ((i * 7 + k * 311) % 3000) as i16 - 200
}

struct SeriesOptions {
    slices: usize,
    z0: f64,
    dz: f64,
    implicit: bool,
    slope: &'static str,
    intercept: &'static str,
}

/// Writes a series made from the real slice's header in a shuffled file order; slice k
/// (in position order) is at z0 + k * dz with pixels `stored(k, i)`.
fn write_series(dir: &Path, template: &Path, o: &SeriesOptions) {
    let bytes = std::fs::read(template).unwrap();
    let (preamble, elements) = parse_dicom(&bytes);
    let n_pixels = 128 * 128;
    for k in 0..o.slices {
        let mut el = elements.clone();
        let pos = format!("-158.135803\\-179.035797\\{:.6}", o.z0 + k as f64 * o.dz);
        set_element(&mut el, 0x0020, 0x0032, *b"DS", text_value(b"DS", &pos));
        // The instance number runs backwards, so it cannot be what orders the slices.
        set_element(&mut el, 0x0020, 0x0013, *b"IS", text_value(b"IS", &(o.slices - k).to_string()));
        set_element(&mut el, 0x0028, 0x1053, *b"DS", text_value(b"DS", o.slope));
        set_element(&mut el, 0x0028, 0x1052, *b"DS", text_value(b"DS", o.intercept));
        if o.implicit {
            set_element(&mut el, 0x0002, 0x0010, *b"UI", text_value(b"UI", "1.2.840.10008.1.2"));
        }
        let px: Vec<u8> = (0..n_pixels).flat_map(|i| stored(k, i).to_le_bytes()).collect();
        set_element(&mut el, 0x7FE0, 0x0010, *b"OW", px);
        // File names in an order unrelated to position.
        let name = format!("IM{:04}.dcm", (k * 7 + 3) % 11 + 100 * (k % 2));
        write_dicom(&dir.join(name), &preamble, &el, o.implicit);
    }
    std::fs::write(dir.join("README.txt"), "not a DICOM file; skipped").unwrap();
}

fn template() -> Option<PathBuf> {
    data_file(CT)
}

#[test]
fn the_real_slice_reads_as_hounsfield_units() {
    let Some(path) = template() else { return };
    let s = read_dicom_slice(&path).unwrap();
    assert_eq!((s.rows, s.columns, s.bits_allocated, s.signed), (128, 128, 16, true));
    assert_eq!((s.slope, s.intercept), (1.0, -1024.0));
    let v = load_volume(&path, &RawHint::default()).unwrap();
    assert_eq!(v.dims(), [128, 128, 1]);
    assert_eq!(v.scalar_type(), ScalarType::I16);
    let vol = v.as_i16().unwrap();
    for i in [0, 1, 500, 128 * 64 + 64, 128 * 128 - 1] {
        assert_eq!(vol.as_slice()[i] as i32, s.stored(i) - 1024, "pixel {i}");
    }
    let (lo, hi) = v.value_range();
    eprintln!("CT_small.dcm: HU {lo}..{hi}, spacing {}, origin {}", v.spacing(), v.origin());
    assert!(lo >= -1100.0 && hi <= 3100.0 && hi - lo > 500.0, "HU range {lo}..{hi}");
    assert!((v.spacing() - Vec3::new(0.661468, 0.661468, 5.0)).length() < 1e-5);
    assert!((v.origin() - Vec3::new(-158.1358, -179.0358, -75.7)).length() < 1e-3);
    // The CT preset finds soft tissue and bone in a slice through a body.
    let h = Histogram::new(&v, 256);
    let c = Classification::ct_hounsfield();
    let mut per = vec![0u64; c.materials.len()];
    for (i, &n) in h.counts().iter().enumerate() {
        if let Some(m) = c.classify(h.bin_center(i)) {
            per[m] += n;
        }
    }
    eprintln!("CT_small.dcm voxels per CT material (air, fat, soft tissue, bone): {per:?}");
    assert!(per[2] > 1000, "soft tissue: {per:?}");
}

#[test]
fn a_series_is_ordered_by_position_and_rescaled() {
    let Some(t) = template() else { return };
    for implicit in [false, true] {
        let dir = scratch(&format!("dicom-series-{implicit}"));
        let o = SeriesOptions { slices: 6, z0: -75.7, dz: 2.5, implicit, slope: "1", intercept: "-1024" };
        write_series(&dir, &t, &o);
        let v = load_volume(&dir, &RawHint::default()).unwrap();
        assert_eq!(v.dims(), [128, 128, 6]);
        let AnyVolume::I16(vol) = &v else { panic!("integer rescale gives i16, got {}", v.scalar_type()) };
        for k in 0..6 {
            for i in [0, 129, 9999, 128 * 128 - 1] {
                assert_eq!(
                    vol.get(i % 128, i / 128, k),
                    stored(k, i) - 1024,
                    "slice {k} pixel {i} (implicit {implicit})"
                );
            }
        }
        assert!((v.spacing() - Vec3::new(0.661468, 0.661468, 2.5)).length() < 1e-4, "{}", v.spacing());
        assert!((v.origin().z - -75.7).abs() < 1e-4);
        assert_eq!(v.direction(), glam::Mat3::IDENTITY);
    }
}

#[test]
fn descending_positions_and_fractional_rescale_give_floats_in_order() {
    let Some(t) = template() else { return };
    let dir = scratch("dicom-float");
    let o = SeriesOptions {
        slices: 4,
        z0: 10.0,
        dz: -1.25,
        implicit: false,
        slope: "0.5",
        intercept: "-1000.25",
    };
    write_series(&dir, &t, &o);
    let v = read_dicom_series(&dir).unwrap();
    let AnyVolume::F32(vol) = &v else { panic!("a fractional rescale gives f32") };
    // Sorted by ascending z: the last written slice (z = 6.25) comes first.
    for (z, k) in [(0, 3), (1, 2), (2, 1), (3, 0)] {
        for i in [0, 4242] {
            let want = stored(k, i) as f32 * 0.5 - 1000.25;
            assert_eq!(vol.get(i % 128, i / 128, z), want, "volume slice {z} is written slice {k}");
        }
    }
    assert!((v.origin().z - 6.25).abs() < 1e-4);
    assert!((v.spacing().z - 1.25).abs() < 1e-4);
}

#[test]
fn bad_series_are_refused_with_clear_messages() {
    let Some(t) = template() else { return };
    // Uneven spacing.
    let dir = scratch("dicom-uneven");
    write_series(
        &dir,
        &t,
        &SeriesOptions { slices: 3, z0: 0.0, dz: 2.0, implicit: false, slope: "1", intercept: "0" },
    );
    let bytes = std::fs::read(&t).unwrap();
    let (pre, mut el) = parse_dicom(&bytes);
    set_element(&mut el, 0x0020, 0x0032, *b"DS", text_value(b"DS", "-158.135803\\-179.035797\\9.0"));
    write_dicom(&dir.join("extra.dcm"), &pre, &el, false);
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    assert!(e.contains("not evenly spaced"), "{e}");
    assert!(!e.contains('\n'));

    // Two slices at one position.
    let dir = scratch("dicom-duplicate");
    write_dicom(&dir.join("a.dcm"), &pre, &el, false);
    write_dicom(&dir.join("b.dcm"), &pre, &el, false);
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    assert!(e.contains("same position"), "{e}");

    // A compressed transfer syntax whose pixel data is not compressed.
    let dir = scratch("dicom-jpeg");
    let mut jpeg = el.clone();
    set_element(&mut jpeg, 0x0002, 0x0010, *b"UI", text_value(b"UI", "1.2.840.10008.1.2.4.70"));
    write_dicom(&dir.join("j.dcm"), &pre, &jpeg, false);
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    assert!(e.contains("j.dcm") && e.contains("JPEG lossless") && e.contains("cannot decode"), "{e}");

    // A transfer syntax with no pure-Rust decoder.
    let dir = scratch("dicom-jpeg-ls");
    let mut jls = el.clone();
    set_element(&mut jls, 0x0002, 0x0010, *b"UI", text_value(b"UI", "1.2.840.10008.1.2.4.81"));
    write_dicom(&dir.join("j.dcm"), &pre, &jls, false);
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    assert!(e.contains("j.dcm") && e.contains("JPEG-LS") && e.contains("not supported"), "{e}");

    // No slices at all.
    let dir = scratch("dicom-empty");
    std::fs::write(dir.join("notes.txt"), "nothing here").unwrap();
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    assert!(e.contains("no DICOM slices"), "{e}");
}
