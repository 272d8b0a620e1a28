//! Isolines: connected polylines, the asymptotic decider on saddle cells, agreement with the
//! isosurface's cuts through a slice, and the SVG and PNG pictures.

use std::collections::HashSet;
use std::path::PathBuf;

use glam::{Vec2, Vec3};
use prism_core::sampling::Sampler;
use prism_volume::Volume;
use prism_volume::iso::{Field2, PlotOptions, isolines, isosurface, write_png, write_svg};

fn scratch(name: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("volume-iso-lines/{name}"))
}

/// Signed area with y up (positive for counter-clockwise).
fn signed_area(p: &[Vec2]) -> f32 {
    (0..p.len()).map(|i| p[i].perp_dot(p[(i + 1) % p.len()])).sum::<f32>() / 2.0
}

#[test]
fn a_bump_gives_one_closed_loop_with_the_inside_on_its_right() {
    let c = Vec2::new(19.3, 14.6);
    let f = Field2::from_fn(40, 30, |x, y| 10.0 - Vec2::new(x as f32, y as f32).distance(c));
    let iso = &isolines(&f, &[0.0])[0];
    assert_eq!(iso.polylines.len(), 1);
    let l = &iso.polylines[0];
    assert!(l.closed);
    for p in &l.points {
        assert!((p.distance(c) - 10.0).abs() < 0.05, "{p}");
    }
    assert!((l.length() - 2.0 * std::f32::consts::PI * 10.0).abs() < 0.3);
    // Inside (higher values) on the right with y up: clockwise.
    assert!(signed_area(&l.points) < 0.0);
    // A dip runs the other way.
    let g = Field2::from_fn(40, 30, |x, y| Vec2::new(x as f32, y as f32).distance(c) - 10.0);
    assert!(signed_area(&isolines(&g, &[0.0])[0].polylines[0].points) > 0.0);
}

#[test]
fn saddles_follow_the_asymptotic_decider() {
    // Corners counter-clockwise (y up): (0,0), (1,0), (1,1), (0,1).
    let cell = |a: f32, b: f32, c: f32, d: f32| Field2::new(2, 2, vec![a, b, d, c]).unwrap();
    // Inside diagonal product 4 > outside product 1: the inside corners are joined, so each
    // line cuts off an outside corner.
    let joined = &isolines(&cell(2.0, -1.0, 2.0, -1.0), &[0.0])[0];
    assert_eq!(joined.polylines.len(), 2);
    let cuts_off = |pl: &prism_volume::iso::Polyline, corner: Vec2| {
        pl.points.iter().all(|p| p.distance(corner) < 1.0 - 1e-6)
    };
    for pl in &joined.polylines {
        assert!(!pl.closed && pl.points.len() == 2);
        assert!(cuts_off(pl, Vec2::new(1.0, 0.0)) || cuts_off(pl, Vec2::new(0.0, 1.0)), "{pl:?}");
    }
    // Inside product 0.25 < 1: separated, each line cuts off an inside corner.
    let sep = &isolines(&cell(0.5, -1.0, 0.5, -1.0), &[0.0])[0];
    for pl in &sep.polylines {
        assert!(cuts_off(pl, Vec2::new(0.0, 0.0)) || cuts_off(pl, Vec2::new(1.0, 1.0)), "{pl:?}");
    }
    // The decision is the bilinear saddle value's sign: (ac - bd) / (a + c - b - d).
    for (a, b, c, d) in [(0.3f32, -0.9, 1.7, -0.2), (1.1, -0.4, 0.2, -2.5), (0.8, -0.8, 0.8, -0.8001)] {
        let saddle = (a * c - b * d) / (a + c - b - d);
        let lines = &isolines(&cell(a, b, c, d), &[0.0])[0];
        let inside_joined = lines
            .polylines
            .iter()
            .all(|pl| cuts_off(pl, Vec2::new(1.0, 0.0)) || cuts_off(pl, Vec2::new(0.0, 1.0)));
        assert_eq!(inside_joined, saddle >= 0.0, "{a} {b} {c} {d}");
    }
}

#[test]
fn lines_are_connected_polylines_using_every_crossing_once() {
    let mut rng = Sampler::new(5, 0, 0);
    let (w, h) = (47, 39);
    let f = Field2::from_fn(w, h, |_, _| rng.next_f32());
    let values = [0.25f32, 0.5, 0.75];
    for iso in isolines(&f, &values) {
        let v = iso.value;
        let inside = |x: usize, y: usize| f.get(x, y) >= v;
        let mut crossings = 0;
        for y in 0..h {
            for x in 0..w {
                crossings += (x + 1 < w && inside(x, y) != inside(x + 1, y)) as usize;
                crossings += (y + 1 < h && inside(x, y) != inside(x, y + 1)) as usize;
            }
        }
        let mut points = HashSet::new();
        let on_border = |p: Vec2| p.x <= 0.0 || p.y <= 0.0 || p.x >= (w - 1) as f32 || p.y >= (h - 1) as f32;
        for pl in &iso.polylines {
            for p in &pl.points {
                assert!(points.insert((p.x.to_bits(), p.y.to_bits())), "point {p} used twice");
            }
            for (a, b) in pl.segments() {
                // Consecutive points lie in one cell.
                assert!((a.x - b.x).abs() <= 1.0 && (a.y - b.y).abs() <= 1.0, "{a} {b}");
                assert!(a.distance(b) > 0.0);
            }
            if pl.closed {
                assert!(pl.points.len() >= 4);
            } else {
                assert!(on_border(pl.points[0]) && on_border(*pl.points.last().unwrap()), "{pl:?}");
            }
        }
        assert_eq!(points.len(), crossings, "level {v}");
        assert!(iso.polylines.iter().filter(|p| p.closed).count() > 10);
    }
}

#[test]
fn isolines_of_a_slice_are_the_isosurface_cut_by_that_plane() {
    // Both use the asymptotic decider on the z = k faces, so the surface's edges in that
    // plane are exactly the isoline segments.
    let mut rng = Sampler::new(17, 0, 0);
    let n = 14;
    let vol = Volume::from_fn([n, n, n], |_, _, _| rng.next_f32());
    let mesh = isosurface(&vol, 0.5);
    for k in [3usize, 7, 10] {
        let key = |p: Vec2| ((p.x * 4096.0).round() as i64, (p.y * 4096.0).round() as i64);
        let seg = |a: Vec2, b: Vec2| {
            let (u, v) = (key(a), key(b));
            if u < v { (u, v) } else { (v, u) }
        };
        let mut from_mesh = HashSet::new();
        for &[a, b, c] in &mesh.indices {
            for (u, v) in [(a, b), (b, c), (c, a)] {
                let (p, q) = (mesh.positions[u as usize], mesh.positions[v as usize]);
                if p.z == k as f32 && q.z == k as f32 {
                    from_mesh.insert(seg(p.truncate(), q.truncate()));
                }
            }
        }
        let slice = Field2::z_slice(&vol, k).unwrap();
        let lines = &isolines(&slice, &[0.5])[0];
        let from_lines: HashSet<_> =
            lines.polylines.iter().flat_map(|pl| pl.segments().map(|(a, b)| seg(a, b))).collect();
        assert!(!from_lines.is_empty());
        assert_eq!(from_mesh, from_lines, "slice {k}");
    }
    assert!(Field2::z_slice(&vol, n).is_err());
    assert_eq!(Field2::z_slice_any(&vol.clone().into_any(), 3).unwrap(), Field2::z_slice(&vol, 3).unwrap());
}

#[test]
fn svg_and_png_pictures() {
    let dir = scratch("pictures");
    let vol = Volume::from_fn([48, 40, 3], |x, y, _| {
        let p = Vec3::new(x as f32, y as f32, 0.0);
        (p.distance(Vec3::new(16.0, 20.0, 0.0)) * 0.3).sin() * 100.0 + p.x
    });
    let slice = Field2::z_slice(&vol, 1).unwrap();
    let lines = isolines(&slice, &[0.0, 20.0, 40.0]);
    let opts = PlotOptions::default();
    let svg = dir.join("lines.svg");
    write_svg(&svg, &slice, &lines, &opts).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    let shapes = text.matches("<polygon").count() + text.matches("<polyline").count();
    assert_eq!(shapes, lines.iter().map(|l| l.polylines.len()).sum::<usize>());
    assert!(text.contains(r#"width="192""#) && text.ends_with("</svg>\n"));
    let png = dir.join("lines.png");
    write_png(&png, &slice, &lines, &opts).unwrap();
    let img = prism_core::image_io::read_image_raw(&png).unwrap();
    assert_eq!((img.width, img.height), (192, 160));
    // Some pixels carry the first line colour (red-dominant), most are grey.
    let px: Vec<[f32; 3]> = (0..img.height)
        .flat_map(|y| (0..img.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let c = img.get(x, y);
            [c.x, c.y, c.z]
        })
        .collect();
    let red = px.iter().filter(|c| c[0] > 0.5 && c[1] < 0.3 && c[2] < 0.4).count();
    let grey = px.iter().filter(|c| (c[0] - c[1]).abs() < 1e-3 && (c[1] - c[2]).abs() < 1e-3).count();
    assert!(red > 100 && grey > px.len() / 2, "{red} {grey}");
    assert!(write_svg(&dir.join("missing/x.svg"), &slice, &lines, &opts).is_err());
}

#[test]
fn fields_check_their_sizes() {
    assert!(Field2::new(3, 2, vec![0.0; 5]).is_err());
    let f = Field2::new(3, 2, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
    assert_eq!((f.width(), f.height(), f.get(2, 1)), (3, 2, 5.0));
    assert_eq!(f.value_range(), (0.0, 5.0));
    assert!(isolines(&Field2::new(1, 4, vec![0.0; 4]).unwrap(), &[0.5])[0].polylines.is_empty());
}
