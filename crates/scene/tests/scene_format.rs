//! The TOML scene format: a file using every feature parses into the scene it describes.

use prism_core::{CameraKind, Filter};
use prism_scene::{Light, Shape, parse_scene};
use std::path::Path;

const FULL: &str = r#"
[camera]
type = "thin-lens"
eye = [0, 1, 5]
target = [0, 1, 0]
fov = 45
lens_radius = 0.1
focus_distance = 5
aperture = { shape = "polygon", blades = 6, rotation = 15 }
shutter = [0, 0.5]

[film]
width = 320
height = 200
filter = "tent"
filter_radius = 1.5

[render]
spp = 4
background = [0.1, 0.2, 0.3]
ambient = [0.05, 0.05, 0.05]

[materials.red]
diffuse = [0.8, 0.1, 0.1]
specular = [0.2, 0.2, 0.2]
shininess = 50

[materials.glass]
transparency = 1.0
ior = 1.5

[materials.floor]
diffuse_texture = { checker = [[1, 1, 1], [0, 0, 0]], scale = 4 }

[[lights]]
type = "point"
position = [0, 5, 0]
intensity = [10, 10, 10]

[[lights]]
type = "spot"
position = [0, 5, 0]
direction = [0, -1, 0]
intensity = [10, 10, 10]
inner_angle = 20
outer_angle = 30

[[lights]]
type = "directional"
direction = [0, -1, -1]
irradiance = [1, 1, 1]

[[lights]]
type = "quad"
corner = [-0.5, 3, -0.5]
u = [1, 0, 0]
v = [0, 0, 1]
radiance = [5, 5, 5]

[[objects]]
name = "ball"
type = "sphere"
radius = 1
material = "red"
transform = { translate = [0, 1, 0], rotate = [0, 90, 0], scale = 2 }

[[objects]]
type = "plane"
normal = [0, 2, 0]
d = 0
material = "floor"

[[objects]]
type = "polygon"
vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0.5, 0.5, 0], [0, 1, 0]]
inside_test = "crossing"

[[objects]]
type = "box"
min = [-1, 0, -1]
max = [1, 2, 1]
material = "glass"
transform = { matrix = [1, 0, 0, 3,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1] }

[[objects]]
type = "disc"
normal = [0, 1, 0]
radius = 0.5

[[objects]]
type = "cylinder"
radius = 0.5
y_min = 0
y_max = 2

[[objects]]
type = "cone"
radius = 0.5
height = 1
capped = false
"#;

#[test]
fn a_file_with_every_feature_parses() {
    let s = parse_scene(FULL, Path::new("full.toml")).unwrap();
    assert_eq!((s.camera.width, s.camera.height), (320, 200));
    assert_eq!(s.camera.shutter, (0.0, 0.5));
    assert!(matches!(s.camera.kind, CameraKind::ThinLens { lens_radius, .. } if lens_radius == 0.1));
    assert_eq!(s.settings.filter, Filter::Tent { radius: 1.5 });
    assert_eq!(s.settings.spp, 4);
    assert_eq!(s.lights.len(), 3);
    assert!(
        matches!(s.lights[2], Light::Directional { direction, .. } if (direction.length() - 1.0).abs() < 1e-6)
    );
    // 7 objects plus the quad light's emitter polygon.
    assert_eq!(s.objects.len(), 8);
    assert!(s.materials.iter().any(|m| m.is_emissive()));
    let ball = s.objects.iter().find(|o| o.name == "ball").unwrap();
    assert!((ball.transform.translation.y - 1.0).abs() < 1e-6);
    assert!((ball.transform.matrix3.determinant() - 8.0).abs() < 1e-4);
    let mut kinds: Vec<&str> = s.objects.iter().map(|o| o.shape.kind()).collect();
    kinds.sort();
    assert_eq!(kinds, ["box", "cone", "cylinder", "disc", "plane", "polygon", "polygon", "sphere"]);
    let plane = s.objects.iter().find(|o| o.shape.kind() == "plane").unwrap();
    assert!(matches!(plane.shape, Shape::Plane { normal, .. } if (normal.y - 1.0).abs() < 1e-6));
    let floor = s.materials.iter().find(|m| m.name == "floor").unwrap();
    assert_eq!(floor.diffuse.texture, Some(0));
    let boxed = s.objects.iter().find(|o| o.shape.kind() == "box").unwrap();
    assert_eq!(boxed.transform.translation.x, 3.0, "file matrices are row-major");
}

#[test]
fn errors_point_at_the_line() {
    let text = "[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nfov = \"wide\"\n";
    let e = parse_scene(text, Path::new("x.toml")).unwrap_err().to_string();
    assert!(e.starts_with("x.toml: line 4"), "{e}");
}
