//! The view-independent output: coloured meshes, their display, light maps.

use std::collections::HashMap;
use std::f32::consts::PI;
use std::path::PathBuf;

use glam::{Vec2, Vec3};
use prism_core::shape::InsideTest;
use prism_core::tonemap::{ToneMap, ToneSettings};
use prism_core::{Camera, CameraKind, Mesh, Rgb};
use prism_radiosity::display::{DisplayOptions, Shading, render};
use prism_radiosity::lightmap::{LightmapOptions, bake, coarse_mesh, write_lightmap};
use prism_radiosity::output::{ColouredMesh, coloured_mesh};
use prism_radiosity::{Discrete, Hierarchy, Sizes, scene_surfaces};
use prism_scene::builtin::builtin;
use prism_scene::{ColorSource, Material, Scene, Shape};
use prism_trace::World;
use prism_trace::optics::{FresnelMode, fresnel_dielectric};

fn cornell(sizes: Sizes) -> (Scene, Hierarchy, Discrete) {
    let scene = builtin("cornell").unwrap();
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let h = Hierarchy::build(&scene, input, sizes).unwrap();
    let d = Discrete::new(&h);
    (scene, h, d)
}

fn material_of(h: &Hierarchy, d: &Discrete, e: usize) -> u32 {
    h.surfaces[h.nodes[d.elements[e] as usize].surface as usize].material
}

fn surface_of(h: &Hierarchy, d: &Discrete, e: usize) -> u32 {
    h.nodes[d.elements[e] as usize].surface
}

/// A scene with nothing in it but `camera`.
fn empty_scene(camera: Camera) -> Scene {
    let mut s = builtin("cornell").unwrap();
    s.objects.clear();
    s.materials.clear();
    s.lights.clear();
    s.camera = camera;
    s
}

fn quad(c: [[f32; 3]; 4]) -> Shape {
    Shape::Polygon { vertices: c.iter().map(|&p| Vec3::from(p)).collect(), test: InsideTest::EdgeSide }
}

fn looking_down_z(eye: Vec3, fov_deg: f32, size: u32) -> Camera {
    let kind = CameraKind::Pinhole { fov: fov_deg.to_radians() };
    Camera::look_at(kind, eye, eye - Vec3::Z, Vec3::Y, size, size).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("radiosity-output/{name}"))
}

#[test]
fn constant_field_gives_b_over_pi_at_every_vertex() {
    let (_, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let b = Rgb::new(1.5, 2.0, 2.5);
    let m = coloured_mesh(&h, &d, &vec![b; d.len()]);
    m.mesh.validate("coloured mesh").unwrap();
    assert!(m.mesh.colors.iter().all(|&c| c == b / PI));
    assert!(m.radiosity.iter().all(|&r| r == b));
    assert!(m.element_radiance.iter().all(|&c| c == b / PI));
    let total: f64 = d.area.iter().map(|&a| a as f64).sum();
    assert!((m.mesh.area() - total).abs() < 1e-4 * total, "the mesh covers every element");
    assert_eq!(m.t_vertices, 0, "a uniform subdivision has no T-vertices");
}

#[test]
fn creases_and_materials_are_not_averaged() {
    let (scene, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let red = scene.materials.iter().position(|m| m.name == "red").unwrap() as u32;
    let back_wall = h.surfaces.iter().position(|s| s.normal.z > 0.999).unwrap() as u32;
    let (b_red, b_white, b_back) = (Rgb::new(2.0, 0.1, 0.1), Rgb::splat(1.0), Rgb::splat(0.3));
    let b: Vec<Rgb> = (0..d.len())
        .map(|e| match (material_of(&h, &d, e), surface_of(&h, &d, e)) {
            (m, _) if m == red => b_red,
            (_, s) if s == back_wall => b_back,
            _ => b_white,
        })
        .collect();
    let m = coloured_mesh(&h, &d, &b);
    // Every triangle's vertices carry exactly its own element's value: no colour crosses the
    // red/white crease, nor the white/white one between the floor and the back wall.
    for (t, tri) in m.mesh.indices.iter().enumerate() {
        let own = b[m.element[t] as usize];
        for &v in tri {
            assert_eq!(m.radiosity[v as usize], own, "triangle {t} of element {}", m.element[t]);
        }
    }
    // The corner line of the red wall and the floor keeps two vertices per point.
    let on_corner = |p: Vec3| (p.x + 1.0).abs() < 1e-5 && (p.y + 1.0).abs() < 1e-5;
    let mut at: HashMap<[i32; 3], Vec<Rgb>> = HashMap::new();
    for (v, &p) in m.mesh.positions.iter().enumerate() {
        if on_corner(p) {
            at.entry((p * 1e4).round().as_ivec3().to_array()).or_default().push(m.radiosity[v]);
        }
    }
    assert!(at.len() >= 9, "{} corner points", at.len());
    for (p, values) in &at {
        // Red wall, floor, and at z = -1 also the back wall: never one averaged vertex.
        assert!(values.contains(&b_red) && values.contains(&b_white), "{p:?}: {values:?}");
        assert!(values.iter().all(|v| [b_red, b_white, b_back].contains(v)), "{p:?}: {values:?}");
    }
}

/// Checks that triangles `tris` of `mesh` form one disc: every edge used once each way, or
/// once on the border, and the border edges all satisfy `on_border`.
fn assert_conforming_disc(mesh: &Mesh, tris: &[usize], on_border: impl Fn(Vec3) -> bool) {
    let sub = Mesh {
        positions: mesh.positions.clone(),
        indices: tris.iter().map(|&t| mesh.indices[t]).collect(),
        ..Default::default()
    };
    let topo = sub.topology();
    assert_eq!(topo.bad_edges, 0, "{topo:?}");
    assert_eq!(topo.components, 1, "{topo:?}");
    assert_eq!(topo.euler, 1, "a disc: {topo:?}");
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &sub.indices {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut border = 0;
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            border += 1;
            let (pa, pb) = (mesh.positions[a as usize], mesh.positions[b as usize]);
            assert!(on_border(pa) && on_border(pb) && on_border((pa + pb) * 0.5), "inner crack {pa} - {pb}");
        }
    }
    assert_eq!(border, topo.boundary_edges);
}

#[test]
fn subdivided_square_has_no_t_junctions() {
    let mut scene = empty_scene(looking_down_z(Vec3::new(0.0, 0.0, 5.0), 40.0, 8));
    let white = scene.add_material(Material::diffuse("white", Rgb::splat(0.5)));
    scene.add_object(
        "square",
        quad([[0., 0., 0.], [2., 0., 0.], [2., 2., 0.], [0., 2., 0.]]),
        white,
        Default::default(),
    );
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let mut h = Hierarchy::build(&scene, input, Sizes { patch: 1.0, element: 1.0 }).unwrap();
    assert_eq!(Discrete::new(&h).len(), 4);
    // One element split twice (in one corner), a neighbour once: three levels side by side.
    let first = Discrete::new(&h).elements[0];
    let kids = h.subdivide(first);
    h.subdivide(kids.start + 2);
    let second =
        Discrete::new(&h).elements.iter().copied().find(|&n| h.nodes[n as usize].depth == 1).unwrap();
    h.subdivide(second);
    let d = Discrete::new(&h);
    let b: Vec<Rgb> = d.centre.iter().map(|c| Rgb::new(c.x, c.y, 1.0)).collect();
    let m = coloured_mesh(&h, &d, &b);
    assert!(m.t_vertices >= 4, "{} T-vertices", m.t_vertices);
    let on_border = |p: Vec3| [p.x, p.y, 2.0 - p.x, 2.0 - p.y].iter().any(|c| c.abs() < 1e-5);
    let all: Vec<usize> = (0..m.mesh.triangle_count()).collect();
    assert_conforming_disc(&m.mesh, &all, on_border);
    let area: f64 = m.mesh.area();
    assert!((area - 4.0).abs() < 1e-5);
    // Every triangle faces the square's front.
    for i in 0..m.mesh.triangle_count() {
        let [a, b, c] = m.mesh.triangle(i);
        assert!((b - a).cross(c - a).z > 0.0, "triangle {i} is flipped or degenerate");
    }
}

#[test]
fn adaptively_subdivided_cornell_floor_is_conforming() {
    let (scene, mut h, d0) = cornell(Sizes { patch: 0.5, element: 0.5 });
    let floor =
        h.surfaces.iter().position(|s| s.normal.y > 0.999 && s.polygon.centroid().y < -0.99).unwrap() as u32;
    // Split some floor elements once, twice or three times, as adaptive subdivision would.
    let mut leaves: Vec<u32> =
        d0.elements.iter().copied().filter(|&n| h.nodes[n as usize].surface == floor).collect();
    for round in 0..3 {
        let mut next = Vec::new();
        for (i, &n) in leaves.iter().enumerate() {
            if (i * 7 + round * 3) % 5 < 2 {
                next.extend(h.subdivide(n));
            }
        }
        leaves = next;
    }
    let d = Discrete::new(&h);
    let b: Vec<Rgb> = d.centre.iter().map(|c| Rgb::splat(2.0 + c.x)).collect();
    let m = coloured_mesh(&h, &d, &b);
    assert!(m.t_vertices > 0);
    let white = scene.materials.iter().position(|m| m.name == "white").unwrap() as u32;
    let tris: Vec<usize> = (0..m.mesh.triangle_count()).filter(|&t| m.surface[t] == floor).collect();
    assert!(m.mesh.material_ids[tris[0]] == white);
    let on_border = |p: Vec3| (1.0 - p.x.abs()).abs() < 1e-5 || (1.0 - p.z.abs()).abs() < 1e-5;
    assert_conforming_disc(&m.mesh, &tris, on_border);
}

/// The cornell box with a made-up solution, constant per material, and its display.
fn cornell_display(shading: Shading) -> (Scene, Vec<Rgb>, prism_core::HdrImage) {
    let (mut scene, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    scene.settings.background = Rgb::new(0.1, 0.2, 0.3);
    scene.camera.width = 96;
    scene.camera.height = 96;
    let value = |m: u32| Rgb::new(1.0 + m as f32, 2.0 + 0.5 * m as f32, 0.25 * (m + 1) as f32) * PI;
    let b: Vec<Rgb> = (0..d.len()).map(|e| value(material_of(&h, &d, e))).collect();
    let m = coloured_mesh(&h, &d, &b);
    let opts = DisplayOptions { shading, ..Default::default() };
    let img = render(&scene, &scene.camera, &m, &opts);
    let per_material = (0..scene.materials.len() as u32).map(|m| value(m) / PI).collect();
    (scene, per_material, img)
}

#[test]
fn display_of_cornell_covers_what_the_ray_tracer_hits() {
    for shading in [Shading::Gouraud, Shading::Flat] {
        let (scene, per_material, img) = cornell_display(shading);
        let world = World::new(&scene);
        let cam = &scene.camera;
        let (mut hits, mut other_surface) = (0, 0);
        for y in 0..cam.height as usize {
            for x in 0..cam.width as usize {
                let ray = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.5);
                let px = img.get(x, y);
                match world.intersect(&ray) {
                    None => assert_eq!(px, scene.settings.background, "pixel {x},{y} should miss"),
                    Some(hit) => {
                        hits += 1;
                        assert_ne!(px, scene.settings.background, "pixel {x},{y} should show a surface");
                        // L = B / pi exactly: the constant is reproduced without rounding.
                        if px != per_material[hit.material as usize] {
                            other_surface += 1;
                            assert!(per_material.contains(&px), "pixel {x},{y}: {px}");
                        }
                    }
                }
            }
        }
        // The box is closed but for its front: almost the whole image is inside it.
        assert!(hits > 90 * 90, "{hits} hits");
        // Only where two surfaces meet may the two tracers pick different sides.
        assert!(other_surface <= 10, "{other_surface} pixels show another surface");
    }
}

#[test]
fn flat_shading_shows_each_elements_own_value() {
    let (mut scene, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    scene.camera.width = 48;
    scene.camera.height = 48;
    let b: Vec<Rgb> = (0..d.len()).map(|e| Rgb::new(e as f32, (e % 7) as f32, 1.0)).collect();
    let m = coloured_mesh(&h, &d, &b);
    let flat =
        render(&scene, &scene.camera, &m, &DisplayOptions { shading: Shading::Flat, ..Default::default() });
    let smooth = render(&scene, &scene.camera, &m, &DisplayOptions::default());
    let world = World::new(&scene);
    let cam = &scene.camera;
    let mut checked = 0;
    for y in 0..48 {
        for x in 0..48 {
            let ray = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.5);
            let Some(hit) = world.intersect(&ray) else { continue };
            let p = Vec3::from(hit.point);
            // The element containing the hit, well inside it.
            let inside = |e: usize| {
                let v = d.polygon[e].vertices();
                (p - v[0]).dot(d.normal[e]).abs() < 1e-4
                    && (0..v.len()).all(|i| {
                        let edge = v[(i + 1) % v.len()] - v[i];
                        edge.cross(p - v[i]).dot(d.normal[e]) > 1e-3 * edge.length()
                    })
            };
            if let Some(e) = (0..d.len()).find(|&e| inside(e)) {
                assert_eq!(flat.get(x, y), b[e] / PI, "pixel {x},{y}");
                checked += 1;
            }
        }
    }
    assert!(checked > 1500, "{checked}");
    assert!(flat.pixels.iter().zip(&smooth.pixels).filter(|(a, b)| a != b).count() > 1000);
}

#[test]
fn gouraud_display_interpolates_a_linear_field_exactly_inside_walls() {
    let (mut scene, h, d) = cornell(Sizes { patch: 0.5, element: 0.125 });
    scene.camera.width = 64;
    scene.camera.height = 64;
    let field = |p: Vec3| Rgb::new(1.0 + 0.3 * p.x + 0.2 * p.y, 1.0 - 0.25 * p.y, 0.5 + 0.1 * p.x);
    let b: Vec<Rgb> = d.centre.iter().map(|&c| field(c) * PI).collect();
    let m = coloured_mesh(&h, &d, &b);
    let img = render(&scene, &scene.camera, &m, &DisplayOptions::default());
    let world = World::new(&scene);
    let mut checked = 0;
    for y in 0..64 {
        for x in 0..64 {
            let ray =
                scene.camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.5);
            let Some(hit) = world.intersect(&ray) else { continue };
            let p = Vec3::from(hit.point);
            // On the back wall, two elements away from its border (vertex means lean inward
            // there); vertex means of a linear field are exact inside, and so is Gouraud.
            if (p.z + 1.0).abs() > 1e-4 || p.x.abs() > 0.75 || p.y.abs() > 0.75 {
                continue;
            }
            let err = (img.get(x, y) - field(p)).abs().max_element();
            assert!(err < 1e-4, "pixel {x},{y} at {p}: {} vs {}", img.get(x, y), field(p));
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked}");
}

/// A wall at z = `wall_z` facing `facing`, something at z = 0, a camera at z = 5 looking at it.
fn specular_scene(
    thing: Material,
    wall_z: f32,
    facing: f32,
    box_glass: bool,
) -> (Scene, Hierarchy, Discrete) {
    let mut scene = empty_scene(looking_down_z(Vec3::new(0.0, 0.0, 5.0), 20.0, 33));
    let wall = scene.add_material(Material::diffuse("wall", Rgb::splat(0.5)));
    let thing = scene.add_material(thing);
    let s = 20.0;
    let corners = if facing > 0.0 {
        [[-s, -s, wall_z], [s, -s, wall_z], [s, s, wall_z], [-s, s, wall_z]]
    } else {
        [[-s, -s, wall_z], [-s, s, wall_z], [s, s, wall_z], [s, -s, wall_z]]
    };
    scene.add_object("wall", quad(corners), wall, Default::default());
    if box_glass {
        let shape = Shape::Box { min: Vec3::new(-1.0, -1.0, -0.1), max: Vec3::new(1.0, 1.0, 0.1) };
        scene.add_object("slab", shape, thing, Default::default());
    } else {
        scene.add_object(
            "thing",
            quad([[-1., -1., 0.], [1., -1., 0.], [1., 1., 0.], [-1., 1., 0.]]),
            thing,
            Default::default(),
        );
    }
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let h = Hierarchy::build(&scene, input, Sizes { patch: 10.0, element: 10.0 }).unwrap();
    let d = Discrete::new(&h);
    (scene, h, d)
}

#[test]
fn mirror_shows_the_wall_times_its_reflectance() {
    let mirror = Material {
        mirror: Rgb::splat(0.8),
        diffuse: ColorSource::constant(Rgb::splat(0.1)),
        ..Material::diffuse("mirror", Rgb::ZERO)
    };
    // The wall is behind the camera, facing the mirror.
    let (scene, h, d) = specular_scene(mirror, 10.0, -1.0, false);
    let wall = scene.materials.iter().position(|m| m.name == "wall").unwrap() as u32;
    let b: Vec<Rgb> = (0..d.len())
        .map(|e| if material_of(&h, &d, e) == wall { Rgb::splat(0.5 * PI) } else { Rgb::splat(0.1 * PI) })
        .collect();
    let m = coloured_mesh(&h, &d, &b);
    let on = render(&scene, &scene.camera, &m, &DisplayOptions::default());
    let off = render(&scene, &scene.camera, &m, &DisplayOptions { specular: false, ..Default::default() });
    for (a, b) in on.pixels.iter().zip(&off.pixels) {
        assert!((*a - Rgb::splat(0.1 + 0.8 * 0.5)).abs().max_element() < 1e-6, "{a}");
        assert!((*b - Rgb::splat(0.1)).abs().max_element() < 1e-6, "{b}");
    }
}

fn glass() -> Material {
    Material { transparency: 1.0, ior: 1.5, ..Material::diffuse("glass", Rgb::ZERO) }
}

#[test]
fn glass_pane_transmits_the_wall_and_reflects_the_background_by_fresnel() {
    let (mut scene, h, d) = specular_scene(glass(), -2.0, 1.0, false);
    scene.settings.background = Rgb::splat(0.25);
    assert_eq!(h.surfaces.len(), 1, "glass is not a patch");
    let m = coloured_mesh(&h, &d, &vec![Rgb::splat(0.5 * PI); d.len()]);
    let img = render(&scene, &scene.camera, &m, &DisplayOptions::default());
    let cam = &scene.camera;
    for y in 0..33 {
        for x in 0..33 {
            let ray = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.5);
            let f = fresnel_dielectric(-ray.dir.z, 1.0 / 1.5, FresnelMode::Exact);
            let want = (1.0 - f) * 0.5 + f * 0.25;
            assert!(
                (img.get(x, y) - Rgb::splat(want)).abs().max_element() < 1e-5,
                "{x},{y}: {}",
                img.get(x, y)
            );
        }
    }
    // Normal incidence: 4% reflected.
    assert!((img.get(16, 16).x - (0.96 * 0.5 + 0.04 * 0.25)).abs() < 1e-5);
    // Without the specular pass glass is not there at all.
    let off = render(&scene, &scene.camera, &m, &DisplayOptions { specular: false, ..Default::default() });
    assert!(off.pixels.iter().all(|p| (*p - Rgb::splat(0.5)).abs().max_element() < 1e-6));
}

#[test]
fn glass_slab_sums_its_inner_reflections() {
    let (mut scene, h, d) = specular_scene(glass(), -2.0, 1.0, true);
    scene.settings.background = Rgb::splat(0.25);
    let m = coloured_mesh(&h, &d, &vec![Rgb::splat(0.5 * PI); d.len()]);
    // Keep the weak inner paths (F^3 = 6e-5) that the default weight cut-off drops.
    let img = render(&scene, &scene.camera, &m, &DisplayOptions { min_weight: 1e-9, ..Default::default() });
    // Straight through two faces, each reflecting F: the wall is seen through
    // (1 - F)^2 (1 + F^2 + F^4 + ...) = (1 - F) / (1 + F), the background in the rest.
    let f = fresnel_dielectric(1.0, 1.0 / 1.5, FresnelMode::Exact);
    let t = (1.0 - f) / (1.0 + f);
    let want = 0.5 * t + 0.25 * (1.0 - t);
    let got = img.get(16, 16).x;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    // A single pass through both faces would miss the inner reflections by F^2 (1 - F)^2 / 4.
    assert!((got - (0.5 * (1.0 - f).powi(2) + 0.25 * (1.0 - (1.0 - f).powi(2)))).abs() > 1e-4);
}

#[test]
fn supersampled_display_is_deterministic_and_averages() {
    let (scene, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let b: Vec<Rgb> = d.centre.iter().map(|c| Rgb::splat(1.0 + c.x)).collect();
    let m = coloured_mesh(&h, &d, &b);
    let mut cam = scene.camera.clone();
    cam.width = 24;
    cam.height = 24;
    let opts = DisplayOptions { spp: 4, seed: 7, ..Default::default() };
    let a = render(&scene, &cam, &m, &opts);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let b1 = pool.install(|| render(&scene, &cam, &m, &opts));
    assert_eq!(a, b1, "the image does not depend on threads");
    let one = render(&scene, &cam, &m, &DisplayOptions::default());
    let diff =
        a.pixels.iter().zip(&one.pixels).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f32::max);
    assert!(diff > 0.0 && diff < 0.5, "{diff}");
}

/// One colour per surface, distinct.
fn per_surface(h: &Hierarchy, d: &Discrete) -> (Vec<Rgb>, Vec<Rgb>) {
    let value = |s: u32| Rgb::new(0.1 + s as f32 * 0.05, 0.5, 1.0 - s as f32 * 0.03) * PI;
    let b = (0..d.len()).map(|e| value(surface_of(h, d, e))).collect();
    (b, (0..h.surfaces.len() as u32).map(|s| value(s) / PI).collect())
}

#[test]
fn lightmap_of_constant_surfaces_is_exact_and_does_not_bleed() {
    let (_, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let (b, want) = per_surface(&h, &d);
    let m = coloured_mesh(&h, &d, &b);
    let lm = bake(&h, &m, &LightmapOptions { texel: 0.05, ..Default::default() }).unwrap();
    assert_eq!(lm.charts.len(), h.surfaces.len());
    let mut owner = vec![u32::MAX; lm.atlas.width * lm.atlas.height];
    for (s, c) in lm.charts.iter().enumerate() {
        for y in c.y..c.y + c.height {
            for x in c.x..c.x + c.width {
                let k = y as usize * lm.atlas.width + x as usize;
                assert_eq!(owner[k], u32::MAX, "charts {} and {s} overlap", owner[k]);
                owner[k] = s as u32;
                assert_eq!(lm.atlas.get(x as usize, y as usize), want[s], "surface {s} at {x},{y}");
            }
        }
    }
    // A 2 x 2 wall at 0.05 per texel: 40 x 40 texels inside a one-texel gutter.
    let floor = h.surfaces.iter().position(|s| s.normal.y > 0.999 && s.polygon.centroid().y < -0.99).unwrap();
    assert_eq!((lm.charts[floor].width, lm.charts[floor].height), (42, 42));
    // A viewer's bilinear lookups anywhere on a polygon, edges included, see only its value.
    let coarse = coarse_mesh(&h, &lm);
    for (t, tri) in coarse.indices.iter().enumerate() {
        let uv = tri.map(|v| coarse.uvs[v as usize]);
        let owner_surface = surface_of_coarse(&h, t);
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.3, 0.3), (0.5, 0.5), (0.999, 0.0)] {
            let p = uv[0] + (uv[1] - uv[0]) * u + (uv[2] - uv[0]) * v;
            let got = lm.sample(p);
            assert!(
                (got - want[owner_surface]).abs().max_element() < 1e-6,
                "{got} vs {}",
                want[owner_surface]
            );
        }
    }
}

/// The surface of coarse-mesh triangle `t` (one triangle per triangle surface, two per quad).
fn surface_of_coarse(h: &Hierarchy, t: usize) -> usize {
    let mut first = 0;
    for (s, surface) in h.surfaces.iter().enumerate() {
        let n = surface.polygon.count as usize - 2;
        if t < first + n {
            return s;
        }
        first += n;
    }
    panic!("triangle {t} past the end");
}

#[test]
fn lightmap_of_a_gradient_matches_it_at_texel_centres() {
    let mut scene = empty_scene(looking_down_z(Vec3::new(0.0, 0.0, 5.0), 40.0, 8));
    let white = scene.add_material(Material::diffuse("white", Rgb::splat(0.5)));
    scene.add_object(
        "square",
        quad([[0., 0., 0.], [2., 0., 0.], [2., 2., 0.], [0., 2., 0.]]),
        white,
        Default::default(),
    );
    let tri = [[3., 0., 0.], [5., 0., 0.], [3., 2., 0.]];
    scene.add_object(
        "triangle",
        Shape::Polygon { vertices: tri.iter().map(|&p| Vec3::from(p)).collect(), test: InsideTest::EdgeSide },
        white,
        Default::default(),
    );
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let element = 0.125;
    let h = Hierarchy::build(&scene, input, Sizes { patch: 0.5, element }).unwrap();
    let d = Discrete::new(&h);
    let g = Vec3::new(0.3, -0.2, 0.0);
    let field = |p: Vec3| Rgb::new(1.0 + g.dot(p), 2.0 - g.dot(p), 1.5);
    let b: Vec<Rgb> = d.centre.iter().map(|&c| field(c) * PI).collect();
    let m = coloured_mesh(&h, &d, &b);
    let texel = 0.05;
    let lm = bake(&h, &m, &LightmapOptions { texel, ..Default::default() }).unwrap();
    let mut inner = 0;
    for (s, c) in lm.charts.iter().enumerate() {
        let poly = &h.surfaces[s].polygon;
        let v = poly.vertices();
        for j in 0..c.height - 2 {
            for i in 0..c.width - 2 {
                let p =
                    c.origin + c.axis_x * ((i as f32 + 0.5) * texel) + c.axis_y * ((j as f32 + 0.5) * texel);
                // Distance inside the polygon (negative outside).
                let depth = (0..v.len())
                    .map(|k| {
                        let e = (v[(k + 1) % v.len()] - v[k]).normalize();
                        e.cross(p - v[k]).dot(h.surfaces[s].normal)
                    })
                    .fold(f32::INFINITY, f32::min);
                if depth < 0.0 {
                    continue;
                }
                let got = lm.atlas.get((c.x + 1 + i) as usize, (c.y + 1 + j) as usize);
                let err = (got - field(p)).abs().max_element();
                // Vertex means are exact inside; on the border they lean half an element in.
                let bound = if depth > 2.0 * element { 1e-4 } else { g.length() * element + 1e-4 };
                assert!(err < bound, "surface {s} texel {i},{j} at {p}: {got} vs {}", field(p));
                inner += (depth > 2.0 * element) as usize;
            }
        }
    }
    assert!(inner > 1000, "{inner}");
}

#[test]
fn coarse_mesh_has_one_polygon_per_surface() {
    let (_, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let (b, _) = per_surface(&h, &d);
    let m = coloured_mesh(&h, &d, &b);
    let lm = bake(&h, &m, &LightmapOptions::default()).unwrap();
    let coarse = coarse_mesh(&h, &lm);
    coarse.validate("coarse").unwrap();
    let corners: usize = h.surfaces.iter().map(|s| s.polygon.count as usize).sum();
    assert_eq!(coarse.vertex_count(), corners);
    assert_eq!(coarse.triangle_count(), corners - 2 * h.surfaces.len());
    assert!((coarse.area() - h.total_area()).abs() < 1e-4);
    for (t, tri) in coarse.indices.iter().enumerate() {
        let (lo, hi) = lm.uv_rect(surface_of_coarse(&h, t));
        for &v in tri {
            let uv = coarse.uvs[v as usize];
            assert!(uv.cmpge(lo - 1e-6).all() && uv.cmple(hi + 1e-6).all(), "{uv} outside {lo}..{hi}");
        }
    }
}

#[test]
fn bad_lightmap_settings_are_errors() {
    let (_, h, d) = cornell(Sizes { patch: 1.0, element: 1.0 });
    let m = coloured_mesh(&h, &d, &vec![Rgb::ONE; d.len()]);
    assert!(bake(&h, &m, &LightmapOptions { texel: 0.0, ..Default::default() }).is_err());
    assert!(bake(&h, &m, &LightmapOptions { texel: 1e-4, ..Default::default() }).is_err(), "too many texels");
}

#[test]
fn files_round_trip() {
    let dir = tmp("files");
    let (_, h, d) = cornell(Sizes { patch: 0.5, element: 0.25 });
    let b: Vec<Rgb> = d.centre.iter().map(|c| Rgb::new(1.0 + c.x, 1.0 + c.y, 1.0 + c.z)).collect();
    let m: ColouredMesh = coloured_mesh(&h, &d, &b);
    let tone = ToneSettings::new(-1.0, ToneMap::Reinhard);
    let shown = m.display_colours(&tone);
    assert!(shown.iter().all(|c| c.cmpge(Rgb::ZERO).all() && c.cmple(Rgb::ONE).all()));
    for name in ["mesh.ply", "mesh.glb", "mesh.gltf", "mesh.obj"] {
        let path = dir.join(name);
        m.write(&path, &tone).unwrap();
        let back = prism_scene::mesh_io::load_mesh_file(&path).unwrap().mesh;
        assert_eq!(back.vertex_count(), m.mesh.vertex_count(), "{name}");
        assert_eq!(back.triangle_count(), m.mesh.triangle_count(), "{name}");
        // PLY stores 8-bit sRGB: within half a step after decoding.
        let tol = if name.ends_with("ply") { 0.01 } else { 1e-6 };
        for (x, y) in back.colors.iter().zip(&shown) {
            assert!((*x - *y).abs().max_element() < tol, "{name}: {x} vs {y}");
        }
    }
    let gltf = std::fs::read_to_string(dir.join("mesh.gltf")).unwrap();
    assert!(gltf.contains("KHR_materials_unlit"));

    let lm = bake(&h, &m, &LightmapOptions::default()).unwrap();
    write_lightmap(&h, &lm, &dir.join("coarse.obj"), &dir.join("atlas.png"), &tone).unwrap();
    let mtl = std::fs::read_to_string(dir.join("coarse.mtl")).unwrap();
    assert!(mtl.contains("map_Kd atlas.png"), "{mtl}");
    let obj = prism_scene::mesh_io::load_mesh_file(&dir.join("coarse.obj")).unwrap();
    assert_eq!(obj.mesh.triangle_count(), coarse_mesh(&h, &lm).triangle_count());
    assert_eq!(obj.materials.len(), 1);
    write_lightmap(&h, &lm, &dir.join("coarse.glb"), &dir.join("atlas.exr"), &ToneSettings::default())
        .unwrap();
    let exr = prism_core::image_io::read_image(&dir.join("atlas.exr")).unwrap();
    assert_eq!(exr, lm.atlas);
    assert!(!prism_scene::mesh_io::load_mesh_file(&dir.join("coarse.glb")).unwrap().mesh.uvs.is_empty());
    std::fs::remove_dir_all(&dir).ok();
}
