//! Volumes while the user drags, over a real socket: an `interactive` transfer-function edit
//! (or camera move) is answered with a preview of half the width and height drawn with the
//! edit, and the full frame follows once the drag ends, with the same edit.

mod common;

use common::ws::{connect, next_frame, send};
use serde_json::json;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dragged_transfer_point_previews_then_draws_in_full() {
    let viewer = common::ball_viewer(128, 96, None);
    let mut s = connect(&viewer.ws_url()).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["kind"] == "volume").await;
    assert_eq!((h["width"].as_u64(), h["preview"].as_bool()), (Some(128), Some(false)), "{h}");
    let tf = |a: f64, interactive: bool| json!({"type": "transfer", "opacity": [[0.0, 0.0], [150.0, a], [255.0, 0.0]], "interactive": interactive});
    send(&mut s, &tf(0.5, true)).await;
    let (h, img) = next_frame(&mut s, |h| h["opacity"][1][1] == 0.5).await;
    assert_eq!(h["preview"], true, "{h}");
    assert_eq!((img.width(), img.height()), (64, 48));
    assert_eq!((h["settings"]["width"].as_u64(), h["settings"]["height"].as_u64()), (Some(128), Some(96)));
    // Letting go: the full frame with the last edit.
    send(&mut s, &tf(0.5, false)).await;
    let (h, img) = next_frame(&mut s, |h| h["opacity"][1][1] == 0.5 && h["preview"] == false).await;
    assert_eq!((img.width(), img.height()), (128, 96), "{h}");
    // A client that vanishes mid-drag: the full frame still follows after the grace period.
    send(&mut s, &tf(0.25, true)).await;
    next_frame(&mut s, |h| h["opacity"][1][1] == 0.25 && h["preview"] == true).await;
    let (_, img) = next_frame(&mut s, |h| h["opacity"][1][1] == 0.25 && h["preview"] == false).await;
    assert_eq!(img.width(), 128);
}
