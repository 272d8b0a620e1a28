//! Volumes written by the test-only writers read back exactly: samples, type, geometry.

mod common;

use common::*;
use glam::{Mat3, Vec3};
use prism_volume::formats::{metaimage, nifti, nrrd, raw, vtk};
use prism_volume::{AnyVolume, Endian, RawHint, Sample, ScalarType, Volume, load_volume};

fn u8_volume() -> Volume<u8> {
    Volume::from_fn([7, 5, 4], |x, y, z| (x * 31 + y * 7 + z * 50) as u8)
}

fn i16_volume() -> Volume<i16> {
    Volume::from_fn([6, 5, 3], |x, y, z| (x as i16 * 1000 - y as i16 * 700 + z as i16 * 3) - 1024)
}

fn u16_volume() -> Volume<u16> {
    Volume::from_fn([5, 4, 3], |x, y, z| (x * 13000 + y * 97 + z) as u16)
}

fn f32_volume() -> Volume<f32> {
    Volume::from_fn([4, 3, 5], |x, y, z| x as f32 * 0.5 - y as f32 * 1e3 + z as f32 * 1e-3)
}

fn geometry<T: Sample>(v: Volume<T>) -> Volume<T> {
    v.with_spacing(Vec3::new(0.5, 2.0, 3.25)).with_origin(Vec3::new(-10.0, 20.5, 3.0))
}

fn assert_same<T: Sample + PartialEq>(got: &Volume<T>, want: &Volume<T>, what: &str) {
    assert_eq!(got.dims(), want.dims(), "{what}: dims");
    assert!(got.as_slice() == want.as_slice(), "{what}: samples differ");
}

fn assert_geometry(got: &AnyVolume, spacing: Vec3, origin: Vec3, what: &str) {
    assert!((got.spacing() - spacing).length() < 1e-5, "{what}: spacing {} vs {spacing}", got.spacing());
    assert!((got.origin() - origin).length() < 1e-4, "{what}: origin {} vs {origin}", got.origin());
}

macro_rules! check_any {
    ($got:expr, $want:expr, $what:expr) => {{
        let got: AnyVolume = $got;
        let want = $want;
        match (&got, want.scalar_type()) {
            (AnyVolume::U8(g), ScalarType::U8) => assert_same(g, want.as_u8().unwrap(), $what),
            (AnyVolume::U16(g), ScalarType::U16) => assert_same(g, want.as_u16().unwrap(), $what),
            (AnyVolume::I16(g), ScalarType::I16) => assert_same(g, want.as_i16().unwrap(), $what),
            (AnyVolume::F32(g), ScalarType::F32) => assert_same(g, want.as_f32().unwrap(), $what),
            (g, t) => panic!("{}: read {} but wrote {t}", $what, g.scalar_type()),
        }
        got
    }};
}

fn all_types() -> Vec<AnyVolume> {
    vec![
        geometry(u8_volume()).into_any(),
        geometry(u16_volume()).into_any(),
        geometry(i16_volume()).into_any(),
        geometry(f32_volume()).into_any(),
    ]
}

macro_rules! each_volume {
    ($any:expr, $v:ident => $body:expr) => {
        match $any {
            AnyVolume::U8($v) => $body,
            AnyVolume::U16($v) => $body,
            AnyVolume::I16($v) => $body,
            AnyVolume::F32($v) => $body,
        }
    };
}

#[test]
fn raw_round_trips_in_every_type_and_byte_order() {
    let dir = scratch("raw");
    for want in all_types() {
        for endian in [Endian::Little, Endian::Big] {
            for header in [0usize, 3] {
                let t = want.scalar_type();
                let [x, y, z] = want.dims();
                let path = dir.join(format!("v_{x}x{y}x{z}_{t}_{endian}_{header}.raw"));
                each_volume!(&want, v => write_raw(&path, v, endian, header));
                let hint = RawHint { endian, header_bytes: header as u64, ..RawHint::default() }
                    .with_spacing(want.spacing());
                let what = format!("{}", path.display());
                let got = check_any!(load_volume(&path, &hint).unwrap(), &want, &what);
                assert_geometry(&got, want.spacing(), Vec3::ZERO, &what);
                // Explicit dims and type override the name.
                let other = dir.join(format!("plain_{t}_{endian}_{header}.bin"));
                std::fs::copy(&path, &other).unwrap();
                let hint = RawHint::new(want.dims(), t).with_endian(endian).with_header_bytes(header as u64);
                check_any!(raw::read_raw(&other, &hint).unwrap(), &want, &what);
            }
        }
    }
}

#[test]
fn raw_gzip_round_trips() {
    let dir = scratch("raw-gz");
    let want = i16_volume();
    let path = dir.join("ct_6x5x3_int16.raw.gz");
    std::fs::write(&path, gzip(&sample_bytes(&want, Endian::Little))).unwrap();
    let got = load_volume(&path, &RawHint::default()).unwrap();
    assert_same(got.as_i16().unwrap(), &want, "raw.gz");
}

#[test]
fn raw_size_must_match_exactly() {
    let dir = scratch("raw-size");
    let path = dir.join("v_7x5x4_uint8.raw");
    let mut b = sample_bytes(&u8_volume(), Endian::Little);
    b.push(0);
    std::fs::write(&path, &b).unwrap();
    let e = load_volume(&path, &RawHint::default()).unwrap_err().to_string();
    assert!(e.contains("7x5x4 uint8 needs 140 bytes but 141 are there (1 too many)"), "{e}");
    b.truncate(100);
    std::fs::write(&path, &b).unwrap();
    let e = load_volume(&path, &RawHint::default()).unwrap_err().to_string();
    assert!(e.contains("truncated") && e.contains("only 100"), "{e}");
}

#[test]
fn large_raw_files_are_memory_mapped_when_aligned_and_native() {
    let dir = scratch("mmap");
    // 1.5 MiB of u16: over the mapping threshold.
    let want = Volume::from_fn([128, 96, 64], |x, y, z| (x + 128 * y + 7 * z) as u16);
    let path = dir.join("big_128x96x64_uint16.raw");
    write_raw(&path, &want, Endian::NATIVE, 0);
    let got = load_volume(&path, &RawHint::default()).unwrap();
    assert!(got.is_mapped(), "an aligned native file is mapped");
    assert_eq!(got.heap_bytes(), 0);
    assert_same(got.as_u16().unwrap(), &want, "mapped");
    // Sampling works on mapped samples.
    let p = Vec3::new(10.5, 3.25, 7.0);
    assert!((got.sample_trilinear(p) - (10.5 + 128.0 * 3.25 + 49.0)).abs() < 1e-2);
    // A clone shares the map; into_owned copies.
    let owned = got.as_u16().unwrap().clone().into_owned();
    assert!(!owned.is_mapped());
    assert_eq!(owned.heap_bytes(), want.data_bytes());
    assert_same(&owned, &want, "owned copy");

    // A 1-byte header misaligns u16 samples: read into memory instead, same values.
    let odd = dir.join("odd_128x96x64_uint16.raw");
    write_raw(&odd, &want, Endian::NATIVE, 1);
    let got = load_volume(&odd, &RawHint::default().with_header_bytes(1)).unwrap();
    assert!(!got.is_mapped(), "a misaligned offset is copied");
    assert_same(got.as_u16().unwrap(), &want, "misaligned");

    // The other byte order cannot be borrowed either.
    let swapped = dir.join("swapped_128x96x64_uint16.raw");
    let other = if Endian::NATIVE == Endian::Little { Endian::Big } else { Endian::Little };
    write_raw(&swapped, &want, other, 0);
    let got = load_volume(&swapped, &RawHint::default().with_endian(other)).unwrap();
    assert!(!got.is_mapped());
    assert_same(got.as_u16().unwrap(), &want, "swapped");

    // Small files are read.
    let small = dir.join("small_7x5x4_uint8.raw");
    write_raw(&small, &u8_volume(), Endian::Little, 0);
    assert!(!load_volume(&small, &RawHint::default()).unwrap().is_mapped());
}

#[test]
fn nrrd_round_trips_in_every_layout_and_encoding() {
    let dir = scratch("nrrd");
    let layouts = [NrrdLayout::Attached, NrrdLayout::Detached, NrrdLayout::Pattern, NrrdLayout::List];
    let mut n = 0;
    for want in all_types() {
        for layout in layouts {
            for (gz, ascii) in [(false, false), (true, false), (false, true)] {
                for endian in [Endian::Little, Endian::Big] {
                    for (line_skip, byte_skip) in [(0, 0), (2, 0), (0, 5)] {
                        if byte_skip > 0 && (gz || ascii) {
                            continue;
                        }
                        let o = NrrdOptions {
                            layout,
                            gzip: gz,
                            ascii,
                            endian,
                            directions: n % 2 == 0,
                            line_skip,
                            byte_skip,
                        };
                        let stem = format!("v{n}");
                        let path = each_volume!(&want, v => write_nrrd(&dir, &stem, v, &o));
                        let what = format!(
                            "{layout:?} gzip={gz} ascii={ascii} {endian} skip {line_skip}/{byte_skip}"
                        );
                        let got = check_any!(
                            nrrd::read_nrrd(&path).unwrap_or_else(|e| panic!("{what}: {e}")),
                            &want,
                            &what
                        );
                        let origin = if o.directions { want.origin() } else { Vec3::ZERO };
                        assert_geometry(&got, want.spacing(), origin, &what);
                        n += 1;
                    }
                }
            }
        }
    }
    assert!(n > 200, "{n} cases");
}

#[test]
fn nrrd_space_directions_give_spacing_and_direction() {
    let dir = scratch("nrrd-dirs");
    let rot = Mat3::from_rotation_z(0.4) * Mat3::from_rotation_x(-0.2);
    let want = geometry(u8_volume()).with_direction(rot);
    let path =
        write_nrrd(&dir, "oblique", &want, &NrrdOptions { directions: true, ..NrrdOptions::default() });
    let got = load_volume(&path, &RawHint::default()).unwrap();
    assert_geometry(&got, want.spacing, want.origin, "oblique");
    let d = got.direction();
    for i in 0..3 {
        assert!((d.col(i) - rot.col(i)).length() < 1e-5, "axis {i}: {} vs {}", d.col(i), rot.col(i));
    }
}

#[test]
fn nrrd_byte_skip_minus_one_reads_from_the_end() {
    let dir = scratch("nrrd-skip-end");
    let want = i16_volume();
    let mut data = vec![0x55; 17];
    data.extend(sample_bytes(&want, Endian::Big));
    std::fs::write(dir.join("v.dat"), data).unwrap();
    let h = "NRRD0005\ntype: int16\ndimension: 3\nsizes: 6 5 3\nencoding: raw\nendian: big\nbyte skip: -1\ndata file: v.dat\n";
    std::fs::write(dir.join("v.nhdr"), h).unwrap();
    let got = load_volume(&dir.join("v.nhdr"), &RawHint::default()).unwrap();
    assert_same(got.as_i16().unwrap(), &want, "byte skip -1");
}

#[test]
fn metaimage_round_trips() {
    let dir = scratch("mhd");
    let mut n = 0;
    for want in all_types() {
        for attached in [false, true] {
            for compressed in [false, true] {
                for endian in [Endian::Little, Endian::Big] {
                    let stem = format!("m{n}");
                    let want = match want.clone() {
                        AnyVolume::F32(v) => v.with_direction(Mat3::from_rotation_y(0.3)).into_any(),
                        other => other,
                    };
                    let path = each_volume!(&want, v => write_metaimage(&dir, &stem, v, attached, compressed, endian));
                    let what = format!(
                        "{} attached={attached} compressed={compressed} {endian}",
                        want.scalar_type()
                    );
                    let got = check_any!(
                        metaimage::read_metaimage(&path).unwrap_or_else(|e| panic!("{what}: {e}")),
                        &want,
                        &what
                    );
                    assert_geometry(&got, want.spacing(), want.origin(), &what);
                    assert!((got.direction() - want.direction()).abs_diff_eq(Mat3::ZERO, 1e-5), "{what}");
                    n += 1;
                }
            }
        }
    }
}

#[test]
fn nifti_round_trips_in_both_byte_orders_compressed_or_not() {
    let dir = scratch("nifti");
    for want in all_types() {
        for endian in [Endian::Little, Endian::Big] {
            for gz in [false, true] {
                let t = want.scalar_type();
                let path = dir.join(format!("n_{t}_{endian}.nii{}", if gz { ".gz" } else { "" }));
                each_volume!(&want, v => write_nifti(&path, v, endian, gz, 0.0, 0.0));
                let what = path.display().to_string();
                let got = check_any!(load_volume(&path, &RawHint::default()).unwrap(), &want, &what);
                assert_geometry(&got, want.spacing(), want.origin(), &what);
            }
        }
    }
}

#[test]
fn nifti_scaling_makes_floats() {
    let dir = scratch("nifti-scale");
    let stored = i16_volume();
    let path = dir.join("scaled.nii");
    write_nifti(&path, &stored, Endian::Little, false, 0.5, -100.0);
    let got = nifti::read_nifti(&path).unwrap();
    let f = got.as_f32().expect("scaled samples are f32");
    for (g, s) in f.as_slice().iter().zip(stored.as_slice()) {
        assert_eq!(*g, *s as f32 * 0.5 - 100.0);
    }
    // Slope 1, intercept 0 keeps the stored type.
    write_nifti(&path, &stored, Endian::Little, false, 1.0, 0.0);
    assert_eq!(nifti::read_nifti(&path).unwrap().scalar_type(), ScalarType::I16);
}

#[test]
fn vtk_round_trips_binary_and_ascii() {
    let dir = scratch("vtk");
    for want in all_types() {
        for binary in [true, false] {
            let path = dir.join(format!("v_{}_{binary}.vtk", want.scalar_type()));
            each_volume!(&want, v => write_vtk(&path, v, binary));
            let what = path.display().to_string();
            let got =
                check_any!(vtk::read_vtk(&path).unwrap_or_else(|e| panic!("{what}: {e}")), &want, &what);
            assert_geometry(&got, want.spacing(), want.origin(), &what);
        }
    }
}

#[test]
fn formats_are_told_by_contents_when_the_extension_says_nothing() {
    let dir = scratch("sniff");
    let want = u8_volume();
    let nrrd = write_nrrd(&dir, "a", &want, &NrrdOptions::default());
    let renamed = dir.join("a-volume");
    std::fs::rename(&nrrd, &renamed).unwrap();
    assert_same(load_volume(&renamed, &RawHint::default()).unwrap().as_u8().unwrap(), &want, "sniffed NRRD");
    let vtk_path = dir.join("b.data");
    write_vtk(&vtk_path, &want, true);
    assert_same(load_volume(&vtk_path, &RawHint::default()).unwrap().as_u8().unwrap(), &want, "sniffed VTK");
    let nii = dir.join("c.img");
    write_nifti(&nii, &want, Endian::Big, false, 0.0, 0.0);
    assert_same(load_volume(&nii, &RawHint::default()).unwrap().as_u8().unwrap(), &want, "sniffed NIfTI");
    // Unknown contents are raw only when the hint gives dimensions.
    let blob = dir.join("d.blob");
    write_raw(&blob, &want, Endian::Little, 0);
    assert!(
        load_volume(&blob, &RawHint::default()).unwrap_err().to_string().contains("unknown volume extension")
    );
    let got = load_volume(&blob, &RawHint::new([7, 5, 4], ScalarType::U8)).unwrap();
    assert_same(got.as_u8().unwrap(), &want, "raw by hint");
}

#[test]
fn nrrd_two_and_four_dimensional_arrays_and_crlf_headers() {
    let dir = scratch("nrrd-dims");
    let want = u8_volume();
    let data = sample_bytes(&want, Endian::Little);
    // 4-D with a leading axis of size 1, CR LF line ends.
    let mut b = b"NRRD0004\r\ntype: uint8\r\ndimension: 4\r\nsizes: 1 7 5 4\r\nspacings: nan 0.5 2 3\r\nencoding: raw\r\n\r\n"
        .to_vec();
    b.extend(&data);
    std::fs::write(dir.join("four.nrrd"), b).unwrap();
    let got = load_volume(&dir.join("four.nrrd"), &RawHint::default()).unwrap();
    assert_same(got.as_u8().unwrap(), &want, "4-D");
    assert_eq!(got.spacing(), Vec3::new(0.5, 2.0, 3.0));
    // 2-D: one slice.
    let mut b = b"NRRD0001\ntype: uchar\ndimension: 2\nsizes: 7 5\nencoding: raw\n\n".to_vec();
    b.extend(&data[..35]);
    std::fs::write(dir.join("two.nrrd"), b).unwrap();
    assert_eq!(load_volume(&dir.join("two.nrrd"), &RawHint::default()).unwrap().dims(), [7, 5, 1]);
    // A real 4-D array (a vector per voxel) is refused clearly.
    let b = b"NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 7 5 4\nencoding: raw\n\n".to_vec();
    std::fs::write(dir.join("vector.nrrd"), b).unwrap();
    let e = load_volume(&dir.join("vector.nrrd"), &RawHint::default()).unwrap_err().to_string();
    assert!(e.contains("not supported") && e.contains("4-D"), "{e}");
    // A missing endian field for 16-bit raw data.
    let b = b"NRRD0004\ntype: short\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n\n\0\0".to_vec();
    std::fs::write(dir.join("noendian.nrrd"), b).unwrap();
    let e = load_volume(&dir.join("noendian.nrrd"), &RawHint::default()).unwrap_err().to_string();
    assert!(e.contains("'endian' is missing"), "{e}");
}

#[test]
fn metaimage_file_lists_and_patterns() {
    let dir = scratch("mhd-list");
    let want = i16_volume();
    let [nx, ny, nz] = want.dims();
    let bytes = sample_bytes(&want, Endian::Big);
    let per = nx * ny * 2;
    for z in 0..nz {
        std::fs::write(dir.join(format!("s{:02}.raw", z + 4)), &bytes[z * per..(z + 1) * per]).unwrap();
    }
    let head =
        format!("NDims = 3\nDimSize = {nx} {ny} {nz}\nElementType = MET_SHORT\nElementByteOrderMSB = True\n");
    let list = format!("{head}ElementDataFile = LIST\ns04.raw\ns05.raw\ns06.raw\n");
    std::fs::write(dir.join("list.mhd"), list).unwrap();
    assert_same(
        load_volume(&dir.join("list.mhd"), &RawHint::default()).unwrap().as_i16().unwrap(),
        &want,
        "LIST",
    );
    let pattern = format!("{head}ElementDataFile = s%02d.raw 4 6 1\n");
    std::fs::write(dir.join("pattern.mhd"), pattern).unwrap();
    let got = load_volume(&dir.join("pattern.mhd"), &RawHint::default()).unwrap();
    assert_same(got.as_i16().unwrap(), &want, "pattern");
    // One slice missing.
    std::fs::remove_file(dir.join("s05.raw")).unwrap();
    let e = load_volume(&dir.join("pattern.mhd"), &RawHint::default()).unwrap_err().to_string();
    assert!(e.contains("pattern.mhd") && e.contains("s05.raw"), "{e}");
}
