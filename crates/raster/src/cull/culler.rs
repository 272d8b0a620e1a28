//! The culling renderer: a world's precomputed structures and the buffers reused from
//! frame to frame, and the frame: the camera's view, then one view per mirror seen (see
//! the module documentation of [`crate::cull`]).

use super::CullOptions;
use super::backface::FacePlanes;
use super::bvh::ObjectBvh;
use super::hzb::ZPyramid;
use super::portals::{self, Walk};
use super::project::Rect;
use super::pvs::{self, Pvs};
use super::stats::CullStats;
use super::view::view;
use crate::camera::RasterCamera;
use crate::error::Result;
use crate::options::RasterOptions;
use crate::pipeline::RasterOutput;
use crate::scene::RasterScene;
use crate::worlds::World;
use glam::{Vec3, Vec3A, Vec4};
use prism_core::{Aabb, Camera, HdrImage, Rgb};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::ops::Range;
use std::time::Instant;

/// A world ready to be drawn with culling.
pub struct Culler {
    c: Ctx,
    pvs: Pvs,
    b: Buffers,
}

/// What does not change from frame to frame.
pub(super) struct Ctx {
    pub(super) world: World,
    pub(super) scene: RasterScene,
    pub(super) bvh: ObjectBvh,
    pub(super) bounds: Vec<Aabb>,
    pub(super) triangles: Vec<u64>,
    pub(super) planes: FacePlanes,
    /// The portals of each cell, and whether an object is in no room (always drawn).
    pub(super) adjacent: Vec<Vec<usize>>,
    pub(super) roomless: Vec<bool>,
}

/// Reused from frame to frame.
#[derive(Default)]
pub(super) struct Buffers {
    pub(super) clip: Vec<Vec4>,
    pub(super) stamp: Vec<u32>,
    pub(super) frame: u32,
    pub(super) allowed: Vec<bool>,
    pub(super) through: Vec<bool>,
    pub(super) live: Vec<(u32, u64)>,
    pub(super) drawn: Vec<u32>,
    pub(super) pool: Vec<Vec<Range<u32>>>,
    pub(super) runs: Vec<Range<u32>>,
    pub(super) starts: Vec<usize>,
    pub(super) stack: Vec<(u32, u8)>,
    pub(super) heap: BinaryHeap<Reverse<(u32, u32, u8)>>,
    pub(super) occluders: Vec<u32>,
    pub(super) boxes: Vec<[Vec4; 8]>,
    pub(super) pyramid: ZPyramid,
    /// The occluder pass's z-buffer, kept for its storage (the pyramid's last level 0).
    pub(super) depth: Vec<f32>,
    pub(super) walk: Walk,
    /// Objects drawn in any view of the last frame.
    pub(super) frame_drawn: Vec<bool>,
    pub(super) union: Vec<u64>,
    /// A frame handed back by [`Culler::recycle`], drawn into next.
    pub(super) spare: Vec<Rgb>,
    /// The last mirror view's frame, drawn into by the next mirror view (every pixel of a
    /// masked view is written, zero outside the mask, so nothing stale shows).
    pub(super) mirror_spare: Vec<Rgb>,
}

/// One view of a frame: the camera's, or a mirror's.
pub(super) struct View<'a> {
    pub(super) camera: &'a Camera,
    pub(super) rc: &'a RasterCamera,
    /// A mirror view draws only what is in front of the mirror plane, not the mirror, from
    /// its room, through its rectangle, shading only the mirror's pixels.
    pub(super) plane: Option<(Vec3A, f32)>,
    pub(super) exclude: Option<usize>,
    pub(super) cell: Option<usize>,
    pub(super) rect: Rect,
    pub(super) mask: Option<&'a [bool]>,
    pub(super) read_ids: bool,
    /// Stop drawing when raised (see [`Culler::render_cancellable`]).
    pub(super) cancel: Option<&'a std::sync::atomic::AtomicBool>,
}

impl Culler {
    /// Tessellate the world and build what culling needs (the PVS sets come later, cell by
    /// cell, with `pvs::RAYS_PER_CELL` rays each).
    pub fn new(world: World) -> Culler {
        Culler::with_pvs_rays(world, pvs::RAYS_PER_CELL)
    }

    pub fn with_pvs_rays(world: World, rays_per_cell: u32) -> Culler {
        let scene = RasterScene::new(&world.scene);
        assert_eq!(scene.objects.len(), world.scene.objects.len(), "every world object tessellates");
        let bounds: Vec<Aabb> = scene.objects.iter().map(|o| o.bounds).collect();
        let tris: Vec<u32> = scene.objects.iter().map(|o| o.triangles.len() as u32).collect();
        let bvh = ObjectBvh::build(&bounds, &tris);
        let mut adjacent = vec![Vec::new(); world.cells.len()];
        for (p, portal) in world.portals.iter().enumerate() {
            for &c in &portal.cells {
                adjacent[c].push(p);
            }
        }
        let mut roomless = vec![true; bounds.len()];
        for c in &world.cells {
            for &o in &c.objects {
                roomless[o as usize] = false;
            }
        }
        let b = Buffers {
            clip: vec![Vec4::ZERO; scene.vertices.len()],
            stamp: vec![0; scene.vertices.len()],
            allowed: vec![true; bounds.len()],
            through: vec![false; bounds.len()],
            frame_drawn: vec![false; bounds.len()],
            live: vec![(0, 0); bvh.nodes.len()],
            ..Default::default()
        };
        Culler {
            pvs: Pvs::new(world.cells.len(), rays_per_cell),
            c: Ctx {
                planes: FacePlanes::new(&scene),
                triangles: tris.iter().map(|&t| t as u64).collect(),
                world,
                scene,
                bvh,
                bounds,
                adjacent,
                roomless,
            },
            b,
        }
    }

    pub fn world(&self) -> &World {
        &self.c.world
    }

    pub fn scene(&self) -> &RasterScene {
        &self.c.scene
    }

    pub fn bvh(&self) -> &ObjectBvh {
        &self.c.bvh
    }

    pub fn pvs(&self) -> &Pvs {
        &self.pvs
    }

    /// Which objects the last frame drew, in any of its views.
    pub fn drawn(&self) -> &[bool] {
        &self.b.frame_drawn
    }

    /// The rooms the last portal walk reached, with their rectangles.
    pub fn last_walk(&self) -> &[(usize, Rect)] {
        &self.b.walk.visits
    }

    /// Build the PVS sets of the cells these cameras are in (so no frame pays for them).
    pub fn precompute_pvs<'a>(&mut self, cameras: impl IntoIterator<Item = &'a Camera>) {
        let c = &self.c;
        let eyes: Vec<Vec3A> = cameras.into_iter().map(|c| c.position()).collect();
        self.pvs.precompute(&c.world, &c.scene, &c.bvh, eyes.into_iter());
        for m in &c.world.mirrors {
            self.pvs.set(m.cell, &c.world, &c.scene, &c.bvh);
        }
    }

    /// The camera's near and far planes for this world: fitted to all of it, whatever is
    /// culled, so that culling never changes depth precision or clipping.
    pub fn raster_camera(&self, camera: &Camera, options: &RasterOptions) -> Result<RasterCamera> {
        RasterCamera::fitted(camera, &self.c.scene.bounds, options.near, options.far)
    }

    /// Hand back a frame's image once done with it: the next frame is drawn into its storage
    /// (as a realtime renderer reuses its framebuffer) instead of a new one.
    pub fn recycle(&mut self, image: HdrImage) {
        self.b.spare = image.pixels;
    }

    /// Draw the world as `camera` sees it, culling with `cull`.
    pub fn render(
        &mut self,
        camera: &Camera,
        options: &RasterOptions,
        cull: &CullOptions,
    ) -> Result<(RasterOutput, CullStats)> {
        self.render_cancellable(camera, options, cull, None)
    }

    /// [`Culler::render`] that stops drawing once `cancel` is raised (an interactive viewer's
    /// camera moved): the screen tiles not yet begun are left black, and the caller, which
    /// raised the flag, throws the frame away.
    pub fn render_cancellable(
        &mut self,
        camera: &Camera,
        options: &RasterOptions,
        cull: &CullOptions,
        cancel: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<(RasterOutput, CullStats)> {
        let start = Instant::now();
        options.validate()?;
        let rc = self.raster_camera(camera, options)?;
        let mut stats = CullStats::default();
        self.b.frame_drawn.fill(false);
        let has_mirrors = !self.c.world.mirrors.is_empty();
        let main = View {
            camera,
            rc: &rc,
            plane: None,
            exclude: None,
            cell: None,
            rect: Rect::screen(&rc),
            mask: None,
            read_ids: has_mirrors,
            cancel,
        };
        let (mut out, readback) = view(&self.c, &mut self.pvs, &mut self.b, &main, options, cull, &mut stats);
        for k in 0..self.c.world.mirrors.len() {
            let m = self.c.world.mirrors[k].clone();
            let range = self.c.scene.objects[m.object].triangles.clone();
            let mask: Vec<bool> = readback.ids.iter().map(|id| range.contains(id)).collect();
            let (n, d) = m.plane();
            if !mask.contains(&true) || Vec3::from(camera.position()).dot(n) + d <= 0.0 {
                continue;
            }
            let mirrored = portals::reflect(camera, n, d);
            let rc2 = self.raster_camera(&mirrored, options)?;
            let Some(rect) = portals::polygon_rect(&rc2, &m.polygon) else { continue };
            let mirror_view = View {
                camera: &mirrored,
                rc: &rc2,
                plane: Some((n.into(), d)),
                exclude: Some(m.object),
                cell: Some(m.cell),
                rect: rect.intersect(&Rect::screen(&rc2)),
                mask: Some(&mask),
                read_ids: false,
                cancel,
            };
            let (reflected, _) =
                view(&self.c, &mut self.pvs, &mut self.b, &mirror_view, options, cull, &mut stats);
            let material = self.c.scene.triangles[range.start as usize].material;
            let k = self.c.scene.materials[material as usize].mirror;
            for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                let r = reflected.image.pixels[i];
                let p = &mut out.image.pixels[i];
                *p = if options.debug.is_some() { r } else { *p + r * k };
            }
            out.stats += reflected.stats;
            self.b.mirror_spare = reflected.image.pixels;
        }
        stats.time = start.elapsed();
        out.stats.time = stats.time;
        Ok((out, stats))
    }
}

/// Draw the world as `camera` sees it with the culling stages in `cull`; its statistics.
pub fn render_culled(
    culler: &mut Culler,
    camera: &Camera,
    options: &RasterOptions,
    cull: &CullOptions,
) -> Result<(RasterOutput, CullStats)> {
    culler.render(camera, options, cull)
}

#[cfg(test)]
mod cancel_tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};

    #[test]
    fn a_raised_cancel_flag_draws_nothing_and_a_lowered_one_changes_nothing() {
        let world = crate::worlds::world("rooms").expect("the rooms");
        let mut camera = world.scene.camera.clone();
        (camera.width, camera.height) = (160, 90);
        let mut c = Culler::new(world);
        let (o, cull) = (RasterOptions::default(), CullOptions::conservative());
        let (a, sa) = c.render(&camera, &o, &cull).unwrap();
        let flag = AtomicBool::new(false);
        let (b, sb) = c.render_cancellable(&camera, &o, &cull, Some(&flag)).unwrap();
        assert_eq!(a.image.pixels, b.image.pixels);
        assert_eq!(sa.counts(), sb.counts());
        assert!(a.stats.triangles_drawn > 0);
        flag.store(true, Ordering::Relaxed);
        let (x, _) = c.render_cancellable(&camera, &o, &cull, Some(&flag)).unwrap();
        assert_eq!((x.stats.triangles_drawn, x.stats.fragments), (0, 0), "{:?}", x.stats);
    }
}
