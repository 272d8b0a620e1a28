//! `prism bench view`: what a client over loopback gets, measured by a headless client that
//! speaks the page's protocol: frames per second delivered (rendering, encoding and the
//! socket included) and the latency from a camera message to the first frame from that
//! camera; for volumes, from a transfer-function edit to its full frame, and to its preview
//! while a point is dragged.

use crate::frame::unpack;
use crate::protocol::{CameraPose, Method};
use crate::{Options, Target, start};
use futures_util::{SinkExt, StreamExt};
use glam::Vec3;
use prism_core::Camera;
use prism_raster::worlds::World;
use serde_json::{Value, json};
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Camera messages per second while streaming (the page sends one per animation frame).
const SEND_RATE: f64 = 60.0;
/// Longest wait for any one frame before the benchmark gives up.
const FRAME_TIMEOUT: Duration = Duration::from_secs(60);

/// What to measure on one world.
pub struct Run {
    pub method: Method,
    pub width: u32,
    pub height: u32,
    /// Camera messages for the latency figures.
    pub moves: usize,
    /// Seconds of back-to-back frames for the throughput figure.
    pub seconds: f64,
    /// `interactive` camera messages for the latency figures: progressive methods (and
    /// volumes) answer with previews. The throughput stream is always interactive, as a drag.
    pub interactive: bool,
}

/// The camera looking where `c` looks (the target one unit ahead).
fn pose_of_camera(c: &Camera) -> CameraPose {
    let eye = Vec3::from(c.to_world.translation);
    let f = -Vec3::from(c.to_world.matrix3.z_axis).normalize_or(Vec3::NEG_Z);
    let up = Vec3::from(c.to_world.matrix3.y_axis).normalize_or(Vec3::Y);
    CameraPose { eye: eye.into(), target: (eye + f).into(), up: up.into() }
}

/// Poses to visit: the world's camera path, or turns about the scene camera's axis.
fn poses(world: &World, n: usize) -> Vec<CameraPose> {
    if world.path.len() > 1 {
        return world.path.iter().map(pose_of_camera).collect();
    }
    let p = pose_of_camera(&world.scene.camera);
    let (eye, up) = (Vec3::from(p.eye), Vec3::from(p.up).normalize_or(Vec3::Y));
    let f = Vec3::from(p.target) - eye;
    (0..n.max(2))
        .map(|k| {
            let a = 0.02 * (k as f32 + 1.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
            let t = glam::Quat::from_axis_angle(up, a) * f;
            CameraPose { eye: p.eye, target: (eye + t).into(), up: p.up }
        })
        .collect()
}

/// Turns of the eye about the target, alternating sides, growing.
fn orbit(p: &CameraPose, n: usize) -> Vec<CameraPose> {
    let (target, up) = (Vec3::from(p.target), Vec3::from(p.up).normalize_or(Vec3::Y));
    let off = Vec3::from(p.eye) - target;
    (0..n.max(2))
        .map(|k| {
            let a = 0.02 * (k as f32 + 1.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
            CameraPose { eye: (target + glam::Quat::from_axis_angle(up, a) * off).into(), ..*p }
        })
        .collect()
}

fn same_opacity(h: &Value, want: &[[f32; 2]]) -> bool {
    let Some(got) = h["opacity"].as_array() else { return false };
    got.len() == want.len()
        && got.iter().zip(want).all(|(g, w)| {
            (0..2)
                .all(|i| g[i].as_f64().is_some_and(|x| (x as f32 - w[i]).abs() <= 1e-6 * (1.0 + w[i].abs())))
        })
}

fn same_pose(h: &Value, p: &CameraPose) -> bool {
    let v = |k: &str| -> Option<[f32; 3]> {
        let a = h["camera"][k].as_array()?;
        Some([a.first()?.as_f64()? as f32, a.get(1)?.as_f64()? as f32, a.get(2)?.as_f64()? as f32])
    };
    let close =
        |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-5 * (1.0 + y.abs()));
    v("eye").is_some_and(|e| close(e, p.eye)) && v("target").is_some_and(|t| close(t, p.target))
}

async fn next_frame(s: &mut Socket) -> Result<(Value, usize), String> {
    loop {
        let m = tokio::time::timeout(FRAME_TIMEOUT, s.next())
            .await
            .map_err(|_| "no frame within a minute".to_string())?
            .ok_or("the server closed the socket")?
            .map_err(|e| format!("socket: {e}"))?;
        if let Message::Binary(b) = m {
            let (h, img) = unpack(&b).ok_or("a malformed frame")?;
            if h["kind"] == "frame" {
                return Ok((h, img.len()));
            }
        }
    }
}

/// A camera message, as the page sends one (`interactive` while the user drags).
fn pose_message(p: &CameraPose, interactive: bool) -> Value {
    json!({"type": "camera", "eye": p.eye, "target": p.target, "up": p.up, "interactive": interactive})
}

async fn send_json(s: &mut Socket, m: &Value) -> Result<(), String> {
    s.send(Message::Text(m.to_string().into())).await.map_err(|e| format!("socket: {e}"))
}

/// The first frame whose header `want` accepts (earlier ones are skipped).
async fn frame_where(s: &mut Socket, want: impl Fn(&Value) -> bool) -> Result<(Value, usize), String> {
    loop {
        let (h, n) = next_frame(s).await?;
        if want(&h) {
            return Ok((h, n));
        }
    }
}

/// `moves` transfer-function edits, each scaling every opacity of `points` by the next of
/// `factors` in turn, sent `interactive` or not: the milliseconds from each edit to the
/// first frame drawn with it (a preview when interactive).
async fn transfer_latencies(
    s: &mut Socket,
    points: &[(f32, f32)],
    factors: [f32; 2],
    moves: usize,
    interactive: bool,
) -> Result<Vec<f64>, String> {
    let mut out = Vec::with_capacity(moves);
    for k in 0..moves {
        let f = factors[k % 2];
        let edited: Vec<[f32; 2]> = points.iter().map(|&(v, a)| [v, a * f]).collect();
        let t = Instant::now();
        send_json(s, &json!({"type": "transfer", "opacity": edited, "interactive": interactive})).await?;
        frame_where(s, |h| same_opacity(h, &edited)).await?;
        out.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(out)
}

fn summary(mut v: Vec<f64>) -> Value {
    if v.is_empty() {
        return Value::Null;
    }
    v.sort_by(f64::total_cmp);
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    json!({"median": q(0.5), "p90": q(0.9), "min": v[0], "max": v[v.len() - 1], "count": v.len()})
}

/// Serve `world` and measure it as a client; the figures as one JSON object.
pub fn run(target: impl Into<Target>, r: &Run) -> Result<Value, String> {
    let target = target.into();
    let (name, poses, opacity) = match &target {
        Target::World(w) => (w.name.clone(), poses(w, r.moves), None),
        Target::Volume(v) => {
            let p = pose_of_camera(&v.camera(r.width, r.height));
            let centre = Vec3::from((v.bounds().min + v.bounds().max) * 0.5);
            let pose = CameraPose { target: centre.into(), ..p };
            (v.name.clone(), orbit(&pose, r.moves), Some(v.transfer.opacity_points().to_vec()))
        }
    };
    let o = Options {
        method: Some(r.method),
        width: Some(r.width),
        height: Some(r.height),
        spp: Some(1),
        ..Options::default()
    };
    let t = Instant::now();
    let viewer = start(target, &o).map_err(|e| e.to_string())?;
    let setup_s = t.elapsed().as_secs_f64();
    let url = viewer.ws_url();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("a runtime for the client: {e}"))?;
    let result = rt.block_on(async {
        let (mut s, _) =
            tokio_tungstenite::connect_async(url.as_str()).await.map_err(|e| format!("connect: {e}"))?;
        // The first frame (structures built on first use are not part of the figures).
        next_frame(&mut s).await?;
        let mut latency = Vec::new();
        let (mut render, mut encode, mut bytes) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..r.moves {
            let p = &poses[k % poses.len()];
            let t = Instant::now();
            send_json(&mut s, &pose_message(p, r.interactive)).await?;
            let (h, n) = frame_where(&mut s, |h| same_pose(h, p)).await?;
            latency.push(t.elapsed().as_secs_f64() * 1e3);
            render.push(h["render_ms"].as_f64().unwrap_or(0.0));
            encode.push(h["encode_ms"].as_f64().unwrap_or(0.0));
            bytes.push(n as f64);
        }
        // Volumes: from a transfer-function edit (every opacity scaled) to the frame drawn
        // with it; then the same while dragging (`interactive` edits, as the page sends
        // them) to the preview frame drawn with the edit, and the drag ends, as on letting go.
        let (mut transfer, mut transfer_preview) = (Vec::new(), Vec::new());
        if let Some(points) = &opacity {
            transfer = transfer_latencies(&mut s, points, [0.5, 1.0], r.moves, false).await?;
            transfer_preview = transfer_latencies(&mut s, points, [0.75, 0.25], r.moves, true).await?;
            let original: Vec<[f32; 2]> = points.iter().map(|&(v, a)| [v, a]).collect();
            send_json(&mut s, &json!({"type": "transfer", "opacity": original})).await?;
            frame_where(&mut s, |h| same_opacity(h, &original) && h["preview"] == false).await?;
        }
        // Throughput: cameras streamed at 60 per second, as the page sends them while the
        // user drags (one per animation frame, not waiting for frames, marked interactive:
        // a frame in flight then finishes, where a pose the user stopped at would be dropped
        // for the next), for `seconds`.
        let (mut tx, mut rx) = s.split();
        let t = Instant::now();
        let sender = async {
            let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / SEND_RATE));
            for k in 0.. {
                tick.tick().await;
                let m = pose_message(&poses[k % poses.len()], true);
                if tx.send(Message::Text(m.to_string().into())).await.is_err() {
                    break;
                }
            }
        };
        let receiver = async {
            let mut frames = 0usize;
            while t.elapsed().as_secs_f64() < r.seconds {
                match tokio::time::timeout(FRAME_TIMEOUT, rx.next()).await {
                    Ok(Some(Ok(Message::Binary(b)))) => {
                        if unpack(&b).is_some_and(|(h, _)| h["kind"] == "frame") {
                            frames += 1;
                        }
                    }
                    Ok(Some(Ok(_))) => {}
                    _ => return Err("the socket failed while streaming".to_string()),
                }
            }
            Ok(frames)
        };
        let frames = tokio::select! {
            f = receiver => f?,
            _ = sender => return Err("the camera stream stopped".to_string()),
        };
        let secs = t.elapsed().as_secs_f64();
        Ok::<Value, String>(json!({
            "scene": name,
            "method": r.method.name(),
            "width": r.width, "height": r.height,
            "setup_s": setup_s,
            "frames": frames,
            "seconds": secs,
            "fps": frames as f64 / secs,
            "latency_ms": summary(latency),
            "render_ms": summary(render),
            "encode_ms": summary(encode),
            "frame_bytes": summary(bytes),
            "transfer_latency_ms": summary(transfer),
            "transfer_preview_latency_ms": summary(transfer_preview),
        }))
    });
    drop(viewer);
    result
}
