//! The built-in scenes are what their descriptions promise.

use prism_scene::builtin::{BUILTINS, builtin, cornell};
use prism_scene::{Shape, builtin::is_builtin};

#[test]
fn cornell_matches_mitsuba_cornell_box() {
    let s = cornell();
    assert_eq!((s.camera.width, s.camera.height), (256, 256));
    assert!((s.camera.position() - glam::Vec3A::new(0.0, 0.0, 3.9)).length() < 1e-6);
    // 5 walls + light as rectangles, two boxes of 12 triangles.
    assert_eq!(s.objects.len(), 8);
    assert_eq!(s.triangle_count(), 24);
    let light = s.materials.iter().find(|m| m.is_emissive()).unwrap();
    assert_eq!(light.emission.to_array(), [18.387, 13.9873, 6.75357]);
    assert!(s.materials.iter().all(|m| !m.two_sided), "Mitsuba's diffuse is one-sided");
    // The small box spans y in [-1, -0.4] (cornell_box.md).
    let small = s.objects.iter().find(|o| o.name == "small-box").unwrap();
    let Shape::Mesh(m) = &small.shape else { panic!() };
    let b = m.bounds();
    assert!((b.min.y + 1.0).abs() < 1e-5 && (b.max.y + 0.4).abs() < 1e-5);
    // Its corners as listed there.
    let want = [(0.13582, 0.005397), (0.709603, 0.18082), (0.53418, 0.754603), (-0.039603, 0.57918)];
    for (x, z) in want {
        assert!(
            m.positions.iter().any(|p| (p.x - x).abs() < 1e-4 && (p.z - z).abs() < 1e-4),
            "corner {x},{z}"
        );
    }
}

#[test]
fn every_builtin_builds_or_explains_what_data_it_needs() {
    for (name, _) in BUILTINS {
        assert!(is_builtin(name));
        match builtin(name) {
            Ok(s) => assert!(!s.objects.is_empty(), "{name}"),
            Err(e) => {
                assert!(prism_core::test_data::data_dir().is_none(), "{name} failed with data present: {e}");
                assert!(e.to_string().contains("PRISM_DATA"), "{e}");
            }
        }
    }
    let e = builtin("teapot-of-doom").unwrap_err().to_string();
    assert!(e.contains("built-ins: cornell"), "{e}");
}

#[test]
fn spheres_has_a_thousand_spheres() {
    let s = builtin("spheres").unwrap();
    assert_eq!(s.objects.iter().filter(|o| o.shape.kind() == "sphere").count(), 1000);
}

/// A mesh file is shown under our lights unless it brings its own: McGuire's Cornell box has
/// an emissive ceiling light, and ours (outside its closed room) would take most light
/// samples and be blocked. A faint glow keeps ours.
#[test]
fn mesh_scenes_keep_their_own_lights() {
    let Some(path) = prism_core::test_data::data_file("meshes/cornell_box/mcguire/CornellBox-Original.obj")
    else {
        return;
    };
    let lit =
        prism_scene::builtin::scene_from_mesh("box", prism_scene::mesh_io::load_mesh_file(&path).unwrap());
    assert!(lit.lights.is_empty() && !lit.objects.iter().any(|o| o.name == "light"), "no light added");
    let emissive = lit.materials.iter().filter(|m| m.is_emissive()).count();
    assert_eq!(emissive, 1, "the box's own light");
    // A faint glow (the same light at 1/100 of its power) does not light a scene: ours stay.
    let mut faint = prism_scene::mesh_io::load_mesh_file(&path).unwrap();
    faint.materials.iter_mut().for_each(|m| m.emission *= 0.01);
    let faint = prism_scene::builtin::scene_from_mesh("box", faint);
    assert_eq!(faint.lights.len(), 1);
    assert!(faint.objects.iter().any(|o| o.name == "light"));
    // Without its materials the same geometry is clay under our area and point lights.
    let bare = prism_scene::mesh_io::load_mesh_geometry(&path).unwrap();
    let plain = prism_scene::builtin::scene_from_mesh("box", bare);
    assert_eq!(plain.lights.len(), 1);
    assert!(plain.objects.iter().any(|o| o.name == "light"));
}
