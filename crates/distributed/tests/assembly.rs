//! Image-parallel rendering without MPI: the tiles of a frame dealt out to pretend ranks,
//! each share rendered alone, sent through the wire format and assembled in tile order,
//! give exactly (bit for bit) the film of one whole-frame render, for every tiled method,
//! light-tracing splats included.

use prism_distributed::assemble::{add_splat_sums, assemble};
use prism_distributed::wire::{decode_tiles, encode_tiles};
use prism_trace::tiles::{TileSelection, tile_origins};
use prism_trace::{AccelKind, Method, RenderOptions, Renderer, RendererOptions};
use std::sync::atomic::AtomicBool;

fn opts(method: Method) -> RendererOptions {
    RendererOptions {
        method,
        render: RenderOptions { spp: 4, seed: 7, tile: 8, ..Default::default() },
        ..Default::default()
    }
}

/// The frame's tiles dealt to `ranks` shares unevenly (as a dynamic queue might), each
/// rendered apart, and put back together.
fn split_render(r: &Renderer, o: &RendererOptions, ranks: usize) -> prism_core::Film {
    let cam = &r.scene.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let total = tile_origins(w, h, o.render.tile).len();
    let cancel = AtomicBool::new(false);
    let mut tiles = Vec::new();
    let mut splats: Option<Vec<u64>> = None;
    for k in 0..ranks {
        // Rank k gets every tile whose index squared falls in its residue class.
        let mine: Vec<usize> = (0..total).filter(|i| (i * i + i / 3) % ranks == k).collect();
        let sel = TileSelection::new(mine);
        r.render_selected(o, Some(&sel), &cancel, &|_| {});
        let (films, raw) = sel.take();
        let mut bytes = Vec::new();
        encode_tiles(&films, &mut bytes);
        tiles.extend(decode_tiles(&bytes, (w, h), o.render.filter).expect("decodes"));
        if let Some(raw) = raw {
            match splats.as_mut() {
                Some(acc) => add_splat_sums(acc, &raw),
                None => splats = Some(raw),
            }
        }
    }
    let out = assemble((w, h), o.render.filter, tiles, total, splats.as_deref().map(|s| (s, o.render.spp)));
    assert!(out.complete);
    out.film
}

#[test]
fn split_renders_equal_the_whole_frame_bit_for_bit() {
    let mut scene = prism_scene::builtin::builtin("cornell").expect("built-in scene");
    (scene.camera.width, scene.camera.height) = (36, 28);
    let r = Renderer::new(&scene, AccelKind::Bvh);
    for method in [Method::Raycast, Method::Whitted, Method::Path, Method::Bdpt] {
        let o = opts(method);
        let whole = r.render(&o, &AtomicBool::new(false), &|_| {});
        for ranks in [1, 2, 3] {
            let film = split_render(&r, &o, ranks);
            assert!(film == whole.film, "{method:?} over {ranks} ranks differs from one process");
            if method == Method::Bdpt {
                assert!(film.splats().1 > 0, "bdpt splatted nothing");
            }
        }
    }
    // The wavefront core goes through the same tile loop: its tiles split over ranks too.
    let o = RendererOptions { wavefront: true, ..opts(Method::Path) };
    assert_eq!(r.wavefront_fallback(&o.render), None);
    let whole = r.render(&o, &AtomicBool::new(false), &|_| {});
    for ranks in [2, 3] {
        assert!(
            split_render(&r, &o, ranks) == whole.film,
            "wavefront over {ranks} ranks differs from one process"
        );
    }
}

/// A truncated or out-of-image tile message is an error, not a panic.
#[test]
fn bad_tile_messages_are_refused() {
    let mut scene = prism_scene::builtin::builtin("cornell").expect("built-in scene");
    (scene.camera.width, scene.camera.height) = (16, 16);
    let r = Renderer::new(&scene, AccelKind::Bvh);
    let sel = TileSelection::new(vec![0]);
    let o = opts(Method::Raycast);
    r.render_selected(&o, Some(&sel), &AtomicBool::new(false), &|_| {});
    let mut bytes = Vec::new();
    encode_tiles(&sel.take().0, &mut bytes);
    let filter = o.render.filter;
    assert!(decode_tiles(&bytes, (16, 16), filter).is_ok());
    assert!(decode_tiles(&bytes[..bytes.len() - 3], (16, 16), filter).is_err());
    assert!(decode_tiles(&bytes, (8, 8), filter).is_err());
}
