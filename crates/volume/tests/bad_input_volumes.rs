//! Every malformed volume file (`volume-*`) in `tests/bad-input/` is refused by
//! `load_volume`, quickly and without allocating for what the header claims, with one line
//! naming the file and saying what is wrong.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use prism_volume::{RawHint, load_volume};

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

/// Words the message must contain, per file.
fn expected(name: &str) -> &'static [&'static str] {
    match name {
        "volume-raw-truncated_16x16x16_uint8.raw" => {
            &["truncated", "16x16x16 uint8 needs 4096 bytes", "only 1000"]
        }
        "volume-raw-too-long_4x4x4_uint16.raw" => &["needs 128 bytes but 130", "2 too many"],
        "volume-raw-no-dimensions.raw" => &["cannot tell the dimensions"],
        "volume-raw-unknown-type_4x4x4_complex64.raw" => &["type 'complex64'", "not a supported sample type"],
        "volume-raw-absurd_1000000x1000000x1000000_uint8.raw" => {
            &["1000000x1000000x1000000", "over the limit"]
        }
        "volume-nrrd-absurd-sizes.nrrd" => &["1000000x1000000x1000000", "over the limit"],
        "volume-nrrd-lying-sizes.nrrd" => &["truncated", "64x64x64 uint8 needs 262144 bytes", "only 100"],
        "volume-nrrd-zero-size.nrrd" => &["4x0x4", "at least 1"],
        "volume-nrrd-unknown-type.nrrd" => &["line 2", "type 'quaternion' is not a NRRD type"],
        "volume-nrrd-missing-data-file.nhdr" => &["volume-nrrd-nowhere.raw", "No such file"],
        "volume-nrrd-truncated-gzip.nrrd" => &["gzip data is corrupt or truncated"],
        "volume-nrrd-gzip-size-claim.nrrd" => {
            &["bytes of gzip data cannot decompress to the 4000000000 bytes"]
        }
        "volume-nrrd-bad-magic.nrrd" => &["not a NRRD file", "NRRX0004"],
        "volume-nrrd-absurd-file-pattern.nhdr" => &["line 6", "1000000000000 file names"],
        "volume-mhd-missing-data-file.mhd" => &["volume-mhd-nowhere.raw", "No such file"],
        "volume-mhd-unknown-type.mhd" => &["line 5", "MET_COMPLEX"],
        "volume-mha-truncated-zlib.mha" => &["zlib data is corrupt or truncated"],
        "volume-nifti-bad-sizeof-hdr.nii" => &["not a NIfTI-1 file", "sizeof_hdr is 123"],
        "volume-nifti-lying-dims.nii" => {
            &["truncated", "1000x1000x1000 int16 needs 2000000000 bytes", "only 400"]
        }
        "volume-nifti-truncated.nii.gz" => &["gzip data is corrupt or truncated"],
        "volume-nifti-unsupported-datatype.nii" => &["not supported", "datatype 32 (complex64)"],
        "volume-vtk-lying-point-data.vtk" => &["POINT_DATA 999 does not match DIMENSIONS 4x4x4"],
        "volume-vtk-truncated-binary.vtk" => &["truncated", "16x16x16 uint8 needs 4096 bytes", "only 100"],
        "volume-vtk-unstructured-grid.vtk" => &["not supported", "UNSTRUCTURED_GRID"],
        "volume-vtk-bad-ascii-value.vtk" => &["value 4 of 8, 'zork'"],
        "volume-dicom-jpeg-compressed.dcm" => &["1.2.840.10008.1.2.4.70", "JPEG lossless", "cannot decode"],
        "volume-dicom-jpeg-lossless-garbage.dcm" => &["1.2.840.10008.1.2.4.70", "cannot decode"],
        "volume-dicom-rle-truncated.dcm" => &["RLE lossless (1.2.840.10008.1.2.5)"],
        "volume-dicom-rle-short-segment.dcm" => &["RLE lossless (1.2.840.10008.1.2.5)", "cannot decode"],
        "volume-dicom-j2k-truncated.dcm" => &["JPEG 2000 lossless (1.2.840.10008.1.2.4.90)"],
        "volume-dicom-truncated-pixel-data.dcm" => &["truncated", "(7FE0,0010)", "claims 32768 bytes"],
        "volume-dicom-not-dicom.dcm" => &["not a DICOM file"],
        "volume-unknown-extension.xyz" => &["unknown volume extension '.xyz'"],
        other => panic!("no expectation for {other}: add one"),
    }
}

#[test]
fn every_bad_volume_is_refused_with_a_one_line_error_naming_the_file() {
    let readme = std::fs::read_to_string(corpus().join("README.md")).unwrap_or_default();
    let mut names: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("volume-"))
        .collect();
    names.sort();
    for name in &names {
        let path = corpus().join(name);
        let t = Instant::now();
        let err = match load_volume(&path, &RawHint::default()) {
            Ok(v) => panic!("{name} was accepted as {:?} {}", v.dims(), v.scalar_type()),
            Err(e) => e.to_string(),
        };
        let dt = t.elapsed();
        eprintln!("{err}");
        assert!(dt < Duration::from_millis(500), "{name} took {dt:?}");
        assert!(err.contains(name.as_str()), "{name}: message does not name the file: {err}");
        assert!(!err.contains('\n') && !err.contains('\r'), "{name}: message is not one line: {err:?}");
        assert!(err.len() < 400, "{name}: message too long: {err}");
        for want in expected(name) {
            assert!(err.contains(want), "{name}: message lacks '{want}': {err}");
        }
        assert!(readme.contains(&format!("| {name} |")), "{name} has no row in tests/bad-input/README.md");
    }
    assert!(names.len() >= 12, "only {} volume cases found", names.len());
}
