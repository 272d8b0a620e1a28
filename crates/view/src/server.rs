//! The HTTP side: one page (HTML, CSS and JavaScript embedded in the binary, so `prism
//! view` needs no files beside it) and one WebSocket per client.
//!
//! Each socket has two halves: a reader that validates messages and changes the shared
//! state, and a writer that sends the newest frame whenever there is one, plus this
//! client's own replies (errors, saved images) from a small bounded queue. Neither half can
//! grow without bound: frames come from a `watch` (latest only), replies that do not fit
//! are dropped.

use crate::access::Access;
use crate::encode::encode;
use crate::engine::Shared;
use crate::frame::pack;
use crate::protocol::{CameraPose, ClientMessage, Format, MAX_MESSAGE_BYTES, Method, SaveKind};
use crate::settings::Invalidates;
use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// How long a camera message marked `interactive` keeps previews on without another.
pub const INTERACTIVE_GRACE: Duration = Duration::from_millis(400);
/// Replies queued for one client at most (errors past this are dropped, not queued).
const REPLY_QUEUE: usize = 16;

/// The page: the three files joined into one response.
pub fn page() -> String {
    include_str!("page/index.html")
        .replace("/*STYLE*/", include_str!("page/style.css"))
        .replace("/*SCRIPT*/", include_str!("page/app.js"))
}

pub struct App {
    pub shared: Arc<Shared>,
    pub access: Access,
    /// Sent to every client when it connects: the scene, the methods, the camera.
    pub hello: Value,
    /// The methods this target has (surfaces or volumes).
    pub methods: Vec<crate::protocol::Method>,
}

pub fn router(app: Arc<App>) -> Router {
    Router::new().route("/", get(index)).route("/ws", get(socket)).with_state(app)
}

fn check(app: &App, q: &HashMap<String, String>, h: &HeaderMap) -> Result<(), Response> {
    let get = |n: header::HeaderName| h.get(n).and_then(|v| v.to_str().ok());
    app.access
        .allows(q.get("token").map(String::as_str), get(header::HOST), get(header::ORIGIN))
        .map_err(|why| (StatusCode::FORBIDDEN, format!("prism view: {why}\n")).into_response())
}

async fn index(
    State(app): State<Arc<App>>,
    Query(q): Query<HashMap<String, String>>,
    h: HeaderMap,
) -> Response {
    if let Err(r) = check(&app, &q, &h) {
        return r;
    }
    // (No Origin on a plain page load; the token, when there is one, rides in the URL.)
    ([(header::CACHE_CONTROL, "no-store")], Html(page())).into_response()
}

async fn socket(
    State(app): State<Arc<App>>,
    Query(q): Query<HashMap<String, String>>,
    h: HeaderMap,
    ws: WebSocketUpgrade,
) -> Response {
    if let Err(r) = check(&app, &q, &h) {
        return r;
    }
    ws.max_message_size(4 * MAX_MESSAGE_BYTES)
        .max_frame_size(4 * MAX_MESSAGE_BYTES)
        .on_upgrade(move |s| client(s, app))
}

fn text(v: Value) -> Message {
    Message::Text(v.to_string().into())
}

async fn client(socket: WebSocket, app: Arc<App>) {
    let (mut tx, mut rx) = socket.split();
    let (reply, mut replies) = mpsc::channel::<Message>(REPLY_QUEUE);
    let mut hello = app.hello.clone();
    hello["settings"] = json!(app.shared.lock().settings);
    hello["camera"] = json!(app.shared.lock().pose);
    let _ = reply.try_send(text(hello));
    let mut frames = app.shared.frames.subscribe();
    // The current frame at once, not only the next one.
    frames.mark_changed();
    let writer = async move {
        loop {
            let m = tokio::select! {
                m = replies.recv() => match m { Some(m) => m, None => break },
                r = frames.changed() => {
                    if r.is_err() {
                        break;
                    }
                    let f = frames.borrow_and_update().clone();
                    match f {
                        Some(f) => Message::Binary(f.message.clone()),
                        None => continue,
                    }
                }
            };
            if tx.send(m).await.is_err() {
                break;
            }
        }
    };
    let shared = app.shared.clone();
    let methods = app.methods.clone();
    let reader = async move {
        while let Some(Ok(m)) = rx.next().await {
            match m {
                Message::Text(t) => handle(&shared, &methods, t.as_str(), &reply),
                Message::Binary(_) => refuse(&reply, "binary messages are not understood (send JSON text)"),
                Message::Close(_) => break,
                Message::Ping(_) | Message::Pong(_) => {}
            }
        }
    };
    tokio::select! {
        _ = writer => {}
        _ = reader => {}
    }
}

fn refuse(reply: &mpsc::Sender<Message>, why: &str) {
    // A client that floods us with bad messages and reads nothing loses the replies.
    let _ = reply.try_send(text(json!({"type": "error", "message": why})));
}

fn handle(shared: &Arc<Shared>, methods: &[Method], t: &str, reply: &mpsc::Sender<Message>) {
    let msg = match ClientMessage::parse(t) {
        Ok(m) => m,
        Err(e) => return refuse(reply, &e),
    };
    match msg {
        ClientMessage::Camera { eye, target, up, interactive } => shared.change(|s| {
            s.pose = CameraPose { eye, target, up };
            s.interactive_until = interactive.then(|| Instant::now() + INTERACTIVE_GRACE);
            Invalidates::Render
        }),
        ClientMessage::ResetCamera => {
            let pose = shared.default_pose;
            shared.change(|s| {
                s.pose = pose;
                s.interactive_until = None;
                Invalidates::Render
            })
        }
        ClientMessage::Settings(c) => {
            if let Some(m) = c.method
                && !methods.contains(&m)
            {
                let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
                return refuse(
                    reply,
                    &format!("method {} is not for this target ({})", m.name(), names.join(", ")),
                );
            }
            shared.change(|s| s.settings.apply(&c))
        }
        ClientMessage::Transfer { opacity, colors, interactive } => {
            if !methods.contains(&Method::Dvr) {
                return refuse(reply, "transfer: this target is not a volume");
            }
            shared.change(|s| {
                if let Some(o) = opacity {
                    s.opacity = Some(o.iter().map(|&[v, a]| (v, a)).collect());
                }
                if let Some(c) = colors {
                    s.colors = Some(c.iter().map(|&[v, r, g, b]| (v, [r, g, b])).collect());
                }
                s.interactive_until = interactive.then(|| Instant::now() + INTERACTIVE_GRACE);
                Invalidates::Render
            })
        }
        ClientMessage::Save { what: SaveKind::Png } => save(shared, reply, Format::Png),
        ClientMessage::Save { what: SaveKind::Exr } => save_exr(shared, reply),
        ClientMessage::Save { what: SaveKind::Camera } => {
            let text = shared.snippets.lock().unwrap_or_else(|e| e.into_inner()).camera.clone();
            if text.is_empty() {
                return refuse(reply, "nothing rendered yet: no camera to save");
            }
            let _ = reply.try_send(self::text(
                json!({"type": "saved", "what": "camera", "name": "camera.toml", "text": text}),
            ));
        }
        ClientMessage::Save { what: SaveKind::Transfer } => {
            let tf = shared.snippets.lock().unwrap_or_else(|e| e.into_inner()).transfer.clone();
            let Some(text) = tf else { return refuse(reply, "save transfer: this target is not a volume") };
            let _ = reply.try_send(self::text(
                json!({"type": "saved", "what": "transfer", "name": "transfer.toml", "text": text}),
            ));
        }
    }
}

/// The latest image as scene-linear EXR (the exposure applied), to this client only.
fn save_exr(shared: &Arc<Shared>, reply: &mpsc::Sender<Message>) {
    let image = shared.latest.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let Some(image) = image else { return refuse(reply, "nothing rendered yet to save") };
    let scale = shared.lock().settings.tone().scale();
    let reply = reply.clone();
    tokio::task::spawn_blocking(move || match crate::save::exr_bytes(&image, scale) {
        Ok(exr) => {
            let h = json!({"kind": "save", "format": "exr", "width": image.width, "height": image.height});
            let _ = reply.try_send(Message::Binary(Bytes::from(pack(&h, &exr))));
        }
        Err(e) => refuse(&reply, &e),
    });
}

/// The latest image as a PNG, encoded off the async threads, to this client only.
fn save(shared: &Arc<Shared>, reply: &mpsc::Sender<Message>, format: Format) {
    let image = shared.latest.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let Some(image) = image else { return refuse(reply, "nothing rendered yet to save") };
    let tone = shared.lock().settings.tone();
    let reply = reply.clone();
    tokio::task::spawn_blocking(move || match encode(&image, &tone, format, 100) {
        Ok(png) => {
            let h = json!({"kind": "save", "format": "png", "width": image.width, "height": image.height});
            let _ = reply.try_send(Message::Binary(Bytes::from(pack(&h, &png))));
        }
        Err(e) => refuse(&reply, &e),
    });
}
