//! Saving over a real socket: the EXR is the renderer's linear image with the exposure, the
//! camera snippet loads back as the same camera in a scene file, and the edited transfer
//! function (colours and opacity) loads back as a `--tf` file that draws the viewer's frame.

mod common;

use common::ws::{Socket, connect, next_binary, next_frame, next_text, send};
use prism_view::protocol::{Format, Method};
use serde_json::{Value, json};

async fn saved_text(s: &mut Socket, what: &str) -> Value {
    send(s, &json!({"type": "save", "what": what})).await;
    loop {
        let m = next_text(s).await;
        if m["type"] == "saved" && m["what"] == what {
            return m;
        }
        assert_ne!(m["type"], "error", "{m}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exr_and_camera_snippet_are_the_frames_own() {
    let (w, h) = (80u32, 60u32);
    let viewer = common::viewer("cornell", Method::Raster, w, h, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let eye = [0.4f32, 1.1, 3.6];
    send(&mut s, &json!({"type": "camera", "eye": eye, "target": [0.0, 0.9, 0.0], "up": [0.0, 1.0, 0.0]}))
        .await;
    send(&mut s, &json!({"type": "settings", "exposure": 1.5})).await;
    let (head, _) =
        next_frame(&mut s, |h| h["settings"]["exposure"] == 1.5 && h["camera"]["eye"][0] == 0.4f32).await;

    send(&mut s, &json!({"type": "save", "what": "exr"})).await;
    let (sh, exr) = next_binary(&mut s, "save", |h| h["format"] == "exr").await;
    assert_eq!((sh["width"].as_u64(), sh["height"].as_u64()), (Some(w as u64), Some(h as u64)));
    let path = prism_core::test_data::scratch_dir("view-save-exr").join("saved.exr");
    std::fs::write(&path, &exr).expect("written");
    let saved = prism_core::image_io::read_image(&path).expect("an EXR prism reads");

    let pose: prism_view::protocol::CameraPose =
        serde_json::from_value(head["camera"].clone()).expect("a pose");
    let world = common::world("cornell");
    let camera = prism_view::camera::camera_at(&world.scene.camera, &pose, w, h).expect("a camera");
    let mut culler = prism_raster::cull::Culler::new(world);
    let options = prism_raster::RasterOptions { shading: prism_raster::Shading::Phong, ..Default::default() };
    let (out, _) =
        culler.render(&camera, &options, &prism_raster::cull::CullOptions::conservative()).expect("drawn");
    let scale = 1.5f32.exp2();
    let worst = saved
        .pixels
        .iter()
        .zip(&out.image.pixels)
        .map(|(a, b)| (*a - *b * scale).abs().max_element())
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "the EXR differs from the linear frame times 2^1.5 by {worst}");

    // The camera snippet, pasted into a scene file, is the camera of the frame.
    let snippet = saved_text(&mut s, "camera").await;
    let text = snippet["text"].as_str().expect("text");
    let scene_text = format!("{text}\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n");
    let scene = prism_scene::format::parse_scene(&scene_text, std::path::Path::new("snippet.toml"))
        .unwrap_or_else(|e| panic!("{e}: {scene_text}"));
    assert_eq!((scene.camera.width, scene.camera.height), (w, h));
    assert_eq!(scene.camera.kind, camera.kind);
    let m = (scene.camera.to_world.to_cols_array(), camera.to_world.to_cols_array());
    assert!(m.0.iter().zip(&m.1).all(|(a, b)| (a - b).abs() < 1e-5), "{:?} vs {:?}", m.0, m.1);
    // Nothing to save for a scene's transfer function.
    send(&mut s, &json!({"type": "save", "what": "transfer"})).await;
    assert_eq!(next_text(&mut s).await["type"], "error");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_edited_transfer_function_saves_as_the_tf_file_of_the_frame() {
    let viewer = common::ball_viewer(64, 64, None);
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "format": "png"})).await;
    let (_, before) = next_frame(&mut s, |h| h["format"] == "png").await;
    // Colours from blue to red, and more opacity in the middle.
    let colors = json!([[0.0, 0.1, 0.2, 1.0], [128.0, 0.2, 1.0, 0.3], [255.0, 1.0, 0.1, 0.1]]);
    let opacity = json!([[0.0, 0.0], [120.0, 0.3], [255.0, 0.05]]);
    send(&mut s, &json!({"type": "transfer", "colors": colors})).await;
    send(&mut s, &json!({"type": "transfer", "opacity": opacity})).await;
    let (_, edited) =
        next_frame(&mut s, |h| h["colors"].is_array() && h["opacity"].is_array() && h["format"] == "png")
            .await;
    assert!(common::ws::differing(&before, &edited) > 200, "the colours changed nothing");

    let saved = saved_text(&mut s, "transfer").await;
    let path = prism_core::test_data::scratch_dir("view-save-tf").join("edited.toml");
    std::fs::write(&path, saved["text"].as_str().expect("text")).expect("written");
    let tf = prism_volume::transfer::TransferFunction::load(&path).expect("a --tf file");
    assert_eq!(tf.color_points().len(), 3);
    assert_eq!(tf.opacity_points(), &[(0.0, 0.0), (120.0, 0.3), (255.0, 0.05)]);
    // Drawn with the loaded file: the viewer's frame, pixel for pixel.
    let v = common::ball();
    let (img, _, _) = v.draw(Method::Dvr, &tf, &v.camera(64, 64));
    let png = prism_view::encode::encode(&img, &Default::default(), Format::Png, 100).expect("png");
    let want = image::load_from_memory(&png).expect("decodes").to_rgb8();
    assert_eq!(common::ws::differing(&want, &edited), 0);
}

/// The isosurface method: the ball's value falls linearly from 255 at the centre to 0 at
/// radius 23.5, so level L is a sphere of radius 23.5 (1 - L / 255); the slider's levels
/// change the frame, and the covered area goes as the radius squared.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_isosurface_follows_its_level() {
    let viewer = common::ball_viewer(128, 128, Some(Method::Iso));
    let mut s = connect(&viewer.ws_url()).await;
    let hello = next_text(&mut s).await;
    assert!(hello["methods"].as_array().is_some_and(|m| m.contains(&json!("iso"))), "{hello}");
    let covered = |img: &image::RgbImage| img.pixels().filter(|p| p.0.iter().any(|&c| c > 10)).count() as f64;
    let mut areas = Vec::new();
    for level in [60.0f64, 180.0] {
        send(&mut s, &json!({"type": "settings", "iso": level, "format": "png"})).await;
        let (h, img) =
            next_frame(&mut s, |h| h["stats"]["kind"] == "iso" && h["stats"]["level"] == level).await;
        assert!(h["stats"]["triangles"].as_u64() > Some(100), "{h}");
        areas.push((covered(&img), 1.0 - level / 255.0));
    }
    let (got, want) = (areas[1].0 / areas[0].0, (areas[1].1 / areas[0].1).powi(2));
    assert!((got / want - 1.0).abs() < 0.2, "area ratio {got:.3}, the radii squared {want:.3}");
    // A level beyond the values: nothing to draw, a black frame, no error.
    send(&mut s, &json!({"type": "settings", "iso": 300.0})).await;
    let (h, img) = next_frame(&mut s, |h| h["stats"]["level"] == 300.0).await;
    assert_eq!(h["stats"]["triangles"], 0);
    assert_eq!(covered(&img), 0.0);
}

/// A clip box cuts the volume: half the ball along x leaves about half the isosurface's
/// triangles and a smaller picture for every volume method; the whole box is the volume again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clip_box_cuts_the_volume_for_every_method() {
    let viewer = common::ball_viewer(96, 96, Some(Method::Iso));
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "iso": 60.0, "format": "png"})).await;
    let (h, whole) = next_frame(&mut s, |h| h["stats"]["level"] == 60.0 && h["format"] == "png").await;
    let all = h["stats"]["triangles"].as_f64().unwrap_or(0.0);
    let half = json!([0.0, 0.5, 0.0, 1.0, 0.0, 1.0]);
    send(&mut s, &json!({"type": "settings", "clip": half})).await;
    let (h, cut) = next_frame(&mut s, |h| h["settings"]["clip"][1] == 0.5).await;
    let part = h["stats"]["triangles"].as_f64().unwrap_or(0.0) / all;
    // (The cut face is open: marching cubes closes nothing at the grid's edge.)
    assert!((0.4..0.65).contains(&part), "{part} of the triangles left");
    assert!(common::ws::differing(&whole, &cut) > 500);
    for method in ["dvr", "mip", "shear_warp", "splat", "slices_axis", "slices_view"] {
        send(&mut s, &json!({"type": "settings", "method": method, "clip": prism_view::clip::NONE})).await;
        let (_, full) =
            next_frame(&mut s, |h| h["method"] == method && h["settings"]["clip"][1] == 1.0).await;
        send(&mut s, &json!({"type": "settings", "clip": half})).await;
        let (_, cut) = next_frame(&mut s, |h| h["method"] == method && h["settings"]["clip"][1] == 0.5).await;
        let lit = |img: &image::RgbImage| img.pixels().filter(|p| p.0.iter().any(|&c| c > 8)).count();
        assert!(
            lit(&cut) < lit(&full) && lit(&cut) > 0,
            "{method}: {} lit pixels clipped, {} whole",
            lit(&cut),
            lit(&full)
        );
    }
    send(&mut s, &json!({"type": "settings", "clip": [0.5, 0.5, 0.0, 1.0, 0.0, 1.0]})).await;
    assert_eq!(next_text(&mut s).await["type"], "error");
}
