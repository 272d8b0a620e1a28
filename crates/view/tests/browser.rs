//! The page in a real browser (headless Chromium over the DevTools protocol): frames arrive
//! and are drawn, a mouse drag moves the camera and changes the image, switching method and
//! culling stages changes the statistics. Screenshots land in `target/view-screenshots/`.
//!
//! Skipped, saying why, when Chromium is not installed (CI installs it).

mod common;

use common::cdp::{Browser, artefact, chromium};
use prism_view::protocol::Method;
use serde_json::Value;

/// Canvas statistics: [min, max] of the pixel sums, and a coarse 8x8 fingerprint.
const CANVAS: &str = r#"(() => {
  const c = document.getElementById('view');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let min = 765, max = 0;
  const cells = new Array(64).fill(0);
  for (let y = 0; y < c.height; y++) for (let x = 0; x < c.width; x++) {
    const i = 4 * (y * c.width + x), s = d[i] + d[i + 1] + d[i + 2];
    min = Math.min(min, s); max = Math.max(max, s);
    cells[Math.floor(8 * y / c.height) * 8 + Math.floor(8 * x / c.width)] += s;
  }
  return { min, max, cells, width: c.width, height: c.height };
})()"#;

/// Chromium, or `None` with the reason printed on a machine without it. Under CI (`CI` set,
/// as `.ci/run` runs) its absence is a failure: `.ci/run` installs it, and a browser test that
/// skips there would pass without testing anything.
fn browser_or_skip(test: &str) -> Option<std::path::PathBuf> {
    match chromium() {
        Ok(p) => Some(p),
        Err(why) if std::env::var("CI").is_ok_and(|v| !v.is_empty()) => {
            panic!("{test}: no browser under CI: {why}")
        }
        Err(why) => {
            eprintln!("{test}: skipped: {why}");
            None
        }
    }
}

/// Sum of the absolute differences of two fingerprints, relative to the first's total.
fn difference(a: &Value, b: &Value) -> f64 {
    let cells = |v: &Value| -> Vec<f64> {
        v["cells"].as_array().expect("cells").iter().map(|c| c.as_f64().unwrap_or(0.0)).collect()
    };
    let (a, b) = (cells(a), cells(b));
    let total: f64 = a.iter().sum::<f64>().max(1.0);
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f64>() / total
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cornell_draws_orbits_and_switches_method() {
    let Some(exe) = browser_or_skip("cornell_draws_orbits_and_switches_method") else { return };
    let viewer = common::viewer("cornell", Method::Path, 256, 256, 16);
    let mut b = Browser::open(&exe, &viewer.url, 1000, 800).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.spp >= 4", 60, "path-traced passes").await;
    let first = b.eval(CANVAS).await;
    assert_eq!((first["width"].as_u64(), first["height"].as_u64()), (Some(256), Some(256)));
    assert!(
        first["max"].as_f64() > Some(300.0) && first["min"].as_f64() < Some(100.0),
        "blank canvas: {first}"
    );
    b.screenshot(&artefact("cornell_path.png")).await;

    // Drag across the canvas (it sits at the page's top left): the camera orbits.
    let eye_before = b.eval("JSON.stringify(prism.header.camera.eye)").await;
    // Hold the button until a preview has been shown: on a loaded machine the drag's
    // moves can all pass before the server has drawn one.
    b.press_and_move((60.0, 128.0), (200.0, 100.0), 12).await;
    b.hold_until((200.0, 100.0), "prism.previews > 0", 60, "a preview while dragging").await;
    b.release((200.0, 100.0)).await;
    b.wait_for(
        &format!("JSON.stringify(prism.header.camera.eye) !== {eye_before} && !prism.header.preview && prism.header.stats.spp >= 2"),
        60,
        "a refined frame from the new camera",
    )
    .await;
    assert!(b.eval("prism.previews").await.as_u64() > Some(0), "no preview was shown while dragging");
    let shown = b.eval("document.getElementById('camera').textContent").await;
    assert!(
        shown.as_str().is_some_and(|t| t.contains("eye") && !t.contains(" 0.000    1.000    6.800")),
        "{shown}"
    );
    let moved = b.eval(CANVAS).await;
    let d = difference(&first, &moved);
    assert!(d > 0.05, "the image hardly changed after the drag ({d})");
    b.screenshot(&artefact("cornell_orbited.png")).await;

    // Switch to ray casting with the method selector: statistics follow.
    b.eval("(() => { const s = document.getElementById('method'); s.value = 'raycast'; s.dispatchEvent(new Event('change')); })()").await;
    b.wait_for("prism.header.method === 'raycast' && prism.header.stats.spp >= 1", 30, "a raycast frame")
        .await;
    let stats = b.eval("document.getElementById('stats').textContent").await;
    let text = stats.as_str().unwrap_or_default();
    assert!(text.contains("raycast") && text.contains("Mrays/s"), "{text}");
    // Raycast shoots no reflection rays; the path tracer did.
    assert_eq!(b.eval("prism.header.stats.rays.reflection").await, 0);
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
    b.screenshot(&artefact("cornell_raycast.png")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn city_culling_stages_show_in_the_statistics() {
    let Some(exe) = browser_or_skip("city_culling_stages_show_in_the_statistics") else { return };
    let viewer = common::viewer("city", Method::Raster, 640, 360, 1);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 800).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'raster'", 60, "a raster frame")
        .await;
    let canvas = b.eval(CANVAS).await;
    assert!(canvas["max"].as_f64() > Some(300.0), "blank canvas: {canvas}");
    // A short orbit: the raster frame follows the camera.
    let seq = b.eval("prism.header.seq").await;
    b.drag((300.0, 180.0), (260.0, 180.0), 4).await;
    b.wait_for(
        &format!("prism.header.seq > {seq} && prism.frames > 1"),
        30,
        "a raster frame after the orbit",
    )
    .await;
    let panned = b.eval(CANVAS).await;
    assert!(difference(&canvas, &panned) > 0.01, "the city did not move");
    let frustum_culled =
        b.eval("prism.header.stats.stages.find(s => s.name === 'frustum').objects_culled").await;
    assert!(frustum_culled.as_u64() > Some(100), "frustum culling removed {frustum_culled} objects");
    let table = b.eval("document.querySelector('#cullstats tr[data-stage=frustum]').textContent").await;
    assert!(table.as_str().is_some_and(|t| t.starts_with("frustum")), "{table}");
    b.screenshot(&artefact("city_conservative.png")).await;
    let submitted = b.eval("prism.header.stats.triangles_submitted").await.as_u64().unwrap_or(0);
    let world = b.eval("prism.header.stats.world_triangles").await.as_u64().unwrap_or(0);
    assert!(submitted < world / 2, "{submitted} of {world} triangles submitted with culling");

    // Every stage off with the checkboxes: everything is submitted, nothing culled.
    b.eval(
        "(() => { for (const c of ['pvs','portals','frustum','detail','hzb','backface']) { \
           const e = document.getElementById('cull_' + c); if (e.checked) { e.checked = false; e.dispatchEvent(new Event('change')); } } })()",
    )
    .await;
    b.wait_for("Object.values(prism.header.settings.cull).every(v => !v)", 30, "a frame without culling")
        .await;
    assert_eq!(b.eval("prism.header.stats.triangles_submitted").await.as_u64(), Some(world));
    assert_eq!(b.eval("prism.header.stats.stages.every(s => s.objects_culled === 0)").await, true);
    b.screenshot(&artefact("city_no_culling.png")).await;
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn volume_follows_a_dragged_transfer_function_point() {
    let Some(exe) = browser_or_skip("volume_follows_a_dragged_transfer_function_point") else { return };
    let viewer = common::ball_viewer(256, 256, None);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 900).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'volume'", 60, "a volume frame")
        .await;
    let before = b.eval(CANVAS).await;
    assert!(before["max"].as_f64() > Some(300.0), "blank canvas: {before}");
    assert_eq!(b.eval("document.getElementById('transfer').classList.contains('hidden')").await, false);
    // Drag the point at value 150 (opacity 0.6) to the bottom: opacity 0.
    let at = b
        .eval(
            "(() => { const r = document.getElementById('tf').getBoundingClientRect(); \
               const c = document.getElementById('tf'); \
               const p = prism.tf.opacity.find(p => p[0] === 150); \
               const [lo, hi] = prism.tf.range; \
               const x = 6 + (p[0] - lo) / (hi - lo) * (c.width - 12), y = 6 + (1 - p[1]) * (c.height - 22); \
               return [r.left + x * r.width / c.width, r.top + y * r.height / c.height, r.top + (c.height - 16) * r.height / c.height]; })()",
        )
        .await;
    let xy = |i: usize| at[i].as_f64().expect("a coordinate");
    b.drag((xy(0), xy(1)), (xy(0), xy(2)), 6).await;
    // The frame drawn with the page's final points (not one from the middle of the drag).
    b.wait_for(
        "prism.header.opacity && prism.header.opacity.length === prism.tf.opacity.length && \
         prism.header.opacity.every((p, i) => Math.abs(p[0] - prism.tf.opacity[i][0]) < 1e-3 \
           && Math.abs(p[1] - prism.tf.opacity[i][1]) < 1e-3)",
        30,
        "a frame with the edited transfer function",
    )
    .await;
    assert_eq!(b.eval("prism.header.stats.transfer").await, "edited");
    let moved = b.eval("prism.tf.opacity.filter(p => p[1] < 0.05).length").await;
    assert!(
        moved.as_u64() >= Some(4),
        "the point did not move down: {}",
        b.eval("JSON.stringify(prism.tf.opacity)").await
    );
    let after = b.eval(CANVAS).await;
    // (Frames are deterministic, so any difference is the edit; a small ball in a black
    // frame changes a few percent of the total.)
    let d = difference(&before, &after);
    assert!(d > 0.01, "the volume hardly changed with its transfer function ({d})");
    b.screenshot(&artefact("volume_transfer.png")).await;
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn volume_colour_strip_and_saves() {
    let Some(exe) = browser_or_skip("volume_colour_strip_and_saves") else { return };
    let viewer = common::ball_viewer(256, 256, None);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 900).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'volume'", 60, "a volume frame")
        .await;
    let before = b.eval(CANVAS).await;
    // Click the colour strip under value 150 and pick pure green in the colour input.
    b.eval(
        "(() => { const c = document.getElementById('tf'), r = c.getBoundingClientRect(); \
           const [lo, hi] = prism.tf.range, x = 6 + (150 - lo) / (hi - lo) * (c.width - 12), y = c.height - 9; \
           c.dispatchEvent(new PointerEvent('pointerdown', { clientX: r.left + x * r.width / c.width, \
             clientY: r.top + y * r.height / c.height, bubbles: true })); \
           const i = document.getElementById('tf_color'); i.value = '#00ff00'; i.dispatchEvent(new Event('input')); })()",
    )
    .await;
    b.wait_for(
        "prism.header.colors && prism.header.colors.some(p => Math.abs(p[0] - 150) < 2 && p[1][1] === 1 && p[1][0] === 0)",
        30,
        "a frame with the green colour point",
    )
    .await;
    let after = b.eval(CANVAS).await;
    let d = difference(&before, &after);
    assert!(d > 0.01, "the volume hardly changed with its colour ({d})");
    b.screenshot(&artefact("volume_colour.png")).await;
    // The save buttons: the transfer function as a --tf file with the green point.
    b.eval("document.getElementById('save_transfer').click()").await;
    b.wait_for("prism.lastSaved && prism.lastSaved.what === 'transfer'", 30, "a saved transfer function")
        .await;
    let text = b.eval("prism.lastSaved.text").await;
    let tf = text.as_str().unwrap_or_default();
    assert!(tf.contains("[[points]]") && tf.contains("color = [0.0, 1.0, 0.0]"), "{tf}");
    b.eval("document.getElementById('save_camera').click()").await;
    b.wait_for("prism.lastSaved.what === 'camera'", 30, "a saved camera").await;
    assert!(b.eval("prism.lastSaved.text.includes('[camera]')").await == true);
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn radiosity_wireframe_and_god_camera_from_the_page() {
    let Some(exe) = browser_or_skip("radiosity_wireframe_and_god_camera_from_the_page") else { return };
    let viewer = common::viewer("cornell", Method::Raster, 256, 256, 1);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 900).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'raster'", 60, "a raster frame")
        .await;
    let main = b.eval(CANVAS).await;
    let click = |id: &str| format!("(() => {{ const e = document.getElementById('{id}'); e.click(); }})()");
    b.eval(&click("god")).await;
    b.wait_for("prism.header.settings.god && prism.header.stats.god", 30, "a god-camera frame").await;
    let god = b.eval(CANVAS).await;
    assert!(difference(&main, &god) > 0.05, "the god view looks like the main view");
    let legend = b.eval("document.getElementById('god_legend').textContent").await;
    assert!(legend.as_str().is_some_and(|t| t.contains("frustum") && t.contains("drawn")), "{legend}");
    b.screenshot(&artefact("cornell_god.png")).await;
    b.eval(&click("god")).await;

    b.eval("(() => { const s = document.getElementById('method'); s.value = 'radiosity'; s.dispatchEvent(new Event('change')); })()").await;
    b.wait_for("prism.header.stats.kind === 'radiosity'", 120, "a radiosity frame").await;
    assert_eq!(b.eval("document.getElementById('radiosity').classList.contains('hidden')").await, false);
    let solved = b.eval(CANVAS).await;
    b.eval(&click("wireframe")).await;
    b.wait_for(
        "prism.header.settings.wireframe && prism.header.stats.wireframe_lines > 0",
        30,
        "a wireframe frame",
    )
    .await;
    let wired = b.eval(CANVAS).await;
    assert!(difference(&solved, &wired) > 0.01, "the wireframe hardly changed the image");
    b.screenshot(&artefact("cornell_radiosity_wireframe.png")).await;
    // The step slider: the first shot only.
    b.eval("(() => { const s = document.getElementById('step'); s.value = 1; s.dispatchEvent(new Event('input')); })()").await;
    b.wait_for("prism.header.stats.step === 1", 30, "the first shot's frame").await;
    let text = b.eval("document.getElementById('stats').textContent").await;
    assert!(
        text.as_str().is_some_and(|t| t.contains("after 1 shots") && t.contains("energy shot")),
        "{text}"
    );
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn city_god_camera_shows_the_culled_blocks() {
    let Some(exe) = browser_or_skip("city_god_camera_shows_the_culled_blocks") else { return };
    let viewer = common::viewer("city", Method::Raster, 640, 360, 1);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 800).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'raster'", 60, "a raster frame")
        .await;
    b.eval("document.getElementById('god').click()").await;
    b.wait_for("prism.header.settings.god && prism.header.stats.god", 60, "a god-camera frame").await;
    // Frustum-culled blocks in red on the canvas.
    let red = b
        .eval(
            "(() => { const c = document.getElementById('view'); \
               const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0; \
               for (let i = 0; i < d.length; i += 4) if (d[i] > 150 && d[i + 1] < 0.45 * d[i] && d[i + 2] < 0.45 * d[i]) n++; \
               return n; })()",
        )
        .await;
    assert!(red.as_u64() > Some(1000), "{red} red pixels in the god view");
    let culled = b.eval("prism.header.stats.god.culled_by.frustum").await;
    assert!(culled.as_u64() > Some(100), "{culled}");
    b.screenshot(&artefact("city_god.png")).await;
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn volume_isosurface_slider_and_clip_sliders() {
    let Some(exe) = browser_or_skip("volume_isosurface_slider_and_clip_sliders") else { return };
    let viewer = common::ball_viewer(192, 192, None);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 900).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'volume'", 60, "a volume frame")
        .await;
    let set = |id: &str, v: f64, ev: &str| {
        format!(
            "(() => {{ const e = document.getElementById('{id}'); e.value = {v}; e.dispatchEvent(new Event('{ev}')); }})()"
        )
    };
    b.eval(&set("method", 0.0, "change").replace("e.value = 0", "e.value = 'iso'")).await;
    b.wait_for("prism.header.stats.kind === 'iso'", 30, "an isosurface frame").await;
    assert_eq!(b.eval("document.getElementById('iso_row').classList.contains('hidden')").await, false);
    let mid = b.eval(CANVAS).await;
    b.eval(&set("iso", 200.0, "input")).await;
    b.wait_for("Math.abs(prism.header.stats.level - 200) < 0.5", 30, "the isosurface at 200").await;
    let small = b.eval(CANVAS).await;
    assert!(difference(&mid, &small) > 0.05, "the isosurface level hardly changed the frame");
    b.eval(&set("clip_x1", 0.5, "input")).await;
    b.wait_for("prism.header.settings.clip[1] === 0.5", 30, "a clipped frame").await;
    let clipped = b.eval(CANVAS).await;
    assert!(difference(&small, &clipped) > 0.01, "the clip box hardly changed the frame");
    b.screenshot(&artefact("volume_iso_clipped.png")).await;
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cells_and_traversal_cost_from_the_page() {
    let Some(exe) = browser_or_skip("cells_and_traversal_cost_from_the_page") else { return };
    let viewer = common::viewer("rooms", Method::Raster, 256, 144, 1);
    let mut b = Browser::open(&exe, &viewer.url, 1100, 800).await;
    b.wait_for("window.prism && prism.header && prism.header.stats.kind === 'raster'", 60, "a raster frame")
        .await;
    let plain = b.eval(CANVAS).await;
    b.eval("(() => { const e = document.getElementById('cells'); e.value = 4; e.dispatchEvent(new Event('change')); })()")
        .await;
    b.wait_for("prism.header.stats.cells && prism.header.stats.cells.depth === 4", 30, "a frame with cells")
        .await;
    assert!(difference(&plain, &b.eval(CANVAS).await) > 0.005, "the cells changed nothing");
    b.eval("(() => { const s = document.getElementById('method'); s.value = 'cost'; s.dispatchEvent(new Event('change')); })()").await;
    b.wait_for("prism.header.stats.kind === 'cost'", 60, "a traversal-cost frame").await;
    let text = b.eval("document.getElementById('stats').textContent").await;
    assert!(text.as_str().is_some_and(|t| t.contains("node tests, mean")), "{text}");
    b.screenshot(&artefact("rooms_cost.png")).await;
    // The structure selector: the grid's and the BSP tree's cells, each named in the stats.
    for (name, row) in [("grid", "grid resolution"), ("bsp", "BSP planes drawn")] {
        b.eval(&format!("(() => {{ const s = document.getElementById('structure'); s.value = '{name}'; s.dispatchEvent(new Event('change')); }})()")).await;
        b.wait_for(
            &format!("prism.header.stats.cells && prism.header.stats.cells.structure === '{name}'"),
            60,
            name,
        )
        .await;
        let text = b.eval("document.getElementById('stats').textContent").await;
        assert!(text.as_str().is_some_and(|t| t.contains(row)), "{name}: {text}");
        b.screenshot(&artefact(&format!("rooms_cost_{name}.png"))).await;
    }
    assert!(b.eval("prism.errors.length").await == 0, "{}", b.eval("prism.errors").await);
}
