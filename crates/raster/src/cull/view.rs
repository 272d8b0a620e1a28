//! One view of a frame: the filters (PVS, portals), the walk down the hierarchy with its
//! per-node tests (frustum, detail, z-pyramid), object-space backface culling, the vertex
//! transform of what is left, and the draw.

use super::backface::Viewer;
use super::culler::{Buffers, Ctx, View};
use super::draw::{Runs, run_starts};
use super::frustum::{self, ALL_PLANES};
use super::hzb::ZPyramid;
use super::occluders::occluder_pass;
use super::portals;
use super::project::footprint;
use super::pvs::{self, Pvs};
use super::stats::{CullStats, StageStats};
use super::{Backface, CullOptions};
use crate::camera::{Projection, RasterCamera};
use crate::options::RasterOptions;
use crate::pipeline::{self, Hooks, RasterOutput, Readback};
use crate::scene::RasterScene;
use glam::Vec4;
use prism_accel::Frustum;
use prism_core::Aabb;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Cull and draw one view; its counts are added to `total`.
pub(super) fn view(
    c: &Ctx,
    pvs_sets: &mut Pvs,
    b: &mut Buffers,
    v: &View,
    options: &RasterOptions,
    cull: &CullOptions,
    total: &mut CullStats,
) -> (RasterOutput, Readback) {
    let mut s = CullStats { views: 1, ..Default::default() };
    let n = c.bounds.len();
    let rc = v.rc;
    let eye = rc.eye();
    b.allowed.fill(true);
    let mut filtered = false;
    if let Some((pn, pd)) = v.plane {
        for (o, bb) in c.bounds.iter().enumerate() {
            let front = bb.corners().iter().any(|&c| pn.dot(c.into()) + pd > 0.0);
            b.allowed[o] = front && Some(o) != v.exclude;
        }
        filtered = true;
    }
    let tris = |o: usize| c.triangles[o];
    let (mut objects, mut triangles) = (0u64, 0u64);
    for o in (0..n).filter(|&o| b.allowed[o]) {
        objects += 1;
        triangles += tris(o);
    }
    s.pvs.objects_in = objects;
    s.pvs.triangles_in = triangles;

    // Potentially visible sets: the camera's cell's (on a boundary between cells, the
    // union of their sets: the eye is in each of them).
    if cull.pvs && !c.world.cells.is_empty() {
        let t = Instant::now();
        b.union.clear();
        let mut found = false;
        for cell in (0..c.world.cells.len())
            .filter(|&k| v.cell.map_or(c.world.cells[k].bounds.contains(eye), |m| m == k))
        {
            let set = pvs_sets.set(cell, &c.world, &c.scene, &c.bvh);
            b.union.resize(set.len(), 0);
            b.union.iter_mut().zip(set).for_each(|(u, s)| *u |= s);
            found = true;
        }
        if found {
            for o in 0..n {
                if b.allowed[o] && !pvs::contains(&b.union, o) {
                    b.allowed[o] = false;
                    s.pvs.objects_culled += 1;
                    s.pvs.triangles_culled += tris(o);
                }
            }
            filtered = true;
        }
        s.pvs.time = t.elapsed();
    }

    // Portals: the rooms reached, each object against the rectangles of its rooms.
    s.portals.after(&s.pvs);
    b.walk.visits.clear();
    if cull.portals && !c.world.portals.is_empty() {
        let t = Instant::now();
        if let Some(start) = v.cell.or_else(|| c.world.cell_at(eye.into())) {
            portals::walk(&c.world, &c.adjacent, rc, start, v.rect, &mut b.walk);
            b.through.fill(false);
            for (cell, rect) in &b.walk.visits {
                for &o in &c.world.cells[*cell].objects {
                    let o = o as usize;
                    if b.allowed[o] && !b.through[o] {
                        b.through[o] = footprint(rc, &c.bounds[o]).is_none_or(|fp| fp.rect.overlaps(rect));
                    }
                }
            }
            for o in 0..n {
                if b.allowed[o] && !c.roomless[o] && !b.through[o] {
                    b.allowed[o] = false;
                    s.portals.objects_culled += 1;
                    s.portals.triangles_culled += tris(o);
                }
            }
            s.cells_visited = b.walk.visits.len() as u64;
            s.portals_tested = b.walk.portals_tested;
            filtered = true;
        }
        s.portals.time = t.elapsed();
    }

    // What each node still holds after the filters (children follow their parent).
    let nodes = &c.bvh.nodes;
    for i in (0..nodes.len()).rev() {
        let node = &nodes[i];
        b.live[i] = if !filtered {
            (node.objects, node.triangles)
        } else if node.is_leaf() {
            c.bvh
                .leaf(node)
                .iter()
                .filter(|&&o| b.allowed[o as usize])
                .fold((0, 0), |(k, t), &o| (k + 1, t + tris(o as usize)))
        } else {
            let (l, r) = c.bvh.children(i);
            (b.live[l].0 + b.live[r].0, b.live[l].1 + b.live[r].1)
        };
    }

    let frustum = rc.frustum();
    let hzb = cull.hzb && occluder_pass(c, b, v, &frustum, cull, &mut s);
    s.frustum.after(&s.portals);
    let tests = Tests {
        frustum: cull.frustum.then_some(&frustum),
        detail: cull.detail,
        hzb: hzb.then_some(&b.pyramid),
        rc,
    };

    // The walk down the hierarchy.
    b.drawn.clear();
    b.stack.clear();
    if !nodes.is_empty() {
        b.stack.push((0, ALL_PLANES));
    }
    let (mut cf, mut cd, mut ch) = (Culled::default(), Culled::default(), Culled::default());
    while let Some((i, mask)) = b.stack.pop() {
        let (live, live_tris) = b.live[i as usize];
        if live == 0 {
            continue;
        }
        s.nodes_visited += 1;
        let node = &nodes[i as usize];
        let Some(mask) =
            tests.run(&node.bounds, mask, &mut s, [&mut cf, &mut cd, &mut ch], (live as u64, live_tris))
        else {
            continue;
        };
        if node.is_leaf() {
            for &o in c.bvh.leaf(node) {
                let o = o as usize;
                if b.allowed[o]
                    && tests
                        .run(&c.bounds[o], mask, &mut s, [&mut cf, &mut cd, &mut ch], (1, tris(o)))
                        .is_some()
                {
                    b.drawn.push(o as u32);
                }
            }
        } else {
            let (l, r) = c.bvh.children(i as usize);
            b.stack.push((r as u32, mask));
            b.stack.push((l as u32, mask));
        }
    }
    cf.into(&mut s.frustum);
    s.detail.after(&s.frustum);
    cd.into(&mut s.detail);
    s.hzb.after(&s.detail);
    ch.into(&mut s.hzb);
    b.drawn.sort_unstable();
    for &o in &b.drawn {
        b.frame_drawn[o as usize] = true;
    }
    s.backface.after(&s.hzb);
    s.objects_drawn = b.drawn.len() as u64;

    // Backface culling in object space, then the vertex transform of what is left.
    let object_space = cull.backface == Some(Backface::ObjectSpace);
    let viewer = match rc.projection {
        Projection::Perspective => Viewer::Eye(eye),
        Projection::Orthographic => Viewer::Toward(-rc.forward()),
    };
    b.frame = b.frame.wrapping_add(1);
    let frame = b.frame;
    if b.pool.len() < b.drawn.len() {
        b.pool.resize_with(b.drawn.len(), Vec::new);
    }
    let scene = &c.scene;
    let mut slices = split(&mut b.clip, &mut b.stamp, scene, &b.drawn);
    let t = Instant::now();
    if object_space {
        let planes = &c.planes;
        slices.par_iter_mut().zip(b.pool.par_iter_mut()).for_each(|((o, _, stamp), runs)| {
            runs.clear();
            let obj = &scene.objects[*o as usize];
            planes.front_runs(obj.triangles.clone(), viewer, runs);
            for r in runs.iter() {
                for t in r.clone() {
                    for v in scene.triangles[t as usize].v {
                        stamp[(v - obj.vertices.start) as usize] = frame;
                    }
                }
            }
        });
    } else {
        for (k, &o) in b.drawn.iter().enumerate() {
            b.pool[k].clear();
            b.pool[k].push(scene.objects[o as usize].triangles.clone());
        }
    }
    s.backface.time = if object_space { t.elapsed() } else { Duration::ZERO };
    let t = Instant::now();
    slices.par_iter_mut().for_each(|(o, clip, stamp)| {
        let first = scene.objects[*o as usize].vertices.start as usize;
        for (i, c) in clip.iter_mut().enumerate() {
            if !object_space || stamp[i] == frame {
                *c = rc.to_clip(scene.vertices[first + i].position.into());
            }
        }
    });
    s.transform_time = t.elapsed();
    drop(slices);
    b.runs.clear();
    for k in 0..b.drawn.len() {
        b.runs.extend(b.pool[k].iter().cloned());
    }
    run_starts(&b.runs, &mut b.starts);
    let submitted = *b.starts.last().unwrap_or(&0) as u64;
    if object_space {
        s.backface.triangles_culled = s.backface.triangles_in - submitted;
    }
    s.triangles_submitted = submitted;

    let hooks = Hooks {
        cull_winding: (cull.backface == Some(Backface::ScreenSpace))
            .then(|| v.camera.to_world.matrix3.determinant() > 0.0),
        read_ids: v.read_ids,
        mask: v.mask,
        pyramid: tests.hzb,
        cancel: v.cancel,
    };
    let prims = Runs { scene, clip: &b.clip, runs: &b.runs, starts: &b.starts };
    let frame = std::mem::take(if v.mask.is_none() { &mut b.spare } else { &mut b.mirror_spare });
    let (out, readback) = pipeline::draw_with(scene, rc, options, &prims, &hooks, frame);
    if cull.backface == Some(Backface::ScreenSpace) {
        s.backface.triangles_culled = readback.backfacing;
        s.backface.time = Duration::ZERO;
    }
    s.hzb_texels_read += readback.hzb_reads;
    s.raster = out.stats;
    total.add_view(&s);
    (out, readback)
}

/// Each object's (disjoint, ascending) slices of the clip and stamp buffers.
pub(super) fn split<'a>(
    clip: &'a mut [Vec4],
    stamp: &'a mut [u32],
    scene: &RasterScene,
    objects: &[u32],
) -> Vec<(u32, &'a mut [Vec4], &'a mut [u32])> {
    let mut out = Vec::with_capacity(objects.len());
    let (mut clip, mut stamp) = (clip, stamp);
    let mut at = 0;
    for &o in objects {
        let r = &scene.objects[o as usize].vertices;
        let (_, c) = std::mem::take(&mut clip).split_at_mut(r.start as usize - at);
        let (_, s) = std::mem::take(&mut stamp).split_at_mut(r.start as usize - at);
        let (mc, c) = c.split_at_mut(r.len());
        let (ms, s) = s.split_at_mut(r.len());
        out.push((o, mc, ms));
        (clip, stamp, at) = (c, s, r.end as usize);
    }
    out
}

/// Objects and triangles one test removed, and its time.
#[derive(Default)]
struct Culled {
    objects: u64,
    triangles: u64,
    time: Duration,
}

impl Culled {
    fn into(self, s: &mut StageStats) {
        s.objects_culled += self.objects;
        s.triangles_culled += self.triangles;
        s.time += self.time;
    }
}

/// The per-node (and per-object) tests of the hierarchy walk.
struct Tests<'a> {
    frustum: Option<&'a Frustum>,
    detail: Option<f32>,
    hzb: Option<&'a ZPyramid>,
    rc: &'a RasterCamera,
}

impl Tests<'_> {
    /// Run the tests on box `b` holding `live` (objects, triangles): `None` if culled
    /// (counted in `c`), else the frustum planes still crossed.
    #[inline]
    fn run(
        &self,
        b: &Aabb,
        mask: u8,
        s: &mut CullStats,
        c: [&mut Culled; 3],
        live: (u64, u64),
    ) -> Option<u8> {
        let [cf, cd, ch] = c;
        let mut mask = mask;
        if let Some(f) = self.frustum
            && mask != 0
        {
            let t = Instant::now();
            let r = frustum::classify(f, b, mask);
            cf.time += t.elapsed();
            match r {
                None => {
                    cf.objects += live.0;
                    cf.triangles += live.1;
                    return None;
                }
                Some(m) => mask = m,
            }
        }
        if self.detail.is_none() && self.hzb.is_none() {
            return Some(mask);
        }
        let t = Instant::now();
        let fp = footprint(self.rc, b);
        if let (Some(px), Some(fp)) = (self.detail, fp) {
            let small = fp.rect.size() < px;
            cd.time += t.elapsed();
            if small {
                cd.objects += live.0;
                cd.triangles += live.1;
                return None;
            }
        }
        if let (Some(p), Some(fp)) = (self.hzb, fp) {
            let t = Instant::now();
            let hidden = p.occluded(&fp, &mut s.hzb_texels_read);
            ch.time += t.elapsed();
            if hidden {
                ch.objects += live.0;
                ch.triangles += live.1;
                return None;
            }
        }
        Some(mask)
    }
}
