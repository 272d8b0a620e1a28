//! No ray escapes a closed triangle mesh through the cracks between its triangles.
//!
//! 1,000,000 rays start inside a closed icosphere and are aimed exactly at its shared edges
//! and vertices (the adversarial case: a non-watertight test loses rays there), plus random
//! directions. Every ray must hit some triangle.

use prism_core::mesh::icosphere;
use prism_core::sampling::{Sampler, uniform_sphere};
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Ray, Vec3A};
use rayon::prelude::*;

#[test]
fn million_rays_from_inside_a_closed_sphere_never_escape() {
    let mesh = icosphere(2); // 320 triangles, 480 shared edges
    let tris: Vec<Triangle> =
        (0..mesh.triangle_count()).map(|i| Triangle::from_array(mesh.triangle(i))).collect();
    let mut edges: Vec<(Vec3A, Vec3A)> = Vec::new();
    for t in &mesh.indices {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a < b {
                edges.push((mesh.positions[a as usize].into(), mesh.positions[b as usize].into()));
            }
        }
    }
    let n: u64 = 1_000_000;
    let escapes: u64 = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut s = Sampler::new(42, i, 0);
            // Origin anywhere well inside (the inscribed radius of the mesh is > 0.9).
            let origin = uniform_sphere(s.next_2d()) * 0.85 * s.next_f32().cbrt();
            let target = match i % 4 {
                // A point exactly on a shared edge (or at its end, a shared vertex).
                0 | 1 => {
                    let (a, b) = edges[(s.next_u64() % edges.len() as u64) as usize];
                    a.lerp(b, s.next_f32())
                }
                2 => {
                    let (a, _) = edges[(s.next_u64() % edges.len() as u64) as usize];
                    a
                }
                _ => origin + uniform_sphere(s.next_2d()),
            };
            let ray = Ray::new(origin, target - origin);
            let wr = WatertightRay::new(&ray);
            u64::from(!tris.iter().any(|t| t.intersect_watertight(&wr).is_some()))
        })
        .sum();
    assert_eq!(escapes, 0, "{escapes} of {n} rays escaped the closed mesh");
}
