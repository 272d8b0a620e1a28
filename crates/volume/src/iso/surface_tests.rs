//! The extractor against a plain reference: one cube and one edge at a time, scalar
//! arithmetic, the public tables ([`Tables::classify`](super::super::tables::Tables)), and
//! the same vertex order (per sample row, its x-, y- and z-edges, then the interior vertices
//! of its cube row). The meshes must agree bit for bit, which covers the fast paths of
//! [`extract`]: the sign bits of each sample type (integer thresholds, NaN), cubes at the
//! word boundaries of the bit rows, the plain cubes' triangles written without a loop (and
//! the general path near the end of a plane), the running vertex ids, the vertex positions
//! computed four lanes at a time, the z-plane offsets and the output written in place.

use glam::{Mat3, Vec3};
use prism_core::{Mesh, Rgb};

use super::super::cube::{corner_coords, edge_corners};
use super::super::tables::tables;
use super::{ColorBy, IsoOptions, extract, extract_until};
use crate::sample::Sample;
use crate::volume::{AnyVolume, Volume};

/// The mesh that [`extract`] must produce for one level, computed the simple way.
fn reference<T: Sample>(vol: &Volume<T>, level: f32, opts: &IsoOptions) -> Mesh {
    let [nx, ny, nz] = vol.dims();
    let s = vol.as_slice();
    let m = vol.direction * Mat3::from_diagonal(vol.spacing);
    let (g, flip) = (m.inverse().transpose(), m.determinant() < 0.0);
    let idx = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    let val = |x: usize, y: usize, z: usize| s[idx(x, y, z)].to_f32();
    let inside = |x: usize, y: usize, z: usize| val(x, y, z) >= level;
    let grad = |x: usize, y: usize, z: usize| {
        let d = |p: usize, n: usize, at: &dyn Fn(usize) -> f32| {
            if n == 1 {
                0.0
            } else if p == 0 {
                at(1) - at(0)
            } else if p == n - 1 {
                at(p) - at(p - 1)
            } else {
                0.5 * (at(p + 1) - at(p - 1))
            }
        };
        Vec3::new(d(x, nx, &|q| val(q, y, z)), d(y, ny, &|q| val(x, q, z)), d(z, nz, &|q| val(x, y, q)))
    };
    let normal = |v: Vec3| (-(g * v)).try_normalize().unwrap_or(Vec3::Z);
    let edge_t = |a: f32, b: f32| {
        let t = (level - a) / (b - a);
        if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 }
    };
    // The crossed edge from sample q along axis: its parameter, voxel position and gradient.
    let on_edge = |q: [usize; 3], axis: usize| {
        let mut r = q;
        r[axis] += 1;
        let t = edge_t(val(q[0], q[1], q[2]), val(r[0], r[1], r[2]));
        let mut p = Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32);
        p[axis] += t;
        (p, grad(q[0], q[1], q[2]).lerp(grad(r[0], r[1], r[2]), t))
    };
    let crossed = |q: [usize; 3], axis: usize| {
        let mut r = q;
        r[axis] += 1;
        r[axis] < [nx, ny, nz][axis] && inside(q[0], q[1], q[2]) != inside(r[0], r[1], r[2])
    };
    let corner_values = |x: usize, y: usize, z: usize| -> [f64; 8] {
        std::array::from_fn(|c| {
            let q = corner_coords(c);
            val(x + q[0], y + q[1], z + q[2]) as f64 - level as f64
        })
    };
    let mask_of = |x: usize, y: usize, z: usize| {
        (0..8).fold(0u8, |mk, c| {
            let q = corner_coords(c);
            mk | (inside(x + q[0], y + q[1], z + q[2]) as u8) << c
        })
    };
    let t = tables();

    let mut mesh = Mesh::default();
    let push = |mesh: &mut Mesh, p: Vec3, gr: Vec3| {
        mesh.positions.push(vol.origin + m * p);
        if opts.normals {
            mesh.normals.push(normal(gr));
        }
        if let Some(c) = &opts.color {
            mesh.colors.push((c.map)(c.field.sample_trilinear(p)));
        }
    };
    // Vertices, and for each cube the id of its first interior vertex.
    let mut edge_id = std::collections::HashMap::new();
    let mut center_id = std::collections::HashMap::new();
    for z in 0..nz {
        for y in 0..ny {
            for axis in 0..3 {
                for x in 0..nx {
                    if crossed([x, y, z], axis) {
                        edge_id.insert(([x, y, z], axis), mesh.positions.len() as u32);
                        let (p, gr) = on_edge([x, y, z], axis);
                        push(&mut mesh, p, gr);
                    }
                }
            }
            if y + 1 == ny || z + 1 == nz {
                continue;
            }
            for x in 0..nx - 1 {
                let mask = mask_of(x, y, z);
                if mask == 0 || mask == 255 {
                    continue;
                }
                let (ci, o) = t.classify(mask, &corner_values(x, y, z));
                let res = &t.configurations()[ci].outcomes[o];
                center_id.insert([x, y, z], mesh.positions.len() as u32);
                for &edges in &res.centers {
                    // The mean of the edge vertices, summed in increasing edge order.
                    let (mut sum, mut gsum, mut n) = (Vec3::ZERO, Vec3::ZERO, 0.0);
                    for e in (0..12).filter(|e| edges >> e & 1 == 1) {
                        let q = corner_coords(edge_corners(e)[0]);
                        let (p, gr) = on_edge([x + q[0], y + q[1], z + q[2]], e / 4);
                        sum += p;
                        gsum += gr;
                        n += 1.0;
                    }
                    let p = sum / n;
                    mesh.positions.push(vol.origin + m * p);
                    if opts.normals {
                        mesh.normals.push(normal(gsum / n));
                    }
                    if let Some(c) = &opts.color {
                        mesh.colors.push((c.map)(c.field.sample_trilinear(p)));
                    }
                }
            }
        }
    }
    // Triangles, cube by cube.
    for z in 0..nz - 1 {
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let mask = mask_of(x, y, z);
                if mask == 0 || mask == 255 {
                    continue;
                }
                let (ci, o) = t.classify(mask, &corner_values(x, y, z));
                for tri in &t.configurations()[ci].outcomes[o].triangles {
                    let mut ids = tri.map(|l| {
                        let l = l as usize;
                        if l < 12 {
                            let q = corner_coords(edge_corners(l)[0]);
                            edge_id[&([x + q[0], y + q[1], z + q[2]], l / 4)]
                        } else {
                            center_id[&[x, y, z]] + (l - 12) as u32
                        }
                    });
                    if flip {
                        ids.swap(1, 2);
                    }
                    mesh.indices.push(ids);
                }
            }
        }
    }
    mesh
}

fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(p, q)| p.to_array().map(f32::to_bits) == q.to_array().map(f32::to_bits))
}

fn check<T: Sample>(what: &str, vol: &Volume<T>, levels: &[f32], opts: &IsoOptions) {
    for &level in levels {
        let got = extract(vol, &[level], opts).unwrap();
        let want = reference(vol, level, opts);
        let m = &got.mesh;
        let at = format!("{what} {:?} level {level}", vol.dims());
        assert_eq!(m.positions.len(), want.positions.len(), "vertices of {at}");
        assert_eq!(m.indices, want.indices, "triangles of {at}");
        assert!(same_bits(&m.positions, &want.positions), "positions of {at}");
        assert!(same_bits(&m.normals, &want.normals), "normals of {at}");
        assert!(same_bits(&m.colors, &want.colors), "colours of {at}");
        assert_eq!(got.stats.triangles, want.indices.len(), "{at}");
        assert_eq!(got.stats.vertices, want.positions.len(), "{at}");
    }
}

/// Noise on a grid wide enough for three words of sign bits per row (cubes at x = 63 and
/// 127 straddle words) and short enough in z that planes end often; in world space with a
/// rotation, unequal spacing and optionally a reflection.
fn noise_volume(dims: [usize; 3], seed: u64, mirrored: bool) -> Volume<f32> {
    let mut rng = prism_core::sampling::Sampler::new(seed, 0, 0);
    let v = Volume::from_fn(dims, |_, _, _| rng.next_f32());
    let rot = Mat3::from_rotation_z(0.3) * Mat3::from_rotation_x(-0.7);
    let dir = if mirrored { rot * Mat3::from_diagonal(Vec3::new(1.0, -1.0, 1.0)) } else { rot };
    v.with_spacing(Vec3::new(0.7, 1.3, 2.1)).with_origin(Vec3::new(-3.0, 5.5, 0.25)).with_direction(dir)
}

#[test]
fn matches_the_reference_on_float_noise_in_world_space() {
    let levels = [0.5, 0.2, 0.83];
    for (i, dims) in [[131, 6, 5], [64, 9, 4], [65, 5, 7], [2, 2, 2], [200, 2, 3]].into_iter().enumerate() {
        for mirrored in [false, true] {
            let vol = noise_volume(dims, 7 + i as u64, mirrored);
            for normals in [false, true] {
                check("f32 noise", &vol, &levels, &IsoOptions { normals, color: None });
            }
        }
    }
    // Colours from a second field, and NaN samples (below every level).
    let vol = noise_volume([70, 7, 6], 99, false);
    let field = AnyVolume::F32(noise_volume([70, 7, 6], 100, false));
    let map = |v: f32| Rgb::new(v, 1.0 - v, 0.5 * v);
    let opts = IsoOptions { normals: true, color: Some(ColorBy { field: &field, map: &map }) };
    check("f32 noise with colours", &vol, &[0.5], &opts);
    let mut rng = prism_core::sampling::Sampler::new(5, 0, 0);
    let holes = Volume::from_fn(
        [97, 6, 6],
        |_, _, _| if rng.next_u64() % 9 == 0 { f32::NAN } else { rng.next_f32() },
    );
    check("f32 noise with NaNs", &holes, &[0.1, 0.5], &IsoOptions::default());
}

#[test]
fn triangulations_fit_the_extractor_buffers() {
    for c in tables().configurations() {
        for o in &c.outcomes {
            assert!(o.centers.len() <= super::MAX_CENTERS, "mask {:#x}", c.mask);
        }
    }
}

#[test]
fn matches_the_reference_on_integer_samples() {
    // Levels at, between and beyond the integer values, ties included.
    let mut rng = prism_core::sampling::Sampler::new(11, 0, 0);
    let u8v = Volume::from_fn([150, 5, 5], |_, _, _| (rng.next_u64() % 7) as u8 * 40);
    check("u8", &u8v, &[120.0, 119.5, 120.5, 0.0, -3.0, 240.0, 255.0, 255.5, 1e9], &IsoOptions::default());
    let u16v = Volume::from_fn([70, 6, 5], |_, _, _| (rng.next_u64() % 5) as u16 * 16000);
    check("u16", &u16v, &[32000.0, 31999.5, 40000.0, 64000.0, 65535.5, -1.0], &IsoOptions::default());
    let i16v = Volume::from_fn([130, 5, 4], |_, _, _| ((rng.next_u64() % 5) as i32 * 16000 - 32000) as i16);
    check("i16", &i16v, &[0.0, -0.5, -32000.0, -32768.0, 32000.0, 32767.5], &IsoOptions::default());
}

/// A flag that stays lowered gives `extract`'s surface bit for bit; a raised one gives none;
/// one raised while the passes run gives either none or the whole surface (never a partial
/// one: planes skipped in a pass must not leave unwritten output behind).
#[test]
fn a_lowered_flag_changes_nothing_and_a_raised_one_stops() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let vol = noise_volume([96, 96, 96], 3, false);
    let opts = IsoOptions::default();
    let want = extract(&vol, &[0.5, 0.25], &opts).unwrap();
    let same = |got: &super::IsoSurface| {
        got.mesh.indices == want.mesh.indices
            && same_bits(&got.mesh.positions, &want.mesh.positions)
            && same_bits(&got.mesh.normals, &want.mesh.normals)
    };
    let lowered = AtomicBool::new(false);
    let got = extract_until(&vol, &[0.5, 0.25], &opts, Some(&lowered)).unwrap().expect("a surface");
    assert!(same(&got), "a lowered flag changed the surface");
    let raised = AtomicBool::new(true);
    assert!(extract_until(&vol, &[0.5, 0.25], &opts, Some(&raised)).unwrap().is_none(), "a raised flag");
    let mut stopped = 0;
    for wait_us in [0u64, 200, 1000, 3000, 10_000, 300_000] {
        let flag = AtomicBool::new(false);
        let got = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(std::time::Duration::from_micros(wait_us));
                flag.store(true, Ordering::SeqCst);
            });
            extract_until(&vol, &[0.5, 0.25], &opts, Some(&flag)).unwrap()
        });
        match got {
            Some(g) => assert!(same(&g), "raised after {wait_us} us: a different surface"),
            None => stopped += 1,
        }
    }
    assert!(stopped >= 1, "a flag raised at once never stopped the extraction");
}
