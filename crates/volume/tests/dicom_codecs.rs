//! DICOM through dicom-rs: one CT series stored in every transfer syntax there is an encoder
//! for (written by `tests/dicom/make_fixtures.py`) loads to the voxels of the uncompressed
//! copy: exactly for the lossless codecs, within a stated error for the lossy ones. Also
//! enhanced multi-frame objects, series selection and refusals.

use std::path::{Path, PathBuf};

use prism_volume::formats::dicom::{list_dicom_series, read_dicom_frames, read_dicom_series};
use prism_volume::formats::dicom_codec::DECODED_SYNTAXES;
use prism_volume::{AnyVolume, RawHint, ScalarType, load_volume};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/dicom").join(name)
}

fn load(name: &str) -> AnyVolume {
    load_volume(&fixture(name), &RawHint::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Voxels as f32, and the geometry.
fn voxels(v: &AnyVolume) -> Vec<f32> {
    let n = v.dims().iter().product::<usize>();
    (0..n)
        .map(|i| {
            let [nx, ny, _] = v.dims();
            v.get_f32(i % nx, (i / nx) % ny, i / (nx * ny))
        })
        .collect()
}

fn max_diff(a: &AnyVolume, b: &AnyVolume) -> f32 {
    assert_eq!(a.dims(), b.dims());
    assert!((a.spacing() - b.spacing()).length() < 1e-5, "{} vs {}", a.spacing(), b.spacing());
    assert!((a.origin() - b.origin()).length() < 1e-4, "{} vs {}", a.origin(), b.origin());
    voxels(a).iter().zip(voxels(b)).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn the_reference_series_reads_in_position_order_as_hounsfield_units() {
    let v = load("plain");
    assert_eq!(v.dims(), [64, 64, 4]);
    assert_eq!(v.scalar_type(), ScalarType::I16);
    assert!((v.spacing() - glam::Vec3::new(0.5, 0.75, 2.5)).length() < 1e-6);
    assert!((v.origin() - glam::Vec3::new(-20.0, -30.0, 10.0)).length() < 1e-6);
    // Slice k pixel (x, y): (x 37 + y 11 + 311 k) % 4096 + (x y + 5 k) % 17, clipped, - 1024.
    for (x, y, k) in [(0, 0, 0), (5, 7, 1), (63, 63, 3), (10, 40, 2)] {
        let s = ((x * 37 + y * 11 + k * 311) % 4096 + (x * y + 5 * k) % 17).min(4095) as f32;
        assert_eq!(v.get_f32(x, y, k), s - 1024.0, "({x}, {y}, {k})");
    }
}

#[test]
fn lossless_syntaxes_load_to_identical_voxels() {
    let plain = load("plain");
    for (dir, uid) in [
        ("rle", "1.2.840.10008.1.2.5"),
        ("jpegll", "1.2.840.10008.1.2.4.70"),
        ("jpegll57", "1.2.840.10008.1.2.4.57"),
        ("j2k", "1.2.840.10008.1.2.4.90"),
        ("deflate", "1.2.840.10008.1.2.1.99"),
        ("bigendian", "1.2.840.10008.1.2.2"),
    ] {
        let frames = read_dicom_frames(&fixture(dir).join("IM00.dcm")).unwrap();
        assert_eq!(frames[0].transfer_syntax, uid, "{dir}");
        let v = load(dir);
        assert_eq!(v.scalar_type(), ScalarType::I16, "{dir}");
        assert_eq!(max_diff(&v, &plain), 0.0, "{dir} ({uid}) differs from the uncompressed series");
    }
    // Signed 16-bit samples through RLE.
    assert_eq!(max_diff(&load("signed_rle"), &load("signed_plain")), 0.0);
}

#[test]
fn lossy_syntaxes_load_within_their_error() {
    // JPEG 2000 at 8:1 on 12-bit data; baseline JPEG quality 95 on 8-bit data.
    let e = max_diff(&load("j2k_lossy"), &load("plain"));
    eprintln!("JPEG 2000 lossy: max error {e} HU");
    assert!(e > 0.0 && e <= 32.0, "JPEG 2000 lossy error {e}");
    let e = max_diff(&load("jpeg8"), &load("plain8"));
    eprintln!("JPEG baseline: max error {e}");
    assert!(e <= 8.0, "JPEG baseline error {e}");
}

#[test]
fn every_decoded_syntax_has_a_test_file() {
    let dirs = ["rle", "jpegll", "jpegll57", "j2k", "j2k_lossy", "deflate", "bigendian", "jpeg8"];
    let mut seen = Vec::new();
    for d in dirs {
        seen.push(read_dicom_frames(&fixture(d).join("IM00.dcm")).unwrap()[0].transfer_syntax.clone());
    }
    for (uid, name) in DECODED_SYNTAXES {
        assert!(seen.iter().any(|s| s == uid), "{uid} ({name}) is claimed but has no test file");
    }
}

#[test]
fn enhanced_multi_frame_objects_are_sorted_and_rescaled_per_frame() {
    let plain = load("plain");
    for name in ["enhanced_plain.dcm", "enhanced_rle.dcm"] {
        let frames = read_dicom_frames(&fixture(name)).unwrap();
        assert_eq!(frames.len(), 4, "{name}");
        assert_eq!(frames[1].frame, Some(2));
        let v = load(name);
        assert_eq!(max_diff(&v, &plain), 0.0, "{name}");
    }
}

#[test]
fn several_series_need_one_chosen() {
    let dir = fixture("two_series");
    let e = read_dicom_series(&dir).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(!e.contains('\n'));
    for want in ["2 series", "--series", "1.2.826.0.1.3680043.8.498.24.7", "1.2.826.0.1.3680043.8.498.24.8"] {
        assert!(e.contains(want), "{want} not in: {e}");
    }
    let list = list_dicom_series(&dir).unwrap();
    assert_eq!(list.len(), 2);
    assert_eq!((list[0].slices, list[1].slices), (2, 2));
    let hint = RawHint { series: Some("1.2.826.0.1.3680043.8.498.24.8".into()), ..RawHint::default() };
    let v = load_volume(&dir, &hint).unwrap();
    assert_eq!(v.dims(), [64, 64, 2]);
    let hint = RawHint { series: Some("9.9".into()), ..RawHint::default() };
    let e = load_volume(&dir, &hint).unwrap_err().to_string();
    assert!(e.contains("no series 9.9") && e.contains(".24.7"), "{e}");
}

#[test]
fn jpeg_ls_is_refused_by_name() {
    let e = load_volume(&fixture("jls"), &RawHint::default()).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(
        e.contains("not supported") && e.contains("1.2.840.10008.1.2.4.80") && e.contains("CharLS"),
        "{e}"
    );
    assert!(e.contains(&Path::new("IM").display().to_string()), "{e}");
}
