//! Mitsuba 3's participating media as Prism's Mitsuba reader maps them: the gas box
//! (`tests/peers/gas_box.xml`, Bitterli's volumetric-caustic without its ball: a white gas
//! behind a `null` front wall that has it as its `interior`, and a light whose `exterior` it
//! is) rendered by Prism from the same XML that Mitsuba rendered
//! (`tests/peers/gas_box_mitsuba.exr`, `bench/mitsuba_gas_box.py`). Without the medium the
//! box is 30% darker in its far corners and brighter near the light; with the front wall's
//! interior swapped to its exterior the file is refused.

use prism_core::Filter;
use prism_scene::mitsuba_xml::{load_mitsuba_xml, parse_mitsuba_xml};
use std::path::Path;

mod common;

fn peers() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/peers")
}

#[test]
fn gas_box_from_mitsuba_xml_matches_mitsuba() {
    let mut scene = load_mitsuba_xml(&peers().join("gas_box.xml")).unwrap();
    assert_eq!(scene.media.len(), 1, "the front wall bounds the gas");
    let m = &scene.media[0];
    assert_eq!((m.sigma_a, m.sigma_s, m.g), (prism_core::Rgb::ZERO, prism_core::Rgb::ONE, 0.0));
    let reference = prism_core::image_io::read_image(&peers().join("gas_box_mitsuba.exr")).unwrap();
    scene.camera.width = 32;
    scene.camera.height = 32;
    assert_eq!(scene.settings.filter, Filter::Tent { radius: 1.0 });
    common::check_gas_box("Mitsuba XML", &scene, &reference);
}

/// A shape's media and the `<medium>` element itself: what is read, and what is refused in
/// one line naming the file and line.
#[test]
fn media_in_mitsuba_xml_are_read_or_refused() {
    let file = Path::new("media.xml");
    let scene_with = |body: &str| {
        format!(
            r#"<scene version="3.0.0">
  <medium type="homogeneous" id="fog"><rgb name="sigma_t" value="2, 1, 0.5"/><float name="albedo" value="0.5"/><float name="scale" value="2"/><phase type="hg"><float name="g" value="0.3"/></phase></medium>
{body}
</scene>"#
        )
    };
    let ball = r#"<shape type="sphere"><bsdf type="dielectric"/><ref name="interior" id="fog"/></shape>"#;
    let s = parse_mitsuba_xml(&scene_with(ball), file).unwrap();
    assert_eq!(s.media.len(), 1);
    let m = &s.media[0];
    assert_eq!(m.sigma_s, prism_core::Rgb::new(2.0, 1.0, 0.5));
    assert_eq!(m.sigma_a, prism_core::Rgb::new(2.0, 1.0, 0.5));
    assert!((m.g - 0.3).abs() < 1e-6);
    assert_eq!(m.inside, Some(s.objects[0].material));
    // A null shape with no media on either side is not drawn.
    let s =
        parse_mitsuba_xml(&scene_with(r#"<shape type="sphere"><bsdf type="null"/></shape>"#), file).unwrap();
    assert!(s.objects.is_empty());
    // A nested anonymous medium.
    let nested = r#"<shape type="sphere"><bsdf type="null"/><medium type="homogeneous" name="interior"><float name="sigma_t" value="3"/></medium></shape>"#;
    let s = parse_mitsuba_xml(&scene_with(nested), file).unwrap();
    assert_eq!(s.media[0].sigma_s + s.media[0].sigma_a, prism_core::Rgb::splat(3.0));
    for (body, expect) in [
        (
            r#"<shape type="sphere"><bsdf type="dielectric"/><ref name="exterior" id="fog"/></shape>"#,
            "no shape that light crosses",
        ),
        (
            r#"<shape type="sphere"><ref name="interior" id="smoke"/></shape>"#,
            "no <medium> with id \"smoke\"",
        ),
        (r#"<medium type="heterogeneous" id="h"/>"#, "needs a <volume name=\"sigma_t\""),
        (
            r#"<medium type="homogeneous" id="h"><phase type="rayleigh"/></medium>"#,
            "phase function \"rayleigh\"",
        ),
        (
            r#"<medium type="homogeneous" id="h"><float name="albedo" value="1.5"/></medium>"#,
            "albedo must be in [0, 1]",
        ),
        (
            r#"<medium type="homogeneous" id="h"><float name="density" value="1"/></medium>"#,
            "property 'density'",
        ),
        (r#"<volume type="gridvolume"/>"#, "grid volumes"),
        (
            r#"<sensor type="perspective"><ref name="medium" id="fog"/></sensor>"#,
            "camera inside a participating medium",
        ),
        (
            r#"<shape type="sphere"><medium type="homogeneous"/></shape>"#,
            "name=\"interior\" or name=\"exterior\"",
        ),
    ] {
        let err = parse_mitsuba_xml(&scene_with(body), file).unwrap_err().to_string();
        assert!(err.contains(expect) && err.contains("media.xml") && !err.contains('\n'), "{body}: {err}");
    }
}
