//! The bidirectional methods in the viewer: bdpt accumulates passes like the path tracer;
//! sppm's last pass is exactly the image `prism render --method sppm --spp N` makes.

mod common;

use common::ws::{connect, next_frame, send};
use prism_view::protocol::{Format, Method};
use serde_json::json;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bdpt_accumulates_and_sppm_ends_on_the_renderers_image() {
    let (w, h) = (40u32, 32u32);
    let viewer = common::viewer("cornell", Method::Bdpt, w, h, 3);
    let mut s = connect(&viewer.ws_url()).await;
    let (head, _) = next_frame(&mut s, |h| h["method"] == "bdpt" && h["stats"]["spp"] == 3).await;
    assert!(head["stats"]["rays"]["shadow"].as_u64() > Some(0), "{head}");

    send(&mut s, &json!({"type": "settings", "method": "sppm", "spp": 4, "format": "png"})).await;
    let (head, two) = next_frame(&mut s, |h| h["method"] == "sppm" && h["stats"]["spp"] == 2).await;
    assert_eq!(head["stats"]["target_spp"], 4);
    let (head, four) = next_frame(&mut s, |h| h["method"] == "sppm" && h["stats"]["spp"] == 4).await;
    assert_ne!(two.as_raw(), four.as_raw(), "more iterations changed nothing");

    // The renderer itself, 4 SPPM iterations from the same camera.
    let world = common::world("cornell");
    let pose: prism_view::protocol::CameraPose =
        serde_json::from_value(head["camera"].clone()).expect("a pose");
    let mut scene = world.scene.clone();
    scene.camera = prism_view::camera::camera_at(&scene.camera, &pose, w, h).expect("a camera");
    let r = prism_trace::Renderer::new(&scene, prism_trace::AccelKind::Bvh);
    let opts = prism_trace::RendererOptions {
        method: prism_trace::Method::Sppm,
        render: prism_trace::RenderOptions {
            spp: 4,
            total_spp: 4,
            filter: scene.settings.filter,
            ..Default::default()
        },
        path: prism_trace::path::PathOptions { max_depth: scene.settings.max_depth, ..Default::default() },
        media_steps: 32,
        ..Default::default()
    };
    let out = r.render(&opts, &std::sync::atomic::AtomicBool::new(false), &|_| {});
    let png =
        prism_view::encode::encode(&out.film.resolve(), &Default::default(), Format::Png, 100).expect("png");
    let want = image::load_from_memory(&png).expect("decodes").to_rgb8();
    let differ = want.pixels().zip(four.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} pixels differ from the renderer's 4-iteration SPPM image");
}
