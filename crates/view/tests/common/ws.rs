//! A WebSocket client for the socket tests: connect, read replies and frames, send JSON.

use futures_util::{SinkExt, StreamExt};
use prism_view::frame::unpack;
use serde_json::Value;
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;

pub type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Long enough for a radiosity solve in a test build on a busy two-core machine.
pub const WAIT: Duration = Duration::from_secs(120);

pub async fn connect(url: &str) -> Socket {
    let (s, _) = tokio_tungstenite::connect_async(url).await.expect("the socket opens");
    s
}

async fn next(s: &mut Socket) -> Message {
    tokio::time::timeout(WAIT, s.next()).await.expect("a message in time").expect("open").expect("ok")
}

/// The next text message (skipping frames).
pub async fn next_text(s: &mut Socket) -> Value {
    loop {
        if let Message::Text(t) = next(s).await {
            return serde_json::from_str(t.as_str()).expect("JSON text");
        }
    }
}

/// The next binary message of `kind` matching `want`, its header and payload.
pub async fn next_binary(s: &mut Socket, kind: &str, want: impl Fn(&Value) -> bool) -> (Value, Vec<u8>) {
    loop {
        let m = next(s).await;
        if let Message::Text(t) = &m {
            eprintln!("text: {}", t.as_str());
        }
        if let Message::Binary(b) = m {
            let (h, payload) = unpack(&b).expect("a well-formed frame");
            if h["kind"] == "status" {
                // (What the server says in place of a frame: seen in a failing test's output.)
                eprintln!("status: {}", h["message"]);
            }
            if h["kind"] == kind && want(&h) {
                return (h, payload.to_vec());
            }
        }
    }
}

/// The next frame matching `want`, decoded.
pub async fn next_frame(s: &mut Socket, want: impl Fn(&Value) -> bool) -> (Value, image::RgbImage) {
    let (h, bytes) = next_binary(s, "frame", want).await;
    (h, image::load_from_memory(&bytes).expect("the image decodes").to_rgb8())
}

pub async fn send(s: &mut Socket, v: &Value) {
    s.send(Message::Text(v.to_string().into())).await.expect("sent");
}

/// Mean of all channels, 0 to 255.
pub fn mean(img: &image::RgbImage) -> f64 {
    img.as_raw().iter().map(|&c| c as f64).sum::<f64>() / img.as_raw().len().max(1) as f64
}

/// Pixels that differ at all.
pub fn differing(a: &image::RgbImage, b: &image::RgbImage) -> usize {
    a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).count()
}
