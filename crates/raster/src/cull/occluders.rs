//! The occluder pass of the z-pyramid stage: choose occluders among what may be drawn,
//! draw their depth, build the pyramid.

use super::CullOptions;
use super::bvh;
use super::culler::{Buffers, Ctx, View};
use super::draw::{Occluders, Runs, box_corners, run_starts};
use super::frustum::{self, ALL_PLANES};
use super::project::{Footprint, Rect, footprint};
use super::stats::CullStats;
use super::view::split;
use crate::options::RasterOptions;
use crate::pipeline::{self, Hooks};
use prism_accel::Frustum;
use prism_core::Aabb;
use rayon::prelude::*;
use std::cmp::Reverse;
use std::time::Instant;

/// Objects the occluder pass draws at most; the share of the triangles in play it may spend
/// on real geometry (boxes are 12 each), within bounds; and the film area (fraction of the
/// image) an occluder must cover.
const MAX_OCCLUDERS: usize = 64;
const OCCLUDER_SHARE: u64 = 10;
const OCCLUDER_TRIANGLES: (u64, u64) = (1_000, 40_000);
const OCCLUDER_AREA: f32 = 0.004;

/// Pick occluders front to back among what is in view and may be drawn, draw their depth
/// (boxes where the world gives one), build the pyramid. False if there is none.
pub(super) fn occluder_pass(
    c: &Ctx,
    b: &mut Buffers,
    v: &View,
    frustum: &Frustum,
    cull: &CullOptions,
    s: &mut CullStats,
) -> bool {
    let start = Instant::now();
    let rc = v.rc;
    let eye = rc.eye();
    let nodes = &c.bvh.nodes;
    let screen = rc.width as f32 * rc.height as f32;
    // Film area covered (all of it when the box reaches the near plane).
    let area = |fp: Option<Footprint>| {
        fp.map_or(screen, |f| {
            let r = f.rect.intersect(&Rect::screen(rc));
            if r.is_empty() { 0.0 } else { (r.x1 - r.x0) * (r.y1 - r.y0) }
        })
    };
    let limit = (b.live.first().map_or(0, |l| l.1) / OCCLUDER_SHARE)
        .clamp(OCCLUDER_TRIANGLES.0, OCCLUDER_TRIANGLES.1);
    b.occluders.clear();
    b.heap.clear();
    if !nodes.is_empty() {
        b.heap.push(Reverse((0, 0, ALL_PLANES)));
    }
    // The nearest candidates, front to back; then the best (most film per triangle) of them
    // within the budget.
    let mut candidates: Vec<(f32, u64, u32)> = Vec::new();
    while let Some(Reverse((_, i, mask))) = b.heap.pop() {
        if candidates.len() >= 4 * MAX_OCCLUDERS {
            break;
        }
        let node = &nodes[i as usize];
        if b.live[i as usize].0 == 0 {
            continue;
        }
        let Some(mask) = frustum::classify(frustum, &node.bounds, mask) else { continue };
        if !node.is_leaf() {
            let (l, r) = c.bvh.children(i as usize);
            for c in [l, r] {
                let d = bvh::distance2(&nodes[c].bounds, eye);
                b.heap.push(Reverse((d.to_bits(), c as u32, mask)));
            }
            continue;
        }
        for &o in c.bvh.leaf(node) {
            let ou = o as usize;
            if !b.allowed[ou] || frustum::classify(frustum, &c.bounds[ou], mask).is_none() {
                continue;
            }
            let fp = footprint(rc, &c.bounds[ou]);
            if cull.detail.is_some_and(|px| fp.is_some_and(|f| f.rect.size() < px)) {
                continue; // it will not be drawn, so it must not hide anything
            }
            let cost = if proxy(c, o).is_some() { 12 } else { c.triangles[ou] };
            let a = area(fp);
            if a >= OCCLUDER_AREA * screen {
                candidates.push((a / cost.max(1) as f32, cost, o));
            }
        }
    }
    candidates.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.2.cmp(&y.2)));
    let mut budget = 0u64;
    for &(_, cost, o) in &candidates {
        if b.occluders.len() < MAX_OCCLUDERS && budget + cost <= limit {
            budget += cost;
            b.occluders.push(o);
        }
    }
    if b.occluders.is_empty() {
        s.hzb_build_time += start.elapsed();
        s.hzb.time += start.elapsed();
        return false;
    }
    b.occluders.sort_unstable();
    b.boxes.clear();
    b.runs.clear();
    for &o in &b.occluders {
        match proxy(c, o) {
            Some(bx) => b.boxes.push(box_corners(rc, &bx)),
            None => b.runs.push(c.scene.objects[o as usize].triangles.clone()),
        }
    }
    let scene = &c.scene;
    let real: Vec<u32> = b.occluders.iter().copied().filter(|&o| proxy(c, o).is_none()).collect();
    let mut slices = split(&mut b.clip, &mut b.stamp, scene, &real);
    slices.par_iter_mut().for_each(|(o, clip, _)| {
        let first = scene.objects[*o as usize].vertices.start as usize;
        for (i, c) in clip.iter_mut().enumerate() {
            *c = rc.to_clip(scene.vertices[first + i].position.into());
        }
    });
    drop(slices);
    run_starts(&b.runs, &mut b.starts);
    let prims =
        Occluders { boxes: &b.boxes, runs: Runs { scene, clip: &b.clip, runs: &b.runs, starts: &b.starts } };
    s.occluders += b.occluders.len() as u64;
    s.occluder_triangles += (12 * b.boxes.len() + *b.starts.last().unwrap_or(&0)) as u64;
    // Only front faces: the nearest surface of a closed occluder faces the eye.
    let front_negative = v.camera.to_world.matrix3.determinant() > 0.0;
    let hooks = Hooks { mask: v.mask, cull_winding: Some(front_negative), ..Default::default() };
    let options = RasterOptions::default();
    let mut depth = std::mem::take(&mut b.depth);
    pipeline::draw_depth_into(scene, rc, &options, &prims, &hooks, &mut depth);
    b.depth = b.pyramid.build(depth, rc.width, rc.height);
    s.hzb_build_time += start.elapsed();
    s.hzb.time += start.elapsed();
    true
}

/// Object `o`'s occluder box, if the world gives one.
fn proxy(c: &Ctx, o: u32) -> Option<Aabb> {
    c.world.occluders.get(o as usize).copied().flatten()
}
