//! Built-in scenes, usable by name wherever a scene file is accepted.

// Mitsuba's matrices and reflectances are quoted at full float32 precision (`%.9g`), so the
// numbers can be checked against `../shared/peers/cornell_box.md` digit by digit.
#![allow(clippy::excessive_precision)]

use crate::error::{Result, SceneError};
use crate::scene::{Scene, SceneIntegrator, SceneMethod, Shape};
use crate::{ColorSource, Light, Material, Texture};
use glam::{Affine3A, Mat4, Vec3};
use prism_core::color::luminance;
use prism_core::mesh::cube;
use prism_core::sampling::Sampler;
use prism_core::shape::InsideTest;
use prism_core::{Camera, CameraKind, Rgb};
use std::sync::Arc;

/// Name and one-line description of every built-in scene.
pub const BUILTINS: &[(&str, &str)] = &[
    ("cornell", "Mitsuba 3's cornell_box(): same camera, walls, boxes, light and reflectances"),
    ("cornell-original", "the Cornell University box from its published coordinates (needs ../shared/data)"),
    ("whitted", "a mirror sphere and a glass sphere over a checkerboard, after Whitted 1980"),
    ("spheres", "1,000 spheres on a plane, for acceleration tests"),
    (
        "dof",
        "a row of objects, a shallow focus on the third, and a hexagonal aperture (try --method whitted)",
    ),
    ("soft-shadows", "objects under a large area light (try --light-samples 16 --adaptive-shadows)"),
    ("fog", "a spot light's beam through fog between pillars (try --method whitted)"),
    ("smoke", "the Cornell box with a cloud of smoke in a closed mesh and a ball of tinted glass (path)"),
    ("motion-blur", "spheres moving during the shutter interval"),
    ("bunny", "the Stanford bunny on a floor (needs ../shared/data)"),
];

/// Whether `name` is a built-in scene.
pub fn is_builtin(name: &str) -> bool {
    BUILTINS.iter().any(|(n, _)| *n == name)
}

/// Build the built-in scene `name`.
pub fn builtin(name: &str) -> Result<Scene> {
    match name {
        "cornell" => Ok(cornell()),
        "cornell-original" => cornell_original(),
        "whitted" => Ok(whitted()),
        "spheres" => Ok(spheres(1000)),
        "dof" => Ok(dof()),
        "soft-shadows" => Ok(soft_shadows()),
        "fog" => Ok(fog()),
        "smoke" => Ok(smoke()),
        "motion-blur" => Ok(motion_blur()),
        "bunny" => bunny(),
        _ => Err(SceneError::NotFound(format!(
            "{name}: not a scene file or a built-in scene (built-ins: {})",
            BUILTINS.iter().map(|b| b.0).collect::<Vec<_>>().join(", ")
        ))),
    }
}

fn empty(name: &str, camera: Camera) -> Scene {
    Scene::new(name, camera)
}

fn pinhole(fov_deg: f32, eye: Vec3, target: Vec3, w: u32, h: u32) -> Camera {
    Camera::look_at(CameraKind::Pinhole { fov: fov_deg.to_radians() }, eye, target, Vec3::Y, w, h)
        .expect("built-in cameras are valid")
}

fn quad(corners: [[f32; 3]; 4]) -> Shape {
    Shape::Polygon { vertices: corners.iter().map(|&c| Vec3::from(c)).collect(), test: InsideTest::EdgeSide }
}

fn one_sided(name: &str, rgb: [f32; 3]) -> Material {
    Material { two_sided: false, ..Material::diffuse(name, Vec3::from(rgb)) }
}

/// Row-major 4x4 (as printed in `cornell_box.md`) to an affine map.
fn row_major(m: [[f32; 4]; 4]) -> Affine3A {
    Affine3A::from_mat4(Mat4::from_cols_array_2d(&m).transpose())
}

/// Mitsuba 3's `cornell_box()`, written out in `../shared/peers/cornell_box.md`: the box
/// fills [-1, 1]^3, open toward the camera at z = 3.9; one-sided diffuse walls; a one-sided
/// area light 0.01 below the ceiling. 256 x 256, Gaussian filter, max depth 8, as Mitsuba.
pub fn cornell() -> Scene {
    let mut s = empty("cornell", pinhole(39.3077, Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, 256, 256));
    s.settings.max_depth = 8;
    s.settings.integrator = Some(SceneIntegrator::exact(SceneMethod::Path));
    let white = s.add_material(one_sided("white", [0.885809, 0.698859, 0.666422]));
    let green = s.add_material(one_sided("green", [0.105421, 0.37798, 0.076425]));
    let red = s.add_material(one_sided("red", [0.570068, 0.0430135, 0.0443706]));
    let light = s.add_material(Material {
        emission: Rgb::new(18.387, 13.9873, 6.75357),
        ..one_sided("light", [0.885809, 0.698859, 0.666422])
    });
    let id = Affine3A::IDENTITY;
    s.add_object("floor", quad([[-1., -1., 1.], [1., -1., 1.], [1., -1., -1.], [-1., -1., -1.]]), white, id);
    s.add_object("ceiling", quad([[-1., 1., -1.], [1., 1., -1.], [1., 1., 1.], [-1., 1., 1.]]), white, id);
    s.add_object("back", quad([[-1., -1., -1.], [1., -1., -1.], [1., 1., -1.], [-1., 1., -1.]]), white, id);
    s.add_object("green-wall", quad([[1., -1., -1.], [1., -1., 1.], [1., 1., 1.], [1., 1., -1.]]), green, id);
    s.add_object("red-wall", quad([[-1., -1., 1.], [-1., -1., -1.], [-1., 1., -1.], [-1., 1., 1.]]), red, id);
    s.add_object(
        "light",
        quad([[-0.23, 0.99, -0.18], [0.23, 0.99, -0.18], [0.23, 0.99, 0.2], [-0.23, 0.99, 0.2]]),
        light,
        id,
    );
    let small = row_major([
        [0.28689146, 0.0, -0.087711513, 0.335000008],
        [0.0, 0.300000012, 0.0, -0.699999988],
        [0.087711513, 0.0, 0.28689146, 0.379999995],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    let large = row_major([
        [0.284909755, 0.0, 0.0939491391, -0.330000013],
        [0.0, 0.610000014, 0.0, -0.400000006],
        [-0.0939491391, 0.0, 0.284909755, -0.280000001],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    for (name, m) in [("small-box", small), ("large-box", large)] {
        let mut c = cube();
        c.transform(&m);
        c.material_ids = vec![white; c.indices.len()];
        s.add_object(name, Shape::Mesh(Arc::new(c)), white, id);
    }
    s
}

/// Media inside closed surfaces, for the path tracer: Mitsuba's Cornell box without its
/// boxes, holding a cloud of smoke whose boundary is a closed icosphere mesh of an interface
/// material (clear, index 1: light crosses it unchanged), and a glass ball (index 1.5) filled
/// with an absorbing medium, so its colour deepens with the length of glass crossed.
pub fn smoke() -> Scene {
    let mut s = cornell();
    s.name = "smoke".into();
    s.objects.retain(|o| !o.name.ends_with("-box"));
    let clear = |name: &str, ior: f32| Material {
        name: name.into(),
        diffuse: ColorSource::constant(Rgb::ZERO),
        transparency: 1.0,
        ior,
        ..Default::default()
    };
    let cloud = s.add_material(clear("cloud", 1.0));
    let glass = s.add_material(clear("tinted-glass", 1.5));
    let mut ball = prism_core::mesh::icosphere(3);
    ball.transform(&Affine3A::from_scale_rotation_translation(
        Vec3::new(0.42, 0.55, 0.42),
        glam::Quat::from_rotation_y(0.4),
        Vec3::new(-0.38, -0.42, -0.25),
    ));
    ball.material_ids = vec![cloud; ball.indices.len()];
    s.add_object("cloud", Shape::Mesh(Arc::new(ball)), cloud, Affine3A::IDENTITY);
    s.add_object(
        "glass-ball",
        Shape::Sphere { center: Vec3::new(0.42, -0.62, 0.3), radius: 0.38 },
        glass,
        Affine3A::IDENTITY,
    );
    s.media.push(crate::scene::Medium {
        min: Vec3::ZERO,
        max: Vec3::ZERO,
        inside: Some(cloud),
        sigma_a: Rgb::splat(0.4),
        sigma_s: Rgb::new(5.0, 5.5, 6.0),
        g: 0.3,
        density: None,
    });
    s.media.push(crate::scene::Medium {
        min: Vec3::ZERO,
        max: Vec3::ZERO,
        inside: Some(glass),
        sigma_a: Rgb::new(0.2, 1.4, 2.6),
        sigma_s: Rgb::ZERO,
        g: 0.0,
        density: None,
    });
    s.settings.max_depth = 64;
    s
}

/// The Cornell box from the OBJ of its published measurements (millimetres), seen from the
/// published camera (278, 273, -800) with a 35 mm lens on a 25 mm film (39.3 degrees). The
/// OBJ's reflectances are idealised (Kd 1 1 1): they are replaced by RGB approximations of the
/// measured spectra, and its light (Ka 20) becomes an emitter.
pub fn cornell_original() -> Result<Scene> {
    let rel = "meshes/cornell_box/original_cornell_data_tinyobjloader/cornell_box.obj";
    let path =
        prism_core::test_data::data_dir().map(|d| d.join(rel)).filter(|p| p.exists()).ok_or_else(|| {
            SceneError::NotFound(format!(
                "cornell-original: needs {rel} under the data folder (set PRISM_DATA)"
            ))
        })?;
    let imported = crate::mesh_io::load_mesh_file(&path)?;
    let cam = pinhole(39.3, Vec3::new(278.0, 273.0, -800.0), Vec3::new(278.0, 273.0, 0.0), 512, 512);
    let mut s = empty("cornell-original", cam);
    s.settings.integrator = Some(SceneIntegrator::exact(SceneMethod::Path));
    let (mesh, _) = s.absorb(imported);
    for m in &mut s.materials {
        let rgb = match m.name.as_str() {
            "red" => Rgb::new(0.63, 0.065, 0.05),
            "green" => Rgb::new(0.14, 0.45, 0.091),
            "blue" => Rgb::new(0.1, 0.1, 0.6),
            _ => Rgb::splat(0.725),
        };
        m.diffuse = ColorSource::constant(rgb);
        m.two_sided = false;
        if m.name == "light" {
            m.emission = Rgb::new(17.0, 12.0, 4.0);
        }
    }
    mesh.validate(&path.display().to_string())?;
    let white = s.materials.iter().position(|m| m.name == "white").unwrap_or(0) as u32;
    s.add_object("cornell", Shape::Mesh(Arc::new(mesh)), white, Affine3A::IDENTITY);
    Ok(s)
}

/// After Whitted's 1980 frontispiece: a mirror sphere and a glass sphere above a red and
/// yellow checkerboard, lit by two point lights, under a blue sky.
pub fn whitted() -> Scene {
    let mut s = empty("whitted", pinhole(45.0, Vec3::new(0.0, 1.2, 4.5), Vec3::new(0.0, 0.6, 0.0), 640, 480));
    s.settings.background = Rgb::new(0.25, 0.45, 0.85);
    s.settings.ambient = Rgb::splat(0.08);
    s.settings.integrator = Some(SceneIntegrator::exact(SceneMethod::Whitted));
    s.textures.push(Texture::Checker { a: Rgb::new(0.8, 0.1, 0.05), b: Rgb::new(0.9, 0.8, 0.1), scale: 1.0 });
    let checker = s.add_material(Material {
        name: "checker".into(),
        diffuse: ColorSource { value: Rgb::ONE, texture: Some(0) },
        ..Default::default()
    });
    let mirror = s.add_material(Material {
        name: "mirror".into(),
        diffuse: ColorSource::constant(Rgb::splat(0.05)),
        specular: Rgb::splat(0.6),
        shininess: 200.0,
        mirror: Rgb::splat(0.85),
        ..Default::default()
    });
    let glass = s.add_material(Material {
        name: "glass".into(),
        diffuse: ColorSource::constant(Rgb::ZERO),
        specular: Rgb::splat(0.6),
        shininess: 300.0,
        mirror: Rgb::splat(0.05),
        transparency: 0.95,
        ior: 1.5,
        ..Default::default()
    });
    let floor = quad([[-6.0, 0.0, 4.0], [6.0, 0.0, 4.0], [6.0, 0.0, -12.0], [-6.0, 0.0, -12.0]]);
    s.add_object("checkerboard", floor, checker, Affine3A::IDENTITY);
    s.add_object(
        "mirror-sphere",
        Shape::Sphere { center: Vec3::new(-0.7, 0.75, -1.2), radius: 0.75 },
        mirror,
        Affine3A::IDENTITY,
    );
    s.add_object(
        "glass-sphere",
        Shape::Sphere { center: Vec3::new(0.65, 0.9, 0.4), radius: 0.6 },
        glass,
        Affine3A::IDENTITY,
    );
    s.lights.push(Light::Point { position: Vec3::new(3.0, 6.0, 4.0), intensity: Rgb::splat(40.0) });
    s.lights.push(Light::Point { position: Vec3::new(-4.0, 5.0, 2.0), intensity: Rgb::splat(15.0) });
    s
}

/// `n` spheres of random size and colour scattered over a plane (deterministic), under a sun.
pub fn spheres(n: u32) -> Scene {
    let mut s =
        empty("spheres", pinhole(40.0, Vec3::new(0.0, 9.0, 22.0), Vec3::new(0.0, 0.0, 0.0), 640, 480));
    s.settings.background = Rgb::new(0.6, 0.7, 0.9);
    s.settings.ambient = Rgb::splat(0.15);
    let ground = s.add_material(Material::diffuse("ground", Rgb::splat(0.5)));
    s.add_object("ground", Shape::Plane { normal: Vec3::Y, d: 0.0 }, ground, Affine3A::IDENTITY);
    let side = (n as f32).sqrt().ceil() as u32;
    for i in 0..n {
        let mut r = Sampler::new(2024, i as u64, 0);
        let (gx, gz) = ((i % side) as f32, (i / side) as f32);
        let radius = 0.1 + 0.25 * r.next_f32();
        let x = (gx + 0.2 + 0.6 * r.next_f32()) / side as f32 * 20.0 - 10.0;
        let z = (gz + 0.2 + 0.6 * r.next_f32()) / side as f32 * 20.0 - 10.0;
        let colour = Rgb::new(r.next_f32(), r.next_f32(), r.next_f32()) * 0.8 + 0.1;
        let m = s.add_material(Material {
            specular: Rgb::splat(0.3),
            shininess: 64.0,
            ..Material::diffuse(&format!("sphere{i}"), colour)
        });
        s.add_object(
            &format!("sphere{i}"),
            Shape::Sphere { center: Vec3::new(x, radius, z), radius },
            m,
            Affine3A::IDENTITY,
        );
    }
    s.lights.push(Light::Directional {
        direction: Vec3::new(-0.4, -1.0, -0.5).normalize(),
        irradiance: Rgb::splat(2.5),
    });
    s
}

/// The Stanford bunny (69,451 triangles) on a floor, with a key light and an area light.
pub fn bunny() -> Result<Scene> {
    let rel = "meshes/stanford_bunny/bun_zipper.ply";
    let path =
        prism_core::test_data::data_dir().map(|d| d.join(rel)).filter(|p| p.exists()).ok_or_else(|| {
            SceneError::NotFound(format!("bunny: needs {rel} under the data folder (set PRISM_DATA)"))
        })?;
    let mut imported = crate::mesh_io::load_mesh_file(&path)?;
    imported.materials.clear();
    let mut s = scene_from_mesh("bunny", imported);
    s.materials[0] = Material {
        specular: Rgb::splat(0.15),
        shininess: 40.0,
        ..Material::diffuse("clay", Rgb::new(0.8, 0.7, 0.6))
    };
    Ok(s)
}

/// A scene around one mesh file, for `prism render model.ply`: the mesh (with its own
/// materials, or grey clay) on a floor, framed by the camera, under an area light and a key
/// light (unless it brings lights of its own).
pub fn scene_from_mesh(name: &str, imported: crate::Imported) -> Scene {
    let mut b = imported.mesh.bounds();
    if !(b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all()) {
        // No vertices: frame the unit box (callers refuse meshes with nothing to draw).
        b = prism_core::Aabb::new(glam::Vec3A::splat(-1.0), glam::Vec3A::ONE);
    }
    let frame = |b: &prism_core::Aabb| {
        let (c, r) = (Vec3::from(b.center()), (Vec3::from(b.extent()).length() * 0.5).max(1e-6));
        (c, r, c + Vec3::new(0.0, 0.35 * r, 3.2 * r))
    };
    let (mut c, mut r, mut eye) = frame(&b);
    let fov = CameraKind::Pinhole { fov: 35f32.to_radians() };
    if !r.is_finite() || Camera::look_at(fov, eye, c, Vec3::Y, 512, 512).is_none() {
        // Coordinates so large (or so far from the origin for their size) that no f32 camera
        // frames them: frame the unit box instead of failing.
        b = prism_core::Aabb::new(glam::Vec3A::splat(-1.0), glam::Vec3A::ONE);
        (c, r, eye) = frame(&b);
    }
    let mut s = empty(name, pinhole(35.0, eye, c, 512, 512));
    s.settings.ambient = Rgb::splat(0.05);
    s.settings.background = Rgb::new(0.05, 0.05, 0.08);
    let clay = s.add_material(Material::diffuse("clay", Rgb::new(0.8, 0.7, 0.6)));
    let had_materials = !imported.materials.is_empty();
    let (mut mesh, lights) = s.absorb(imported);
    s.lights.extend(lights);
    if !had_materials {
        mesh.material_ids = vec![clay; mesh.indices.len()];
    }
    if mesh.normals.is_empty() {
        mesh.compute_smooth_normals();
    }
    let floor_mat = s.add_material(Material::diffuse("floor", Rgb::splat(0.6)));
    let y0 = b.min.y;
    let e = 4.0 * r;
    let floor = quad([
        [c.x - e, y0, c.z + e],
        [c.x + e, y0, c.z + e],
        [c.x + e, y0, c.z - e],
        [c.x - e, y0, c.z - e],
    ]);
    s.add_object("floor", floor, floor_mat, Affine3A::IDENTITY);
    // A mesh with lights of its own (lights in the file, or emissive materials giving at
    // least 1% of the power of the area light we would add) is lit by them alone: ours,
    // outside a closed room, would take most light samples (picked by power) and be
    // blocked, leaving the room's own light a few bright speckles. (McGuire's Cornell box
    // light gives 4% of ours; a glowing detail on a model far less, and keeps our lights.)
    let (ours_half, ours_emission) = (0.6 * r, 12.0);
    let emitted: f32 = (0..mesh.triangle_count())
        .filter_map(|i| {
            let m = s.materials.get(*mesh.material_ids.get(i)? as usize)?;
            let [a, b, c] = mesh.triangle(i);
            Some(0.5 * (b - a).cross(c - a).length() * luminance(m.emission))
        })
        .sum();
    let ours = (2.0 * ours_half) * (2.0 * ours_half) * ours_emission;
    let own_light = !s.lights.is_empty() || emitted >= 0.01 * ours;
    s.add_object(name, Shape::Mesh(Arc::new(mesh)), clay, Affine3A::IDENTITY);
    if own_light {
        return s;
    }
    let light = s.add_material(Material {
        emission: Rgb::splat(ours_emission),
        two_sided: false,
        ..Material::diffuse("light", Rgb::ZERO)
    });
    let (ly, h) = (b.max.y + 2.0 * r, ours_half);
    let lq = quad([
        [c.x - h, ly, c.z - h],
        [c.x + h, ly, c.z - h],
        [c.x + h, ly, c.z + h],
        [c.x - h, ly, c.z + h],
    ]);
    s.add_object("light", lq, light, Affine3A::IDENTITY);
    s.lights.push(Light::Point {
        position: c + Vec3::new(2.0 * r, 3.0 * r, 2.5 * r),
        intensity: Rgb::splat(2.0 * r * r),
    });
    s
}

/// A checkerboard floor on the xz plane, `half` units each way, `squares` per unit.
fn checker_floor(s: &mut Scene, half: f32, squares: f32, a: Rgb, b: Rgb) {
    s.textures.push(Texture::Checker { a, b, scale: squares });
    let tex = s.textures.len() as u32 - 1;
    let m = s.add_material(Material {
        name: "floor".into(),
        diffuse: ColorSource { value: Rgb::ONE, texture: Some(tex) },
        ..Default::default()
    });
    let q = quad([[-half, 0.0, half], [half, 0.0, half], [half, 0.0, -half], [-half, 0.0, -half]]);
    s.add_object("floor", q, m, Affine3A::IDENTITY);
}

/// Depth of field: five objects in a diagonal row, focused on the middle one, through a
/// hexagonal aperture, so the nearest and farthest are blurred and highlights become hexagons.
pub fn dof() -> Scene {
    let kind = CameraKind::ThinLens {
        fov: 40f32.to_radians(),
        lens_radius: 0.25,
        focus_distance: (Vec3::new(0.0, 1.0, 6.0) - Vec3::new(0.0, 0.5, 0.0)).length(),
        aperture: prism_core::Aperture::Polygon { blades: 6, rotation: 0.0 },
    };
    let cam = Camera::look_at(kind, Vec3::new(0.0, 1.0, 6.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y, 640, 360)
        .expect("valid camera");
    let mut s = empty("dof", cam);
    s.settings.background = Rgb::new(0.02, 0.02, 0.04);
    s.settings.ambient = Rgb::splat(0.05);
    checker_floor(&mut s, 20.0, 1.0, Rgb::splat(0.7), Rgb::splat(0.15));
    for k in 0..5 {
        let z = 3.0 - 2.5 * k as f32;
        let x = -2.0 + 1.0 * k as f32;
        let hue = Rgb::new(0.9 - 0.2 * k as f32, 0.2 + 0.15 * k as f32, 0.3 + 0.1 * k as f32);
        let m = s.add_material(Material {
            specular: Rgb::splat(0.8),
            shininess: 400.0,
            mirror: Rgb::splat(0.15),
            ..Material::diffuse(&format!("ball{k}"), hue)
        });
        s.add_object(
            &format!("ball{k}"),
            Shape::Sphere { center: Vec3::new(x, 0.5, z), radius: 0.5 },
            m,
            Affine3A::IDENTITY,
        );
    }
    // Small bright lights behind the row: out of focus they show the aperture's shape.
    let glow = s.add_material(Material {
        emission: Rgb::new(40.0, 30.0, 12.0),
        ..Material::diffuse("glow", Rgb::ZERO)
    });
    for k in 0..7 {
        let c = Vec3::new(-3.0 + k as f32, 1.6 + 0.2 * (k % 3) as f32, -14.0);
        s.add_object(
            &format!("glow{k}"),
            Shape::Sphere { center: c, radius: 0.06 },
            glow,
            Affine3A::IDENTITY,
        );
    }
    s.lights.push(Light::Point { position: Vec3::new(4.0, 6.0, 6.0), intensity: Rgb::splat(60.0) });
    s
}

/// Soft shadows: a sphere, a box and a cylinder under one large square area light, whose
/// penumbrae are wide enough that uniform and adaptive shadow sampling differ visibly.
pub fn soft_shadows() -> Scene {
    let mut s =
        empty("soft-shadows", pinhole(40.0, Vec3::new(0.0, 3.5, 7.0), Vec3::new(0.0, 0.6, 0.0), 512, 384));
    s.settings.ambient = Rgb::splat(0.02);
    let floor = s.add_material(Material::diffuse("floor", Rgb::splat(0.75)));
    let q = quad([[-10.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 0.0, -10.0], [-10.0, 0.0, -10.0]]);
    s.add_object("floor", q, floor, Affine3A::IDENTITY);
    let red = s.add_material(Material::diffuse("red", Rgb::new(0.8, 0.2, 0.15)));
    let blue = s.add_material(Material::diffuse("blue", Rgb::new(0.15, 0.3, 0.8)));
    let green = s.add_material(Material::diffuse("green", Rgb::new(0.2, 0.7, 0.25)));
    s.add_object(
        "sphere",
        Shape::Sphere { center: Vec3::new(-1.6, 0.7, 0.0), radius: 0.7 },
        red,
        Affine3A::IDENTITY,
    );
    let turn =
        Affine3A::from_rotation_translation(glam::Quat::from_rotation_y(0.5), Vec3::new(0.2, 0.0, -0.6));
    s.add_object(
        "box",
        Shape::Box { min: Vec3::new(-0.5, 0.0, -0.5), max: Vec3::new(0.5, 1.2, 0.5) },
        blue,
        turn,
    );
    let cyl = prism_core::shape::Cylinder { radius: 0.35, y_min: 0.0, y_max: 1.6, capped: true };
    s.add_object(
        "cylinder",
        Shape::Cylinder(cyl),
        green,
        Affine3A::from_translation(Vec3::new(1.7, 0.0, 0.4)),
    );
    let light = s.add_material(Material {
        emission: Rgb::splat(6.0),
        two_sided: false,
        ..Material::diffuse("light", Rgb::ZERO)
    });
    let (h, y) = (1.0, 4.0);
    let lq = quad([[-h, y, -h], [h, y, -h], [h, y, h], [-h, y, h]]);
    s.add_object("light", lq, light, Affine3A::from_translation(Vec3::new(0.5, 0.0, 0.3)));
    s
}

/// Participating media: a spot light shining through a box of fog between pillars, so the
/// beam and the pillars' shadows in it are visible (single scattering by ray marching).
pub fn fog() -> Scene {
    let mut s = empty("fog", pinhole(45.0, Vec3::new(0.0, 2.0, 8.0), Vec3::new(0.0, 1.5, 0.0), 512, 384));
    s.settings.background = Rgb::new(0.01, 0.01, 0.015);
    s.settings.ambient = Rgb::splat(0.01);
    let floor = s.add_material(Material::diffuse("floor", Rgb::splat(0.5)));
    let q = quad([[-10.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 0.0, -10.0], [-10.0, 0.0, -10.0]]);
    s.add_object("floor", q, floor, Affine3A::IDENTITY);
    let stone = s.add_material(Material::diffuse("stone", Rgb::new(0.6, 0.55, 0.5)));
    for k in 0..4 {
        let x = -2.25 + 1.5 * k as f32;
        let c = prism_core::shape::Cylinder { radius: 0.2, y_min: 0.0, y_max: 3.5, capped: true };
        s.add_object(
            &format!("pillar{k}"),
            Shape::Cylinder(c),
            stone,
            Affine3A::from_translation(Vec3::new(x, 0.0, -1.0)),
        );
    }
    s.lights.push(Light::Spot {
        position: Vec3::new(0.0, 5.0, -4.0),
        direction: Vec3::new(0.0, -1.0, 1.2).normalize(),
        intensity: Rgb::new(120.0, 110.0, 90.0),
        inner: 15f32.to_radians(),
        outer: 22f32.to_radians(),
    });
    s.media.push(crate::scene::Medium {
        min: Vec3::new(-6.0, 0.0, -6.0),
        max: Vec3::new(6.0, 5.5, 6.0),
        inside: None,
        sigma_a: Rgb::splat(0.01),
        sigma_s: Rgb::splat(0.06),
        g: 0.3,
        density: None,
    });
    s
}

/// Motion blur: three spheres moving at different speeds while the shutter is open.
pub fn motion_blur() -> Scene {
    let mut cam = pinhole(40.0, Vec3::new(0.0, 1.5, 6.0), Vec3::new(0.0, 0.7, 0.0), 512, 288);
    cam.shutter = (0.0, 1.0);
    let mut s = empty("motion-blur", cam);
    s.settings.ambient = Rgb::splat(0.08);
    s.settings.background = Rgb::new(0.3, 0.4, 0.6);
    checker_floor(&mut s, 20.0, 1.0, Rgb::splat(0.8), Rgb::splat(0.2));
    for (k, speed) in [0.0f32, 0.6, 1.5].iter().enumerate() {
        let m =
            s.add_material(Material::diffuse(&format!("ball{k}"), Rgb::new(0.8, 0.3 + 0.2 * k as f32, 0.2)));
        let c = Vec3::new(-1.8 + 1.6 * k as f32, 0.5, 0.0);
        s.add_object(&format!("ball{k}"), Shape::Sphere { center: c, radius: 0.5 }, m, Affine3A::IDENTITY);
        if let Some(o) = s.objects.last_mut() {
            o.motion = Vec3::new(*speed, 0.0, 0.0);
        }
    }
    s.lights.push(Light::Point { position: Vec3::new(2.0, 5.0, 4.0), intensity: Rgb::splat(50.0) });
    s
}
