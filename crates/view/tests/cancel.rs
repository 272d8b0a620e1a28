//! Frames in flight stop when the input changes, over a real socket: a slow frame for a
//! camera or transfer function the user has stopped at is abandoned as soon as the next one
//! arrives, and never sent; the next one's frame is. One test per renderer that has a token
//! (the rasterizer's is in `god.rs`): the volume ray caster (camera and transfer function),
//! the BSP painter, and the radiosity walk-through. Each fails without its token: the frame
//! for the first input would finish and be sent first. And a marching-cubes extraction for
//! a level the page has left is stopped, not finished (counted in the `iso` statistics).

mod common;

use common::ws::{Socket, connect, next_frame, send};
use prism_view::protocol::Method;
use serde_json::{Value, json};
use std::time::Duration;

/// The render time of the first frame matching `want`, which must be slow enough that a
/// message sent a quarter of the way in arrives while it is drawn.
async fn slow_frame(s: &mut Socket, want: impl Fn(&Value) -> bool) -> f64 {
    let (h, _) = next_frame(s, want).await;
    let slow = h["render_ms"].as_f64().unwrap_or(0.0);
    assert!(slow > 60.0, "a frame took only {slow} ms: no time to stop one ({h})");
    slow
}

/// Send `first`, then `second` a quarter of a slow frame later.
async fn first_then_second(s: &mut Socket, slow: f64, first: &Value, second: &Value) {
    send(s, first).await;
    tokio::time::sleep(Duration::from_millis((slow / 4.0) as u64)).await;
    send(s, second).await;
}

fn pose(x: f64, y: f64, z: f64, target: [f64; 3]) -> Value {
    json!({"type": "camera", "eye": [x, y, z], "target": target, "up": [0.0, 1.0, 0.0]})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_volume_frame_in_flight_stops_when_the_camera_moves_or_the_transfer_function_changes() {
    let viewer = common::ball_viewer(2048, 2048, None);
    let mut s = connect(&viewer.ws_url()).await;
    let slow = slow_frame(&mut s, |h| h["stats"]["kind"] == "volume").await;
    let c = [23.5, 23.5, 23.5];
    first_then_second(&mut s, slow, &pose(1.0, 30.0, 150.0, c), &pose(2.0, 30.0, 150.0, c)).await;
    let (h, _) = next_frame(&mut s, |h| h["camera"]["eye"][2] == 150.0).await;
    assert_eq!(h["camera"]["eye"][0], 2.0, "the frame in flight for the first camera was sent");

    let tf = |a: f64| json!({"type": "transfer", "opacity": [[0.0, 0.0], [150.0, a], [255.0, 0.0]]});
    // (The frame from this camera, with the same edit as the first one below, sets the pace.)
    send(&mut s, &tf(0.25)).await;
    let slow = slow_frame(&mut s, |h| h["opacity"][1][1] == 0.25).await;
    send(&mut s, &tf(0.5)).await;
    next_frame(&mut s, |h| h["opacity"][1][1] == 0.5).await;
    first_then_second(&mut s, slow, &tf(0.25), &tf(0.75)).await;
    let (h, _) = next_frame(&mut s, |h| h["opacity"][1][1] != 0.5).await;
    assert_eq!(h["opacity"][1][1], 0.75, "the frame in flight for the first edit was sent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bsp_frame_in_flight_stops_when_the_camera_moves() {
    let viewer = common::viewer("cornell", Method::Bsp, 4096, 4096, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let slow = slow_frame(&mut s, |h| h["stats"]["kind"] == "bsp").await;
    let c = [0.0, 0.0, 0.0];
    first_then_second(&mut s, slow, &pose(0.25, 0.0, 4.0, c), &pose(0.5, 0.0, 4.0, c)).await;
    let (h, _) = next_frame(&mut s, |h| h["camera"]["eye"][2] == 4.0).await;
    assert_eq!(h["camera"]["eye"][0], 0.5, "the frame in flight for the first camera was sent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_radiosity_frame_in_flight_stops_when_the_camera_moves() {
    let viewer = common::viewer("cornell", Method::Radiosity, 96, 96, 1);
    let mut s = connect(&viewer.ws_url()).await;
    // Solved at a small size first, then drawn large with its wireframe (two passes).
    next_frame(&mut s, |h| h["stats"]["kind"] == "radiosity" && h["stats"]["solving"].is_null()).await;
    send(&mut s, &json!({"type": "settings", "width": 4096, "height": 4096, "wireframe": true})).await;
    let slow = slow_frame(&mut s, |h| h["stats"]["kind"] == "radiosity" && h["width"] == 4096).await;
    let c = [0.0, 0.0, 0.0];
    first_then_second(&mut s, slow, &pose(0.25, 0.0, 4.0, c), &pose(0.5, 0.0, 4.0, c)).await;
    let (h, _) = next_frame(&mut s, |h| h["camera"]["eye"][2] == 4.0).await;
    assert_eq!(h["camera"]["eye"][0], 0.5, "the frame in flight for the first camera was sent");
}

/// A volume whose isosurface at the middle value is many nested sheets, so that marching
/// cubes takes a while.
fn waves(n: usize) -> prism_view::volume::VolumeTarget {
    use prism_volume::transfer::{ControlPoint, TransferFunction};
    let v = prism_volume::Volume::<u8>::from_fn([n, n, n], |x, y, z| {
        let f = |i: usize| (i as f32 * 0.45).sin();
        (127.5 * (1.0 + f(x) * f(y) * f(z))) as u8
    });
    let transfer = TransferFunction::from_points(&[
        ControlPoint::new(0.0, [1.0, 1.0, 1.0], 0.0),
        ControlPoint::new(255.0, [1.0, 1.0, 1.0], 0.5),
    ])
    .expect("a transfer function");
    prism_view::volume::VolumeTarget {
        name: "waves".into(),
        volume: prism_volume::render::PreparedVolume::new(v),
        transfer,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_isosurface_extraction_for_a_level_left_behind_stops() {
    let o = prism_view::Options {
        width: Some(64),
        height: Some(64),
        method: Some(Method::Iso),
        ..prism_view::Options::default()
    };
    let viewer = prism_view::start(prism_view::Target::Volume(Box::new(waves(160))), &o).expect("started");
    let mut s = connect(&viewer.ws_url()).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["kind"] == "iso").await;
    let slow = h["stats"]["extract_ms"].as_f64().unwrap_or(0.0);
    assert!(slow > 60.0, "an extraction took only {slow} ms: no time to stop one ({h})");
    assert_eq!(h["stats"]["extractions_stopped"], 0, "{h}");
    let first = h["stats"]["level"].clone();
    let level = |l: f64| json!({"type": "settings", "iso": l});
    first_then_second(&mut s, slow, &level(100.0), &level(150.0)).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["kind"] == "iso" && h["stats"]["level"] != first).await;
    assert_eq!(h["stats"]["level"], 150.0, "the surface in flight for the first level was drawn");
    assert_eq!(h["stats"]["extractions_stopped"], 1, "the extraction for the first level finished ({h})");
    // The camera does not stop an extraction: the surface does not depend on it.
    first_then_second(&mut s, slow, &level(120.0), &pose(10.0, 20.0, 300.0, [96.0, 96.0, 96.0])).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["level"] == 120.0 && h["camera"]["eye"][2] == 300.0).await;
    assert_eq!(h["stats"]["extractions_stopped"], 1, "a camera move stopped the extraction ({h})");
}
