//! Trilinear sampling and gradients are exact on linear fields (every sample type, inside
//! and clamped outside the grid); histogram peaks and classification find the materials of
//! a synthetic two-material volume.

mod common;

use glam::Vec3;
use prism_core::sampling::Sampler;
use prism_volume::{Classification, Histogram, PeakOptions, Sample, Scale, Volume};

/// Roughly normal: the sum of four uniforms, scaled to unit variance.
fn normal(rng: &mut Sampler) -> f32 {
    let s: f32 = (0..4).map(|_| rng.next_f32()).sum();
    (s - 2.0) * 3.0f32.sqrt()
}

fn check_linear<T: Sample>(v: &Volume<T>, f: impl Fn(Vec3) -> f32, grad: Vec3) {
    let [nx, ny, nz] = v.dims();
    let max = Vec3::new(nx as f32 - 1.0, ny as f32 - 1.0, nz as f32 - 1.0);
    // Interpolation rounds at the size of the voxel values, not of the result: where the
    // terms of a field cancel to near zero, the error is the values' rounding.
    let corners = (0..8).map(|k| Vec3::new((k & 1) as f32, (k >> 1 & 1) as f32, (k >> 2) as f32) * max);
    let rounding = 8.0 * f32::EPSILON * corners.map(|c| f(c).abs()).fold(0.0, f32::max);
    let mut rng = Sampler::new(0x9E37_79B9_7F4A_7C15, 0, 0);
    for _ in 0..2000 {
        // Points from a voxel outside each face to a voxel beyond the far side.
        let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * (max + 2.0) - 1.0;
        let clamped = p.clamp(Vec3::ZERO, max);
        let want = f(clamped);
        let got = v.sample_trilinear(p);
        let tol = 1e-4 * want.abs().max(1.0) + rounding;
        assert!((got - want).abs() <= tol, "{:?} at {p}: {got} vs {want}", T::TYPE);
        let g = v.gradient(p);
        assert!(
            (g - grad).length() <= 1e-4 * grad.length().max(1.0),
            "{:?} gradient at {p}: {g} vs {grad}",
            T::TYPE
        );
    }
    // At the samples themselves.
    for (x, y, z) in [(0, 0, 0), (nx - 1, ny - 1, nz - 1), (nx / 2, 1, nz - 1)] {
        let p = Vec3::new(x as f32, y as f32, z as f32);
        assert_eq!(v.sample_trilinear(p), v.get_f32(x, y, z));
        assert!((v.gradient_at(x, y, z) - grad).length() < 1e-3);
    }
}

#[test]
fn trilinear_and_gradient_are_exact_on_linear_fields_of_every_type() {
    let dims = [9, 7, 6];
    let lin = |a: f32, b: f32, c: f32, d: f32| move |p: Vec3| a * p.x + b * p.y + c * p.z + d;
    let f = lin(3.0, 5.0, 7.0, 2.0);
    check_linear(
        &Volume::from_fn(dims, |x, y, z| f(Vec3::new(x as f32, y as f32, z as f32)) as u8),
        f,
        Vec3::new(3.0, 5.0, 7.0),
    );
    let f = lin(1000.0, 2000.0, 3000.0, 17.0);
    check_linear(
        &Volume::from_fn(dims, |x, y, z| f(Vec3::new(x as f32, y as f32, z as f32)) as u16),
        f,
        Vec3::new(1000.0, 2000.0, 3000.0),
    );
    let f = lin(-900.0, 300.0, -50.0, 4000.0);
    check_linear(
        &Volume::from_fn(dims, |x, y, z| f(Vec3::new(x as f32, y as f32, z as f32)) as i16),
        f,
        Vec3::new(-900.0, 300.0, -50.0),
    );
    let f = lin(0.25, -1.5, 2.0, -3.0);
    check_linear(
        &Volume::from_fn(dims, |x, y, z| f(Vec3::new(x as f32, y as f32, z as f32))),
        f,
        Vec3::new(0.25, -1.5, 2.0),
    );
}

#[test]
fn trilinear_reproduces_a_bilinear_saddle_inside_each_cell() {
    // f = x * y is reproduced exactly by trilinear interpolation (it is bilinear).
    let v = Volume::from_fn([5, 5, 3], |x, y, _| (x * y) as f32);
    let mut rng = Sampler::new(7, 0, 0);
    for _ in 0..500 {
        let p = Vec3::new(rng.next_f32() * 4.0, rng.next_f32() * 4.0, rng.next_f32() * 2.0);
        assert!((v.sample_trilinear(p) - p.x * p.y).abs() < 1e-4);
    }
}

/// A 48^3 volume: a ball of material B (about 180) in material A (about 40), with noise.
fn two_materials() -> Volume<u8> {
    let mut rng = Sampler::new(12345, 0, 0);
    Volume::from_fn([48, 48, 48], |x, y, z| {
        let d = Vec3::new(x as f32, y as f32, z as f32) - Vec3::splat(23.5);
        let base = if d.length() < 15.0 { 180.0 } else { 40.0 };
        (base + 8.0 * normal(&mut rng)).clamp(0.0, 255.0) as u8
    })
}

#[test]
fn peaks_boundaries_and_classes_of_two_materials() {
    let v = two_materials();
    for scale in [Scale::Log, Scale::Linear] {
        let h = Histogram::new(&v, 256).with_scale(scale);
        let opts = PeakOptions::default();
        let peaks = h.peaks(&opts);
        assert_eq!(peaks.len(), 2, "{scale:?}: {peaks:?}");
        assert!((peaks[0].value - 40.0).abs() < 4.0, "{scale:?}: {peaks:?}");
        assert!((peaks[1].value - 180.0).abs() < 4.0, "{scale:?}: {peaks:?}");
        let b = h.boundaries(&peaks, &opts);
        assert_eq!(b.len(), 1);
        assert!(b[0] > 70.0 && b[0] < 150.0, "{scale:?}: boundary {}", b[0]);
        let c = Classification::automatic(&h, &opts);
        assert_eq!(c.materials.len(), 2);
        assert_eq!(c.classify(40.0), Some(0));
        assert_eq!(c.classify(180.0), Some(1));
        assert_eq!(c.materials[0].opacity, 0.0, "the background is transparent");
        assert!(c.materials[1].opacity > 0.5);
        assert!((c.materials[1].peak.unwrap() - 180.0).abs() < 4.0);
    }
    // The same in floats, with fewer bins.
    let f = v.to_f32();
    let h = Histogram::new(&f, 64);
    assert_eq!(h.bins(), 64);
    let peaks = h.peaks(&PeakOptions::default());
    assert_eq!(peaks.len(), 2, "{peaks:?}");
}

#[test]
fn a_flat_histogram_has_no_peaks_and_one_material() {
    let v = Volume::from_fn([16, 16, 1], |x, y, _| (x * 16 + y) as u8);
    let h = Histogram::new(&v, 256);
    assert!(h.peaks(&PeakOptions::default()).is_empty());
    let c = Classification::automatic(&h, &PeakOptions::default());
    assert_eq!(c.materials.len(), 1);
    let constant = Volume::from_fn([4, 4, 4], |_, _, _| 7u8);
    let h = Histogram::new(&constant, 256);
    assert_eq!((h.bins(), h.total()), (1, 64));
}

#[test]
fn quantile_preset_splits_by_voxel_share() {
    let v = two_materials();
    let h = Histogram::new(&v, 256);
    let c = Classification::quantile_preset(&h);
    let names: Vec<&str> = c.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["background", "low", "medium", "high"]);
    // The ball is about 12.5 % of the volume, so the top 10 % is material B.
    assert!(c.materials[2].min > 100.0, "{:?}", c.materials[2]);
    let q = Classification::quantiles(&h, &[0.5]);
    assert_eq!(q.materials.len(), 2);
    assert_eq!(q.materials[0].name, "q0-q50");
}

#[test]
fn the_histogram_picture_marks_peaks_and_boundaries() {
    let v = two_materials();
    let h = Histogram::new(&v, 256);
    let out = common::scratch("histogram-png").join("two_materials.png");
    h.draw_png(&out, 300, 120).unwrap();
    let img = prism_core::image_io::read_image_raw(&out).unwrap();
    assert_eq!((img.width, img.height), (300, 120));
    let red = img.pixels.iter().filter(|p| p.x > 0.8 && p.y < 0.2 && p.z < 0.2).count();
    let blue = img.pixels.iter().filter(|p| p.z > 0.9 && p.x < 0.1).count();
    assert!(red > 20, "peaks are drawn in red ({red} pixels)");
    assert!(blue > 20, "boundaries are drawn in blue ({blue} pixels)");
    let e = h.draw_png(&out, 0, 10).unwrap_err().to_string();
    assert!(e.contains("two_materials.png"), "{e}");
}
