//! The culling stages of section 12 on the built-in worlds: conservative stages change no
//! pixel, the sampled PVS rarely does, the city at street level draws a small fraction of
//! itself, portals reach only rooms seen through portals, the mirror shows the room, and
//! hierarchical frustum culling is exactly the flat test.

use glam::Vec3;
use prism_core::{Camera, CameraKind, HdrImage};
use prism_raster::cull::portals::reflect;
use prism_raster::cull::{self, Backface, CullOptions, CullStats, Culler, frustum};
use prism_raster::worlds::{self, CityConfig, ModelConfig, World};
use prism_raster::{DebugView, RasterOptions, render, render_objects};
use std::time::Instant;

const W: u32 = 192;
const H: u32 = 108;

fn small_city() -> World {
    worlds::city(&CityConfig { blocks: 5, ..Default::default() })
}

fn small_model() -> World {
    worlds::model(&ModelConfig {
        segments: 768,
        sides: 32,
        pieces: 24,
        spheres: 12,
        sphere_slices: 32,
        frames: 60,
    })
}

/// Every `step`th frame of the path at the test size.
fn cameras(c: &Culler, step: usize) -> Vec<(usize, Camera)> {
    c.world().path_at(W, H).into_iter().enumerate().step_by(step).collect()
}

fn differing(a: &HdrImage, b: &HdrImage) -> usize {
    a.pixels.iter().zip(&b.pixels).filter(|(p, q)| p != q).count()
}

fn draw(c: &mut Culler, cam: &Camera, cull: &CullOptions) -> (HdrImage, CullStats) {
    let (out, stats) = c.render(cam, &RasterOptions::default(), cull).unwrap();
    (out.image, stats)
}

fn stage(f: impl FnOnce(&mut CullOptions)) -> CullOptions {
    let mut o = CullOptions::NONE;
    f(&mut o);
    o
}

/// The conservative stages, alone and together.
fn conservative_configs() -> Vec<CullOptions> {
    vec![
        stage(|o| o.frustum = true),
        stage(|o| o.hzb = true),
        stage(|o| o.portals = true),
        stage(|o| o.backface = Some(Backface::ObjectSpace)),
        stage(|o| o.backface = Some(Backface::ScreenSpace)),
        stage(|o| o.detail = Some(0.0)),
        CullOptions { backface: Some(Backface::ScreenSpace), ..CullOptions::conservative() },
        CullOptions::conservative(),
    ]
}

/// Whether the unculled frame shows a back face at pixel `i` (seen from the camera or, in a
/// mirror, from the reflected camera). A closed mesh's front and back faces meet at equal
/// depth along its silhouette, and at a pixel centre within rounding of that edge the
/// z-buffer may keep either: there, and only there, backface culling may change a pixel (it
/// removes the tie, keeping the face the mesh really shows).
fn shows_back_face(c: &Culler, cam: &Camera, ids: &HdrImage, i: usize) -> bool {
    let id = ids.pixels[i].x;
    if id <= 0.0 {
        return false;
    }
    let [a, b, cc] = c.scene().positions(id as usize - 1).map(|p| p.as_dvec3());
    let n = (b - a).cross(cc - a);
    let mut eyes = vec![cam.position().as_dvec3()];
    for m in &c.world().mirrors {
        let (mn, md) = m.plane();
        eyes.push(reflect(cam, mn, md).position().as_dvec3());
    }
    eyes.iter().any(|&e| n.dot(e - a) < 0.0)
}

#[test]
fn conservative_culling_draws_the_same_image_as_no_culling() {
    for world in [small_city(), worlds::rooms(60), small_model()] {
        let name = world.name.clone();
        let mut c = Culler::new(world);
        let mut culled = [0u64; 8];
        let mut hidden = 0;
        let (mut ties, mut compared) = (0, 0);
        for (f, cam) in cameras(&c, 6) {
            let (none, base) = draw(&mut c, &cam, &CullOptions::NONE);
            let ids = c
                .render(&cam, &RasterOptions::with_debug(DebugView::TriangleId), &CullOptions::NONE)
                .unwrap()
                .0
                .image;
            assert!(base.triangles_submitted as usize >= c.scene().triangle_count());
            for (k, cull) in conservative_configs().iter().enumerate() {
                let (img, s) = draw(&mut c, &cam, cull);
                compared += img.pixels.len();
                for i in (0..img.pixels.len()).filter(|&i| img.pixels[i] != none.pixels[i]) {
                    let tie = cull.backface.is_some() && shows_back_face(&c, &cam, &ids, i);
                    assert!(tie, "{name} frame {f}: {cull} changed pixel {i} (not a back face tie)\n{s}");
                    ties += 1;
                }
                culled[k] += base.triangles_submitted - s.triangles_submitted + s.backface.triangles_culled;
                hidden += s.raster.triangles_hidden;
            }
        }
        println!("{name}: {ties} silhouette ties of {compared} pixels compared; {hidden} triangles hidden");
        // The z-pyramid also tests each triangle of what it lets through.
        if name == "city" {
            assert!(hidden > 0, "{name}: the z-pyramid hid no triangle");
        }
        assert!(ties * 20_000 <= compared, "{name}: {ties} pixels changed at silhouettes");
        // Each stage did something somewhere (portals only where there are portals; detail
        // at 0 px never culls).
        for (k, cull) in conservative_configs().iter().enumerate() {
            let expected = !(cull.portals && !cull.frustum && name != "rooms") && cull.detail.is_none();
            assert_eq!(culled[k] > 0, expected, "{name}: {cull} culled {} triangles", culled[k]);
        }
    }
}

#[test]
fn the_full_city_is_a_million_triangles_and_street_level_culling_draws_a_tenth() {
    let start = Instant::now();
    let world = worlds::world("city").unwrap();
    let built = start.elapsed();
    let mut c = Culler::new(world);
    let total = c.scene().triangle_count();
    println!(
        "city: {total} triangles, {} objects, world {built:?}, culler {:?}",
        c.scene().objects.len(),
        start.elapsed()
    );
    assert!(total >= 1_000_000, "{total}");
    assert!(start.elapsed().as_secs_f32() < 20.0, "{:?}", start.elapsed());
    let fh = stage(|o| {
        o.frustum = true;
        o.hzb = true;
    });
    let path = c.world().path_at(W, H);
    let mut worst: f64 = f64::INFINITY;
    for (f, cam) in path.iter().enumerate().step_by(4) {
        let (_, s) = draw(&mut c, cam, &fh);
        let ratio = total as f64 / s.triangles_submitted as f64;
        worst = worst.min(ratio);
        assert!(ratio >= 10.0, "frame {f}: {} of {total} triangles drawn\n{s}", s.triangles_submitted);
    }
    println!("frustum + hzb: at least {worst:.1}x fewer triangles on every 4th frame");
    // On a few frames, the full city's image too.
    for cam in path.iter().step_by(29) {
        let (none, n) = draw(&mut c, cam, &CullOptions::NONE);
        let (img, s) = draw(
            &mut c,
            cam,
            &stage(|o| {
                o.frustum = true;
                o.hzb = true;
                o.backface = Some(Backface::ObjectSpace);
            }),
        );
        let ids = c
            .render(cam, &RasterOptions::with_debug(DebugView::TriangleId), &CullOptions::NONE)
            .unwrap()
            .0
            .image;
        for i in (0..img.pixels.len()).filter(|&i| img.pixels[i] != none.pixels[i]) {
            assert!(shows_back_face(&c, cam, &ids, i), "pixel {i} changed");
        }
        assert!(
            n.raster.triangles_drawn >= 10 * s.raster.triangles_drawn,
            "set up: {} vs {}",
            n.raster.triangles_drawn,
            s.raster.triangles_drawn
        );
    }
}

#[test]
fn pvs_misses_are_rare_on_the_camera_paths() {
    let rays = cull::pvs::RAYS_PER_CELL;
    for world in [small_city(), worlds::rooms(60)] {
        let name = world.name.clone();
        let mut c = Culler::with_pvs_rays(world, rays);
        let (mut bad, mut pixels, mut culled) = (0, 0, 0);
        for (_, cam) in cameras(&c, 5) {
            let (none, _) = draw(&mut c, &cam, &CullOptions::NONE);
            let (img, s) = draw(&mut c, &cam, &stage(|o| o.pvs = true));
            bad += differing(&img, &none);
            pixels += none.pixels.len();
            culled += s.pvs.objects_culled;
        }
        let fraction = bad as f64 / pixels as f64;
        println!(
            "{name}: PVS ({rays} rays per cell) changed {bad} of {pixels} pixels ({:.4}%), culled {culled} objects",
            fraction * 100.0
        );
        assert!(culled > 0, "{name}: the PVS culled nothing");
        assert!(fraction < 1e-3, "{name}: {bad} of {pixels} pixels differ");
    }
}

#[test]
fn detail_culling_drops_only_small_objects() {
    let px = 6.0;
    for world in [small_city(), worlds::rooms(60), small_model()] {
        let name = world.name.clone();
        let mut c = Culler::new(world);
        let (mut culled, mut bad, mut pixels) = (0, 0, 0);
        // A small image, so that objects are small.
        for cam in c.world().path_at(64, 36).into_iter().step_by(10) {
            let (none, _) = draw(&mut c, &cam, &CullOptions::NONE);
            let (img, s) = draw(&mut c, &cam, &stage(|o| o.detail = Some(px)));
            culled += s.detail.objects_culled;
            bad += differing(&img, &none);
            pixels += none.pixels.len();
            // What it dropped projected to less than px by px: only pixels under those boxes
            // can change.
            let bound = s.detail.objects_culled * ((px + 1.0) * (px + 1.0)) as u64;
            assert!(differing(&img, &none) as u64 <= bound, "{name}: {s}");
        }
        println!("{name}: detail={px} culled {culled} objects, changed {bad} of {pixels} pixels");
        assert!(culled > 0, "{name}");
    }
}

/// The rooms (cells) whose own objects (listed in one room only) were drawn.
fn rooms_drawn(c: &Culler) -> Vec<usize> {
    let w = c.world();
    (0..w.cells.len())
        .filter(|&r| {
            w.cells[r].objects.iter().any(|&o| {
                w.cells.iter().filter(|k| k.objects.contains(&o)).count() == 1 && c.drawn()[o as usize]
            })
        })
        .collect()
}

/// The rooms whose own objects are seen in the image (mirror included).
fn rooms_seen(c: &mut Culler, cam: &Camera) -> Vec<usize> {
    let opts = RasterOptions::with_debug(DebugView::TriangleId);
    let (out, _) = c.render(cam, &opts, &CullOptions::NONE).unwrap();
    let objects = &c.scene().objects;
    let mut seen = vec![false; objects.len()];
    for p in &out.image.pixels {
        if p.x > 0.0 {
            let t = p.x as u32 - 1;
            seen[objects.partition_point(|o| o.triangles.end <= t)] = true;
        }
    }
    let w = c.world();
    (0..w.cells.len())
        .filter(|&r| {
            w.cells[r]
                .objects
                .iter()
                .any(|&o| w.cells.iter().filter(|k| k.objects.contains(&o)).count() == 1 && seen[o as usize])
        })
        .collect()
}

#[test]
fn portals_reach_only_rooms_seen_through_portals() {
    let mut c = Culler::new(worlds::rooms(60));
    let portals = stage(|o| o.portals = true);
    // In room 0 looking at the closed wall it shares with room 3: only room 0 is drawn.
    let cam = Camera::look_at(
        CameraKind::Pinhole { fov: 1.2 },
        Vec3::new(2.0, 1.6, 2.0),
        Vec3::new(2.5, 1.5, 9.0),
        Vec3::Y,
        W,
        H,
    )
    .unwrap();
    let (img, s) = draw(&mut c, &cam, &portals);
    assert_eq!(rooms_drawn(&c), vec![0], "{s}");
    assert_eq!(c.last_walk().len(), 1);
    assert_eq!(differing(&img, &draw(&mut c, &cam, &CullOptions::NONE).0), 0);
    let mut fewer = 0;
    for (f, cam) in cameras(&c, 2) {
        let seen = rooms_seen(&mut c, &cam);
        draw(&mut c, &cam, &portals);
        let drawn = rooms_drawn(&c);
        assert!(seen.iter().all(|r| drawn.contains(r)), "frame {f}: seen {seen:?}, drawn {drawn:?}");
        // Room 3 is behind a closed wall from rooms 0 and 1, and round the corner of the
        // house from room 2: until the walk reaches room 5 it is never drawn.
        if c.world().cell_at(cam.position().into()).is_some_and(|r| r <= 2) {
            assert!(!drawn.contains(&3), "frame {f}: room 3 drawn ({drawn:?})");
        }
        fewer += (drawn.len() < 6) as u32;
    }
    assert_eq!(fewer as usize, cameras(&c, 2).len(), "some frame drew every room");
}

#[test]
fn the_mirror_shows_the_reflected_room() {
    let mut c = Culler::new(worlds::rooms(60));
    let cam = c.world().path_at(W, H)[26].clone();
    let mirror = c.world().mirrors[0].clone();
    let range = c.scene().objects[mirror.object].triangles.clone();
    // The mirror's pixels, from the plain renderer.
    let ids = render(c.scene(), &cam, &RasterOptions::with_debug(DebugView::TriangleId)).unwrap().image;
    let mask: Vec<bool> = ids.pixels.iter().map(|p| p.x > 0.0 && range.contains(&(p.x as u32 - 1))).collect();
    let inside = mask.iter().filter(|&&m| m).count();
    assert!(inside > 500, "the mirror covers {inside} pixels");
    let opts = RasterOptions::default();
    // The wall behind the mirror, drawn without it.
    let others: Vec<usize> = (0..c.scene().objects.len()).filter(|&o| o != mirror.object).collect();
    let rc = c.raster_camera(&cam, &opts).unwrap();
    let fixed = RasterOptions { near: Some(rc.near), far: Some(rc.far), ..opts };
    let wall = render_objects(c.scene(), &cam, &fixed, &others).unwrap().image;
    // The reflected camera's view of what is in front of the mirror.
    let (n, d) = mirror.plane();
    let mirrored = reflect(&cam, n, d);
    let rc2 = c.raster_camera(&mirrored, &opts).unwrap();
    let front: Vec<usize> = others
        .iter()
        .copied()
        .filter(|&o| c.scene().objects[o].bounds.corners().iter().any(|&p| n.dot(p) + d > 0.0))
        .collect();
    let reflected = render_objects(
        c.scene(),
        &mirrored,
        &RasterOptions { near: Some(rc2.near), far: Some(rc2.far), ..opts },
        &front,
    )
    .unwrap()
    .image;
    let path = c.world().path_at(W, H);
    for cull in [CullOptions::NONE, CullOptions::conservative(), CullOptions::all()] {
        // Other views of the mirror first: their frames are recycled, and nothing of them
        // may show.
        let seen: Vec<u32> = [20, 23, 29].iter().map(|&k| draw(&mut c, &path[k], &cull).1.views).collect();
        assert!(seen.contains(&2), "{cull}: no other view of the mirror ({seen:?} views)");
        let (img, s) = draw(&mut c, &cam, &cull);
        assert_eq!(s.views, 2, "{cull}: the mirror is a second view");
        let (mut unlike_wall, mut unlike_reflection) = (0, 0);
        for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            unlike_wall += ((img.pixels[i] - wall.pixels[i]).abs().max_element() > 0.02) as usize;
            unlike_reflection += (img.pixels[i] != reflected.pixels[i]) as usize;
        }
        assert!(
            unlike_wall * 10 > inside * 8,
            "{cull}: only {unlike_wall} of {inside} mirror pixels differ from the wall"
        );
        // PVS sampling (in `all`) may miss a little of what the mirror shows.
        let allowed = if cull.pvs { inside / 100 } else { 0 };
        assert!(
            unlike_reflection <= allowed,
            "{cull}: {unlike_reflection} of {inside} mirror pixels are not the reflection"
        );
        // Outside the mirror the image is the plain render.
        let plain = render(c.scene(), &cam, &opts).unwrap().image;
        let outside = (0..mask.len()).filter(|&i| !mask[i] && img.pixels[i] != plain.pixels[i]).count();
        assert!(outside <= allowed, "{cull}: {outside} pixels outside the mirror changed");
    }
}

#[test]
fn hierarchical_frustum_culling_with_plane_masks_equals_the_flat_test() {
    for world in [small_city(), worlds::rooms(60), small_model()] {
        let c = Culler::new(world);
        let bounds: Vec<prism_core::Aabb> = c.scene().objects.iter().map(|o| o.bounds).collect();
        let mut cams: Vec<Camera> = c.world().path_at(W, H);
        // And some views from outside, looking every way.
        let centre = Vec3::from(c.scene().bounds.center());
        let size = c.scene().bounds.extent().length();
        for k in 0..12 {
            let a = k as f32 * 0.9;
            let eye = centre + Vec3::new(a.cos(), 0.3 * (k % 3) as f32, a.sin()) * size * 0.4;
            let target = centre + Vec3::new((2.0 * a).sin(), -0.2, (3.0 * a).cos()) * size * 0.2;
            cams.push(
                Camera::look_at(
                    CameraKind::Pinhole { fov: 0.3 + 0.2 * k as f32 },
                    eye,
                    target,
                    Vec3::Y,
                    W,
                    H,
                )
                .unwrap(),
            );
        }
        let mut out = Vec::new();
        let (mut visited, mut culled) = (0, 0);
        for cam in &cams {
            let f = c.raster_camera(cam, &RasterOptions::default()).unwrap().frustum();
            visited += c.bvh().frustum_cull(&f, &bounds, &mut out);
            let flat = frustum::flat(&f, &bounds);
            assert_eq!(out, flat, "{}", c.world().name);
            culled += bounds.len() - flat.len();
        }
        assert!(culled > 0 && visited < cams.len() * c.bvh().nodes.len());
    }
}

#[test]
fn backface_culling_in_object_and_screen_space_removes_the_same_half() {
    let mut c = Culler::new(small_model());
    for (f, cam) in cameras(&c, 15) {
        let (_, obj) = draw(&mut c, &cam, &stage(|o| o.backface = Some(Backface::ObjectSpace)));
        let (_, scr) = draw(&mut c, &cam, &stage(|o| o.backface = Some(Backface::ScreenSpace)));
        let share = obj.backface.triangles_culled as f64 / obj.backface.triangles_in as f64;
        assert!((0.35..0.65).contains(&share), "frame {f}: object space culled {share}");
        // Screen space only sees what survives clipping; it culls as many of those.
        let after_clip = scr.raster.triangles_in - scr.raster.triangles_culled;
        assert!(scr.backface.triangles_culled as f64 >= 0.35 * after_clip as f64, "frame {f}\n{scr}");
        // Object space never transforms what it drops; screen space transforms everything.
        assert!(obj.triangles_submitted < scr.triangles_submitted);
        assert_eq!(scr.triangles_submitted as usize, c.scene().triangle_count());
    }
}

#[test]
fn stage_counts_chain_and_print() {
    let mut c = Culler::new(worlds::rooms(60));
    let cam = c.world().path_at(W, H)[26].clone();
    let (_, s) = draw(&mut c, &cam, &CullOptions::all());
    let stages = s.stages();
    for w in stages.windows(2) {
        let ((_, a), (_, b)) = (w[0], w[1]);
        assert_eq!(b.objects_in, a.objects_in - a.objects_culled);
        assert_eq!(b.triangles_in, a.triangles_in - a.triangles_culled);
    }
    let last = stages[5].1;
    assert_eq!(s.objects_drawn, last.objects_in);
    assert_eq!(s.triangles_submitted, last.triangles_in - last.triangles_culled);
    assert!(s.portals.objects_culled > 0 && s.cells_visited > 0 && s.nodes_visited > 0);
    let header = CullStats::csv_header();
    let row = s.csv_row();
    assert_eq!(header.split(',').count(), row.split(',').count());
    assert!(header.starts_with("frame_ms,views,pvs_objects_in"));
    let text = s.to_string();
    assert!(text.contains("portals") && text.contains("raster:"), "{text}");
}

/// A frame drawn into the storage of a recycled one is the frame drawn afresh: every pixel
/// is overwritten (the mirror's too).
#[test]
fn a_recycled_frame_leaves_no_trace() {
    for world in [small_city(), worlds::rooms(60)] {
        let mut c = Culler::new(world);
        let path = c.world().path_at(W, H);
        let (a, b) = (&path[10], &path[40]);
        for cull in [CullOptions::NONE, CullOptions::all()] {
            let fresh = draw(&mut c, b, &cull).0;
            let (old, _) = c.render(a, &RasterOptions::default(), &cull).unwrap();
            c.recycle(old.image);
            let reused = draw(&mut c, b, &cull).0;
            assert_eq!(differing(&fresh, &reused), 0, "{}: {cull}", c.world().name);
        }
    }
}

#[test]
fn culled_frames_do_not_depend_on_thread_count() {
    let mut c = Culler::new(worlds::rooms(60));
    let cam = c.world().path_at(W, H)[26].clone();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| draw(&mut c, &cam, &CullOptions::all()));
    let two = pool(2).install(|| draw(&mut c, &cam, &CullOptions::all()));
    assert_eq!(differing(&one.0, &two.0), 0);
    assert_eq!(one.1.counts(), two.1.counts());
}

#[test]
fn worlds_are_well_formed() {
    assert_eq!(worlds::WORLDS.iter().map(|w| w.0).collect::<Vec<_>>(), ["city", "rooms", "model"]);
    assert!(worlds::world("nowhere").is_none());
    for world in [small_city(), worlds::rooms(60), small_model()] {
        let name = world.name.clone();
        assert_eq!(world.path.len(), 60, "{name}");
        assert_eq!(world.occluders.len(), world.scene.objects.len());
        for (o, obj) in world.scene.objects.iter().enumerate() {
            let prism_scene::Shape::Mesh(m) = &obj.shape else {
                panic!("{name}: {} is not a mesh", obj.name)
            };
            let t = m.topology();
            assert_eq!(t.bad_edges, 0, "{name}: {}", obj.name);
            if let Some(b) = world.occluders[o] {
                let bounds = m.bounds();
                assert!(bounds.contains(b.min) && bounds.contains(b.max), "{name}: {}'s occluder", obj.name);
            }
        }
        for cam in &world.path {
            if !world.cells.is_empty() && name != "city" {
                assert!(world.cell_at(cam.position().into()).is_some(), "{name}: eye outside every cell");
            }
        }
        for p in &world.portals {
            let centre = p.polygon.iter().copied().sum::<Vec3>() / p.polygon.len() as f32;
            for &cell in &p.cells {
                let b = world.cells[cell].bounds;
                assert!(
                    (b.min - 1e-4).cmple(centre.into()).all() && (b.max + 1e-4).cmpge(centre.into()).all()
                );
            }
        }
    }
    // Spheres and boxes in the model are closed; the knot pieces close up together.
    let model = small_model();
    let mut knot = prism_core::Mesh::default();
    for o in &model.scene.objects {
        if let prism_scene::Shape::Mesh(m) = &o.shape {
            if o.name.starts_with("knot") {
                knot.append(m, 0);
            } else if o.name.starts_with("sphere") {
                assert!(m.topology().watertight(), "{}", o.name);
            }
        }
    }
    // Appended pieces duplicate their shared rings: weld by position before counting.
    let mut welded = prism_raster::worlds::mesh::MeshBuilder::new();
    for i in 0..knot.triangle_count() {
        let t = knot.triangle(i);
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        welded.triangle(t, n, 0);
    }
    assert!(welded.finish().topology().watertight());
}

#[test]
fn benchmark_support_runs_a_path_and_tabulates() {
    let mut c = Culler::new(worlds::rooms(60));
    let frames = [0, 20, 40];
    let stats =
        cull::run_path(&mut c, W, H, &RasterOptions::default(), &CullOptions::all(), Some(&frames)).unwrap();
    assert_eq!(stats.len(), 3);
    assert!(stats.iter().all(|s| s.time > std::time::Duration::ZERO && s.triangles_submitted > 0));
    let configs = cull::bench_configs(&c);
    assert!(configs.iter().any(|(l, _)| l == "portals") && configs.iter().any(|(l, _)| l == "pvs"));
    let rows = cull::bench(&mut c, W, H, &RasterOptions::default(), &configs[..3], Some(&frames)).unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0].speedup, 1.0);
    let table = cull::format_table("rooms", &rows);
    assert_eq!(table.lines().count(), 5, "{table}");
    assert!(table.contains("backface=object"));
}
