//! Radiosity in the viewer, over a real socket: the solved Cornell box drawn by the
//! rasterizer matches `prism radiosity`'s own display of the same solution from the same
//! camera; the wireframe, the shot-by-shot steps, flat shading and adaptive rounds each
//! change the frame the way they should.

mod common;

use common::ws::{connect, differing, mean, next_frame, next_text, send};
use prism_radiosity::display::{Display, DisplayOptions, Shading};
use prism_radiosity::output::coloured_mesh;
use prism_view::protocol::{Format, Method};
use serde_json::json;

/// Pixels in the patch wireframe's orange.
fn orange(img: &image::RgbImage) -> usize {
    img.pixels().filter(|p| p.0[0] > 200 && (100..200).contains(&p.0[1]) && p.0[2] < 90).count()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_solved_cornell_box_is_walked_through_with_its_wireframe_and_steps() {
    let (w, h) = (96u32, 96u32);
    let viewer = common::viewer("cornell", Method::Radiosity, w, h, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let hello = next_text(&mut s).await;
    assert!(hello["methods"].as_array().is_some_and(|m| m.contains(&json!("radiosity"))), "{hello}");
    send(&mut s, &json!({"type": "settings", "format": "png"})).await;
    let (head, solution) =
        next_frame(&mut s, |h| h["stats"]["kind"] == "radiosity" && h["format"] == "png").await;
    let st = &head["stats"];
    assert!(st["elements"].as_u64() > Some(1000) && st["patches"].as_u64() > Some(100), "{st}");
    let e = &st["energy"];
    let shares: f64 = ["absorbed", "unshot", "lost"].iter().map(|k| e[k].as_f64().unwrap_or(9.0)).sum();
    assert!((shares - 1.0).abs() < 0.05, "energy shares sum to {shares}: {e}");
    assert!(e["unshot"].as_f64() < Some(0.02), "{e}");

    // The same solution as `prism radiosity` makes it, shown by its own ray-cast display
    // (Gouraud, no specular) from the viewer's camera: the rasterized mesh agrees.
    let world = common::world("cornell");
    let pose: prism_view::protocol::CameraPose =
        serde_json::from_value(head["camera"].clone()).expect("a pose");
    let camera = prism_view::camera::camera_at(&world.scene.camera, &pose, w, h).expect("a camera");
    let solved = prism_radiosity::pipeline::solve_scene(
        &world.scene,
        &prism_view::radiosity::solve_config(0),
        &mut prism_radiosity::pipeline::quiet,
    )
    .expect("solved");
    let sol = &solved.solution;
    assert_eq!(st["elements"].as_u64(), Some(sol.stats.elements as u64));
    let mesh = coloured_mesh(&solved.hierarchy, &sol.discrete, &sol.radiosity);
    let opts = DisplayOptions { shading: Shading::Gouraud, spp: 4, specular: false, ..Default::default() };
    let want = Display::new(&world.scene, &mesh, &opts).render(&camera);
    let tone = prism_core::tonemap::ToneSettings::default();
    let png = prism_view::encode::encode(&want, &tone, Format::Png, 100).expect("encoded");
    let want = image::load_from_memory(&png).expect("decodes").to_rgb8();
    let mad =
        solution.as_raw().iter().zip(want.as_raw()).map(|(&a, &b)| (a as f64 - b as f64).abs()).sum::<f64>()
            / want.as_raw().len() as f64;
    assert!(mad < 4.0, "mean absolute difference {mad:.2} / 255 from the radiosity display");
    assert!((mean(&solution) / mean(&want) - 1.0).abs() < 0.03, "{} vs {}", mean(&solution), mean(&want));
    assert!(mean(&solution) > 40.0, "a dark solution: {}", mean(&solution));

    // The wireframe: element and patch edges over the same image.
    send(&mut s, &json!({"type": "settings", "wireframe": true})).await;
    let (head, wired) = next_frame(&mut s, |h| h["settings"]["wireframe"] == true).await;
    assert!(head["stats"]["wireframe_lines"].as_u64() > Some(1000), "{}", head["stats"]);
    let n = (w * h) as usize;
    assert!(
        differing(&solution, &wired) > n / 10,
        "the wireframe changed {} pixels",
        differing(&solution, &wired)
    );
    assert!(orange(&wired) > 100 && orange(&solution) < 10, "patch edges: {} orange pixels", orange(&wired));

    // Shot by shot: after the first shot only one patch of the light has shot.
    let steps = head["stats"]["steps"].as_array().expect("steps").len();
    assert!(steps >= 8, "{} snapshots", steps);
    send(&mut s, &json!({"type": "settings", "wireframe": false, "step": 1})).await;
    let (head, first) =
        next_frame(&mut s, |h| h["stats"]["step"] == 1 && h["settings"]["wireframe"] == false).await;
    assert_eq!(head["stats"]["step_shots"], 1);
    assert!(head["stats"]["step_shot_fraction"].as_f64() < Some(0.5), "{}", head["stats"]);
    assert!(mean(&first) < 0.8 * mean(&solution), "{} vs {}", mean(&first), mean(&solution));
    // Past the last snapshot: the solution again.
    send(&mut s, &json!({"type": "settings", "step": 64})).await;
    let (_, back) = next_frame(&mut s, |h| h["settings"]["step"] == 64).await;
    assert_eq!(differing(&back, &solution), 0);

    // Flat shading shows each element's own value.
    send(&mut s, &json!({"type": "settings", "step": 0, "shading": "flat"})).await;
    let (_, flat) =
        next_frame(&mut s, |h| h["settings"]["shading"] == "flat" && h["settings"]["step"] == 0).await;
    assert!(
        differing(&flat, &solution) > n / 20,
        "flat shading changed {} pixels",
        differing(&flat, &solution)
    );

    // An adaptive round splits elements where neighbours differ, and solves again.
    let elements = st["elements"].as_u64().unwrap_or(0);
    send(&mut s, &json!({"type": "settings", "refine": 1, "shading": "gouraud"})).await;
    let (head, _) =
        next_frame(&mut s, |h| h["stats"]["kind"] == "radiosity" && h["stats"]["refine"] == 1).await;
    let st = &head["stats"];
    assert!(st["elements"].as_u64() > Some(elements), "{elements} -> {}", st["elements"]);
    assert!(st["refined"][0].as_u64() > Some(0), "{st}");

    // Malformed radiosity settings are refused, and nothing changes.
    for bad in [
        json!({"type": "settings", "refine": 9}),
        json!({"type": "settings", "step": -1}),
        json!({"type": "settings", "wireframe": 3}),
    ] {
        send(&mut s, &bad).await;
        assert_eq!(next_text(&mut s).await["type"], "error", "{bad}");
    }
}

/// The solve runs off the render thread: while it goes on, frames of the partly solved mesh
/// come with its progress and follow the camera, before the solution. Patch and element
/// sizes are settings: larger ones solve again with fewer elements.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_camera_moves_while_radiosity_solves_and_sizes_are_settings() {
    let viewer = common::viewer("cornell", Method::Radiosity, 64, 64, 1);
    let mut s = connect(&viewer.ws_url()).await;
    let (h, _) = next_frame(&mut s, |h| h["stats"]["kind"] == "radiosity_solving").await;
    assert!(h["stats"]["unshot"].as_f64() <= Some(1.0), "{h}");
    let pose =
        json!({"type": "camera", "eye": [0.5, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]});
    send(&mut s, &pose).await;
    let (h, _) = next_frame(&mut s, |h| h["camera"]["eye"][0] == 0.5).await;
    assert_eq!(h["stats"]["kind"], "radiosity_solving", "the camera waited for the solve: {h}");
    // Frames with more shots and less energy unshot, until the solution.
    let mut seen: Vec<(u64, f64)> = Vec::new();
    let solution = loop {
        let (h, _) =
            next_frame(&mut s, |h| h["stats"]["kind"].as_str().is_some_and(|k| k.starts_with("radiosity")))
                .await;
        if h["stats"]["kind"] == "radiosity" {
            break h;
        }
        if h["stats"]["mesh_shots"].as_u64().is_some() {
            seen.push((
                h["stats"]["shots"].as_u64().unwrap_or(0),
                h["stats"]["unshot"].as_f64().unwrap_or(9.0),
            ));
        }
    };
    assert!(seen.len() >= 2, "too few frames of the partly solved mesh: {seen:?}");
    assert!(seen.windows(2).all(|w| w[1].0 >= w[0].0), "shots went back: {seen:?}");
    assert!(seen[seen.len() - 1].1 < seen[0].1, "the energy unshot did not fall: {seen:?}");
    let st = &solution["stats"];
    let (patch, element, elements) = (
        st["patch_size"].as_f64().expect("a patch size"),
        st["element_size"].as_f64().expect("an element size"),
        st["elements"].as_u64().expect("elements"),
    );
    send(&mut s, &json!({"type": "settings", "patch_size": 2.0 * patch, "element_size": 2.0 * element}))
        .await;
    let (h, _) = next_frame(&mut s, |h| {
        h["stats"]["kind"] == "radiosity"
            && h["stats"]["patch_size"].as_f64() == Some((2.0 * patch) as f32 as f64)
    })
    .await;
    let (e2, el2) = (h["stats"]["elements"].as_u64().unwrap_or(0), h["stats"]["element_size"].as_f64());
    assert_eq!(el2, Some((2.0 * element) as f32 as f64), "{h}");
    // Elements twice as long each way: about a quarter as many.
    assert!(
        e2 * 3 < elements && e2 * 6 > elements,
        "{e2} elements at twice the sizes, {elements} at the defaults"
    );
}
