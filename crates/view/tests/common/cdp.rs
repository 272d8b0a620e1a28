//! Just enough of the Chrome DevTools Protocol to drive headless Chromium from a test:
//! open a page, evaluate JavaScript, send mouse events, take screenshots.
//!
//! Spoken directly over tokio-tungstenite (already a test dependency) rather than through a
//! CDP crate: the five commands used here do not justify compiling a whole generated
//! protocol binding on a two-core CI machine.

use base64::Engine as _;
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Chromium's executable, or why there is none (the browser tests then skip).
pub fn chromium() -> Result<PathBuf, String> {
    if let Ok(p) = std::env::var("PRISM_CHROMIUM") {
        let p = PathBuf::from(p);
        return if p.exists() {
            Ok(p)
        } else {
            Err(format!("PRISM_CHROMIUM={} does not exist", p.display()))
        };
    }
    for p in ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"] {
        if Path::new(p).exists() {
            return Ok(PathBuf::from(p));
        }
    }
    Err("no Chromium (apt-get install chromium, or set PRISM_CHROMIUM)".into())
}

/// A headless Chromium with one page attached, killed when dropped.
pub struct Browser {
    child: Child,
    ws: Socket,
    next_id: u64,
    session: String,
    _profile: TempDir,
}

/// A fresh profile folder, removed afterwards.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    /// Start Chromium and open `url` in a page of `width` x `height` CSS pixels.
    pub async fn open(exe: &Path, url: &str, width: u32, height: u32) -> Browser {
        let profile = std::env::temp_dir().join(format!(
            "prism-view-chromium-{}-{}",
            std::process::id(),
            rand_suffix()
        ));
        std::fs::create_dir_all(&profile).expect("a profile folder");
        // The flags that keep Chromium from waiting on a closed network.
        let child = Command::new(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-port=0",
                &format!("--window-size={width},{height}"),
                &format!("--user-data-dir={}", profile.display()),
                "about:blank",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("Chromium starts");
        let port_file = profile.join("DevToolsActivePort");
        let t = Instant::now();
        let text = loop {
            if let Ok(s) = std::fs::read_to_string(&port_file)
                && s.lines().count() >= 2
            {
                break s;
            }
            assert!(t.elapsed() < Duration::from_secs(30), "Chromium did not open its DevTools port");
            tokio::time::sleep(Duration::from_millis(50)).await;
        };
        let mut lines = text.lines();
        let port = lines.next().unwrap_or_default().trim().to_string();
        let path = lines.next().unwrap_or_default().trim().to_string();
        let (ws, _) = tokio_tungstenite::connect_async(format!("ws://127.0.0.1:{port}{path}"))
            .await
            .expect("DevTools socket");
        let mut b = Browser { child, ws, next_id: 0, session: String::new(), _profile: TempDir(profile) };
        let target = b.call_browser("Target.createTarget", json!({"url": "about:blank"})).await;
        let id = target["targetId"].as_str().expect("a target id").to_string();
        let s = b.call_browser("Target.attachToTarget", json!({"targetId": id, "flatten": true})).await;
        b.session = s["sessionId"].as_str().expect("a session").to_string();
        b.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": false}),
        )
        .await;
        b.call("Page.navigate", json!({"url": url})).await;
        b
    }

    async fn send(&mut self, method: &str, params: Value, session: Option<String>) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut m = json!({"id": id, "method": method, "params": params});
        if let Some(s) = session {
            m["sessionId"] = s.into();
        }
        self.ws.send(Message::Text(m.to_string().into())).await.expect("sent to Chromium");
        loop {
            let m = tokio::time::timeout(Duration::from_secs(30), self.ws.next())
                .await
                .unwrap_or_else(|_| panic!("Chromium did not answer {method}"))
                .expect("DevTools socket open")
                .expect("DevTools message");
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(t.as_str()).expect("DevTools JSON");
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
        }
    }

    async fn call_browser(&mut self, method: &str, params: Value) -> Value {
        self.send(method, params, None).await
    }

    /// A command to the page.
    pub async fn call(&mut self, method: &str, params: Value) -> Value {
        let s = self.session.clone();
        self.send(method, params, Some(s)).await
    }

    /// The value of a JavaScript expression (promises awaited).
    pub async fn eval(&mut self, expr: &str) -> Value {
        let r = self
            .call(
                "Runtime.evaluate",
                json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
            )
            .await;
        assert!(r.get("exceptionDetails").is_none(), "{expr}: {}", r["exceptionDetails"]);
        r["result"]["value"].clone()
    }

    /// Wait until `expr` is true; panics with `what` after `secs` seconds.
    pub async fn wait_for(&mut self, expr: &str, secs: u64, what: &str) {
        let t = Instant::now();
        loop {
            if self.eval(&format!("!!({expr})")).await == Value::Bool(true) {
                return;
            }
            assert!(t.elapsed() < Duration::from_secs(secs), "timed out waiting for {what} ({expr})");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Press at `from`, move to `to` in `steps`, release: a drag with the left button.
    pub async fn drag(&mut self, from: (f64, f64), to: (f64, f64), steps: u32) {
        self.press_and_move(from, to, steps).await;
        self.release(to).await;
    }

    /// The first half of [`Browser::drag`]: press at `from` and move to `to`, the button
    /// still held (so a test can wait for what the page shows mid-drag).
    pub async fn press_and_move(&mut self, from: (f64, f64), to: (f64, f64), steps: u32) {
        self.call("Input.dispatchMouseEvent", mouse("mouseMoved", from, 0)).await;
        self.call("Input.dispatchMouseEvent", mouse("mousePressed", from, 1)).await;
        for i in 1..=steps {
            let f = i as f64 / steps as f64;
            let p = (from.0 + (to.0 - from.0) * f, from.1 + (to.1 - from.1) * f);
            self.call("Input.dispatchMouseEvent", mouse("mouseMoved", p, 1)).await;
            tokio::time::sleep(Duration::from_millis(16)).await;
        }
    }

    /// With the button held at `at`, keep nudging the mouse by a pixel (as a hand does)
    /// until `js` is true, for at most `secs` seconds: on a loaded machine a drag's moves
    /// can all pass before the server has drawn a preview, and a still mouse ends the drag's
    /// grace period.
    pub async fn hold_until(&mut self, at: (f64, f64), js: &str, secs: u64, what: &str) {
        let deadline = Instant::now() + Duration::from_secs(secs);
        let mut k = 0u32;
        while self.eval(js).await != Value::Bool(true) {
            assert!(Instant::now() < deadline, "timed out waiting for {what}");
            let p = (at.0 + (k % 2) as f64, at.1);
            self.call("Input.dispatchMouseEvent", mouse("mouseMoved", p, 1)).await;
            k += 1;
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Let go of the mouse button at `at`.
    pub async fn release(&mut self, at: (f64, f64)) {
        self.call("Input.dispatchMouseEvent", mouse("mouseReleased", at, 0)).await;
    }

    /// A PNG of the page, written to `path` (the test's artefact) and returned decoded.
    pub async fn screenshot(&mut self, path: &Path) -> image::RgbImage {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"})).await;
        let png = base64::engine::general_purpose::STANDARD
            .decode(r["data"].as_str().expect("screenshot data"))
            .expect("base64");
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        std::fs::write(path, &png).expect("screenshot written");
        image::load_from_memory(&png).expect("a PNG").to_rgb8()
    }
}

/// A CDP mouse event of the left button.
fn mouse(kind: &str, (x, y): (f64, f64), buttons: u32) -> serde_json::Value {
    json!({"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons, "clickCount": 1})
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos())
}

/// Where screenshots go: `target/view-screenshots/`.
pub fn artefact(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/view-screenshots").join(name)
}
