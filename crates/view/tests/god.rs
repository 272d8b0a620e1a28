//! The god camera over a real socket, on the city and on the rooms: its picture differs from
//! the main view, shows frustum-culled objects in the frustum colour, and its counts by
//! stage are the main frame's own culling statistics.

mod common;

use common::ws::{connect, differing, next_frame, send};
use prism_view::protocol::Method;
use serde_json::{Value, json};

/// Pixels whose strongest channel is `c`'s strongest, by most of the margin `c` has over its
/// next channel after the sRGB curve (lighting scales all channels alike): grey never counts.
fn hued(img: &image::RgbImage, c: [f32; 3]) -> usize {
    let top = (0..3).max_by(|&a, &b| c[a].total_cmp(&c[b])).unwrap_or(0);
    let next_c = (0..3).filter(|&k| k != top).map(|k| c[k]).fold(1e-3, f32::max);
    let margin = 0.8 * (c[top] / next_c).powf(1.0 / 2.2);
    img.pixels()
        .filter(|p| {
            let mut v = p.0.map(|x| x as f32);
            let strongest = v[top];
            v[top] = 0.0;
            let next = v.iter().cloned().fold(0.0, f32::max);
            strongest > 40.0 && strongest > margin * next
        })
        .count()
}

fn stage<'a>(stats: &'a Value, name: &str) -> &'a Value {
    stats["stages"].as_array().and_then(|s| s.iter().find(|s| s["name"] == name)).expect("the stage")
}

async fn check(world: &str, coloured: &[&str], views: u64) {
    let viewer = common::viewer(world, Method::Raster, 192, 108, 1);
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "format": "png"})).await;
    let (_, main) = next_frame(&mut s, |h| h["format"] == "png").await;
    send(&mut s, &json!({"type": "settings", "god": true})).await;
    let (head, god) = next_frame(&mut s, |h| h["settings"]["god"] == true).await;
    // A test artefact to look at.
    let out = common::cdp::artefact(&format!("god_{world}.png"));
    if let Some(dir) = out.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let _ = god.save(out);
    let st = &head["stats"];
    let g = &st["god"];
    assert_eq!(st["views"], views, "{world}: {st}");
    assert!(differing(&main, &god) > (192 * 108) / 4, "{world}: the god view looks like the main view");
    // The counts by stage add up to what was not drawn.
    let culled: u64 = ["pvs", "portals", "frustum", "detail", "hzb"]
        .iter()
        .map(|n| g["culled_by"][n].as_u64().unwrap_or(0))
        .sum();
    if st["views"] == 1 {
        assert_eq!(g["drawn"], st["objects_drawn"], "{world}: {g}");
    }
    assert_eq!(culled + g["drawn"].as_u64().unwrap_or(0), g["objects"].as_u64().unwrap_or(0), "{world}: {g}");
    for name in coloured {
        assert!(g["culled_by"][name].as_u64() > Some(0), "{world}: nothing culled by {name}: {g}");
        let c: Vec<f32> = g["colours"][name]
            .as_array()
            .expect("a colour")
            .iter()
            .map(|v| v.as_f64().unwrap_or(0.0) as f32)
            .collect();
        let n = hued(&god, [c[0], c[1], c[2]]);
        assert!(n > 100, "{world}: {n} pixels in {name}'s colour in the god view");
        let before = hued(&main, [c[0], c[1], c[2]]);
        assert!(
            n > 2 * before,
            "{world}: {n} pixels of {name}'s colour in the god view, {before} in the main view"
        );
    }
    if st["views"] == 1 {
        // Each stage's count is what it removes after the stages before it: the main view
        // with the z-pyramid off culls the god view's frustum count by frustum, and draws
        // the z-pyramid's count more than with it on.
        let cull = json!({"portals": true, "frustum": true, "backface": true});
        send(&mut s, &json!({"type": "settings", "god": false, "cull": cull})).await;
        let (h, _) =
            next_frame(&mut s, |h| h["settings"]["god"] == false && h["settings"]["cull"]["hzb"] == false)
                .await;
        let st = &h["stats"];
        assert_eq!(g["culled_by"]["frustum"], stage(st, "frustum")["objects_culled"], "{world}: {g}");
        let more = st["objects_drawn"].as_u64().unwrap_or(0) - g["drawn"].as_u64().unwrap_or(0);
        assert_eq!(g["culled_by"]["hzb"].as_u64(), Some(more), "{world}: {g}");
        send(&mut s, &json!({"type": "settings", "god": true, "cull": {"portals": true, "frustum": true, "hzb": true, "backface": true}})).await;
        next_frame(&mut s, |h| h["settings"]["god"] == true && h["settings"]["cull"]["hzb"] == true).await;
    }
    // The god camera is not the main one, and follows it.
    assert_ne!(g["camera"]["eye"], head["camera"]["eye"]);
    let eye = g["camera"]["eye"].clone();
    let p = &head["camera"];
    let moved = json!({"type": "camera", "eye": [p["eye"][0].as_f64().unwrap_or(0.0) + 1.0, p["eye"][1], p["eye"][2]],
                       "target": p["target"], "up": p["up"]});
    send(&mut s, &moved).await;
    let (head, _) = next_frame(&mut s, |h| h["stats"]["god"]["camera"]["eye"] != eye).await;
    assert_eq!(head["settings"]["god"], true);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_god_camera_colours_the_city_by_culling_stage() {
    check("city", &["frustum"], 1).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_god_camera_colours_the_rooms_by_culling_stage() {
    // (Its first camera sees a mirror: two views.)
    check("rooms", &["portals"], 2).await;
}

/// The object hierarchy's cells over the city: more boxes one level down, in their colour.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hierarchy_cells_are_drawn_to_the_chosen_depth() {
    let viewer = common::viewer("city", Method::Raster, 192, 108, 1);
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "format": "png"})).await;
    let (_, plain) = next_frame(&mut s, |h| h["format"] == "png").await;
    let green = [0.3, 1.0, 0.2];
    let mut last = (0, 0);
    for depth in [2u64, 5] {
        send(&mut s, &json!({"type": "settings", "cells": depth})).await;
        let (h, img) = next_frame(&mut s, |h| h["settings"]["cells"] == depth).await;
        let boxes = h["stats"]["cells"]["boxes"].as_u64().unwrap_or(0);
        let n = hued(&img, green);
        assert!(boxes > last.0 && n > last.1, "depth {depth}: {boxes} boxes, {n} pixels after {last:?}");
        assert!(differing(&plain, &img) > 0);
        last = (boxes, n);
    }
    assert!(hued(&plain, green) < last.1 / 4, "the city is as green without cells");
}

/// Traversal cost in false colour on the city: the walk tests far fewer boxes than there are
/// triangles, the frame spans the scale (some pixel at its red end, many colours), and moving
/// to look at the sky makes it cheaper.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn traversal_cost_is_false_colour_that_follows_the_view() {
    let viewer = common::viewer("city", Method::Cost, 160, 90, 1);
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "format": "png"})).await;
    let (h, img) = next_frame(&mut s, |h| h["stats"]["kind"] == "cost" && h["format"] == "png").await;
    let st = &h["stats"];
    let (mean, most) =
        (st["mean_node_tests"].as_f64().unwrap_or(0.0), st["max_node_tests"].as_f64().unwrap_or(0.0));
    let tris = st["triangles"].as_f64().unwrap_or(0.0);
    assert!(tris > 1e6 && mean > 10.0 && mean < tris / 1000.0 && most > mean, "{st}");
    let red = img.pixels().filter(|p| p.0[0] > 240 && p.0[1] < 90 && p.0[2] < 40).count();
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(red > 0 && colours.len() > 20, "{red} red pixels, {} colours", colours.len());
    // Looking up at the sky: most rays leave the boxes at once.
    let p = &h["camera"];
    let up = json!({"type": "camera", "eye": p["eye"], "target": [p["eye"][0], 1000.0, p["eye"][2].as_f64().unwrap_or(0.0) + 1.0], "up": [0.0, 0.0, 1.0]});
    send(&mut s, &up).await;
    let (h2, _) = next_frame(&mut s, |h| h["camera"]["target"][1] == 1000.0).await;
    let sky = h2["stats"]["mean_node_tests"].as_f64().unwrap_or(f64::MAX);
    assert!(sky < 0.7 * mean, "the sky costs {sky} tests a pixel, the street {mean}");
    // The BVH's boxes three levels down over it: four of them (the tree is full that far).
    send(&mut s, &json!({"type": "settings", "cells": 3})).await;
    let (h3, boxed) =
        next_frame(&mut s, |h| h["settings"]["cells"] == 3 && h["stats"]["kind"] == "cost").await;
    assert_eq!(h3["stats"]["cells"]["boxes"], 4, "{}", h3["stats"]);
    send(&mut s, &json!({"type": "settings", "cells": 0})).await;
    let (_, bare) = next_frame(&mut s, |h| h["settings"]["cells"] == 0 && h["stats"]["kind"] == "cost").await;
    assert!(differing(&bare, &boxed) > 50, "the boxes changed {} pixels", differing(&bare, &boxed));
}

/// Radiosity on the 1.27M-triangle city is refused with a status line (it would take hours),
/// and the viewer goes on serving the rasterizer.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn radiosity_on_the_city_is_refused_and_the_viewer_goes_on() {
    let viewer = common::viewer("city", Method::Raster, 96, 54, 1);
    let mut s = connect(&viewer.ws_url()).await;
    next_frame(&mut s, |h| h["method"] == "raster").await;
    send(&mut s, &json!({"type": "settings", "method": "radiosity"})).await;
    let (h, _) = common::ws::next_binary(&mut s, "status", |h| {
        h["message"].as_str().is_some_and(|m| m.starts_with("radiosity failed"))
    })
    .await;
    let m = h["message"].as_str().unwrap_or_default();
    assert!(m.contains("more than the viewer solves") && !m.contains('\n'), "{m}");
    send(&mut s, &json!({"type": "settings", "method": "raster", "width": 80})).await;
    let (h, _) = next_frame(&mut s, |h| h["method"] == "raster" && h["width"] == 80).await;
    assert!(h["stats"]["objects_drawn"].as_u64() > Some(0), "{h}");
}

/// A slow raster frame (the whole city, no culling) in flight for a camera the user stopped
/// at is stopped by the next camera: its frame is never sent, the next camera's is.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_raster_frame_in_flight_stops_when_the_camera_moves() {
    let viewer = common::viewer("city", Method::Raster, 1280, 720, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let none = json!({"pvs": false, "portals": false, "frustum": false, "detail": false, "hzb": false, "backface": false});
    send(&mut s, &json!({"type": "settings", "cull": none})).await;
    let (h, _) = next_frame(&mut s, |h| h["settings"]["cull"]["frustum"] == false).await;
    let slow = h["render_ms"].as_f64().unwrap_or(0.0);
    assert!(slow > 60.0, "a frame without culling took only {slow} ms: no time to stop one");
    let pose = |x: f64| json!({"type": "camera", "eye": [x, 30.0, 0.0], "target": [300.0, 1.7, 300.0], "up": [0.0, 1.0, 0.0]});
    send(&mut s, &pose(1.0)).await;
    // Well inside the first frame, the second camera.
    tokio::time::sleep(std::time::Duration::from_millis((slow / 4.0) as u64)).await;
    send(&mut s, &pose(2.0)).await;
    let (h, _) = next_frame(&mut s, |h| h["camera"]["eye"][1] == 30.0).await;
    assert_eq!(h["camera"]["eye"][0], 2.0, "the frame in flight for the first camera was sent");
}

/// The cost view draws the cells of the structure chosen: the BVH it traverses, a kd-tree,
/// an octree, a uniform grid or the BSP tree over the same triangles, each a different set of
/// lines over the same colours.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cost_view_draws_the_cells_of_every_structure() {
    let viewer = common::viewer("cornell", Method::Cost, 128, 128, 1);
    let mut s = connect(&viewer.ws_url()).await;
    send(&mut s, &json!({"type": "settings", "format": "png", "cells": 3})).await;
    let mut images = Vec::new();
    for name in ["bvh", "kdtree", "octree", "grid", "bsp"] {
        send(&mut s, &json!({"type": "settings", "structure": name})).await;
        let (h, img) = next_frame(&mut s, |h| {
            h["format"] == "png" && h["settings"]["cells"] == 3 && h["stats"]["cells"]["structure"] == name
        })
        .await;
        let boxes = h["stats"]["cells"]["boxes"].as_u64().unwrap_or(0);
        assert!(boxes >= 2, "{name}: {}", h["stats"]);
        let cells = &h["stats"]["cells"];
        match name {
            "grid" => assert!(cells["resolution"].as_array().is_some_and(|r| r.len() == 3), "{cells}"),
            "bsp" => assert!(cells["planes"].as_u64().is_some_and(|n| n >= 1), "{cells}"),
            _ => {}
        }
        images.push((name, boxes, img));
    }
    for i in 0..images.len() {
        for j in i + 1..images.len() {
            let d = differing(&images[i].2, &images[j].2);
            assert!(d > 20, "{} and {} cells differ in {d} pixels", images[i].0, images[j].0);
        }
    }
    send(&mut s, &json!({"type": "settings", "structure": "quadtree"})).await;
    let e = common::ws::next_text(&mut s).await;
    assert!(
        e["type"] == "error" && e["message"].as_str().is_some_and(|m| m.contains("unknown variant")),
        "{e}"
    );
}
