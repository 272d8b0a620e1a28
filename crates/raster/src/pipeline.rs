//! One frame: vertex transform, clipping and setup (in parallel over fixed chunks of
//! triangles), binning, then every tile rasterized, resolved and shaded on its own.
//!
//! Work is split into pieces whose boundaries do not depend on the number of threads (chunks
//! of triangles, tiles of pixels), the results are gathered in order, and a tile draws its
//! triangles in submission order: the same frame is bit for bit the same image on any number
//! of threads. Shading is deferred: a tile first resolves which triangle each pixel sees,
//! then shades each visible pixel once.

use crate::camera::RasterCamera;
use crate::clip::{ClipPolygon, ClipVertex, Clipped, Clipper, MAX_VERTICES};
use crate::cull::hzb::ZPyramid;
use crate::cull::project::{Footprint, Rect};
use crate::error::Result;
use crate::lights::{LightSet, RasterLight};
use crate::options::{DebugView, RasterOptions, Shading};
use crate::raster::{self, Coverage, Fragments, Painter, ZBuffer};
use crate::scene::RasterScene;
use crate::setup::{self, GUARD_PIXELS, RasterTri, ScreenVertex};
use crate::shade::{CornerLight, Fetched, Lit, ShadeTri, Shader};
use crate::stats::RasterStats;
use crate::tiles::{Bins, TileRect, Tiles};
use glam::{Vec3, Vec4};
use prism_core::{Aabb, Camera, HdrImage, Rgb};
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct RasterOutput {
    pub image: HdrImage,
    pub stats: RasterStats,
}

/// Triangles to draw, in order: clip-space corners with their weights of the scene
/// triangle's corners, and that triangle's index.
pub(crate) trait Primitives: Sync {
    /// A position in the sequence.
    type Cursor;
    fn len(&self) -> usize;
    fn cursor(&self, i: usize) -> Self::Cursor;
    /// The primitive at the cursor; advances it.
    fn next(&self, at: &mut Self::Cursor) -> ([ClipVertex; 3], u32);
}

/// How a tile decides what a pixel sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Visibility {
    ZBuffer,
    Painter,
}

/// What a culling pass may ask of a frame besides the image (see [`crate::cull`]); the
/// default asks nothing and draws exactly what [`draw`] draws.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Hooks<'a> {
    /// Screen-space backface culling: drop a triangle by the winding of its (clipped)
    /// projection. `Some(true)`: front faces wind negatively on the film (y down), as for a
    /// right-handed camera; `Some(false)`: a mirrored camera.
    pub cull_winding: Option<bool>,
    /// Hand back the scene triangle seen at each pixel (`u32::MAX` for none).
    pub read_ids: bool,
    /// Shade only the pixels marked here (row-major, one per pixel); others stay black and
    /// tiles with none are not rasterized (a stencil, for mirrors).
    pub mask: Option<&'a [bool]>,
    /// Drop each triangle the z-pyramid of this view's occluder pass hides, before setup.
    pub pyramid: Option<&'a ZPyramid>,
    /// Raised while the frame is drawn: the chunks and tiles not yet begun are skipped (the
    /// caller then throws the partial frame away).
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
}

impl Hooks<'_> {
    #[inline]
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// What [`Hooks`] asked for.
#[derive(Clone, Debug, Default)]
pub(crate) struct Readback {
    pub ids: Vec<u32>,
    /// Triangles dropped by the winding test.
    pub backfacing: u64,
    /// Z-pyramid texels [`Hooks::pyramid`]'s tests read.
    pub hzb_reads: u64,
}

/// Triangles per unit of front-end work (fixed, so chunking never depends on threads).
const CHUNK: usize = 2048;
/// A pixel no triangle covers.
const EMPTY: u32 = u32::MAX;
/// Scene triangles whose shading data a tile keeps at hand.
const FETCH_CACHE: usize = 16;

/// Draw every triangle of `scene` as seen by `camera`, with a z-buffer.
pub fn render(scene: &RasterScene, camera: &Camera, options: &RasterOptions) -> Result<RasterOutput> {
    let all: Vec<usize> = (0..scene.objects.len()).collect();
    render_objects(scene, camera, options, &all)
}

/// [`render`] that stops drawing once `cancel` is raised (an interactive viewer's input
/// changed): the front-end chunks and screen tiles not yet begun are skipped, and the
/// caller, which raised the flag, throws the partial frame away. A flag never raised draws
/// exactly what [`render`] draws.
pub fn render_cancellable(
    scene: &RasterScene,
    camera: &Camera,
    options: &RasterOptions,
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<RasterOutput> {
    let all: Vec<usize> = (0..scene.objects.len()).collect();
    render_objects_until(scene, camera, options, &all, Some(cancel))
}

/// Draw only the listed objects (indices into `scene.objects`), in that order: the entry
/// point for culling, which decides what is worth drawing.
pub fn render_objects(
    scene: &RasterScene,
    camera: &Camera,
    options: &RasterOptions,
    objects: &[usize],
) -> Result<RasterOutput> {
    render_objects_until(scene, camera, options, objects, None)
}

fn render_objects_until(
    scene: &RasterScene,
    camera: &Camera,
    options: &RasterOptions,
    objects: &[usize],
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<RasterOutput> {
    let start = Instant::now();
    options.validate()?;
    let objects: Vec<usize> = objects.iter().copied().filter(|&o| o < scene.objects.len()).collect();
    let bounds = objects.iter().fold(Aabb::EMPTY, |b, &o| b.union(scene.objects[o].bounds));
    let rc = RasterCamera::fitted(camera, &bounds, options.near, options.far)?;
    // The vertex stage: every vertex of the drawn objects to clip space once, in one
    // parallel pass over the objects' (disjoint) vertex slices.
    let mut clip = vec![Vec4::ZERO; scene.vertices.len()];
    let mut sorted: Vec<usize> = objects.clone();
    sorted.sort_unstable();
    sorted.dedup();
    let mut slices = Vec::with_capacity(sorted.len());
    let mut rest: &mut [Vec4] = &mut clip;
    let mut at = 0;
    for &o in &sorted {
        let r = &scene.objects[o].vertices;
        let (_, tail) = rest.split_at_mut(r.start as usize - at);
        let (mine, tail) = tail.split_at_mut(r.len());
        slices.push((mine, r.start as usize));
        rest = tail;
        at = r.end as usize;
    }
    slices.into_par_iter().for_each(|(out, first)| {
        for (c, v) in out.iter_mut().zip(&scene.vertices[first..]) {
            *c = rc.to_clip(v.position.into());
        }
    });
    let ranges: Vec<Range<u32>> = objects.iter().map(|&o| scene.objects[o].triangles.clone()).collect();
    let prims = SceneTriangles::new(scene, &clip, ranges);
    let mut out = draw(scene, &rc, options, &prims, Visibility::ZBuffer, cancel);
    out.stats.time = start.elapsed();
    Ok(out)
}

/// Scene triangles from object ranges, with their corners transformed already.
struct SceneTriangles<'a> {
    scene: &'a RasterScene,
    clip: &'a [Vec4],
    ranges: Vec<Range<u32>>,
    /// Primitive index where each range starts.
    starts: Vec<usize>,
}

impl<'a> SceneTriangles<'a> {
    fn new(scene: &'a RasterScene, clip: &'a [Vec4], ranges: Vec<Range<u32>>) -> Self {
        let mut starts = Vec::with_capacity(ranges.len() + 1);
        let mut n = 0;
        for r in &ranges {
            starts.push(n);
            n += r.len();
        }
        starts.push(n);
        SceneTriangles { scene, clip, ranges, starts }
    }
}

const CORNERS: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];

impl Primitives for SceneTriangles<'_> {
    /// (range, triangle)
    type Cursor = (usize, u32);

    fn len(&self) -> usize {
        *self.starts.last().unwrap_or(&0)
    }

    fn cursor(&self, i: usize) -> (usize, u32) {
        let r = self
            .starts
            .partition_point(|&s| s <= i)
            .saturating_sub(1)
            .min(self.ranges.len().saturating_sub(1));
        (r, self.ranges.get(r).map_or(0, |range| range.start + (i - self.starts[r]) as u32))
    }

    #[inline]
    fn next(&self, (r, t): &mut (usize, u32)) -> ([ClipVertex; 3], u32) {
        while *t >= self.ranges[*r].end {
            *r += 1;
            *t = self.ranges[*r].start;
        }
        let tri = *t;
        *t += 1;
        let v = self.scene.triangles[tri as usize].v;
        (std::array::from_fn(|k| ClipVertex { pos: self.clip[v[k] as usize], bary: CORNERS[k] }), tri)
    }
}

/// What one chunk of the front end hands the tiles. Chunks stay apart (no copying into one
/// array); a screen triangle is named by [`pack`]ed (chunk, index), which sorts in submission
/// order.
#[derive(Default)]
pub(crate) struct Front {
    pub raster: Vec<RasterTri>,
    /// Each `raster` triangle's pixel bounds, packed apart for binning.
    pub boxes: Vec<[i32; 4]>,
    pub shade: Vec<ShadeTri>,
    /// Flat and Gouraud shading only.
    pub lit: Vec<CornerLight>,
    stats: RasterStats,
    backfacing: u64,
    hzb_reads: u64,
}

/// Bits of a screen triangle id for its index in its chunk: a chunk of `CHUNK` triangles
/// clipped into at most `MAX_VERTICES - 2` pieces each fits.
const INDEX_BITS: u32 = 15;
const _: () = assert!(CHUNK * (MAX_VERTICES - 2) < 1 << INDEX_BITS);

/// Most triangles one frame can submit (the chunk part of a packed id has 32 - INDEX_BITS
/// bits); beyond it triangles are counted as culled and not drawn.
pub const MAX_TRIANGLES: usize = CHUNK << (32 - INDEX_BITS);

#[inline]
pub(crate) fn pack(chunk: usize, index: usize) -> u32 {
    ((chunk as u32) << INDEX_BITS) | index as u32
}

#[inline]
pub(crate) fn unpack(id: u32) -> (usize, usize) {
    ((id >> INDEX_BITS) as usize, (id & ((1 << INDEX_BITS) - 1)) as usize)
}

/// The frame after the vertex stage: shared by the z-buffer and the painter. Once `cancel`
/// is raised, the chunks and tiles not yet begun are skipped.
pub(crate) fn draw<P: Primitives>(
    scene: &RasterScene,
    camera: &RasterCamera,
    options: &RasterOptions,
    prims: &P,
    visibility: Visibility,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> RasterOutput {
    let hooks = Hooks { cancel, ..Hooks::default() };
    draw_into(scene, camera, options, prims, visibility, &hooks, Target::Image(Vec::new())).0
}

/// [`draw`] with a z-buffer and the culling hooks, into the storage of `frame` when it is a
/// previous frame's pixels (a frame-sized buffer is then neither allocated, and page-faulted
/// in, nor cleared: the tiles overwrite every pixel).
pub(crate) fn draw_with<P: Primitives>(
    scene: &RasterScene,
    camera: &RasterCamera,
    options: &RasterOptions,
    prims: &P,
    hooks: &Hooks,
    frame: Vec<Rgb>,
) -> (RasterOutput, Readback) {
    draw_into(scene, camera, options, prims, Visibility::ZBuffer, hooks, Target::Image(frame))
}

/// A depth-only z-buffer pass (an occluder pass: no shading, no image) that writes the
/// frame's z-buffer (reversed depth, `-inf` where nothing was drawn) straight into `depth`,
/// resized to the frame with its storage reused.
pub(crate) fn draw_depth_into<P: Primitives>(
    scene: &RasterScene,
    camera: &RasterCamera,
    options: &RasterOptions,
    prims: &P,
    hooks: &Hooks,
    depth: &mut Vec<f32>,
) -> RasterStats {
    draw_into(scene, camera, options, prims, Visibility::ZBuffer, hooks, Target::Depth(depth)).0.stats
}

/// What a frame is drawn into.
enum Target<'a> {
    /// A shaded image, in this storage if it has the frame's size.
    Image(Vec<Rgb>),
    /// Depth only.
    Depth(&'a mut Vec<f32>),
}

fn draw_into<P: Primitives>(
    scene: &RasterScene,
    camera: &RasterCamera,
    options: &RasterOptions,
    prims: &P,
    visibility: Visibility,
    hooks: &Hooks,
    target: Target,
) -> (RasterOutput, Readback) {
    let t0 = Instant::now();
    let mut lights: Vec<RasterLight> = scene.lights.iter().map(|l| RasterLight::Scene(l.clone())).collect();
    if options.emitters_as_lights {
        lights.extend(scene.emitters.iter().map(|&e| RasterLight::Emitter(e)));
    }
    let lights = LightSet::new(&lights);
    let shader = Shader { scene, camera, lights: &lights, options };
    let (w, h) = (camera.width, camera.height);
    let clipper =
        Clipper { guard: (1.0 + 2.0 * GUARD_PIXELS / w as f32, 1.0 + 2.0 * GUARD_PIXELS / h as f32) };
    let corner_light = options.debug.is_none() && options.shading != Shading::Phong;
    let depth_only = matches!(target, Target::Depth(_));

    // Clip and set up, in chunks gathered in order.
    let n = prims.len().min(MAX_TRIANGLES);
    // One job per chunk (and below, per tile or band of tiles): rayon's default pieces of
    // several would leave a thread idle while the other finishes the piece holding the
    // busiest part of the frame.
    let chunks: Vec<Front> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .with_max_len(1)
        .map(|c| {
            if hooks.cancelled() {
                return Front::default();
            }
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let mut f = Front {
                raster: Vec::with_capacity(range.len()),
                boxes: Vec::with_capacity(range.len()),
                shade: Vec::with_capacity(range.len()),
                ..Default::default()
            };
            let mut poly = ClipPolygon::default();
            let mut sv = [ScreenVertex::default(); MAX_VERTICES];
            let mut cursor = prims.cursor(range.start);
            for _ in range {
                let (tri, source) = prims.next(&mut cursor);
                f.stats.triangles_in += 1;
                let verts: &[ClipVertex] = match clipper.clip(&tri, &mut poly) {
                    Clipped::Outside => {
                        f.stats.triangles_culled += 1;
                        continue;
                    }
                    Clipped::Inside => &tri,
                    Clipped::Cut => {
                        f.stats.triangles_clipped += 1;
                        poly.vertices()
                    }
                };
                for (s, v) in sv.iter_mut().zip(verts) {
                    *s = ScreenVertex::new(camera, v);
                }
                if let Some(front_negative) = hooks.cull_winding {
                    let area = setup::polygon_area2(&sv[..verts.len()]);
                    if area != 0 && (area > 0) == front_negative {
                        f.backfacing += 1;
                        continue;
                    }
                }
                if let Some(p) = hooks.pyramid
                    && p.occluded_coarse(&screen_footprint(&sv[..verts.len()]), &mut f.hzb_reads)
                {
                    f.stats.triangles_hidden += 1;
                    continue;
                }
                if depth_only {
                    for k in 1..verts.len() - 1 {
                        if let Some((r, _)) = setup::setup([sv[0], sv[k], sv[k + 1]], w, h) {
                            f.boxes.push(r.bbox);
                            f.raster.push(r);
                        }
                    }
                    continue;
                }
                let mut surface = None;
                for k in 1..verts.len() - 1 {
                    if let Some((r, weights)) = setup::setup([sv[0], sv[k], sv[k + 1]], w, h) {
                        let (surface, lit) = *surface.get_or_insert_with(|| shader.surface(source));
                        f.boxes.push(r.bbox);
                        f.raster.push(r);
                        f.shade.push(ShadeTri { weights, surface });
                        if corner_light {
                            f.lit.push(lit);
                        }
                    }
                }
            }
            f.stats.triangles_drawn = f.raster.len() as u64;
            f
        })
        .collect();
    let mut stats = RasterStats::default();
    let mut readback = Readback::default();
    for c in &chunks {
        stats += c.stats;
        readback.backfacing += c.backfacing;
        readback.hzb_reads += c.hzb_reads;
    }
    let excess = (prims.len() - n) as u64;
    stats.triangles_in += excess;
    stats.triangles_culled += excess;
    let tiles = Tiles::new(w, h, options.tile_size);
    let bins = Bins::build_boxes(
        &tiles,
        chunks
            .iter()
            .enumerate()
            .flat_map(|(c, f)| f.boxes.iter().enumerate().map(move |(i, b)| (pack(c, i), b))),
    );
    stats.bin_references = bins.references() as u64;
    stats.setup_time = t0.elapsed();

    // Every tile on its own.
    let t1 = Instant::now();
    let frame = w as usize * h as usize;
    let pixels = match target {
        Target::Depth(depth) => {
            depth.resize(frame, f32::NEG_INFINITY);
            stats.fragments += depth_bands(depth, &tiles, &bins, &chunks, hooks);
            stats.tile_time = t1.elapsed();
            stats.time = t0.elapsed();
            return (RasterOutput { image: HdrImage::new(0, 0), stats }, readback);
        }
        Target::Image(p) if p.len() == frame => p,
        Target::Image(_) => filled(Rgb::ZERO, frame),
    };
    // Each tile writes its pixels (and ids) straight into its rows of the frame.
    let mut image = HdrImage { width: w as usize, height: h as usize, pixels };
    if hooks.read_ids {
        readback.ids = filled(EMPTY, frame);
    }
    let rows = tile_rows(&mut image.pixels, &tiles);
    let id_rows = tile_rows(&mut readback.ids, &tiles);
    let tile_stats: Vec<RasterStats> = rows
        .into_par_iter()
        .zip(id_rows)
        .enumerate()
        .with_max_len(1)
        .map(|(t, (mut rows, mut ids))| {
            if hooks.cancelled() {
                return RasterStats::default();
            }
            draw_tile(&shader, &tiles, &bins, &chunks, t, visibility, hooks, &mut rows, &mut ids)
        })
        .collect();
    for s in tile_stats {
        stats += s;
    }
    stats.tile_time = t1.elapsed();
    stats.time = t0.elapsed();
    (RasterOutput { image, stats }, readback)
}

/// The film rectangle and nearest depth of a clipped polygon on the screen: what the
/// z-pyramid tests. Its pixels lie in the rectangle and, depth being affine on the screen,
/// none is nearer than its nearest corner (the pyramid's margin covers rounding).
fn screen_footprint(v: &[ScreenVertex]) -> Footprint {
    let s = 1.0 / setup::SUBPIXEL as f32;
    let mut rect = Rect::EMPTY;
    let mut z_near = f32::NEG_INFINITY;
    for p in v {
        rect.add(p.x as f32 * s, p.y as f32 * s);
        z_near = z_near.max(p.z);
    }
    Footprint { rect, z_near }
}

/// `n` copies of `v`, written in parallel (a frame-sized clear is a serial memset otherwise).
fn filled<T: Copy + Send + Sync>(v: T, n: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    out.par_extend(rayon::iter::repeat_n(v, n));
    out
}

/// Each tile's rows of the row-major frame `pixels` (none if it is empty), as disjoint
/// slices, so tiles can write their pixels in place in parallel.
fn tile_rows<'a, T>(pixels: &'a mut [T], tiles: &Tiles) -> Vec<Vec<&'a mut [T]>> {
    if pixels.is_empty() {
        // (An unread id buffer, every frame: no per-tile allocation for it.)
        return (0..tiles.count()).map(|_| Vec::new()).collect();
    }
    let mut out: Vec<Vec<&mut [T]>> =
        (0..tiles.count()).map(|_| Vec::with_capacity(tiles.size as usize)).collect();
    let (width, size) = (tiles.width as usize, tiles.size as usize);
    for (y, mut row) in pixels.chunks_exact_mut(width).enumerate() {
        let first = (y / size) * tiles.nx as usize;
        for list in &mut out[first..first + tiles.nx as usize] {
            let (mine, rest) = row.split_at_mut(size.min(row.len()));
            list.push(mine);
            row = rest;
        }
    }
    out
}

/// The depth-only z-buffer pass of [`draw_depth_into`]: each band of tile rows in parallel
/// draws its tiles into one reused tile buffer and copies it into the frame `dst` (every
/// pixel written, `-inf` where nothing was drawn). Returns the fragments.
fn depth_bands(dst: &mut [f32], tiles: &Tiles, bins: &Bins, chunks: &[Front], hooks: &Hooks) -> u64 {
    let width = tiles.width as usize;
    let band = width * tiles.size as usize;
    let masked = |x: u32, y: u32| hooks.mask.is_none_or(|m| m[y as usize * width + x as usize]);
    dst.par_chunks_mut(band)
        .with_max_len(1)
        .enumerate()
        .map(|(ty, dst)| {
            let mut fragments = 0;
            let mut tile: Vec<f32> = Vec::new();
            for tx in 0..tiles.nx as usize {
                let t = ty * tiles.nx as usize + tx;
                let r = tiles.rect(t);
                let list = bins.tile(t);
                let skip = list.is_empty()
                    || (hooks.mask.is_some() && !(r.y0..r.y1).any(|y| (r.x0..r.x1).any(|x| masked(x, y))));
                if skip {
                    for row in 0..(r.y1 - r.y0) as usize {
                        let d = row * width + r.x0 as usize;
                        dst[d..d + r.width()].fill(f32::NEG_INFINITY);
                    }
                    continue;
                }
                tile.clear();
                tile.resize(r.pixels(), f32::NEG_INFINITY);
                for &id in list {
                    let (c, i) = unpack(id);
                    fragments += raster::draw_depth(&chunks[c].raster[i], &r, &mut tile);
                }
                for (row, s) in tile.chunks_exact(r.width()).enumerate() {
                    let d = row * width + r.x0 as usize;
                    dst[d..d + r.width()].copy_from_slice(s);
                }
            }
            fragments
        })
        .sum()
}

/// Draw a tile's triangles in order; returns the fragments.
fn draw_list<F: Fragments>(chunks: &[Front], list: &[u32], rect: &TileRect, sink: &mut F) -> u64 {
    let mut fragments = 0;
    for &id in list {
        let (c, i) = unpack(id);
        fragments += raster::draw(&chunks[c].raster[i], id, rect, sink);
    }
    fragments
}

/// Rasterize tile `t`'s triangles, resolve visibility, shade into `rows` (the tile's rows of
/// the frame), and with [`Hooks::read_ids`] write the scene triangle seen at each pixel into
/// `id_rows` (left as they are, `EMPTY`, where the tile draws nothing).
#[allow(clippy::too_many_arguments)]
fn draw_tile(
    shader: &Shader,
    tiles: &Tiles,
    bins: &Bins,
    chunks: &[Front],
    t: usize,
    visibility: Visibility,
    hooks: &Hooks,
    rows: &mut [&mut [Rgb]],
    id_rows: &mut [&mut [u32]],
) -> RasterStats {
    let rect = tiles.rect(t);
    let n = rect.pixels();
    let mut stats = RasterStats::default();
    let list = bins.tile(t);
    let masked =
        |x: u32, y: u32| hooks.mask.is_none_or(|m| m[y as usize * tiles.width as usize + x as usize]);
    if hooks.mask.is_some() && !(rect.y0..rect.y1).any(|y| (rect.x0..rect.x1).any(|x| masked(x, y))) {
        rows.iter_mut().for_each(|r| r.fill(Rgb::ZERO));
        return stats;
    }
    if shader.options.debug == Some(DebugView::Coverage) {
        let mut counts = vec![0u32; n];
        stats.fragments = draw_list(chunks, list, &rect, &mut Coverage { counts: &mut counts });
        for (row, c) in rows.iter_mut().zip(counts.chunks_exact(rect.width())) {
            row.iter_mut().zip(c).for_each(|(p, &c)| *p = Rgb::splat(c as f32));
        }
        return stats;
    }
    let mut ids = vec![EMPTY; n];
    stats.fragments = match visibility {
        Visibility::ZBuffer => {
            let mut depth = vec![f32::NEG_INFINITY; n];
            draw_list(chunks, list, &rect, &mut ZBuffer { depth: &mut depth, ids: &mut ids })
        }
        Visibility::Painter => draw_list(chunks, list, &rect, &mut Painter { ids: &mut ids }),
    };
    const NO_LIGHT: CornerLight = [Lit { diffuse: Rgb::ZERO, specular: Rgb::ZERO }; 3];
    let uniform = shader.lights.uniform();
    let sky = shader.uniform_background();
    let w = rect.width();
    // Pixels near each other mostly see the same few triangles: fetch a triangle's data once
    // and keep it in a small cache (direct mapped by the scene triangle).
    let mut fetched: [Option<(u32, Fetched)>; FETCH_CACHE] = std::array::from_fn(|_| None);
    for ((ids, y), out) in ids.chunks_exact(w).zip(rect.y0..).zip(rows.iter_mut()) {
        // Runs of pixels that see the same screen triangle: what a pixel's shading reads is
        // looked up once per run, and the run's loop has no branch that changes within it.
        let mut start = 0;
        while start < w {
            let id = ids[start];
            let len = ids[start..].iter().take_while(|&&i| i == id).count();
            let xs = rect.x0 + start as u32..rect.x0 + (start + len) as u32;
            let out = &mut out[start..start + len];
            start += len;
            if id == EMPTY {
                if let (None, Some(bg)) = (hooks.mask, sky) {
                    out.fill(bg);
                    continue;
                }
                for (p, x) in out.iter_mut().zip(xs) {
                    *p = if masked(x, y) { shader.background(x, y) } else { Rgb::ZERO };
                }
                continue;
            }
            let (c, i) = unpack(id);
            let (front, st) = (&chunks[c], &chunks[c].shade[i]);
            let source = st.surface.source;
            let slot = &mut fetched[source as usize % FETCH_CACHE];
            let f = match slot {
                Some((s, f)) if *s == source => f,
                _ => &slot.insert((source, shader.fetch_for(&st.surface, uniform))).1,
            };
            let lit = front.lit.get(i).unwrap_or(&NO_LIGHT);
            if hooks.mask.is_none() {
                stats.pixels_shaded += len as u64;
                shader.run(xs, y, st, f, lit, out);
            } else {
                for (p, x) in out.iter_mut().zip(xs) {
                    *p = if masked(x, y) {
                        stats.pixels_shaded += 1;
                        shader.pixel(x, y, st, f, lit)
                    } else {
                        Rgb::ZERO
                    };
                }
            }
        }
    }
    for (out, ids) in id_rows.iter_mut().zip(ids.chunks_exact(w)) {
        for (o, &id) in out.iter_mut().zip(ids) {
            *o = if id == EMPTY {
                EMPTY
            } else {
                let (c, i) = unpack(id);
                chunks[c].shade[i].surface.source
            };
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::DebugView;
    use glam::{Affine3A, Vec3};
    use prism_core::{CameraKind, Mesh};
    use prism_scene::{Material, RenderSettings, Scene, Shape};
    use std::sync::Arc;

    fn scene_of(quads: &[[Vec3; 4]]) -> Scene {
        let camera = Camera::look_at(
            CameraKind::Orthographic { size: 16.0 },
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            16,
            16,
        )
        .unwrap();
        let mut s = Scene {
            settings: RenderSettings { ambient: Rgb::ONE, ..Default::default() },
            materials: vec![Material::default()],
            ..Scene::new("t", camera)
        };
        for (k, q) in quads.iter().enumerate() {
            let mesh =
                Mesh { positions: q.to_vec(), indices: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() };
            s.add_object(&format!("q{k}"), Shape::Mesh(Arc::new(mesh)), 0, Affine3A::IDENTITY);
        }
        s
    }

    fn square(x0: f32, y0: f32, x1: f32, y1: f32, z: f32) -> [Vec3; 4] {
        [Vec3::new(x0, y0, z), Vec3::new(x1, y0, z), Vec3::new(x1, y1, z), Vec3::new(x0, y1, z)]
    }

    #[test]
    fn stats_count_what_the_frame_did() {
        // In view (4 x 4 pixels), behind the camera plane, and crossing the far plane.
        let s = scene_of(&[
            square(-2.0, -2.0, 2.0, 2.0, 0.0),
            square(-2.0, -2.0, 2.0, 2.0, 6.0),
            [
                Vec3::new(4.0, 4.0, 1.0),
                Vec3::new(6.0, 4.0, 1.0),
                Vec3::new(6.0, 6.0, -20.0),
                Vec3::new(4.0, 6.0, -20.0),
            ],
        ]);
        let rs = RasterScene::new(&s);
        let opts = RasterOptions { far: Some(10.0), ..Default::default() };
        let out = render(&rs, &s.camera, &opts).unwrap();
        let st = out.stats;
        assert_eq!(st.triangles_in, 6);
        assert_eq!(st.triangles_culled, 2, "{st}");
        assert_eq!(st.triangles_clipped, 2, "{st}");
        // The square's 2, and the far-clipped triangles fanned into 2 + 1.
        assert_eq!(st.triangles_drawn, 5, "{st}");
        // 16 pixels of the square; the far-clipped strip covers the rest.
        let covered = out.image.pixels.iter().filter(|p| **p != Rgb::ZERO).count() as u64;
        assert_eq!(st.pixels_shaded, covered);
        assert_eq!(st.fragments, covered, "no overlap, so every fragment is shaded");
        assert!(covered > 16);
        assert!(st.time >= st.tile_time && st.bin_references >= st.triangles_drawn);
    }

    #[test]
    fn render_objects_draws_only_the_listed_objects_in_order() {
        let s = scene_of(&[square(-4.0, -4.0, 4.0, 4.0, 0.0), square(-2.0, -2.0, 2.0, 2.0, 0.0)]);
        let rs = RasterScene::new(&s);
        let ids = RasterOptions::with_debug(DebugView::TriangleId);
        let only_big = render_objects(&rs, &s.camera, &ids, &[0]).unwrap().image;
        assert!(only_big.pixels.iter().all(|p| p.x == 0.0 || p.x == 1.0 || p.x == 2.0));
        assert_eq!(only_big.pixels.iter().filter(|p| p.x > 0.0).count(), 64);
        // Coplanar squares: on ties the first drawn stays, so the order given decides.
        let small_first = render_objects(&rs, &s.camera, &ids, &[1, 0]).unwrap().image;
        assert!((3.0..=4.0).contains(&small_first.get(8, 8).x));
        let big_first = render_objects(&rs, &s.camera, &ids, &[0, 1]).unwrap().image;
        assert!((1.0..=2.0).contains(&big_first.get(8, 8).x));
        // Nothing listed, or an index out of range: the background.
        assert!(render_objects(&rs, &s.camera, &ids, &[7]).unwrap().image.pixels.iter().all(|p| p.x == 0.0));
    }

    #[test]
    fn bad_options_and_cameras_are_errors() {
        let s = scene_of(&[]);
        let rs = RasterScene::new(&s);
        let opts = RasterOptions { tile_size: 0, ..Default::default() };
        assert!(render(&rs, &s.camera, &opts).is_err());
        let mut cam = s.camera.clone();
        cam.height = 0;
        assert!(render(&rs, &cam, &RasterOptions::default()).is_err());
        // An empty scene is just the background.
        let out = render(&rs, &s.camera, &RasterOptions::default()).unwrap();
        assert_eq!(out.stats.triangles_in, 0);
        assert!(out.image.pixels.iter().all(|&p| p == s.settings.background));
    }
}
