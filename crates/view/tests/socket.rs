//! The WebSocket protocol over a real socket: frames arrive and decode, camera moves give
//! new frames, hostile messages get error replies and break nothing, for this client or
//! any other.

mod common;

use futures_util::{SinkExt, StreamExt};
use prism_view::frame::unpack;
use prism_view::protocol::Method;
use serde_json::{Value, json};
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

const WAIT: Duration = Duration::from_secs(20);

async fn connect(url: &str) -> Socket {
    let (s, _) = tokio_tungstenite::connect_async(url).await.expect("the socket opens");
    s
}

/// The next text message (skipping frames).
async fn next_text(s: &mut Socket) -> Value {
    loop {
        let m =
            tokio::time::timeout(WAIT, s.next()).await.expect("a reply in time").expect("open").expect("ok");
        if let Message::Text(t) = m {
            return serde_json::from_str(t.as_str()).expect("JSON text");
        }
    }
}

/// The next frame (skipping status messages and text) matching `want`.
async fn next_frame(s: &mut Socket, want: impl Fn(&Value) -> bool) -> (Value, image::RgbImage) {
    loop {
        let m =
            tokio::time::timeout(WAIT, s.next()).await.expect("a frame in time").expect("open").expect("ok");
        if let Message::Binary(b) = m {
            let (h, img) = unpack(&b).expect("a well-formed frame");
            if h["kind"] == "frame" && want(&h) {
                let img = image::load_from_memory(img).expect("the image decodes").to_rgb8();
                return (h, img);
            }
        }
    }
}

async fn send(s: &mut Socket, v: &Value) {
    s.send(Message::Text(v.to_string().into())).await.expect("sent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_flow_and_hostile_messages_get_errors_not_panics() {
    let viewer = common::viewer("cornell", Method::Raycast, 64, 48, 2);
    let url = viewer.ws_url();
    let mut a = connect(&url).await;
    let mut b = connect(&url).await;
    let hello = next_text(&mut a).await;
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["settings"]["method"], "raycast");
    let (h, img) = next_frame(&mut a, |_| true).await;
    assert_eq!((img.width(), img.height()), (64, 48));
    assert_eq!(h["format"], "jpeg");
    // Not blank: the Cornell box has lit walls and a dark background.
    let lum: Vec<u32> = img.pixels().map(|p| p.0.iter().map(|&c| c as u32).sum()).collect();
    assert!(lum.iter().max() > Some(&200) && lum.iter().min() < Some(&60), "a flat frame");

    let hostile = [
        "not json at all",
        r#"{"type":"camera","eye":"here"}"#,
        r#"{"type":"settings","method":"nuke"}"#,
        r#"{"type":"settings","width":1000000,"height":1000000}"#,
        r#"{"type":"settings","spp":-1}"#,
        r#"{"type":"settings","exposure":1e39}"#,
        r#"{"type":"settings","file":"../../etc/passwd"}"#,
        r#"{"type":"load","path":"/etc/passwd"}"#,
        r#"{"type":"camera","eye":[0,0,1],"target":[0,0,1],"up":[0,1,0]}"#,
        r#"[1,2,3]"#,
        r#"{"type":"settings","method":"mip"}"#,
        r#"{"type":"transfer","opacity":[[0,0.5]]}"#,
        r#"{"type":"transfer","opacity":[[0,0.5]],"colors":[]}"#,
        r#"{"type":"camera","eye":[null,0,1],"target":[0,0,0],"up":[0,1,0]}"#,
        r#"{"type":"settings","god":"on"}"#,
        r#"{"type":"settings","wireframe":1}"#,
        r#"{"type":"settings","refine":1000}"#,
        r#"{"type":"settings","step":4294967296}"#,
        r#"{"type":"settings","method":"radiosity","refine":-2}"#,
        r#"{"type":"settings","method":"mlt"}"#,
    ];
    for text in hostile {
        a.send(Message::Text(text.into())).await.expect("sent");
        let r = next_text(&mut a).await;
        assert_eq!(r["type"], "error", "{text}: {r}");
        assert!(r["message"].as_str().is_some_and(|m| !m.is_empty()), "{r}");
    }
    a.send(Message::Binary(vec![0u8; 100].into())).await.expect("sent");
    assert_eq!(next_text(&mut a).await["type"], "error");

    // The same client still works: a camera move gives a frame from that camera.
    let eye = [0.5, 1.0, 3.5];
    send(&mut a, &json!({"type": "camera", "eye": eye, "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]}))
        .await;
    let (h, moved) = next_frame(&mut a, |h| h["camera"]["eye"][0] == 0.5).await;
    assert_eq!(h["camera"]["eye"], json!(eye));
    assert_ne!(moved.as_raw(), img.as_raw(), "the image did not change with the camera");

    // A message far over the size limit closes that socket only.
    let huge = format!(r#"{{"type":"save","pad":"{}"}}"#, "x".repeat(1 << 20));
    let _ = a.send(Message::Text(huge.into())).await;
    // The other client shares the frames and is still served.
    send(&mut b, &json!({"type": "settings", "method": "whitted", "format": "png"})).await;
    let (h, _) = next_frame(&mut b, |h| h["method"] == "whitted").await;
    assert_eq!(h["format"], "png");
    assert_eq!(h["stats"]["kind"], "trace");
    drop(viewer);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_progressive_render_accumulates_to_its_target_and_saves_a_png() {
    let viewer = common::viewer("cornell", Method::Path, 32, 32, 3);
    let mut s = connect(&viewer.ws_url()).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["spp"] == 3).await;
    assert_eq!(h["stats"]["target_spp"], 3);
    assert!(h["stats"]["rays"]["shadow"].as_u64() > Some(0), "{h}");
    send(&mut s, &json!({"type": "save"})).await;
    loop {
        let m =
            tokio::time::timeout(WAIT, s.next()).await.expect("saved in time").expect("open").expect("ok");
        if let Message::Binary(b) = m {
            let (h, png) = unpack(&b).expect("well formed");
            if h["kind"] == "save" {
                assert_eq!(&png[1..4], b"PNG");
                let img = image::load_from_memory(png).expect("decodes");
                assert_eq!((img.width(), img.height()), (32, 32));
                break;
            }
        }
    }
}

/// The saved PNG is what `prism render --method raster` writes for the same camera and
/// settings, pixel for pixel (the viewer's tone and sRGB path against the CLI's writer).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_saved_raster_image_equals_the_renderers_own_png() {
    let (w, h) = (96, 64);
    let viewer = common::viewer("cornell", Method::Raster, w, h, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let hello = next_text(&mut s).await;
    send(&mut s, &json!({"type": "settings", "exposure": 0.5})).await;
    next_frame(&mut s, |h| h["settings"]["exposure"] == 0.5).await;
    send(&mut s, &json!({"type": "save"})).await;
    let saved = loop {
        let m =
            tokio::time::timeout(WAIT, s.next()).await.expect("saved in time").expect("open").expect("ok");
        if let Message::Binary(b) = m
            && let Some((h, png)) = unpack(&b)
            && h["kind"] == "save"
        {
            break image::load_from_memory(png).expect("decodes").to_rgb8();
        }
    };

    let pose: prism_view::protocol::CameraPose =
        serde_json::from_value(hello["camera"].clone()).expect("a pose");
    let world = common::world("cornell");
    let camera = prism_view::camera::camera_at(&world.scene.camera, &pose, w, h).expect("a camera");
    let mut culler = prism_raster::cull::Culler::new(world);
    let options = prism_raster::RasterOptions { shading: prism_raster::Shading::Phong, ..Default::default() };
    let (out, _) =
        culler.render(&camera, &options, &prism_raster::cull::CullOptions::conservative()).expect("drawn");
    let path = std::env::temp_dir().join(format!("prism-view-save-{}.png", std::process::id()));
    let tone = prism_core::tonemap::ToneSettings { exposure: 0.5, ..Default::default() };
    prism_core::image_io::write_image(
        &path,
        &out.image,
        &prism_core::image_io::WriteOptions { tone, ..Default::default() },
    )
    .expect("written");
    let want = image::open(&path).expect("read back").to_rgb8();
    let _ = std::fs::remove_file(&path);
    assert_eq!((saved.width(), saved.height()), (w, h));
    let differ = saved.pixels().zip(want.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} pixels differ from prism render's PNG");
}

/// A client that reads nothing while another drives many frames is not queued every frame:
/// when it reads again it gets what the socket buffers held and then the newest, far fewer
/// than were made.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_client_skips_frames_instead_of_queueing_them() {
    // Large frames (2048 x 2048 JPEG at quality 100) and a small receive buffer, so the
    // kernel's socket buffers hold only a few of them.
    let viewer = common::viewer("cornell", Method::Raster, 2048, 2048, 1);
    let url = viewer.ws_url();
    let sock = tokio::net::TcpSocket::new_v4().expect("a socket");
    sock.set_recv_buffer_size(16 * 1024).expect("a small receive buffer");
    let stream = sock.connect(viewer.addr).await.expect("connected");
    let (mut slow, _) =
        tokio_tungstenite::client_async(url.as_str(), stream).await.expect("the socket opens");
    let mut fast = connect(&url).await;
    send(&mut fast, &json!({"type": "settings", "quality": 100})).await;
    let (h, _) = next_frame(&mut fast, |h| h["settings"]["quality"] == 100).await;
    let frame_bytes = h["bytes"].as_u64().unwrap_or(0);
    // (The kernel buffers some 5 MB between the server and a client that does not read.)
    let made = 40;
    for k in 0..made {
        let x = 0.01 * (k + 1) as f32;
        send(&mut fast, &json!({"type": "camera", "eye": [x, 1.0, 3.9], "target": [0.0, 1.0, 0.0], "up": [0.0, 1.0, 0.0]}))
            .await;
        next_frame(&mut fast, |h| (h["camera"]["eye"][0].as_f64().unwrap_or(0.0) as f32 - x).abs() < 1e-6)
            .await;
    }
    // Now drain the slow client: frames until none comes for a while.
    let mut got = 0;
    let mut last = Value::Null;
    while let Ok(Some(Ok(m))) =
        tokio::time::timeout(std::time::Duration::from_millis(1500), slow.next()).await
    {
        if let Message::Binary(b) = m
            && let Some((h, _)) = unpack(&b)
            && h["kind"] == "frame"
        {
            got += 1;
            last = h;
        }
    }
    assert!(
        got < made / 2,
        "the slow client got {got} of {made} frames of {frame_bytes} bytes: they were queued"
    );
    // And the last it got is the newest.
    let x = 0.01 * made as f32;
    assert!((last["camera"]["eye"][0].as_f64().unwrap_or(0.0) as f32 - x).abs() < 1e-6, "{last}");
}
