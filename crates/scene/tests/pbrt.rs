//! The pbrt-v4 reader: Bitterli's Cornell box as its file says, a handmade scene using every
//! supported directive, and one-line errors (naming file and line) for what is not supported.

use glam::{Vec2, Vec3};
use prism_core::{CameraKind, Filter, HdrImage, Mesh, Rgb};
use prism_scene::pbrt::{load_pbrt, spectrum};
use prism_scene::{Light, Scene, SceneIntegrator, SceneMethod, SceneSampler, Shape};
use std::path::PathBuf;

fn scratch(test: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("pbrt/{test}"))
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

fn mesh(s: &Scene, i: usize) -> &Mesh {
    match &s.objects[i].shape {
        Shape::Mesh(m) => m,
        other => panic!("object {i} is a {}", other.kind()),
    }
}

/// Geometric (counter-clockwise) normal of triangle `t`.
fn face_normal(m: &Mesh, t: usize) -> Vec3 {
    let [a, b, c] = m.triangle(t);
    (b - a).cross(c - a).normalize()
}

#[test]
fn bitterli_cornell_box_loads_as_the_file_says() {
    let Some(path) = prism_core::test_data::data_file("scenes/bitterli_cornell_box/pbrt-v4/scene-v4.pbrt")
    else {
        return;
    };
    let s = load_pbrt(&path).unwrap();
    assert_eq!(s.objects.len(), 8);
    assert_eq!(s.triangle_count(), 5 * 2 + 2 * 12 + 2);
    assert_eq!(s.materials.len(), 8, "7 walls and boxes, and the light");
    assert_eq!(s.materials.iter().filter(|m| m.is_emissive()).count(), 1);
    assert!(s.lights.is_empty() && s.textures.is_empty());

    // Camera: `Transform [1 0 0 0  0 1 0 0  0 0 -1 0  0 -1 6.8 1]` puts the eye at (0, 1, 6.8)
    // looking down -z; fov 19.5 across the (square) film; 1024 x 1024.
    let c = &s.camera;
    assert_eq!((c.width, c.height), (1024, 1024));
    let CameraKind::Pinhole { fov } = c.kind else { panic!("{:?}", c.kind) };
    assert!((fov.to_degrees() - 19.5).abs() < 1e-4);
    assert!(close(c.position().into(), Vec3::new(0.0, 1.0, 6.8), 1e-6));
    let centre = c.generate_ray(Vec2::new(512.0, 512.0), Vec2::splat(0.5), 0.0);
    assert!(close(centre.dir.normalize().into(), Vec3::NEG_Z, 1e-6));
    // The red wall (x = -1) is on the left of the image, as in Bitterli's reference render.
    let right = c.generate_ray(Vec2::new(1024.0, 512.0), Vec2::splat(0.5), 0.0);
    assert!(right.dir.x > 0.1, "{:?}", right.dir);
    let t = (fov / 2.0).tan();
    assert!((right.dir.x / -right.dir.z - t).abs() < 1e-5);

    assert_eq!(s.settings.spp, 64);
    assert_eq!(s.settings.max_depth, 66, "maxdepth 65 bounces = 66 path segments");
    assert_eq!(s.settings.filter, Filter::Tent { radius: 1.0 });

    let by_name = |n: &str| s.objects.iter().position(|o| o.name == n).unwrap_or_else(|| panic!("{n}"));
    let left = by_name("LeftWall");
    let mat = &s.materials[s.objects[left].material as usize];
    assert_eq!(mat.diffuse.value, Rgb::new(0.63, 0.065, 0.05));
    assert!(mat.two_sided && !mat.is_emissive());
    assert!(mesh(&s, left).positions.iter().all(|p| p.x == -1.0));
    let right_wall = &s.materials[s.objects[by_name("RightWall")].material as usize];
    assert_eq!(right_wall.diffuse.value, Rgb::new(0.14, 0.45, 0.091));
    assert_eq!(
        s.materials[s.objects[by_name("Floor")].material as usize].diffuse.value,
        Rgb::new(0.725, 0.71, 0.68)
    );

    // The light: L = 17 12 4, one-sided, black, 0.02 below the ceiling, facing down.
    let light = by_name("Light");
    let lm = &s.materials[s.objects[light].material as usize];
    assert_eq!(lm.emission, Rgb::new(17.0, 12.0, 4.0));
    assert_eq!(lm.diffuse.value, Rgb::ZERO);
    assert!(!lm.two_sided, "pbrt area lights are one-sided unless twosided");
    let lmesh = mesh(&s, light);
    assert_eq!(lmesh.triangle_count(), 2);
    assert!(lmesh.positions.iter().all(|p| (p.y - 1.98).abs() < 1e-6));
    for t in 0..2 {
        assert!(close(face_normal(lmesh, t), Vec3::NEG_Y, 1e-5));
    }
    // Every triangle faces the way the file's normals say (the floor and ceiling inward, the
    // other walls outward: pbrt's materials are two-sided, so the file does not care).
    for (name, n) in [
        ("Floor", Vec3::Y),
        ("Ceiling", Vec3::NEG_Y),
        ("BackWall", Vec3::NEG_Z),
        ("LeftWall", Vec3::NEG_X),
        ("RightWall", Vec3::X),
    ] {
        let m = mesh(&s, by_name(name));
        for t in 0..m.triangle_count() {
            assert!(close(face_normal(m, t), n, 1e-5), "{name} triangle {t}");
        }
        assert!(m.normals.iter().all(|&v| close(v, n, 1e-5)), "{name}");
    }
    // Boxes: 12 triangles each, facing out.
    for name in ["ShortBox", "TallBox"] {
        let m = mesh(&s, by_name(name));
        assert_eq!(m.triangle_count(), 12);
        let centre = m.positions.iter().sum::<Vec3>() / m.positions.len() as f32;
        for t in 0..12 {
            let [a, b, c] = m.triangle(t);
            assert!(face_normal(m, t).dot((a + b + c) / 3.0 - centre) > 0.0, "{name} {t}");
        }
    }
}

/// A scene that uses every directive the reader supports.
const HANDMADE: &str = r#"# Every supported directive, in one file.
Option "bool disablepixeljitter" true   # ignored: does not change the image
ColorSpace "srgb"
Scale -1 1 1
LookAt 0 2 10   0 1 0   0 1 0
Camera "perspective" "float fov" [ 30 ] "float lensradius" 0.1 "float focaldistance" 9
    "float shutteropen" 0 "float shutterclose" 1
Film "rgb" "integer xresolution" [ 320 ] "integer yresolution" [ 200 ] "string filename" "out.exr"
Sampler "stratified" "integer xsamples" 3 "integer ysamples" 5 "bool jitter" false
Integrator "volpath" "integer maxdepth" [ 7 ] "string lightsampler" "bvh"
PixelFilter "gaussian" "float xradius" 2 "float yradius" 2 "float sigma" 0.7
Accelerator "bvh"
WorldBegin
Include "included.pbrt"
LightSource "point" "rgb I" [ 1 2 3 ] "point3 from" [ 0 5 0 ] "float scale" 2
AttributeBegin
  Translate 0 1 0
  LightSource "spot" "blackbody I" [ 3000 ] "point3 from" [ 0 0 0 ] "point3 to" [ 0 -1 0 ]
      "float coneangle" 40 "float conedelta" 10
AttributeEnd
LightSource "distant" "point3 from" [ 0 1 0 ] "point3 to" [ 0 0 0 ] "rgb L" [ 3 3 3 ]
LightSource "infinite" "rgb L" [ 0.1 0.2 0.3 ]
Texture "checks" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 4
    "rgb tex1" [ 1 0 0 ] "rgb tex2" [ 0 0 1 ]
Texture "img" "spectrum" "imagemap" "string filename" "tex.pfm" "float scale" 0.5 "string filter" "bilinear"
Texture "rough" "float" "constant" "float value" 0.1
MakeNamedMaterial "Gold" "string type" "conductor" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k"
    "float roughness" 0.01
MakeNamedMaterial "Glass" "string type" "dielectric" "spectrum eta" "glass-BK7"
MakeNamedMaterial "Coat" "string type" "coateddiffuse" "texture reflectance" "checks" "float roughness" 0.04
    "float eta" 1.5
MakeNamedMaterial "RgbMetal" "string type" [ "conductor" ] "rgb eta" [ 0.2 0.9 1.1 ] "rgb k" [ 3.9 2.4 2.2 ]
    "bool remaproughness" false "float uroughness" 0.04 "float vroughness" 0.16
MakeNamedMaterial "Grey" "string type" "diffuse" "spectrum reflectance" [ 400 0.5 700 0.5 ]
AttributeBegin   # 0: textured floor
  Material "diffuse" "texture reflectance" "img"
  Translate 0 -1 0
  Scale 10 1 10
  Shape "trianglemesh" "point3 P" [ -1 0 -1  1 0 -1  1 0 1  -1 0 1 ] "integer indices" [ 0 1 2 0 2 3 ]
      "point2 uv" [ 0 0 1 0 1 1 0 1 ]
AttributeEnd
AttributeBegin   # 1: gold sphere
  NamedMaterial "Gold"
  Translate -2 0 0
  Shape "sphere" "float radius" 0.5
AttributeEnd
AttributeBegin   # 2: glass disk at height 0.5, turned by Rotate 90 about x
  NamedMaterial "Glass"
  Rotate 90 1 0 0
  Shape "disk" "float radius" 2 "float height" 0.5
AttributeEnd
AttributeBegin   # 3: cylinder, placed by Transform and ConcatTransform
  NamedMaterial "RgbMetal"
  Transform [ 1 0 0 0  0 1 0 0  0 0 1 0  0 0 3 1 ]
  ConcatTransform [ 2 0 0 0  0 2 0 0  0 0 2 0  0 0 0 1 ]
  Shape "cylinder" "float radius" 0.25 "float zmin" 0 "float zmax" 1
AttributeEnd
AttributeBegin   # 4: a PLY mesh with normals, reversed
  NamedMaterial "Coat"
  ReverseOrientation
  Shape "plymesh" "string filename" "tri.ply"
AttributeEnd
AttributeBegin   # 5: a planar bilinear patch, a two-sided blackbody emitter
  AreaLightSource "diffuse" "blackbody L" [ 6500 ] "float scale" 4 "bool twosided" true
  NamedMaterial "Red"
  Shape "bilinearmesh" "point3 P" [ -1 3 -1  1 3 -1  -1 3 1  1 3 1 ]
  # 6: a curved patch, same light and material (shares the emissive material)
  Shape "bilinearmesh" "point3 P" [ 0 0 0  1 0 0  0 1 0  1 1 1 ] "integer indices" [ 0 1 2 3 ]
AttributeEnd
AttributeBegin   # 7: one-sided emitter without normals, reversed: its winding flips
  AreaLightSource "diffuse" "rgb L" [ 1 1 1 ] "float scale" 2
  ReverseOrientation
  Shape "trianglemesh" "point3 P" [ 0 0 0  1 0 0  0 1 0 ]
AttributeEnd
AttributeBegin   # 8: normals against the winding: the winding follows the normals
  AreaLightSource "diffuse" "spectrum L" [ 400 1  700 1 ]
  Shape "trianglemesh" "point3 P" [ 0 0 0  1 0 0  0 1 0 ] "normal N" [ 0 0 -1  0 0 -1  0 0 -1 ]
      "integer indices" [ 0 1 2 ]
AttributeEnd
AttributeBegin   # not drawn: interface material, and alpha 0
  Material "interface"
  Shape "sphere"
AttributeEnd
Shape "sphere" "float alpha" 0
AttributeBegin   # 9: at the camera, through a named coordinate system
  NamedMaterial "Grey"
  CoordinateSystem "here"
  Translate 100 100 100
  Identity
  CoordSysTransform "camera"
  Shape "sphere" "float radius" 0.1
  CoordSysTransform "here"
  Shape "sphere" "float radius" 0.2   # 10: back at the world origin
AttributeEnd
ObjectBegin "ball"
  Material "diffuse" "rgb reflectance" [ 0.2 0.3 0.4 ]
  Shape "sphere" "float radius" 0.3
ObjectEnd
AttributeBegin   # 11, 12: two instances
  Translate 5 0 0
  ObjectInstance "ball"
  Translate 1 0 0
  ObjectInstance "ball"
AttributeEnd
TransformBegin
  Translate 1 2 3
TransformEnd
Shape "sphere" "float radius" 0.4   # 13: default material, TransformEnd restored the CTM
WorldEnd
"#;

#[test]
fn handmade_scene_uses_every_supported_directive() {
    let dir = scratch("handmade");
    write(
        &dir,
        "included.pbrt",
        "# a named material from an included file\nMakeNamedMaterial \"Red\" \"string type\" \"diffuse\"\n  \"rgb reflectance\" [ 0.8 0.1 0.1 ]\n",
    );
    let img = prism_core::HdrImage::from_fn(2, 2, |x, y| Rgb::new(x as f32, y as f32, 1.0));
    prism_core::image_io::write_image(&dir.join("tex.pfm"), &img, &Default::default()).unwrap();
    // A triangle whose normals face -z although its winding faces +z.
    let tri = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: vec![Vec3::NEG_Z; 3],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    };
    prism_scene::ply::write_ply(&dir.join("tri.ply"), &tri, false).unwrap();
    let path = write(&dir, "handmade.pbrt", HANDMADE);
    let s = load_pbrt(&path).unwrap();

    // Options.
    let c = &s.camera;
    assert_eq!((c.width, c.height), (320, 200));
    let CameraKind::ThinLens { fov, lens_radius, focus_distance, .. } = &c.kind else {
        panic!("{:?}", c.kind)
    };
    assert!((fov.to_degrees() - 30.0).abs() < 1e-4 && *lens_radius == 0.1 && *focus_distance == 9.0);
    assert!(close(c.position().into(), Vec3::new(0.0, 2.0, 10.0), 1e-5));
    // `Scale -1 1 1` before LookAt undoes pbrt's mirror: world +x is on the image's right.
    let r = c.generate_ray(Vec2::new(320.0, 100.0), Vec2::splat(0.5), 0.0);
    assert!(r.dir.x > 0.2, "{:?}", r.dir);
    // 30 degrees across the shorter side (the height).
    let top = c.generate_ray(Vec2::new(160.0, 0.0), Vec2::splat(0.5), 0.0);
    let view = (Vec3::new(0.0, 1.0, 0.0) - Vec3::new(0.0, 2.0, 10.0)).normalize();
    let angle = Vec3::from(top.dir.normalize()).angle_between(view).to_degrees();
    assert!((angle - 15.0).abs() < 0.3, "{angle}");
    assert_eq!(s.settings.spp, 15);
    assert_eq!(s.settings.max_depth, 8);
    assert_eq!(s.settings.filter, Filter::Gaussian { sigma: 0.7, radius: 2.0 });
    assert!(close(s.settings.background, Rgb::new(0.1, 0.2, 0.3), 1e-6));

    // Lights.
    assert_eq!(s.lights.len(), 3);
    assert_eq!(
        s.lights[0],
        Light::Point { position: Vec3::new(0.0, 5.0, 0.0), intensity: Rgb::new(2.0, 4.0, 6.0) }
    );
    let Light::Spot { position, direction, intensity, inner, outer } = s.lights[1] else { panic!() };
    assert!(close(position, Vec3::Y, 1e-6) && close(direction, Vec3::NEG_Y, 1e-6));
    assert!((inner.to_degrees() - 30.0).abs() < 1e-4 && (outer.to_degrees() - 40.0).abs() < 1e-4);
    assert!(close(intensity, spectrum::blackbody_rgb(3000.0).unwrap(), 1e-6));
    assert!(intensity.x > intensity.z && (spectrum::luminance(intensity) - 1.0).abs() < 1e-3);
    assert_eq!(s.lights[2], Light::Directional { direction: Vec3::NEG_Y, irradiance: Rgb::splat(3.0) });

    // Shapes: everything drawn, in file order.
    let kinds: Vec<&str> = s.objects.iter().map(|o| o.shape.kind()).collect();
    assert_eq!(
        kinds,
        [
            "mesh", "sphere", "disc", "cylinder", "mesh", "mesh", "mesh", "mesh", "mesh", "sphere", "sphere",
            "sphere", "sphere", "sphere"
        ]
    );
    let mat = |i: usize| &s.materials[s.objects[i].material as usize];

    // 0: floor, scaled and translated into world space, with the image texture times 0.5.
    let floor = mesh(&s, 0);
    assert!(floor.positions.iter().all(|p| p.y == -1.0 && p.x.abs() == 10.0 && p.z.abs() == 10.0));
    assert_eq!(floor.uvs.len(), 4);
    assert_eq!(s.textures.len(), 2);
    let fm = mat(0);
    assert_eq!(fm.diffuse.texture, Some(1));
    // pbrt's scale is baked into the texels (then `invert` would apply, as pbrt does).
    assert_eq!(fm.diffuse.value, Rgb::ONE);
    assert!(matches!(&s.textures[1], prism_scene::Texture::Image { image, .. } if image.width == 2));

    // 1: gold sphere: metallic with gold's colour, alpha = sqrt(0.01) (remapped) = roughness^2.
    assert_eq!(s.objects[1].shape, Shape::Sphere { center: Vec3::ZERO, radius: 0.5 });
    assert!(close(s.objects[1].transform.translation.into(), Vec3::new(-2.0, 0.0, 0.0), 1e-6));
    let gold = mat(1);
    assert_eq!((gold.name.as_str(), gold.metallic), ("Gold", 1.0));
    // The complex index per channel from the metal table, pbrt's height-correlated masking.
    let (eta, k) = spectrum::metal_eta_k("Au").unwrap();
    match gold.bxdf {
        Some(prism_scene::Bxdf::Conductor { eta: e, k: kk, roughness, separable: false, .. }) => {
            assert_eq!((e, kk), (eta, k));
            assert!((roughness.ax - 0.1).abs() < 1e-6 && roughness.ax == roughness.ay, "{roughness:?}");
        }
        b => panic!("gold: {b:?}"),
    }
    let f0 = |i: usize| spectrum::conductor_f0(eta[i] as f64, k[i] as f64) as f32;
    assert!(close(gold.diffuse.value, Rgb::new(f0(0), f0(1), f0(2)), 1e-6));
    assert!((gold.roughness * gold.roughness - 0.1).abs() < 1e-6);

    // 2: glass disk at z = 0.5, rotated 90 degrees about x: its centre lands at y = -0.5.
    let Shape::Disc { center, normal, radius } = s.objects[2].shape else { panic!() };
    assert_eq!((center, normal, radius), (Vec3::new(0.0, 0.0, 0.5), Vec3::Z, 2.0));
    let t = s.objects[2].transform;
    assert!(close(t.transform_point3(center), Vec3::new(0.0, -0.5, 0.0), 1e-6));
    let glass = mat(2);
    assert_eq!((glass.transparency, glass.ior), (1.0, 1.5168));

    // 3: cylinder along pbrt's z from 0 to 1, scaled by 2 and moved to z = 3: from z = 3 to 5.
    let Shape::Cylinder(cyl) = &s.objects[3].shape else { panic!() };
    assert_eq!((cyl.radius, cyl.y_min, cyl.y_max, cyl.capped), (0.25, 0.0, 1.0, false));
    let t = s.objects[3].transform;
    assert!(close(t.transform_point3(Vec3::new(0.0, 1.0, 0.0)), Vec3::new(0.0, 0.0, 5.0), 1e-5));
    assert!(close(t.transform_point3(Vec3::ZERO), Vec3::new(0.0, 0.0, 3.0), 1e-5));
    let metal = mat(3);
    let f = |e: f64, k: f64| spectrum::conductor_f0(e, k) as f32;
    assert!(close(metal.diffuse.value, Rgb::new(f(0.2, 3.9), f(0.9, 2.4), f(1.1, 2.2)), 1e-6));
    // remaproughness false: alpha = mean(0.04, 0.16) = 0.1.
    assert!((metal.roughness * metal.roughness - 0.1).abs() < 1e-6);

    // 4: the PLY triangle, ReverseOrientation on normals facing -z: normals now +z, and the
    // winding follows them. Coated diffuse: the checkerboard under a 0.04 Phong coat.
    let ply = mesh(&s, 4);
    assert_eq!(ply.triangle_count(), 1);
    assert!(close(face_normal(ply, 0), Vec3::Z, 1e-6));
    assert!(ply.normals.iter().all(|n| close(*n, Vec3::Z, 1e-6)));
    let coat = mat(4);
    assert_eq!(coat.diffuse.texture, Some(0));
    assert_eq!(s.textures[0], prism_scene::Texture::Checker { a: Rgb::X, b: Rgb::Z, scale: 4.0 });
    assert!((coat.specular.x - 0.04).abs() < 1e-6);
    assert!((coat.shininess - 48.0).abs() < 1e-3, "alpha 0.2: 2 / 0.04 - 2 = 48, got {}", coat.shininess);
    // ...which approximate pbrt-v4's layered BSDF, the path tracer's: pbrt's defaults.
    match coat.bxdf {
        Some(prism_scene::Bxdf::CoatedDiffuse(c)) => {
            assert_eq!((c.eta, c.thickness, c.max_depth, c.n_samples, c.g), (1.5, 0.01, 10, 1, 0.0));
            assert!((c.roughness.ax - 0.2).abs() < 1e-6 && c.albedo == Rgb::ZERO, "{c:?}");
        }
        b => panic!("coated diffuse: {b:?}"),
    }

    // 5, 6: bilinear patches: planar as 2 triangles, curved as an 8 x 8 grid; one material.
    assert_eq!(mesh(&s, 5).triangle_count(), 2);
    assert_eq!(mesh(&s, 6).triangle_count(), 128);
    assert_eq!(s.objects[5].material, s.objects[6].material);
    let lamp = mat(5);
    assert!(lamp.two_sided && lamp.name == "Red");
    assert_eq!(lamp.diffuse.value, Rgb::new(0.8, 0.1, 0.1));
    assert!(close(lamp.emission, spectrum::blackbody_rgb(6500.0).unwrap() * 4.0, 1e-5));
    for t in 0..2 {
        assert!(close(face_normal(mesh(&s, 5), t), Vec3::NEG_Y, 1e-6), "(p10 - p00) x (p01 - p00) is -y");
    }
    let curved = mesh(&s, 6);
    assert!(curved.positions.iter().any(|p| (p.z - 0.25).abs() < 1e-6), "z = s t on the grid");

    // 7: one-sided, no normals, reversed: the winding flips (its front is now -z).
    assert!(close(face_normal(mesh(&s, 7), 0), Vec3::NEG_Z, 1e-6));
    assert!(!mat(7).two_sided && mat(7).emission == Rgb::splat(2.0));
    assert_eq!(mat(7).diffuse.value, Rgb::splat(0.5), "the default material, emitting");
    // 8: normals win over the winding; a flat spectrum L becomes luminance 1.
    assert!(close(face_normal(mesh(&s, 8), 0), Vec3::NEG_Z, 1e-6));
    assert!((spectrum::luminance(mat(8).emission) - 1.0).abs() < 1e-3);

    // 9: sphere at the camera's origin; 10 back at the world origin (CoordinateSystem "here").
    assert!(close(s.objects[9].transform.translation.into(), Vec3::new(0.0, 2.0, 10.0), 1e-5));
    assert!(close(mat(9).diffuse.value, Rgb::splat(0.5), 0.005), "flat spectrum 0.5 is grey 0.5");
    assert_eq!(s.objects[10].transform, glam::Affine3A::IDENTITY);
    // 11, 12: instances.
    for (i, x) in [(11, 5.0), (12, 6.0)] {
        assert!(close(s.objects[i].transform.translation.into(), Vec3::new(x, 0.0, 0.0), 1e-6));
        assert_eq!(mat(i).diffuse.value, Rgb::new(0.2, 0.3, 0.4));
    }
    assert_eq!(s.objects[11].material, s.objects[12].material);
    // 13: TransformEnd restored the identity; the default material (diffuse 0.5).
    assert_eq!(s.objects[13].transform, glam::Affine3A::IDENTITY);
    assert_eq!(mat(13).diffuse.value, Rgb::splat(0.5));
    assert!(s.objects[13].material != s.objects[7].material, "7 is the emissive variant");
}

#[test]
fn orthographic_camera_default_film_and_integrator() {
    let dir = scratch("ortho");
    let p = write(&dir, "o.pbrt", "Camera \"orthographic\"\nWorldBegin\nShape \"sphere\"\n");
    let s = load_pbrt(&p).unwrap();
    assert_eq!((s.camera.width, s.camera.height), (1280, 720));
    assert_eq!(s.camera.kind, CameraKind::Orthographic { size: 2.0 });
    assert_eq!(s.settings.max_depth, 6, "pbrt's default maxdepth 5");
    assert_eq!(s.settings.spp, 16);
    assert_eq!(s.settings.filter, Filter::Gaussian { sigma: 0.5, radius: 1.5 });
    // pbrt-v4's default integrator (volpath) and sampler (zsobol).
    assert_eq!(s.settings.integrator, Some(SceneIntegrator::exact(SceneMethod::Path)));
    assert_eq!(s.settings.sampler, Some(SceneSampler::Sobol));
    let p = write(&dir, "b.pbrt", "Integrator \"sppm\"\nSampler \"halton\"\nWorldBegin\n");
    let b = load_pbrt(&p).unwrap();
    let i = b.settings.integrator.unwrap();
    assert_eq!((i.method, i.fallback_from.as_deref()), (SceneMethod::Sppm, None));
    assert_eq!((b.settings.photon_radius, b.settings.photons), (Some(1.0), None), "pbrt's defaults");
    assert_eq!(b.settings.sampler, Some(SceneSampler::Halton));
    // No LookAt: pbrt's camera at the origin looks down +z.
    let r = s.camera.generate_ray(Vec2::new(640.0, 360.0), Vec2::ZERO, 0.0);
    assert!(close(r.dir.into(), Vec3::Z, 1e-6));
    assert_eq!(s.materials.len(), 1);
}

#[test]
fn unsupported_input_gives_one_line_naming_file_and_line() {
    let dir = scratch("errors");
    write(&dir, "bad-include.pbrt", "# fine\nShape \"hyperboloid\"\n");
    let cases: &[(&str, u32, &str)] = &[
        (
            "WorldBegin\nShape \"curve\" \"point3 P\" [ 0 0 0 1 1 1 2 2 2 3 3 3 ]",
            2,
            "Shape \"curve\" is not supported",
        ),
        ("WorldBegin\n\nFrobnicate 1 2", 3, "unknown directive 'Frobnicate'"),
        (
            "WorldBegin\nShape \"sphere\"\n  \"float radus\" 2",
            3,
            "\"float radus\": parameter not supported for Shape \"sphere\"",
        ),
        ("WorldBegin\nShape \"sphere\" \"integer radius\" 2", 2, "expected type float"),
        ("WorldBegin\nMaterial \"hair\"", 2, "material \"hair\" is not supported"),
        (
            "WorldBegin\nMakeNamedMedium \"fog\" \"string type\" \"nanovdb\"",
            2,
            "medium type \"nanovdb\" is not supported",
        ),
        ("WorldBegin\nMediumInterface \"fog\" \"\"", 2, "no medium named \"fog\""),
        (
            "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\nMediumInterface \"fog\"\nCamera \"perspective\"",
            3,
            "camera inside a participating medium",
        ),
        (
            "WorldBegin\nMakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"float g\" 1",
            2,
            "g must be in (-1, 1)",
        ),
        ("Camera \"realistic\"", 1, "Camera \"realistic\" is not supported"),
        ("WorldBegin\nLightSource \"goniometric\"", 2, "LightSource \"goniometric\": needs a filename"),
        ("WorldBegin\nLightSource \"projection\" \"string filename\" \"no-slide.png\"", 2, "no-slide.png"),
        ("WorldBegin\nLightSource \"sunsky\"", 2, "LightSource \"sunsky\" is not supported"),
        ("WorldBegin\nLightSource \"infinite\" \"string filename\" \"sky.exr\"", 2, "sky.exr"),
        (
            "WorldBegin\nLightSource \"infinite\" \"string filename\" \"sky.exr\" \"point3 portal\" [0 0 0 1 0 0 1 1 0 0 1 0]",
            2,
            "portals are not supported",
        ),
        ("WorldBegin\nAreaLightSource \"diffuse\" \"string filename\" \"x.exr\"", 2, "\"string filename\""),
        ("WorldBegin\nTexture \"t\" \"spectrum\" \"marble\"", 2, "Texture \"marble\" is not supported"),
        ("WorldBegin\nCamera \"perspective\"", 2, "must come before WorldBegin"),
        ("Shape \"sphere\"", 1, "must come after WorldBegin"),
        ("WorldBegin\nAttributeEnd", 2, "without a matching AttributeBegin"),
        ("WorldBegin\nNamedMaterial \"nope\"", 2, "no such material"),
        (
            "WorldBegin\nShape \"trianglemesh\" \"point3 P\" [ 0 0 0 1 0 0 0 1 0 ] \"integer indices\" [ 0 1 3 ]",
            2,
            "out of range",
        ),
        ("ActiveTransform EndTime", 1, "motion blur"),
        ("WorldBegin\nMaterial \"diffuse\" \"spectrum reflectance\" \"metal-Au-eta\"", 2, "not supported"),
        ("ColorSpace \"aces2065-1\"", 1, "ColorSpace"),
        ("WorldBegin\nInclude \"missing.pbrt\"", 2, "missing.pbrt"),
        ("WorldBegin\nShape \"sphere\" \"float radius\" [ 1", 2, "never closed"),
        ("WorldBegin\nShape \"sphere\" \"float radius\" [ 1..2 ]", 2, "'1..2' is not a number"),
        ("WorldBegin\nMaterial \"dielectric\" \"float roughness\" -0.1", 2, "roughness must be >= 0"),
        ("PixelFilter \"mitchell\"", 1, "mitchell"),
        ("Film \"rgb\"\n \"float cropwindow\" [ 0 1 0 0.5 ]", 2, "cropwindow"),
        ("Film \"rgb\" \"integer xresolution\" 0", 1, "resolution"),
        ("Camera \"perspective\" \"float fov\" 190", 1, "fov"),
        ("WorldBegin\nShape \"sphere\" \"float zmax\" 0.5", 2, "partial spheres"),
        ("WorldBegin\nMaterial \"diffuse\" \"texture reflectance\" \"nope\"", 2, "no texture \"nope\""),
        (
            "WorldBegin\nTexture \"r\" \"float\" \"constant\" \"float value\" 1\nMaterial \"diffuse\" \"texture reflectance\" \"r\"",
            3,
            "float texture",
        ),
        ("WorldBegin\nMaterial \"conductor\" \"spectrum eta\" \"metal-Xy-eta\"", 2, "not a known metal"),
        ("WorldBegin\nMaterial \"coateddiffuse\" \"float g\" 1", 2, "g must be in (-1, 1)"),
        ("WorldBegin\nMaterial \"coateddiffuse\" \"float thickness\" 0", 2, "thickness must be > 0"),
        (
            "WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\" \"string encoding\" \"gamma -2\"",
            2,
            "encoding",
        ),
        ("WorldBegin\nScale 0 1 1\nShape \"sphere\"", 3, "singular"),
        ("LookAt 0 0 0  0 0 0  0 1 0", 1, "LookAt"),
        (
            "WorldBegin\nAttributeBegin\nReverseOrientation\nAreaLightSource \"diffuse\"\nShape \"sphere\"",
            5,
            "ReverseOrientation",
        ),
        ("WorldBegin\nShape \"sphere\" \"float alpha\" 1.5", 2, "expected one float in [0, 1]"),
        (
            "WorldBegin\nAreaLightSource \"diffuse\"\nShape \"sphere\" \"float alpha\" 0.5",
            3,
            "alpha on an area light is not supported",
        ),
        ("WorldBegin\nShape \"plymesh\" \"string filename\" \"no-such.ply\"", 2, "no-such.ply"),
        ("\"float fov\" 3", 1, "expected a directive"),
        ("WorldBegin\n\"stray", 2, "string not closed"),
    ];
    for (i, (text, line, want)) in cases.iter().enumerate() {
        let name = format!("case{i}.pbrt");
        let p = write(&dir, &name, text);
        let err = match load_pbrt(&p) {
            Ok(_) => panic!("{name} was accepted:\n{text}"),
            Err(e) => e.to_string(),
        };
        assert!(!err.contains('\n'), "{name}: not one line: {err}");
        assert!(err.contains(&name), "{name}: does not name the file: {err}");
        assert!(err.contains(&format!("line {line}:")), "{name}: not at line {line}: {err}");
        assert!(err.contains(want), "{name}: lacks '{want}': {err}");
        eprintln!("{err}");
    }
    // An error inside an included file names that file and its line.
    let p = write(&dir, "includes-bad.pbrt", "WorldBegin\nInclude \"bad-include.pbrt\"\n");
    let err = load_pbrt(&p).unwrap_err().to_string();
    assert!(err.contains("bad-include.pbrt: line 2:") && err.contains("hyperboloid"), "{err}");
    // A missing file.
    let err = load_pbrt(&dir.join("no-such-scene.pbrt")).unwrap_err().to_string();
    assert!(err.contains("no-such-scene.pbrt") && !err.contains('\n'), "{err}");
}

#[test]
fn includes_cannot_recurse_forever() {
    let dir = scratch("recursion");
    let p = write(&dir, "self.pbrt", "Include \"self.pbrt\"\n");
    let err = load_pbrt(&p).unwrap_err().to_string();
    assert!(err.contains("nested") && err.contains("self.pbrt"), "{err}");
}

/// The `pbrt-*.pbrt` files of `tests/bad-input/`: refused, in one line naming the file.
#[test]
fn bad_input_pbrt_files_are_refused_with_one_line_naming_them() {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input");
    let readme = std::fs::read_to_string(corpus.join("README.md")).unwrap();
    let expected = |name: &str| match name {
        "pbrt-unsupported-shape.pbrt" => "line 5: Shape \"curve\" is not supported",
        "pbrt-index-out-of-range.pbrt" => "line 3: \"integer indices\": index 7 out of range (3 vertices)",
        "pbrt-mix-unknown-material.pbrt" => "line 3: mix: no material named \"nowhere\"",
        "pbrt-medium-grid.pbrt" => "a 4 x 4 x 4 grid needs 64 values, not 1",
        "pbrt-coat-negative-thickness.pbrt" => "line 2: thickness must be > 0",
        "pbrt-envmap-missing.pbrt" => "missing-sky.exr",
        "pbrt-unknown-metal.pbrt" => "\"metal-Unobtainium-eta\" is not a known metal spectrum",
        "pbrt-bad-encoding.pbrt" => "encoding \"gamma zero\"",
        "pbrt-normalmap-sphere.pbrt" => {
            "line 6: Shape \"sphere\": bump and normal maps are supported on triangle meshes only"
        }
        "pbrt-displacement-color-texture.pbrt" => {
            "\"texture displacement\": texture \"checks\" is not a float texture"
        }
        "pbrt-projection-no-file.pbrt" => "line 2: LightSource \"projection\": needs a filename (an image)",
        "pbrt-projection-fov.pbrt" => "fov must be in (0, 180) degrees, not 180",
        "pbrt-goniometric-not-square.pbrt" => {
            "a goniometric map must be square (pbrt-v4's equal-area layout), not 3 x 2"
        }
        other => panic!("no expectation for {other}: add one"),
    };
    let mut n = 0;
    for entry in std::fs::read_dir(&corpus).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with("pbrt-") {
            continue;
        }
        let err = match load_pbrt(&path) {
            Ok(_) => panic!("{name} was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(&name), "{name}: message does not name the file: {err}");
        assert!(!err.contains('\n'), "{name}: message is not one line: {err}");
        assert!(err.contains(expected(&name)), "{name}: lacks '{}': {err}", expected(&name));
        assert!(readme.contains(&format!("| {name} |")), "{name} has no row in tests/bad-input/README.md");
        n += 1;
    }
    assert!(n >= 8, "only {n} pbrt cases found");
}

/// `LightSource "infinite"` with pbrt-v4's equal-area octahedral map: resampled through the
/// light's transform into Prism's environment (a cap toward the light's +z, rotated by
/// `Rotate -90 1 0 0`, is straight up, +y), and `illuminance` scales a constant map of 0.5 so
/// that a surface facing +z receives pi lux: radiance 1.
#[test]
fn image_infinite_lights_are_resampled_and_scaled() {
    use prism_scene::pbrt::envmap::equal_area_square_to_sphere;
    let dir = scratch("envmap");
    let cap = HdrImage::from_fn(32, 32, |x, y| {
        let d = equal_area_square_to_sphere(Vec2::new((x as f32 + 0.5) / 32.0, (y as f32 + 0.5) / 32.0));
        Rgb::splat(if d.z > 0.8 { 4.0 } else { 0.0 })
    });
    prism_core::image_io::write_image(&dir.join("cap.pfm"), &cap, &Default::default()).unwrap();
    let flat = HdrImage::from_fn(16, 16, |_, _| Rgb::splat(0.5));
    prism_core::image_io::write_image(&dir.join("flat.pfm"), &flat, &Default::default()).unwrap();
    let p = write(
        &dir,
        "cap.pbrt",
        "WorldBegin\nAttributeBegin\nRotate -90 1 0 0\nLightSource \"infinite\" \"string filename\" \"cap.pfm\" \"float scale\" 2\nAttributeEnd\n",
    );
    let s = load_pbrt(&p).unwrap();
    let (env, scale) = s.settings.environment.clone().unwrap();
    assert_eq!((env.width, env.height, scale), (128, 64, 2.0));
    assert!(env.get(7, 0).x > 3.0, "the cap is at the top");
    assert_eq!(env.get(7, 63).x, 0.0);
    assert_eq!(env.get(7, 32).x, 0.0);
    let p = write(
        &dir,
        "flat.pbrt",
        "WorldBegin\nLightSource \"infinite\" \"string filename\" \"flat.pfm\" \"float illuminance\" 3.14159265\n",
    );
    let (env, scale) = load_pbrt(&p).unwrap().settings.environment.unwrap();
    assert!((env.get(3, 3).x * scale - 1.0).abs() < 1e-3, "{} x {scale}", env.get(3, 3).x);
    let p =
        write(&dir, "wide.pbrt", "WorldBegin\nLightSource \"infinite\" \"string filename\" \"wide.pfm\"\n");
    prism_core::image_io::write_image(
        &dir.join("wide.pfm"),
        &HdrImage::from_fn(30, 10, |_, _| Rgb::ONE),
        &Default::default(),
    )
    .unwrap();
    let e = load_pbrt(&p).unwrap_err().to_string();
    assert!(e.contains("neither square") && e.contains("wide.pbrt"), "{e}");
}

/// Photometric light settings as pbrt-v4 defines them: a point light's `power` spreads over
/// 4 pi, a spot's over 2 pi (1 - (cos start + cos end) / 2), a distant light's
/// `illuminance` is its irradiance, in units of the spectrum at unit luminance (an RGB value
/// as given: pbrt-v4 normalises only its illuminant).
#[test]
fn power_and_illuminance_set_a_lights_brightness() {
    let dir = scratch("power");
    let p = write(
        &dir,
        "p.pbrt",
        "WorldBegin\nLightSource \"point\" \"rgb I\" [2 1 1] \"float power\" 100\nLightSource \"spot\" \"float power\" 50 \"float coneangle\" 60 \"float conedelta\" 20 \"float scale\" 2\nLightSource \"distant\" \"rgb L\" [1 1 3] \"float illuminance\" 7\n",
    );
    let s = load_pbrt(&p).unwrap();
    let pi = std::f32::consts::PI;
    match &s.lights[..] {
        [
            Light::Point { intensity: a, .. },
            Light::Spot { intensity: b, .. },
            Light::Directional { irradiance: c, .. },
        ] => {
            let want = Rgb::new(2.0, 1.0, 1.0) * (100.0 / (4.0 * pi));
            assert!(close(*a, want, 1e-4), "{a} vs {want}");
            let k = 2.0 * pi * (1.0 - 0.5 * (40f32.to_radians().cos() + 60f32.to_radians().cos()));
            assert!(close(*b, Rgb::splat(2.0 * 50.0 / k), 1e-4), "{b}");
            assert!(close(*c, Rgb::new(7.0, 7.0, 21.0), 1e-4), "{c}");
        }
        l => panic!("{l:?}"),
    }
    let p = write(&dir, "bad.pbrt", "WorldBegin\nLightSource \"distant\" \"float power\" 3\n");
    let e = load_pbrt(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.pbrt") && e.contains("line 2") && e.contains("power is for point and spot"),
        "{e}"
    );
}

/// An area light's `power` as pbrt-v4 defines it: radiance power / (pi area), halved when
/// two-sided, per shape (a 2 x 3 quad; a sphere of radius 0.5 scaled by 2).
#[test]
fn area_light_power_sets_radiance_from_each_shapes_area() {
    let dir = scratch("area-power");
    let p = write(
        &dir,
        "a.pbrt",
        "WorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 2 3] \"float power\" 60\nShape \"trianglemesh\" \"point3 P\" [0 0 0 2 0 0 2 3 0 0 3 0] \"integer indices\" [0 1 2 0 2 3]\nScale 2 2 2\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\nAttributeBegin\nAreaLightSource \"diffuse\" \"float power\" 10 \"bool twosided\" true\nScale 1 2 1\nShape \"sphere\"\nAttributeEnd\n",
    );
    let e = load_pbrt(&p).unwrap_err().to_string();
    assert!(e.contains("non-uniformly scaled sphere") && e.contains("line 11"), "{e}");
    let p = write(
        &dir,
        "b.pbrt",
        "WorldBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 2 3] \"float power\" 60\nShape \"trianglemesh\" \"point3 P\" [0 0 0 2 0 0 2 3 0 0 3 0] \"integer indices\" [0 1 2 0 2 3]\nScale 2 2 2\nShape \"sphere\" \"float radius\" 0.5\nAreaLightSource \"diffuse\" \"float power\" 10 \"bool twosided\" true\nShape \"disk\"\n",
    );
    let s = load_pbrt(&p).unwrap();
    let emission = |i: usize| s.materials[s.objects[i].material as usize].emission;
    let pi = std::f32::consts::PI;
    assert!(close(emission(0), Rgb::new(1.0, 2.0, 3.0) * (60.0 / (pi * 6.0)), 1e-4), "{}", emission(0));
    assert!(close(emission(1), Rgb::new(1.0, 2.0, 3.0) * (60.0 / (pi * 4.0 * pi)), 1e-4), "{}", emission(1));
    assert!(close(emission(2), Rgb::ONE * (10.0 / (pi * 4.0 * pi * 2.0)), 1e-4), "{}", emission(2));
}

/// A float `scale` texture over a float image (how pbrt scenes set a bump map's height)
/// becomes a bump map of the image times the scale; float textures stay
/// refused where a colour is expected.
#[test]
fn float_scale_textures_scale_a_bump_map() {
    let peers = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers");
    let height = peers.join("mitsuba_bump_height.png");
    let text = |material: &str| {
        format!(
            "WorldBegin\nTexture \"h\" \"float\" \"imagemap\" \"string filename\" \"{}\" \"float scale\" 0.5\n\
             Texture \"bump\" \"float\" \"scale\" \"texture tex\" \"h\" \"float scale\" 0.2\n\
             Material {material}\n\
             Shape \"trianglemesh\" \"point3 P\" [ 0 0 0 1 0 0 1 1 0 ] \"integer indices\" [ 0 1 2 ] \"point2 uv\" [ 0 0 1 0 1 1 ]\n",
            height.display()
        )
    };
    let dir = scratch("pbrt_float_scale");
    let s =
        load_pbrt(&write(&dir, "bump.pbrt", &text("\"diffuse\" \"texture displacement\" \"bump\""))).unwrap();
    let m = &s.materials[mesh(&s, 0).material_ids.first().map_or(0, |&i| i as usize)];
    match &m.normal_map {
        // (The image's own scale is applied to its texels when it is read.)
        Some(prism_scene::NormalMap::Bump { scale, .. }) => {
            assert!((scale - 0.2).abs() < 1e-6, "scale {scale}")
        }
        other => panic!("a bump map expected, got {other:?}"),
    }
    let e = load_pbrt(&write(&dir, "colour.pbrt", &text("\"diffuse\" \"texture reflectance\" \"bump\"")))
        .unwrap_err();
    assert!(e.to_string().contains("is a float texture"), "{e}");
}
