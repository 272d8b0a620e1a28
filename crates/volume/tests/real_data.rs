//! Every volume under `../shared/data/volumes` loads with the dimensions, type and spacing
//! that `SOURCES.md` gives and a plausible value range. Skips (with a message) when the
//! data folder is absent.

mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use prism_core::test_data::{data_dir, data_file};
use prism_volume::{AnyVolume, Classification, Histogram, PeakOptions, RawHint, ScalarType, load_volume};

struct Case {
    rel: &'static str,
    dims: [usize; 3],
    scalar: ScalarType,
    spacing: [f32; 3],
    /// The exact value range, when SOURCES.md states it.
    range: Option<(f32, f32)>,
}

const fn case(rel: &'static str, dims: [usize; 3], scalar: ScalarType, spacing: [f32; 3]) -> Case {
    Case { rel, dims, scalar, spacing, range: None }
}

const CASES: &[Case] = &[
    case("volumes/engine_256x256x128_uint8.raw", [256, 256, 128], ScalarType::U8, [1.0, 1.0, 1.0]),
    case("volumes/fuel_64x64x64_uint8.raw", [64, 64, 64], ScalarType::U8, [1.0, 1.0, 1.0]),
    case("volumes/tooth_103x94x161_uint8.raw", [103, 94, 161], ScalarType::U8, [1.0, 1.0, 1.0]),
    case("volumes/neghip_64x64x64_uint8.raw", [64, 64, 64], ScalarType::U8, [1.0, 1.0, 1.0]),
    Case {
        range: Some((0.0, 3926.0)),
        ..case("volumes/vtk_headsq_quarter/quarter.nhdr", [64, 64, 93], ScalarType::I16, [3.2, 3.2, 1.5])
    },
    case("volumes/HeadMRVolume/HeadMRVolume.mhd", [48, 62, 42], ScalarType::U8, [4.0, 4.0, 4.0]),
    case("volumes/ironProt.vtk", [68, 68, 68], ScalarType::U8, [1.0, 1.0, 1.0]),
    case("volumes/avg152T1_RL_nifti.nii.gz", [91, 109, 91], ScalarType::U8, [2.0, 2.0, 2.0]),
    Case {
        range: Some((0.0, 29.0)),
        ..case("volumes/frogtissue/frogtissue.mhd", [500, 470, 136], ScalarType::U8, [1.0, 1.0, 1.5])
    },
    case("volumes/niivue/FLAIR.nrrd", [124, 160, 140], ScalarType::U8, [1.0, 1.0, 1.0]),
    case("volumes/niivue/mha.mha", [64, 64, 37], ScalarType::I16, [3.4375, 3.4375, 3.8]),
    Case {
        range: Some((0.0, 1570.0)),
        ..case(
            "volumes/niivue/MNI152_2009_template.nii.gz",
            [193, 229, 193],
            ScalarType::I16,
            [1.0, 1.0, 1.0],
        )
    },
    case("volumes/dicom/CT_small.dcm", [128, 128, 1], ScalarType::I16, [0.661468, 0.661468, 5.0]),
];

/// Files that are read through another file (detached data).
fn is_companion(rel: &str) -> bool {
    rel.ends_with("HeadMRVolume.raw")
        || rel.ends_with("frogtissue.zraw")
        || rel.split('/').next_back().is_some_and(|n| {
            n.strip_prefix("quarter.").is_some_and(|k| k.parse::<u32>().is_ok_and(|k| (1..=93).contains(&k)))
        })
}

fn files_under(dir: &Path, root: &Path, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, root, out);
        } else {
            out.push(p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/"));
        }
    }
}

fn load(rel: &str) -> Option<(PathBuf, AnyVolume, f64)> {
    let path = data_file(rel)?;
    let t = Instant::now();
    let v = load_volume(&path, &RawHint::default()).unwrap_or_else(|e| panic!("{rel}: {e}"));
    Some((path, v, t.elapsed().as_secs_f64() * 1e3))
}

#[test]
fn every_volume_in_the_data_folder_loads_as_documented() {
    let Some(root) = data_dir() else {
        eprintln!("skipped: test data folder not found (set PRISM_DATA)");
        return;
    };
    let mut all = Vec::new();
    files_under(&root.join("volumes"), &root, &mut all);
    all.sort();
    for rel in &all {
        assert!(
            CASES.iter().any(|c| c.rel == rel) || is_companion(rel),
            "{rel} is in the data folder but no test loads it"
        );
    }
    for c in CASES {
        let Some((_, v, ms)) = load(c.rel) else { continue };
        let (lo, hi) = v.value_range();
        eprintln!(
            "{}: {:?} {} range {lo}..{hi}, spacing {}, {}, loaded in {ms:.1} ms",
            c.rel,
            v.dims(),
            v.scalar_type(),
            v.spacing(),
            if v.is_mapped() { "memory-mapped" } else { "in memory" }
        );
        assert_eq!(v.dims(), c.dims, "{}: dims", c.rel);
        assert_eq!(v.scalar_type(), c.scalar, "{}: type", c.rel);
        assert!((v.spacing() - Vec3::from(c.spacing)).length() < 1e-4, "{}: spacing {}", c.rel, v.spacing());
        match c.range {
            Some(r) => assert_eq!((lo, hi), r, "{}: value range", c.rel),
            None => {
                assert!(hi > lo, "{}: constant volume", c.rel);
                if c.scalar == ScalarType::U8 {
                    assert!(lo <= 20.0 && hi >= 100.0, "{}: range {lo}..{hi}", c.rel);
                } else {
                    assert!(
                        lo >= -4096.0 && hi <= 32767.0 && hi - lo >= 255.0,
                        "{}: range {lo}..{hi}",
                        c.rel
                    );
                }
            }
        }
        // Not noise: neighbouring samples are much closer than random pairs would be.
        let vol = v.to_f32();
        let s = vol.as_slice();
        let step = (s.len() / 20_000).max(1);
        let (mut near, mut far, mut n) = (0.0f64, 0.0f64, 0);
        for i in (0..s.len() - 1).step_by(step) {
            let j = (i * 7919 + 104_729) % s.len();
            near += (s[i] - s[i + 1]).abs() as f64;
            far += (s[i] - s[j]).abs() as f64;
            n += 1;
        }
        assert!(
            near < 0.5 * far,
            "{}: neighbours differ by {:.2} on average, random pairs by {:.2}",
            c.rel,
            near / n as f64,
            far / n as f64
        );
    }
}

#[test]
fn the_large_raw_file_is_memory_mapped() {
    let Some((_, v, ms)) = load("volumes/engine_256x256x128_uint8.raw") else { return };
    assert!(v.is_mapped(), "the 8 MiB engine is mapped, not read");
    assert_eq!(v.heap_bytes(), 0);
    assert_eq!(v.data_bytes(), 256 * 256 * 128);
    eprintln!("engine mapped in {ms:.2} ms");
}

#[test]
fn the_frog_labels_are_26_distinct_values() {
    let Some((_, v, _)) = load("volumes/frogtissue/frogtissue.mhd") else { return };
    let mut seen = [false; 256];
    for &s in v.as_u8().unwrap().as_slice() {
        seen[s as usize] = true;
    }
    assert_eq!(seen.iter().filter(|&&b| b).count(), 26);
}

#[test]
fn the_big_endian_nifti_has_its_mni_geometry() {
    let Some((_, v, _)) = load("volumes/avg152T1_RL_nifti.nii.gz") else { return };
    // sform: 2 mm voxels, the MNI origin (0, 0, 0) inside the volume.
    let vol = v.as_u8().unwrap();
    let centre = vol.world_to_voxel(Vec3::ZERO);
    for i in 0..3 {
        assert!(centre[i] > 0.0 && centre[i] < v.dims()[i] as f32, "MNI origin at voxel {centre}");
    }
}

#[test]
fn the_engine_ct_histogram_has_at_least_two_peaks() {
    let Some((_, v, _)) = load("volumes/engine_256x256x128_uint8.raw") else { return };
    let h = Histogram::new(&v, 256);
    let opts = PeakOptions::default();
    let peaks = h.peaks(&opts);
    let bounds = h.boundaries(&peaks, &opts);
    eprintln!(
        "engine peaks: {:?}; boundaries {bounds:?}",
        peaks.iter().map(|p| (p.value, p.count, (p.prominence * 100.0).round() / 100.0)).collect::<Vec<_>>()
    );
    assert!(peaks.len() >= 2, "only {} peaks", peaks.len());
    assert!(peaks[0].value < 40.0, "the air peak is at the low end: {}", peaks[0].value);
    assert!(peaks.last().unwrap().value > 100.0, "a metal peak is high: {}", peaks.last().unwrap().value);
    let c = Classification::automatic(&h, &opts);
    assert_eq!(c.materials.len(), peaks.len());
    assert_eq!(c.classify(0.0), Some(0));
    assert_eq!(c.classify(255.0), Some(peaks.len() - 1));
    let out = common::scratch("engine-histogram").join("engine_histogram.png");
    h.draw_png(&out, 512, 200).unwrap();
    eprintln!("engine histogram drawn to {}", out.display());
}

#[test]
fn mri_histograms_have_a_background_and_a_tissue_peak() {
    let dir = common::scratch("mri-histograms");
    for rel in ["volumes/vtk_headsq_quarter/quarter.nhdr", "volumes/niivue/MNI152_2009_template.nii.gz"] {
        let Some((_, v, _)) = load(rel) else { continue };
        let h = Histogram::new(&v, 256);
        let peaks = h.peaks(&PeakOptions::default());
        eprintln!("{rel}: peaks at {:?}", peaks.iter().map(|p| p.value).collect::<Vec<_>>());
        assert!(peaks.len() >= 2, "{rel}: {} peaks", peaks.len());
        let out = dir.join(format!("{}.png", rel.replace('/', "_")));
        h.draw_png(&out, 400, 160).unwrap();
    }
}
