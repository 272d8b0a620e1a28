//! `prism view` and `prism bench view` refuse bad arguments with one line and a non-zero
//! exit, before any server starts.

mod common;

use common::assert_refused;

#[test]
fn view_refuses_bad_arguments_in_one_line() {
    assert_refused(&["view", "no-such-file.obj"], "no-such-file.obj: no such file");
    assert_refused(&["view", "no-such-scene"], "not a scene file or a built-in scene");
    assert_refused(&["view", "cornell", "--width", "0"], "--width 0: must be between 16 and 4096");
    assert_refused(&["view", "cornell", "--spp", "0"], "--spp 0");
    assert_refused(&["view", "cornell", "--max-depth", "1000"], "--max-depth 1000");
    assert_refused(
        &["view", "cornell", "--method", "mip"],
        "--method mip: not a method for scenes and meshes",
    );
    assert_refused(&["view", "cornell", "--tf", "ramp"], "--tf: only volumes take a transfer function");
    assert_refused(&["view", "cornell", "--method", "teleport"], "teleport");
    assert_refused(&["view", "cornell", "--host", "not-an-address"], "not-an-address");
    assert_refused(&["bench", "view", "--width", "1"], "--width 1: must be between 16 and 4096");
    assert_refused(&["bench", "view", "--seconds", "0"], "--seconds between 0 and 3600");
}

/// A transfer function edited in the viewer and saved (colours and opacity), given to
/// `prism volume render --tf`, renders the viewer's frame: the same TOML, the same volume,
/// the same default camera.
#[test]
fn a_transfer_function_saved_by_the_viewer_renders_the_same_in_prism_volume_render() {
    let n = 24usize;
    let mut data = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = [x, y, z].map(|i| i as f32 - 11.5);
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                data.push((255.0 * (1.0 - r / 10.0).clamp(0.0, 1.0)).round() as u8);
            }
        }
    }
    let raw = common::scratch_in("view-tf", &format!("ball_{n}x{n}x{n}_uint8.raw"));
    std::fs::write(&raw, data).unwrap();
    let volume = prism_volume::render::PreparedVolume::new(
        prism_volume::load_volume(&raw, &prism_volume::RawHint::default()).unwrap(),
    );
    let start = prism_volume::transfer::TransferFunction::preset("ramp", 0.0, 255.0).unwrap();
    let v = prism_view::volume::VolumeTarget { name: "ball".into(), volume, transfer: start };
    // What the page sends: new colour points and new opacity points.
    let colors = [(0.0, [0.1, 0.2, 1.0]), (128.0, [0.2, 1.0, 0.3]), (255.0, [1.0, 0.1, 0.1])];
    let opacity = [(0.0, 0.0), (100.0, 0.05), (200.0, 0.4), (255.0, 0.1)];
    let tf = v.edited(Some(&opacity), Some(&colors)).unwrap();
    // What "save transfer" replies with (the engine keeps the TOML of the frame's function).
    let toml = common::scratch_in("view-tf", "saved.toml");
    std::fs::write(&toml, tf.to_toml_string()).unwrap();
    let (w, h) = (96u32, 80u32);
    let (viewer_image, _, _) = v.draw(prism_view::protocol::Method::Dvr, &tf, &v.camera(w, h));

    let out = common::scratch_in("view-tf", "rendered.exr");
    let _ = std::fs::remove_file(&out);
    let size = format!("{w}x{h}");
    let o = common::prism(&[
        "volume",
        "render",
        raw.to_str().unwrap(),
        "--tf",
        toml.to_str().unwrap(),
        "--size",
        &size,
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cli = prism_core::image_io::read_image(&out).unwrap();
    assert_eq!((cli.width, cli.height), (w as usize, h as usize));
    let worst = cli
        .pixels
        .iter()
        .zip(&viewer_image.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    let lit = viewer_image.pixels.iter().filter(|p| p.max_element() > 0.05).count();
    assert!(lit > (w * h / 10) as usize, "the ball hardly shows: {lit} pixels");
    assert!(worst < 1e-5, "prism volume render --tf differs from the viewer by {worst}");
}
