//! The four solvers against analytic answers and against each other.

use glam::{Affine3A, Vec3};
use prism_core::Rgb;
use prism_radiosity::Sizes;
use prism_radiosity::formfactor::FormFactorMethod;
use prism_radiosity::pipeline::{Settings, Solved, quiet, solve_scene};
use prism_radiosity::solve::{Method, SolveSettings};
use prism_radiosity::transport::FormFactorSettings;
use prism_scene::builtin::builtin;
use prism_scene::{Material, Scene, Shape};

fn settings(method: Method, ff: FormFactorMethod, sizes: Sizes) -> Settings {
    Settings {
        sizes: Some(sizes),
        form_factors: FormFactorSettings { method: ff, hemicube_res: 128, samples: 16 },
        solve: SolveSettings { method, tolerance: 1e-5, shoot_fraction: 0.9999, ..Default::default() },
        ..Default::default()
    }
}

/// Area-weighted mean radiosity of the elements of each scene object.
fn object_means(s: &Solved, objects: usize) -> Vec<Rgb> {
    let d = &s.solution.discrete;
    let mut sum = vec![Rgb::ZERO; objects];
    let mut area = vec![0.0f32; objects];
    for e in 0..d.len() {
        let node = &s.hierarchy.nodes[d.elements[e] as usize];
        let o = s.hierarchy.surfaces[node.surface as usize].object as usize;
        sum[o] += s.solution.radiosity[e] * d.area[e];
        area[o] += d.area[e];
    }
    sum.iter().zip(&area).map(|(s, a)| *s / a.max(1e-30)).collect()
}

/// A closed cube seen from inside, every wall emitting `e` and reflecting `rho`: the exact
/// radiosity is `e / (1 - rho)` everywhere.
fn furnace(e: f32, rho: f32) -> Scene {
    let mut s = builtin("cornell").unwrap();
    s.objects.clear();
    s.materials.clear();
    s.lights.clear();
    let m = s.add_material(Material {
        emission: Rgb::splat(e / std::f32::consts::PI),
        two_sided: false,
        ..Material::diffuse("wall", Rgb::splat(rho))
    });
    // Inward-facing faces of the cube [-1, 1]^3: a box's mesh faces out, so mirror it.
    let mut c = prism_core::mesh::cube();
    for t in &mut c.indices {
        t.swap(1, 2);
    }
    c.material_ids = vec![m; c.indices.len()];
    s.add_object("room", Shape::Mesh(std::sync::Arc::new(c)), m, Affine3A::IDENTITY);
    s
}

#[test]
fn furnace_every_method_gives_e_over_one_minus_rho() {
    let (e, rho) = (1.0, 0.5);
    let scene = furnace(e, rho);
    let sizes = Sizes { patch: 0.5, element: 0.25 };
    for (method, ff, tol) in [
        (Method::MatrixJacobi, FormFactorMethod::Analytic, 0.02),
        (Method::MatrixGaussSeidel, FormFactorMethod::Analytic, 0.02),
        (Method::MatrixGaussSeidel, FormFactorMethod::Hemicube, 0.02),
        (Method::MatrixGaussSeidel, FormFactorMethod::RayCast, 0.03),
        (Method::Progressive, FormFactorMethod::Analytic, 0.02),
        (Method::Progressive, FormFactorMethod::Hemicube, 0.02),
        (Method::Hierarchical, FormFactorMethod::Analytic, 0.03),
    ] {
        let s = solve_scene(&scene, &settings(method, ff, sizes), &mut quiet).unwrap();
        let want = e / (1.0 - rho);
        let mean = object_means(&s, 1)[0];
        let worst = s.solution.radiosity.iter().map(|b| (b.x / want - 1.0).abs()).fold(0.0, f32::max);
        println!(
            "{method} {ff}: mean {mean:?}, worst element off by {:.2}%, {:?}",
            worst * 100.0,
            s.solution.stats
        );
        assert!((mean.x / want - 1.0).abs() < tol, "{method} {ff}: mean {mean:?} vs {want}");
        // Shooting from a hemicube aliases per element (section 8.2), gathering does not.
        // Wallace's disc approximation is biased between neighbouring elements (corners).
        let allowed = match (method, ff) {
            (Method::Progressive, FormFactorMethod::Hemicube) => 0.1,
            (_, FormFactorMethod::RayCast) => 0.15,
            _ => 3.0 * tol,
        };
        assert!(worst < allowed, "{method} {ff}: an element is {:.1}% off", worst * 100.0);
        // Closed room: nothing lost.
        let [_, _, lost] = s.solution.energy.shares();
        // Wallace's disc approximation underestimates between neighbouring elements.
        let allowed = if ff == FormFactorMethod::RayCast { 0.05 } else { 0.02 };
        assert!(lost.abs() < allowed, "{method} {ff}: {} lost", s.solution.energy);
    }
}

#[test]
fn cornell_box_methods_agree_per_wall() {
    let scene = builtin("cornell").unwrap();
    let sizes = Sizes { patch: 0.25, element: 0.125 };
    let reference = solve_scene(
        &scene,
        &settings(Method::MatrixGaussSeidel, FormFactorMethod::Analytic, sizes),
        &mut quiet,
    )
    .unwrap();
    let want = object_means(&reference, scene.objects.len());
    println!("reference (matrix-gs analytic) {:?}; {}", reference.solution.stats, reference.solution.energy);
    for (method, ff) in [
        (Method::MatrixJacobi, FormFactorMethod::Analytic),
        (Method::Progressive, FormFactorMethod::Analytic),
        (Method::Progressive, FormFactorMethod::Hemicube),
        (Method::MatrixGaussSeidel, FormFactorMethod::RayCast),
        (Method::Hierarchical, FormFactorMethod::Analytic),
    ] {
        let s = solve_scene(&scene, &settings(method, ff, sizes), &mut quiet).unwrap();
        let got = object_means(&s, scene.objects.len());
        println!("{method} {ff}: {:?}; {}", s.solution.stats, s.solution.energy);
        for (o, (g, w)) in got.iter().zip(&want).enumerate() {
            let name = &scene.objects[o].name;
            if name == "light" {
                continue;
            }
            let err = ((*g - *w).abs() / w.max(Rgb::splat(1e-3))).max_element();
            println!("  {name:12} {g:?} vs {w:?}: {:.2}%", err * 100.0);
            assert!(err < 0.05, "{method} {ff}: {name} {g:?} vs {w:?}");
        }
    }
}

#[test]
fn energy_balances_and_a_hole_leaks() {
    let mut scene = furnace(0.0, 0.7);
    // One emitting patch on the floor, and a missing ceiling quarter.
    let light = scene.add_material(Material {
        emission: Rgb::splat(5.0),
        two_sided: false,
        ..Material::diffuse("light", Rgb::splat(0.0))
    });
    scene.add_object(
        "lamp",
        Shape::Polygon {
            vertices: vec![
                Vec3::new(-0.2, -0.99, 0.2),
                Vec3::new(0.2, -0.99, 0.2),
                Vec3::new(0.2, -0.99, -0.2),
                Vec3::new(-0.2, -0.99, -0.2),
            ],
            test: Default::default(),
        },
        light,
        Affine3A::IDENTITY,
    );
    let sizes = Sizes { patch: 0.5, element: 0.25 };
    let closed =
        solve_scene(&scene, &settings(Method::Progressive, FormFactorMethod::Analytic, sizes), &mut quiet)
            .unwrap();
    let en = closed.solution.energy;
    let total = en.absorbed + en.unshot + en.lost;
    assert!(((total - en.emitted).abs() / en.emitted).max_element() < 1e-3, "{en:?}");
    assert!(en.shares()[2].abs() < 0.01, "closed room loses {}", en);
    // Remove the ceiling's two triangles (y = +1): light escapes.
    let Shape::Mesh(m) = &scene.objects[0].shape else { panic!() };
    let mut m = (**m).clone();
    let keep: Vec<usize> =
        (0..m.indices.len()).filter(|&t| m.triangle(t).iter().any(|v| v.y < 0.999)).collect();
    m.indices = keep.iter().map(|&t| m.indices[t]).collect();
    m.material_ids = keep.iter().map(|&t| m.material_ids[t]).collect();
    scene.objects[0].shape = Shape::Mesh(std::sync::Arc::new(m));
    let open =
        solve_scene(&scene, &settings(Method::Progressive, FormFactorMethod::Analytic, sizes), &mut quiet)
            .unwrap();
    let lost = open.solution.energy.shares()[2];
    println!("open: {}", open.solution.energy);
    assert!(lost > 0.1, "an open ceiling must leak: {}", open.solution.energy);
}
