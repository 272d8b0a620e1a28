//! The Mitsuba 3 XML reader: Mitsuba's Cornell box (spectral, RGB and documentation variants),
//! a handmade scene using every supported element, and one-line errors for the rest.

use glam::{Vec2, Vec3};
use prism_core::{CameraKind, Filter, Mesh, Rgb};
use prism_scene::mitsuba_xml::{UNLIMITED_DEPTH, load_mitsuba_xml};
use prism_scene::pbrt::spectrum;
use prism_scene::{Light, Scene, Shape};
use std::path::{Path, PathBuf};

fn scratch(test: &str) -> PathBuf {
    prism_core::test_data::scratch_dir(&format!("mitsuba/{test}"))
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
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

fn face_normal(m: &Mesh, t: usize) -> Vec3 {
    let [a, b, c] = m.triangle(t);
    (b - a).cross(c - a).normalize()
}

fn material_of<'a>(s: &'a Scene, object: &str) -> &'a prism_scene::Material {
    let o = s.objects.iter().find(|o| o.name == object).unwrap_or_else(|| panic!("no object {object}"));
    &s.materials[o.material as usize]
}

/// What every Cornell box variant shares: geometry, camera, one-sided materials.
fn check_cbox(s: &Scene, res: u32) {
    assert_eq!(s.objects.len(), 8);
    // Quads as two triangles: light, floor, back, two walls; a ceiling of two quads; two boxes
    // of six quads.
    assert_eq!(s.triangle_count(), 5 * 2 + 4 + 2 * 12);
    assert_eq!(s.materials.len(), 5, "light, white, green, red, box");
    assert_eq!(s.materials.iter().filter(|m| m.is_emissive()).count(), 1);
    assert!(s.materials.iter().all(|m| !m.two_sided), "Mitsuba's diffuse BSDF is one-sided");
    assert!(s.lights.is_empty());

    let c = &s.camera;
    assert_eq!((c.width, c.height), (res, res));
    let CameraKind::Pinhole { fov } = c.kind else { panic!("{:?}", c.kind) };
    assert!((fov.to_degrees() - 39.3077).abs() < 1e-4, "{}", fov.to_degrees());
    assert!(close(c.position().into(), Vec3::new(278.0, 273.0, -800.0), 1e-3));
    let centre = c.generate_ray(Vec2::splat(res as f32 / 2.0), Vec2::ZERO, 0.0);
    assert!(close(centre.dir.normalize().into(), Vec3::Z, 1e-6));
    // Looking down +z with y up, the image's right is -x: the red wall (x = 550) is on the left.
    let right = c.generate_ray(Vec2::new(res as f32, res as f32 / 2.0), Vec2::ZERO, 0.0);
    assert!(right.dir.x < -0.1, "{:?}", right.dir);

    // The light: translated 0.5 down, below the ceiling (y = 548.8), facing down.
    let i = s.objects.iter().position(|o| o.name == "cbox_luminaire").unwrap();
    let lm = &s.materials[s.objects[i].material as usize];
    assert!(lm.is_emissive());
    let light = mesh(s, i);
    assert!(light.positions.iter().all(|p| (p.y - 548.3).abs() < 1e-3));
    for t in 0..light.triangle_count() {
        assert!(close(face_normal(light, t), Vec3::NEG_Y, 1e-5));
    }
    // The floor faces up and the red wall faces the inside (-x), as one-sided surfaces must.
    let floor = mesh(s, s.objects.iter().position(|o| o.name == "cbox_floor").unwrap());
    assert!(face_normal(floor, 0).y > 0.99);
    let red = mesh(s, s.objects.iter().position(|o| o.name == "cbox_redwall").unwrap());
    assert!(face_normal(red, 0).x < -0.99);
    assert_eq!(s.settings.max_depth, 6);
}

#[test]
fn mitsuba_cornell_box_spectral_loads_with_the_rgb_of_mitsubas_rgb_variant() {
    let Some(path) = prism_core::test_data::data_file("scenes/mitsuba3_cbox/scenes/cbox/cbox.xml") else {
        return;
    };
    let s = load_mitsuba_xml(&path).unwrap();
    check_cbox(&s, 256);
    assert_eq!(s.settings.spp, 128);
    assert_eq!(s.settings.filter, Filter::Gaussian { sigma: 0.5, radius: 2.0 });
    // The measured spectra, projected: within 1% of the RGB values Mitsuba's cbox-rgb.xml gives
    // for the same materials (fragments/bsdfs-rgb.xml).
    let cases = [
        ("cbox_floor", Rgb::new(0.885809, 0.698859, 0.666422)),
        ("cbox_redwall", Rgb::new(0.570068, 0.0430135, 0.0443706)),
        ("cbox_greenwall", Rgb::new(0.105421, 0.37798, 0.076425)),
        ("cbox_smallbox", Rgb::new(0.885809, 0.698859, 0.666422)),
        ("cbox_luminaire", Rgb::new(0.936461, 0.740433, 0.705267)),
    ];
    for (object, want) in cases {
        let got = material_of(&s, object).diffuse.value;
        assert!(close(got, want, 0.005), "{object}: {got} vs {want}");
    }
    // The emission spectrum 400:0, 500:8, 600:15.6, 700:18.4, projected (with tabulated CIE
    // 1931 functions it is (20.72, 10.85, 2.77)).
    let e = material_of(&s, "cbox_luminaire").emission;
    assert!(close(e, Rgb::new(20.72, 10.85, 2.77), 0.2), "{e}");
    assert_eq!(material_of(&s, "cbox_smallbox").name, "box");
}

#[test]
fn mitsuba_cornell_box_rgb_variant_with_includes_and_forward_references() {
    let Some(path) = prism_core::test_data::data_file("scenes/mitsuba3_cbox/scenes/cbox/cbox-rgb.xml") else {
        return;
    };
    let s = load_mitsuba_xml(&path).unwrap();
    check_cbox(&s, 256);
    assert_eq!(s.settings.spp, 256);
    assert_eq!(s.settings.filter, Filter::Box);
    assert_eq!(material_of(&s, "cbox_luminaire").emission, Rgb::new(18.387, 10.9873, 2.75357));
    assert_eq!(material_of(&s, "cbox_smallbox").diffuse.value, Rgb::new(0.45, 0.30, 0.90));
    assert_eq!(material_of(&s, "cbox_redwall").diffuse.value, Rgb::new(0.570068, 0.0430135, 0.0443706));

    // The spectral variant: same includes, spectra instead of RGB.
    let Some(path) = prism_core::test_data::data_file("scenes/mitsuba3_cbox/scenes/cbox/cbox-spectral.xml")
    else {
        return;
    };
    let s = load_mitsuba_xml(&path).unwrap();
    check_cbox(&s, 256);
    assert!(close(
        material_of(&s, "cbox_floor").diffuse.value,
        Rgb::new(0.885809, 0.698859, 0.666422),
        0.005
    ));
}

#[test]
fn mitsuba_documentation_scene_finds_meshes_through_path() {
    let Some(path) =
        prism_core::test_data::data_file("scenes/mitsuba3_cbox/docs/scenes/variants_cbox_rgb.xml")
    else {
        return;
    };
    let s = load_mitsuba_xml(&path).unwrap();
    assert_eq!(s.objects.len(), 8);
    assert_eq!((s.camera.width, s.camera.height), (500, 500));
    assert_eq!(s.materials.iter().filter(|m| m.is_emissive()).count(), 1);
}

const HANDMADE: &str = r#"<?xml version="1.0"?>
<!-- Every supported element, in one file. -->
<scene version="3.0.0">
    <default name="spp" value="9"/>
    <default name="w" value="300"/>
    <default name="spp" value="1000"/> <!-- a later default does not override -->
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
        <integer name="rr_depth" value="3"/>
    </integrator>
    <sensor type="thinlens">
        <float name="fov" value="60"/>
        <string name="fov_axis" value="x"/>
        <float name="aperture_radius" value="0.05"/>
        <float name="focus_distance" value="4"/>
        <float name="near_clip" value="0.01"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$w"/>
            <integer name="height" value="150"/>
            <rfilter type="tent"><float name="radius" value="1.5"/></rfilter>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <include filename="materials.xml"/>
    <bsdf type="twosided" id="two">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.1 0.2 0.3"/></bsdf>
    </bsdf>
    <bsdf type="conductor" id="gold"><string name="material" value="Au"/></bsdf>
    <bsdf type="roughconductor" id="rough">
        <rgb name="eta" value="0.2, 0.9, 1.1"/>
        <rgb name="k" value="3.9, 2.4, 2.2"/>
        <float name="alpha" value="0.09"/>
        <string name="distribution" value="ggx"/>
    </bsdf>
    <bsdf type="dielectric" id="glass">
        <string name="int_ior" value="water"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <bsdf type="plastic" id="plastic">
        <rgb name="diffuse_reflectance" value="0.5"/>
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1"/>
    </bsdf>
    <bsdf type="roughplastic" id="rplastic">
        <float name="alpha" value="0.2"/>
    </bsdf>
    <emitter type="area" id="lamp"><float name="radiance" value="7"/></emitter>

    <!-- 0: obj, scaled, referencing a BSDF defined in an included file -->
    <shape type="obj">
        <string name="filename" value="tri.obj"/>
        <transform name="to_world"><scale value="2"/><translate x="1"/></transform>
        <ref id="spectral"/>
    </shape>
    <!-- 1: ply with a nested emitter, flipped -->
    <shape type="ply">
        <string name="filename" value="tri.ply"/>
        <boolean name="flip_normals" value="true"/>
        <ref id="two"/>
        <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter>
    </shape>
    <!-- 2: rectangle, rotated to face -y, with a referenced emitter -->
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
        <ref id="gold"/>
        <ref id="lamp"/>
    </shape>
    <!-- 3: cube placed by a row-major matrix -->
    <shape type="cube">
        <transform name="to_world">
            <matrix value="1 0 0 10  0 1 0 0  0 0 1 0  0 0 0 1"/>
        </transform>
        <ref id="rough"/>
    </shape>
    <!-- 4: sphere -->
    <shape type="sphere">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="0.5"/>
        <ref id="glass"/>
    </shape>
    <!-- 5: disk -->
    <shape type="disk" id="the-disk">
        <ref id="plastic"/>
    </shape>
    <!-- 6: cylinder from p0 to p1, with a nested BSDF -->
    <shape type="cylinder">
        <point name="p0" value="0, 0, 0"/>
        <point name="p1" value="2, 0, 0"/>
        <float name="radius" value="0.1"/>
        <bsdf type="roughplastic"><float name="alpha" value="0.2"/></bsdf>
    </shape>
    <!-- 7: no BSDF: Mitsuba's default, one-sided diffuse 0.5 -->
    <shape type="sphere"/>
    <emitter type="point">
        <rgb name="intensity" value="5"/>
        <point name="position" value="1, 2, 3"/>
    </emitter>
    <emitter type="spot">
        <rgb name="intensity" value="2"/>
        <float name="cutoff_angle" value="30"/>
        <transform name="to_world"><lookat origin="0, 4, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0, -1, 0"/>
        <spectrum name="irradiance" value="2"/>
    </emitter>
    <emitter type="constant"><rgb name="radiance" value="0.1, 0.2, 0.3"/></emitter>
</scene>
"#;

#[test]
fn handmade_scene_uses_every_supported_element() {
    let dir = scratch("handmade");
    write(
        &dir,
        "materials.xml",
        r#"<scene version="3.0.0">
    <bsdf type="diffuse" id="spectral">
        <spectrum name="reflectance" value="360:0.5, 830:0.5"/>
    </bsdf>
</scene>"#,
    );
    write(&dir, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let tri = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: vec![Vec3::Z; 3],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    };
    prism_scene::ply::write_ply(&dir.join("tri.ply"), &tri, true).unwrap();
    let path = write(&dir, "handmade.xml", HANDMADE);
    let s = load_mitsuba_xml(&path).unwrap();

    assert_eq!(s.settings.spp, 9, "the first default wins");
    assert_eq!(s.settings.max_depth, UNLIMITED_DEPTH);
    assert_eq!(s.settings.filter, Filter::Tent { radius: 1.5 });
    let c = &s.camera;
    assert_eq!((c.width, c.height), (300, 150));
    // 60 degrees across x (the wider side): tan(30) * 150 / 300 across the height.
    let CameraKind::ThinLens { fov, lens_radius, focus_distance, .. } = &c.kind else {
        panic!("{:?}", c.kind)
    };
    let want = 2.0 * (30f32.to_radians().tan() * 0.5).atan();
    assert!((fov - want).abs() < 1e-5, "{fov} vs {want}");
    assert_eq!((*lens_radius, *focus_distance), (0.05, 4.0));
    let r = c.generate_ray(Vec2::new(300.0, 75.0), Vec2::splat(0.5), 0.0);
    let angle = Vec3::from(r.dir.normalize()).angle_between(Vec3::NEG_Z).to_degrees();
    assert!((angle - 30.0).abs() < 0.2, "half the fov across x: {angle}");
    assert!(r.dir.x > 0.0, "looking down -z from +z, the right is +x");

    let kinds: Vec<&str> = s.objects.iter().map(|o| o.shape.kind()).collect();
    assert_eq!(kinds, ["mesh", "mesh", "polygon", "mesh", "sphere", "disc", "cylinder", "sphere"]);
    let mat = |i: usize| &s.materials[s.objects[i].material as usize];

    // 0: scaled by 2, then moved by 1 in x; a flat spectrum of 0.5 projects to Mitsuba's
    // slightly pink grey.
    let m0 = mesh(&s, 0);
    assert_eq!(
        m0.positions,
        vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 0.0)]
    );
    assert!(close(mat(0).diffuse.value, spectrum::spectrum_to_rgb(|_| 0.5), 1e-3));
    assert!(!mat(0).two_sided);
    assert_eq!(s.objects[0].name, "tri");
    // 1: flipped: faces -z; emitting; still one-sided (Mitsuba emitters are).
    let m1 = mesh(&s, 1);
    assert!(close(face_normal(m1, 0), Vec3::NEG_Z, 1e-6));
    assert!(m1.normals.iter().all(|n| close(*n, Vec3::NEG_Z, 1e-6)));
    assert_eq!(mat(1).emission, Rgb::new(1.0, 2.0, 3.0));
    assert_eq!(mat(1).diffuse.value, Rgb::new(0.1, 0.2, 0.3));
    assert!(!mat(1).two_sided);
    // 2: the rectangle faces +z locally; rotated 90 degrees about x it faces -y. Gold, lit.
    let Shape::Polygon { vertices, .. } = &s.objects[2].shape else { panic!() };
    assert_eq!(vertices.len(), 4);
    let n = s.objects[2]
        .transform
        .transform_vector3((vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]));
    assert!(close(n.normalize(), Vec3::NEG_Y, 1e-6), "{n}");
    assert_eq!((mat(2).metallic, mat(2).emission), (1.0, Rgb::splat(7.0)));
    // Gold's complex index per channel (the table), with Mitsuba's separable masking.
    let (eta, k) = spectrum::metal_eta_k("Au").unwrap();
    match mat(2).bxdf {
        Some(prism_scene::Bxdf::Conductor { eta: e, k: kk, separable: true, .. }) => {
            assert_eq!((e, kk), (eta, k))
        }
        b => panic!("gold: {b:?}"),
    }
    let f0 = |i: usize| spectrum::conductor_f0(eta[i] as f64, k[i] as f64) as f32;
    assert!(close(mat(2).diffuse.value, Rgb::new(f0(0), f0(1), f0(2)), 1e-6));
    // 3: cube moved to x = 10; a rough conductor from eta and k (roughness^2 = alpha).
    let m3 = mesh(&s, 3);
    assert_eq!(m3.triangle_count(), 12);
    assert!(m3.positions.iter().all(|p| p.x == 9.0 || p.x == 11.0));
    let f = |e: f64, k: f64| spectrum::conductor_f0(e, k) as f32;
    assert!(close(mat(3).diffuse.value, Rgb::new(f(0.2, 3.9), f(0.9, 2.4), f(1.1, 2.2)), 1e-6));
    assert!((mat(3).roughness.powi(2) - 0.09).abs() < 1e-6);
    // 4: glass sphere (water in vacuum).
    assert_eq!(s.objects[4].shape, Shape::Sphere { center: Vec3::Y, radius: 0.5 });
    assert_eq!((mat(4).transparency, mat(4).ior), (1.0, 1.333));
    // 5: disk with a smooth plastic: diffuse under a Fresnel mirror.
    assert_eq!(s.objects[5].name, "the-disk");
    assert!((mat(5).mirror.x - 0.04).abs() < 1e-6 && mat(5).diffuse.value == Rgb::splat(0.5));
    assert_eq!(
        mat(5).bxdf,
        Some(prism_scene::Bxdf::Plastic { eta: 1.5, alpha: 0.0, specular: Rgb::ONE, nonlinear: false })
    );
    // 6: cylinder along +x of length 2: Prism's local +y axis maps onto it.
    let Shape::Cylinder(cyl) = &s.objects[6].shape else { panic!() };
    assert_eq!((cyl.radius, cyl.y_max, cyl.capped), (0.1, 2.0, false));
    assert!(close(
        s.objects[6].transform.transform_point3(Vec3::new(0.0, 2.0, 0.0)),
        Vec3::new(2.0, 0.0, 0.0),
        1e-5
    ));
    // Rough plastic: a Phong coat with a shininess from alpha 0.2 (2 / 0.04 - 2 = 48).
    // The default interior is polypropylene (1.49) in air.
    let eta = 1.49 / 1.000277f32;
    assert!((mat(6).specular.x - ((eta - 1.0) / (eta + 1.0)).powi(2)).abs() < 1e-6);
    assert!((mat(6).shininess - 48.0).abs() < 1e-3);
    // Mitsuba's default distribution is Beckmann, which Prism's plastic (GGX) is not.
    assert_eq!(mat(6).bxdf, None);
    // 7: the default BSDF.
    assert_eq!(mat(7).diffuse.value, Rgb::splat(0.5));
    assert!(!mat(7).two_sided);

    // Emitters.
    assert_eq!(s.lights.len(), 3);
    assert_eq!(s.lights[0], Light::Point { position: Vec3::new(1.0, 2.0, 3.0), intensity: Rgb::splat(5.0) });
    let Light::Spot { position, direction, inner, outer, intensity } = s.lights[1] else { panic!() };
    assert!(close(position, Vec3::new(0.0, 4.0, 0.0), 1e-6) && close(direction, Vec3::NEG_Y, 1e-6));
    assert!((outer.to_degrees() - 30.0).abs() < 1e-4 && (inner.to_degrees() - 22.5).abs() < 1e-4);
    assert_eq!(intensity, Rgb::splat(2.0));
    assert_eq!(s.lights[2], Light::Directional { direction: Vec3::NEG_Y, irradiance: Rgb::splat(2.0) });
    assert_eq!(s.settings.background, Rgb::new(0.1, 0.2, 0.3));
}

#[test]
fn unsupported_input_gives_one_line_naming_file_and_line() {
    let dir = scratch("errors");
    let wrap = |body: &str| format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n");
    let cases: &[(&str, u32, &str)] = &[
        ("<shape type=\"torus\"/>", 2, "shape \"torus\" is not supported"),
        ("<bsdf type=\"hair\" id=\"h\"/>", 2, "bsdf \"hair\" is not supported"),
        (
            "<shape type=\"sphere\">\n  <float name=\"radus\" value=\"2\"/>\n</shape>",
            3,
            "property 'radus' is not supported",
        ),
        (
            "<integrator type=\"path\"><integer name=\"max_depth\" value=\"$depth\"/></integrator>",
            2,
            "$depth is not defined",
        ),
        (
            "<shape type=\"sphere\"><ref id=\"nope\"/></shape>",
            2,
            "no <bsdf> or area <emitter> with id \"nope\"",
        ),
        ("<integrator type=\"aov\"/>", 2, "integrator \"aov\" is not supported"),
        (
            "<sensor type=\"perspective\"><float name=\"focal_length\" value=\"50\"/></sensor>",
            2,
            "focal_length",
        ),
        (
            "<sensor type=\"perspective\"><film type=\"hdrfilm\"><rfilter type=\"lanczos\"/></film></sensor>",
            2,
            "lanczos",
        ),
        (
            "<emitter type=\"projector\"/>",
            2,
            "a projector needs <texture type=\"bitmap\" name=\"irradiance\">",
        ),
        ("<emitter type=\"spotlight\"/>", 2, "emitter \"spotlight\" is not supported"),
        ("<emitter type=\"envmap\"/>", 2, "missing 'filename'"),
        (
            "<emitter type=\"envmap\"><string name=\"filename\" value=\"no-such-sky.exr\"/></emitter>",
            2,
            "no-such-sky.exr",
        ),
        (
            "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"1\"/></emitter>\n<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.pfm\"/></emitter>",
            3,
            "together with a constant emitter",
        ),
        (
            "<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.pfm\"/></emitter>\n<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.pfm\"/></emitter>",
            3,
            "only one envmap",
        ),
        (
            "<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.pfm\"/><float name=\"scale\" value=\"-1\"/></emitter>",
            2,
            "scale must be >= 0",
        ),
        (
            "<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.pfm\"/><float name=\"gamma\" value=\"2\"/></emitter>",
            2,
            "property 'gamma' is not supported",
        ),
        (
            "<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\"/></bsdf></shape>",
            2,
            "missing 'filename'",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"s\"><spectrum name=\"reflectance\" filename=\"x.spd\"/></bsdf>",
            2,
            "spectrum files",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"s\"><spectrum name=\"reflectance\" value=\"500:1, 400:2\"/></bsdf>",
            2,
            "wavelengths must increase",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"s\"><rgb name=\"reflectance\" value=\"1, 2\"/></bsdf>",
            2,
            "expected 1 or 3 numbers",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"s\"><float name=\"reflectance\" value=\"abc\"/></bsdf>",
            2,
            "'abc' is not a finite number",
        ),
        ("<shape type=\"obj\"><string name=\"filename\" value=\"no-such.obj\"/></shape>", 2, "no-such.obj"),
        (
            "<shape type=\"sphere\"><transform name=\"to_world\"><scale value=\"0\"/></transform></shape>",
            2,
            "singular",
        ),
        (
            "<shape type=\"sphere\"><transform name=\"to_world\"><skew value=\"0\"/></transform></shape>",
            2,
            "unknown transform operation <skew>",
        ),
        ("<medium type=\"heterogeneous\"/>", 2, "needs a <volume name=\"sigma_t\""),
        (
            "<bsdf type=\"twosided\" id=\"t\"><bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf>",
            2,
            "different front and back",
        ),
        (
            "<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"0\"/></film></sensor>",
            2,
            "resolution",
        ),
        (
            "<bsdf type=\"conductor\" id=\"c\"><string name=\"material\" value=\"Unobtainium\"/></bsdf>",
            2,
            "Unobtainium",
        ),
        ("<shape type=\"sphere\" colour=\"red\"/>", 2, "attribute 'colour'"),
        (
            "<shape type=\"sphere\"><boolean name=\"flip_normals\" value=\"yes\"/></shape>",
            2,
            "'yes' is not true or false",
        ),
        ("<frobnicate/>", 2, "unknown element <frobnicate>"),
        (
            "<bsdf type=\"diffuse\" id=\"t\">\n<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"sky.pfm\"/><string name=\"wrap_mode\" value=\"mirror\"/></texture></bsdf>",
            3,
            "wrap_mode \"mirror\" is not supported",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"t\">\n<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"sky.pfm\"/><string name=\"filter_type\" value=\"nearest\"/></texture></bsdf>",
            3,
            "filter_type \"nearest\"",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"t\">\n<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"sky.pfm\"/><transform name=\"to_uv\"><scale x=\"2\"/></transform></texture></bsdf>",
            3,
            "to_uv other than the identity",
        ),
        (
            "<bsdf type=\"diffuse\" id=\"t\"><texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"no-such-tex.png\"/></texture></bsdf>",
            2,
            "no-such-tex.png",
        ),
        (
            "<texture type=\"checkerboard\" id=\"c\"><transform name=\"to_uv\"><scale x=\"2\" y=\"3\"/></transform></texture>",
            2,
            "uniform scale",
        ),
        ("<texture type=\"noise\" id=\"c\"/>", 2, "texture \"noise\" is not supported"),
        (
            "<bsdf type=\"diffuse\" id=\"t\"><ref name=\"reflectance\" id=\"nope\"/></bsdf>",
            2,
            "no <texture> with id \"nope\"",
        ),
        (
            "<bsdf type=\"conductor\" id=\"t\"><texture type=\"checkerboard\" name=\"specular_reflectance\"/></bsdf>",
            2,
            "textures are not supported",
        ),
        (
            "<shape type=\"sphere\">\n<bsdf type=\"diffuse\"><texture type=\"checkerboard\" name=\"reflectance\"/></bsdf></shape>",
            2,
            "a textured sphere is not supported",
        ),
        (
            "<bsdf type=\"blendbsdf\" id=\"b\"><bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf>",
            2,
            "missing 'weight'",
        ),
        (
            "<bsdf type=\"blendbsdf\" id=\"b\"><float name=\"weight\" value=\"1.5\"/><bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf>",
            2,
            "weight 1.5 is not in [0, 1]",
        ),
        (
            "<bsdf type=\"blendbsdf\" id=\"b\"><float name=\"weight\" value=\"0.5\"/>\n<bsdf type=\"diffuse\"/></bsdf>",
            2,
            "needs two nested",
        ),
        (
            "<bsdf type=\"blendbsdf\" id=\"b\"><texture type=\"bitmap\" name=\"weight\"/><bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf>",
            2,
            "textured weight",
        ),
        (
            "<bsdf type=\"blendbsdf\" id=\"b\"><float name=\"weight\" value=\"0.5\"/>\n<bsdf type=\"diffuse\"/><ref id=\"nope\"/></bsdf>",
            3,
            "no <bsdf> with id \"nope\"",
        ),
        (
            "<shape type=\"sphere\">\n<bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.5\"/><bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf><emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/></emitter></shape>",
            2,
            "emitting shape with a blendbsdf",
        ),
        ("<shape type=\"sphere\"><emitter type=\"point\"/></shape>", 2, "only area emitters"),
        ("<include filename=\"missing.xml\"/>", 2, "missing.xml"),
    ];
    let sky = prism_core::HdrImage::from_fn(4, 2, |_, _| Rgb::ONE);
    prism_core::image_io::write_image(&dir.join("sky.pfm"), &sky, &Default::default()).unwrap();
    for (i, (body, line, want)) in cases.iter().enumerate() {
        let name = format!("case{i}.xml");
        let p = write(&dir, &name, &wrap(body));
        let err = match load_mitsuba_xml(&p) {
            Ok(_) => panic!("{name} was accepted:\n{body}"),
            Err(e) => e.to_string(),
        };
        assert!(!err.contains('\n'), "{name}: not one line: {err}");
        assert!(err.contains(&name), "{name}: does not name the file: {err}");
        assert!(err.contains(&format!("line {line}:")), "{name}: not at line {line}: {err}");
        assert!(err.contains(want), "{name}: lacks '{want}': {err}");
        eprintln!("{err}");
    }
    // Not XML at all, and a Mitsuba 0.6 scene.
    let p = write(&dir, "broken.xml", "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>\n");
    let err = load_mitsuba_xml(&p).unwrap_err().to_string();
    assert!(err.contains("broken.xml") && err.contains("not valid XML") && !err.contains('\n'), "{err}");
    let p = write(&dir, "old.xml", "<scene version=\"0.6.0\"/>\n");
    let err = load_mitsuba_xml(&p).unwrap_err().to_string();
    assert!(err.contains("old.xml: line 1:") && err.contains("Mitsuba 2 and 3"), "{err}");
    // An error inside an included file names that file.
    write(&dir, "inner.xml", "<scene version=\"3.0.0\">\n\n<shape type=\"cone\"/>\n</scene>\n");
    let p = write(&dir, "outer.xml", &wrap("<include filename=\"inner.xml\"/>"));
    let err = load_mitsuba_xml(&p).unwrap_err().to_string();
    assert!(err.contains("inner.xml: line 3:") && err.contains("cone"), "{err}");
}

/// The `mitsuba-*.xml` files of `tests/bad-input/`: refused, in one line naming the file.
#[test]
fn bad_input_mitsuba_files_are_refused_with_one_line_naming_them() {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input");
    let readme = std::fs::read_to_string(corpus.join("README.md")).unwrap();
    let expected = |name: &str| match name {
        "mitsuba-unknown-plugin.xml" => "line 5: <shape type=\"torus\">: shape \"torus\" is not supported",
        "mitsuba-malformed.xml" => "line 4: not valid XML",
        "mitsuba-envmap-missing.xml" => "line 3: <emitter type=\"envmap\">: ",
        "mitsuba-texture-clamp.xml" => {
            "line 4: <texture type=\"bitmap\">: bitmap: wrap_mode \"clamp\" is not supported"
        }
        "mitsuba-blendbsdf-one-bsdf.xml" => "line 3: <bsdf type=\"blendbsdf\">: blendbsdf needs two nested",
        "mitsuba-bumpmap-no-texture.xml" => "line 3: <bsdf type=\"bumpmap\">: bumpmap needs a nested texture",
        "mitsuba-medium-heterogeneous.xml" => "line 4: <volume type=\"gridvolume\">: ",
        "mitsuba-medium-exterior-only.xml" => {
            "line 5: <shape type=\"sphere\">: medium \"fog\" is this shape's exterior"
        }
        "mitsuba-projector-no-picture.xml" => {
            "line 3: <emitter type=\"projector\">: a projector needs <texture"
        }
        "mitsuba-projector-nearest.xml" => {
            "line 4: <texture type=\"bitmap\">: bitmap: filter_type \"nearest\" is not supported (bilinear)"
        }
        other => panic!("no expectation for {other}: add one"),
    };
    let mut n = 0;
    for entry in std::fs::read_dir(&corpus).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with("mitsuba-") {
            continue;
        }
        let err = match load_mitsuba_xml(&path) {
            Ok(_) => panic!("{name} was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(&name), "{name}: message does not name the file: {err}");
        assert!(!err.contains('\n'), "{name}: message is not one line: {err}");
        assert!(err.contains(expected(&name)), "{name}: lacks '{}': {err}", expected(&name));
        assert!(readme.contains(&format!("| {name} |")), "{name} has no row in tests/bad-input/README.md");
        eprintln!("{err}");
        n += 1;
    }
    assert!(n >= 2, "only {n} Mitsuba cases found");
}

/// A GGX roughplastic loads into Mitsuba's model (`Bxdf::Plastic`) with its specular factor
/// and `nonlinear`, keeping the classic approximation beside it; anisotropic roughness is
/// refused, as Mitsuba refuses it.
#[test]
fn roughplastic_loads_into_bxdf_plastic() {
    let dir = scratch("roughplastic");
    let scene = |bsdf: &str| {
        format!("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n{bsdf}\n</shape>\n</scene>\n")
    };
    let path = write(
        &dir,
        "rough.xml",
        &scene(
            r#"<bsdf type="roughplastic">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.3"/>
    <rgb name="diffuse_reflectance" value="0.6, 0.3, 0.1"/>
    <rgb name="specular_reflectance" value="0.9, 0.7, 0.5"/>
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1.0"/>
    <boolean name="nonlinear" value="true"/>
</bsdf>"#,
        ),
    );
    let s = load_mitsuba_xml(&path).unwrap();
    let m = &s.materials[s.objects[0].material as usize];
    assert_eq!(
        m.bxdf,
        Some(prism_scene::Bxdf::Plastic {
            eta: 1.5,
            alpha: 0.3,
            specular: Rgb::new(0.9, 0.7, 0.5),
            nonlinear: true
        })
    );
    assert_eq!(m.diffuse.value, Rgb::new(0.6, 0.3, 0.1));
    assert!(close(m.specular, Rgb::new(0.9, 0.7, 0.5) * 0.04, 1e-6), "{}", m.specular);
    let aniso = write(
        &dir,
        "aniso.xml",
        &scene(
            r#"<bsdf type="roughplastic">
    <string name="distribution" value="ggx"/>
    <float name="alpha_u" value="0.1"/>
    <float name="alpha_v" value="0.3"/>
</bsdf>"#,
        ),
    );
    let err = load_mitsuba_xml(&aniso).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("anisotropic") && err.contains("aniso.xml") && !err.contains('\n'), "{err}");
}

/// An `envmap` becomes Prism's environment: Mitsuba's map (u = 0.5 looking down +z, u = 0.25
/// down +x) resampled into Prism's (u = 0.5 down -z, u = 0.75 down +x) through `to_world`,
/// with `scale` as the environment's scale.
#[test]
fn envmap_is_resampled_into_prisms_environment() {
    let dir = scratch("envmap");
    // Red: the column (x + 1); green: the row (y + 1).
    let map = prism_core::HdrImage::from_fn(8, 4, |x, y| Rgb::new(x as f32 + 1.0, y as f32 + 1.0, 0.0));
    prism_core::image_io::write_image(&dir.join("sky.exr"), &map, &Default::default()).unwrap();
    let scene_with = |xf: &str| {
        let text = format!(
            "<scene version=\"3.0.0\"><emitter type=\"envmap\"><string name=\"filename\" value=\"sky.exr\"/><float name=\"scale\" value=\"2\"/>{xf}</emitter></scene>"
        );
        load_mitsuba_xml(&write(&dir, "envmap.xml", &text)).unwrap()
    };
    // Prism's environment toward a world direction, by its own convention.
    let toward = |s: &Scene, d: Vec3| {
        let (env, scale) = s.settings.environment.as_ref().expect("an environment");
        let u = 0.5 + d.x.atan2(-d.z) / std::f32::consts::TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let x = ((u * env.width as f32) as usize).min(env.width - 1);
        let y = ((v * env.height as f32) as usize).min(env.height - 1);
        (env.get(x, y), *scale)
    };
    let s = scene_with("");
    assert_eq!(s.settings.background, Rgb::ZERO);
    let near = |a: Rgb, r: f32, g: f32| (a.x - r).abs() < 0.05 && (a.y - g).abs() < 0.05;
    let (c, scale) = toward(&s, Vec3::X);
    assert_eq!(scale, 2.0);
    assert!(near(c, 2.5, 2.5), "+x: {c:?}");
    assert!(near(toward(&s, Vec3::NEG_X).0, 6.5, 2.5), "-x: {:?}", toward(&s, Vec3::NEG_X).0);
    assert!(near(toward(&s, Vec3::Z).0, 4.5, 2.5), "+z: {:?}", toward(&s, Vec3::Z).0);
    assert!(near(toward(&s, Vec3::new(0.0, 1.0, 1.0).normalize()).0, 4.5, 1.75));
    // Turned a quarter about y, the map's +z (u = 0.5) looks down world +x.
    let s = scene_with("<transform name=\"to_world\"><rotate y=\"1\" angle=\"90\"/></transform>");
    assert!(near(toward(&s, Vec3::X).0, 4.5, 2.5), "turned, +x: {:?}", toward(&s, Vec3::X).0);
}

/// `blendbsdf`: its two BSDFs become scene materials of their own and the blend a
/// `Bxdf::Mix` choosing the second with probability `weight` (Mitsuba's `eval` at weight
/// 0.25 of diffuse 0.2 and 0.8 gives 0.35 / pi: the weight is the second's); inside
/// `twosided`, both halves are two-sided.
#[test]
fn blendbsdf_loads_into_a_mix_of_two_materials() {
    let dir = scratch("blendbsdf");
    let text = r#"<scene version="3.0.0">
    <bsdf type="conductor" id="metal"/>
    <bsdf type="blendbsdf" id="blend">
        <float name="weight" value="0.25"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2"/></bsdf>
        <ref id="metal"/>
    </bsdf>
    <shape type="sphere" id="one"><ref id="blend"/></shape>
    <shape type="sphere" id="two">
        <bsdf type="twosided">
            <bsdf type="blendbsdf">
                <float name="weight" value="0.75"/>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.2"/></bsdf>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
            </bsdf>
        </bsdf>
    </shape>
</scene>"#;
    let s = load_mitsuba_xml(&write(&dir, "blend.xml", text)).unwrap();
    let m = material_of(&s, "one");
    let Some(prism_scene::Bxdf::Mix { a, b, amount }) = m.bxdf else { panic!("{:?}", m.bxdf) };
    assert_eq!(amount, 0.25);
    let (ma, mb) = (&s.materials[a as usize], &s.materials[b as usize]);
    assert_eq!(ma.diffuse.value, Rgb::splat(0.2));
    assert!(matches!(mb.bxdf, Some(prism_scene::Bxdf::Conductor { .. })), "{:?}", mb.bxdf);
    assert!(!m.two_sided && !ma.two_sided && !mb.two_sided);
    let m = material_of(&s, "two");
    let Some(prism_scene::Bxdf::Mix { a, b, amount }) = m.bxdf else { panic!("{:?}", m.bxdf) };
    assert_eq!(amount, 0.75);
    let (ma, mb) = (&s.materials[a as usize], &s.materials[b as usize]);
    assert!(m.two_sided && ma.two_sided && mb.two_sided);
    assert_eq!((ma.diffuse.value, mb.diffuse.value), (Rgb::splat(0.2), Rgb::splat(0.8)));
}

/// `bitmap` and `checkerboard` textures: a diffuse `reflectance` (nested, or a `<ref>` to a
/// top-level texture) and a plastic's `diffuse_reflectance` become image and checker
/// textures; 8-bit files are sRGB unless `raw`; a textured `rectangle` becomes a mesh with
/// Mitsuba's uv in Prism's orientation (v = 1 - Mitsuba's: Mitsuba's v = 0 is the image's top
/// row, Prism's the bottom one), and a checker's colours follow Mitsuba's squares there.
#[test]
fn bitmap_and_checkerboard_textures_load() {
    let dir = scratch("textures");
    let png = prism_core::HdrImage::from_fn(2, 1, |x, _| Rgb::splat(if x == 0 { 0.0 } else { 0.5 }));
    prism_core::image_io::write_image(&dir.join("tex.png"), &png, &Default::default()).unwrap();
    let text = r#"<scene version="3.0.0">
    <texture type="checkerboard" id="checks">
        <rgb name="color0" value="1, 0, 0"/>
        <rgb name="color1" value="0, 0, 1"/>
        <transform name="to_uv"><scale x="2" y="2"/></transform>
    </texture>
    <shape type="rectangle" id="srgb">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="tex.png"/></texture>
        </bsdf>
    </shape>
    <shape type="obj" id="raw">
        <string name="filename" value="tri.obj"/>
        <bsdf type="plastic">
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="tex.png"/>
                <boolean name="raw" value="true"/>
                <string name="filter_type" value="bilinear"/>
                <string name="wrap_mode" value="repeat"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="checked"><bsdf type="diffuse"><ref name="reflectance" id="checks"/></bsdf></shape>
    <shape type="rectangle" id="plain"/>
</scene>"#;
    write(&dir, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n");
    let s = load_mitsuba_xml(&write(&dir, "tex.xml", text)).unwrap();
    let texture = |object: &str| {
        let m = material_of(&s, object);
        assert_eq!(m.diffuse.value, Rgb::ONE);
        &s.textures[m.diffuse.texture.unwrap_or_else(|| panic!("{object} is not textured")) as usize]
    };
    let pixel = |t: &prism_scene::Texture| match t {
        prism_scene::Texture::Image { image, .. } => image.get(1, 0).x,
        other => panic!("{other:?}"),
    };
    // Linear 0.5, written sRGB-encoded as 188 of 255: decoded back to 0.5, or raw 188 / 255.
    assert!((pixel(texture("srgb")) - 0.5).abs() < 5e-3, "{}", pixel(texture("srgb")));
    assert!((pixel(texture("raw")) - 188.0 / 255.0).abs() < 1e-6, "{}", pixel(texture("raw")));
    assert!(matches!(material_of(&s, "raw").bxdf, Some(prism_scene::Bxdf::Plastic { .. })));
    // The textured rectangle is a mesh; (x, y) = (1, 1), Mitsuba's uv (1, 1), has Prism's (1, 0).
    let o = s.objects.iter().position(|o| o.name == "srgb").unwrap();
    let m = mesh(&s, o);
    let corner = m.positions.iter().position(|p| close(*p, Vec3::new(1.0, 1.0, 0.0), 1e-6)).unwrap();
    assert_eq!(m.uvs[corner], Vec2::new(1.0, 0.0));
    // Mitsuba's color0 at uv (0.1, 0.1) with to_uv scale 2 (squares of 0.25), which is
    // Prism's (0.1, 0.9).
    let t = texture("checked");
    assert!(matches!(t, prism_scene::Texture::Checker { scale: 4.0, .. }), "{t:?}");
    assert_eq!(t.eval(Vec2::new(0.1, 0.9)), Rgb::new(1.0, 0.0, 0.0));
    assert_eq!(t.eval(Vec2::new(0.35, 0.9)), Rgb::new(0.0, 0.0, 1.0));
    // An untextured rectangle stays a polygon.
    let o = s.objects.iter().position(|o| o.name == "plain").unwrap();
    assert!(matches!(s.objects[o].shape, Shape::Polygon { .. }));
}
