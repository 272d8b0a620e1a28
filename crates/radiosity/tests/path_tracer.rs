//! Radiosity against the path tracer on the diffuse Cornell box: the mean radiance leaving
//! each wall and box, estimated independently by Monte Carlo path tracing (rays fired at
//! points of each surface from just in front of it), must agree within 5%.

use glam::Vec3A;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};
use prism_radiosity::Sizes;
use prism_radiosity::formfactor::FormFactorMethod;
use prism_radiosity::pipeline::{Settings, quiet, solve_scene};
use prism_radiosity::solve::{Method, SolveSettings};
use prism_radiosity::transport::FormFactorSettings;
use prism_scene::builtin::builtin;
use prism_trace::media::Media;
use prism_trace::path::{PathOptions, PathTracer};
use prism_trace::{Emitters, RayStats, World};
use rayon::prelude::*;

#[test]
fn matrix_radiosity_matches_the_path_tracer_per_surface() {
    compare(
        &Settings {
            // Patches as small as elements: the sources' radiosity is then not averaged over
            // large patches (with 0.25 patches the boxes come out 3-5% dark).
            sizes: Some(Sizes { patch: 0.125, element: 0.125 }),
            form_factors: FormFactorSettings {
                method: FormFactorMethod::Analytic,
                samples: 8,
                ..Default::default()
            },
            solve: SolveSettings { method: Method::MatrixGaussSeidel, tolerance: 1e-5, ..Default::default() },
            ..Default::default()
        },
        0.05,
    );
}

#[test]
fn hierarchical_radiosity_matches_the_path_tracer_per_surface() {
    compare(
        &Settings {
            sizes: Some(Sizes { patch: 0.5, element: 0.0625 }),
            form_factors: FormFactorSettings {
                method: FormFactorMethod::Analytic,
                samples: 8,
                ..Default::default()
            },
            solve: SolveSettings {
                method: Method::Hierarchical,
                tolerance: 1e-5,
                f_eps: 0.02,
                ..Default::default()
            },
            ..Default::default()
        },
        // Links between large nodes carry a constant form factor over each: the floor and the
        // small box come out 4-5% off at this oracle, the walls within 2%.
        0.06,
    );
}

fn compare(settings: &Settings, tolerance: f32) {
    let mut scene = builtin("cornell").unwrap();
    scene.settings.max_depth = 64; // radiosity sums every bounce
    let solved = solve_scene(&scene, settings, &mut quiet).unwrap();
    let d = &solved.solution.discrete;

    let world = World::new(&scene);
    let emitters = Emitters::new(&world);
    let media = Media::new(&scene.media, 32);
    let pt = PathTracer {
        world: &world,
        emitters: &emitters,
        lights: &scene.lights,
        media: &media,
        background: Rgb::ZERO,
        env: None,
        footprint: (0.0, 0.0),
        opts: PathOptions { max_depth: 64, rr_depth: 8, blinn: false },
    };
    const SPP: u32 = 48;
    // Per element: the path-traced radiance leaving its centre toward its normal.
    let traced: Vec<Rgb> = (0..d.len())
        .into_par_iter()
        .map(|e| {
            let n = Vec3A::from(d.normal[e]);
            let p = Vec3A::from(d.centre[e]);
            let ray = Ray::new(p + n * 1e-3, -n);
            let mut sum = Rgb::ZERO;
            let mut stats = RayStats::default();
            for i in 0..SPP {
                let mut s = Sampler::new(7, e as u64, i as u64);
                sum += pt.radiance(&ray, &mut s, &mut stats);
            }
            sum / SPP as f32
        })
        .collect();
    let objects = scene.objects.len();
    let (mut rad, mut pth, mut area) =
        (vec![Rgb::ZERO; objects], vec![Rgb::ZERO; objects], vec![0.0f32; objects]);
    for (e, traced) in traced.iter().enumerate() {
        let node = &solved.hierarchy.nodes[d.elements[e] as usize];
        let o = solved.hierarchy.surfaces[node.surface as usize].object as usize;
        rad[o] += solved.solution.radiosity[e] / std::f32::consts::PI * d.area[e];
        pth[o] += *traced * d.area[e];
        area[o] += d.area[e];
    }
    for o in 0..objects {
        let name = &scene.objects[o].name;
        let (r, p) = (rad[o] / area[o], pth[o] / area[o]);
        let err = ((r - p).abs() / p.max(Rgb::splat(1e-3))).max_element();
        println!("{name:12} radiosity {r:?} path {p:?}: {:.2}%", err * 100.0);
        if name != "light" {
            assert!(err < tolerance, "{name}: radiosity {r:?} vs path tracer {p:?}");
        }
    }
}
