//! Direct volume rendering (sections 10, 10.1, 10.2 and 10.4 of the notes): four ways of
//! turning a volume and a [`TransferFunction`](crate::transfer::TransferFunction) into an
//! image.
//!
//! * [`raycast`]: a ray per pixel through the volume, trilinear samples at sub-voxel steps,
//!   front-to-back compositing with early ray termination and empty-space skipping; MIP,
//!   average and shaded isosurface modes.
//! * [`shear_warp`]: Lacroute and Levoy's factorisation: composite the slices of the
//!   principal axis into a sheared intermediate image, then warp it to the screen.
//! * [`splat`]: Westover's splatting: every visible voxel thrown onto the image as a Gaussian
//!   footprint, back to front.
//! * [`slices`]: proxy geometry: axis-aligned or view-aligned slice polygons, each sampled
//!   from the volume and blended back to front (what a GPU does with 3D textures).
//!
//! All four take a [`PreparedVolume`] (the volume plus view-independent acceleration data:
//! a min/max grid of bricks, gradients and axis-permuted copies, each built on first use), a
//! transfer function and any [`prism_core::Camera`] (an [`OrbitCamera`] makes one around the
//! volume), and return a [`RenderOutput`]: premultiplied RGBA, the image composited over a
//! background colour, and [`RenderStats`] counters. They run in parallel on rayon's current
//! pool (use `ThreadPool::install` to choose the thread count).
//!
//! # Conventions
//!
//! * Compositing is the correct front-to-back "over" with premultiplied colours (Levoy's
//!   erratum to Figure 28): `C += (1 - A) a_i c_i`, `A += (1 - A) a_i`. Back-to-front methods
//!   use the equivalent `C = a_i c_i + (1 - a_i) C`.
//! * Steps are in *voxel lengths*: multiples of the smallest voxel spacing, in world space.
//!   Opacities of the transfer function are per its `reference_step` and are corrected for
//!   the actual distance between samples, `alpha' = 1 - (1 - alpha)^(step / reference)`.
//! * The volume occupies the box between its first and last sample centres (voxel
//!   coordinates `0..=n-1` on each axis), as in VTK.
//! * Shading is Blinn-Phong with the normal along minus the gradient (pointing from high
//!   values to low), flipped toward the viewer when two-sided. The light vector `L` is the
//!   unit vector from the sample to the light, computed before the half vector
//!   `H = normalize(L + V)` (the shader of Appendix C uses `L` before setting it).

use std::sync::OnceLock;
use std::time::Instant;

use glam::{Affine3A, Mat3, Vec2, Vec3, Vec3A, Vec4};
use prism_core::{Aabb, Camera, HdrImage, Ray, Rgb};
use rayon::prelude::*;

use crate::volume::AnyVolume;

/// Runs `$body` with `$v` bound to the typed volume inside an [`AnyVolume`].
macro_rules! dispatch {
    ($any:expr, $v:ident => $body:expr) => {
        match $any {
            $crate::volume::AnyVolume::U8($v) => $body,
            $crate::volume::AnyVolume::U16($v) => $body,
            $crate::volume::AnyVolume::I16($v) => $body,
            $crate::volume::AnyVolume::F32($v) => $body,
        }
    };
}

mod camera;
pub mod cancel;
pub(crate) mod grid;
pub mod raycast;
pub mod shear_warp;
pub mod slices;
pub mod splat;
mod window;

pub use camera::{OrbitCamera, Projection};
pub use grid::BrickGrid;
pub use raycast::{Classify, Mode, RayCastSettings, Simd};
pub use shear_warp::{Factorization, ShearWarpSettings, factorize};
pub use slices::{SliceOrientation, SlicePlane, SliceSettings, SliceStack, slice_polygon};
pub use splat::SplatSettings;
pub use window::SampleWindow;

/// Voxels along each side of a brick of the empty-space-skipping grid.
pub const DEFAULT_BRICK_SIZE: usize = 8;

/// A volume with what the renderers need besides it: its geometry, a min/max brick grid for
/// empty-space skipping, and (built on first use) per-voxel gradients and axis-permuted
/// copies for shear-warp.
pub struct PreparedVolume {
    volume: AnyVolume,
    bricks: BrickGrid,
    gradients: OnceLock<Vec<Vec3A>>,
    permuted: [OnceLock<AnyVolume>; 3],
    to_voxel: Affine3A,
    to_world: Affine3A,
    /// World gradient = `normal_matrix * voxel gradient`.
    normal_matrix: Mat3,
    min_spacing: f32,
    value_range: (f32, f32),
    /// A brick of a larger volume: where its rays sample (see [`SampleWindow`]).
    window: Option<SampleWindow>,
}

impl PreparedVolume {
    /// Prepares `volume` with bricks of [`DEFAULT_BRICK_SIZE`] voxels.
    pub fn new(volume: impl Into<AnyVolume>) -> PreparedVolume {
        PreparedVolume::with_brick_size(volume, DEFAULT_BRICK_SIZE)
    }

    /// Prepares `volume` with bricks of `brick_size` voxels a side (at least 1).
    pub fn with_brick_size(volume: impl Into<AnyVolume>, brick_size: usize) -> PreparedVolume {
        let volume = volume.into();
        let bricks = dispatch!(&volume, v => BrickGrid::build(v, brick_size.max(1)));
        let spacing = volume.spacing();
        let m = volume.direction() * Mat3::from_diagonal(spacing);
        let to_world = Affine3A::from_mat3_translation(m, volume.origin());
        let normal_matrix = volume.direction() * Mat3::from_diagonal(spacing.recip());
        let min_spacing = spacing.min_element();
        let value_range = volume.value_range();
        PreparedVolume {
            volume,
            bricks,
            gradients: OnceLock::new(),
            permuted: [OnceLock::new(), OnceLock::new(), OnceLock::new()],
            to_voxel: to_world.inverse(),
            to_world,
            normal_matrix,
            min_spacing,
            value_range,
            window: None,
        }
    }

    /// This volume as a brick of a larger one: its rays take the larger volume's sample
    /// positions inside the window's own box only (sort-last rendering).
    pub fn with_sample_window(mut self, window: SampleWindow) -> PreparedVolume {
        self.window = Some(window);
        self
    }

    pub fn volume(&self) -> &AnyVolume {
        &self.volume
    }

    pub fn dims(&self) -> [usize; 3] {
        self.volume.dims()
    }

    pub fn bricks(&self) -> &BrickGrid {
        &self.bricks
    }

    /// The smallest voxel spacing: the world length of one "voxel length" step.
    pub fn voxel_length(&self) -> f32 {
        self.min_spacing
    }

    /// Voxel coordinates to world.
    pub fn to_world(&self) -> Affine3A {
        self.to_world
    }

    /// World to voxel coordinates.
    pub fn to_voxel(&self) -> Affine3A {
        self.to_voxel
    }

    /// The world-space bounding box of the sample centres.
    pub fn world_bounds(&self) -> Aabb {
        let [nx, ny, nz] = self.dims();
        let top = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        Aabb::new(Vec3::ZERO, top).transformed(&self.to_world)
    }

    /// The world-space centre of the volume.
    pub fn center(&self) -> Vec3 {
        let [nx, ny, nz] = self.dims();
        let mid = 0.5 * Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        self.to_world.transform_point3(mid)
    }

    /// Per-voxel gradients (central differences, as [`Volume::gradient_at`](crate::Volume::gradient_at)), built on first
    /// use.
    pub fn gradients(&self) -> &[Vec3A] {
        self.gradients.get_or_init(|| dispatch!(&self.volume, v => grid::gradient_volume(v)))
    }

    /// The volume with its axes permuted so that `axis` varies slowest: the layout shear-warp
    /// wants for slices across `axis`. Axis 2 (z) is the volume itself.
    pub(crate) fn permuted(&self, axis: usize) -> &AnyVolume {
        if axis == 2 {
            return &self.volume;
        }
        self.permuted[axis].get_or_init(|| dispatch!(&self.volume, v => grid::permute(v, axis).into_any()))
    }

    /// The voxel-space ray of a world ray, clipped to the volume's box; `None` if it misses.
    pub(crate) fn voxel_ray(&self, ray: &Ray) -> Option<VoxelRay> {
        let o = self.to_voxel.transform_point3(Vec3::from(ray.origin));
        let d = self.to_voxel.transform_vector3(Vec3::from(ray.dir));
        self.clip(o, d, Vec3::from(ray.dir), ray.t_min.max(0.0), ray.t_max)
    }

    /// Clips the voxel-space ray `o + d t` (`t` in world distance along the unit world
    /// direction `world_dir`) to the volume box within `t0..t1`.
    #[inline]
    pub(crate) fn clip(
        &self,
        o: Vec3,
        d: Vec3,
        world_dir: Vec3,
        mut t0: f32,
        mut t1: f32,
    ) -> Option<VoxelRay> {
        if let Some(w) = &self.window {
            let (t0, t1) = w.clip(o, d, t0, t1)?;
            return Some(VoxelRay { o, d, t0, t1, world_dir });
        }
        let [nx, ny, nz] = self.dims();
        let top = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
        for a in 0..3 {
            if d[a].abs() < 1e-12 {
                if o[a] < 0.0 || o[a] > top[a] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[a];
            let (mut ta, mut tb) = (-o[a] * inv, (top[a] - o[a]) * inv);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
        (t1 > t0).then_some(VoxelRay { o, d, t0, t1, world_dir })
    }

    /// The value range of the volume.
    pub fn value_range(&self) -> (f32, f32) {
        self.value_range
    }
}

/// A ray in voxel coordinates: `p(t) = o + d t`, `t` in world distance along a unit world
/// direction, clipped to the volume box as `t0..t1`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct VoxelRay {
    pub o: Vec3,
    pub d: Vec3,
    pub t0: f32,
    pub t1: f32,
    pub world_dir: Vec3,
}

impl VoxelRay {
    /// A placeholder that no renderer marches (zero length).
    pub const NONE: VoxelRay =
        VoxelRay { o: Vec3::ZERO, d: Vec3::ZERO, t0: 0.0, t1: 0.0, world_dir: Vec3::ZERO };

    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Counters of one render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Rays (or pixels) that met the volume.
    pub rays: u64,
    /// Samples taken: interpolations of the volume (ray samples, slice samples, splats).
    pub samples: u64,
    /// Sample positions skipped by empty-space skipping (bricks whose value range maps to
    /// zero opacity).
    pub skipped_empty: u64,
    /// Sample positions skipped because the ray (or pixel) was already opaque.
    pub skipped_early: u64,
    /// Rays stopped by early ray termination.
    pub terminated_early: u64,
    /// Wall time of the render, in milliseconds.
    pub millis: f64,
}

impl RenderStats {
    pub fn add(&mut self, o: &RenderStats) {
        self.rays += o.rays;
        self.samples += o.samples;
        self.skipped_empty += o.skipped_empty;
        self.skipped_early += o.skipped_early;
        self.terminated_early += o.terminated_early;
    }

    /// Every sample position: taken plus skipped.
    pub fn positions(&self) -> u64 {
        self.samples + self.skipped_empty + self.skipped_early
    }

    /// Share of the positions that empty-space skipping saved.
    pub fn empty_share(&self) -> f64 {
        self.skipped_empty as f64 / self.positions().max(1) as f64
    }

    /// Share of the positions that early termination saved.
    pub fn early_share(&self) -> f64 {
        self.skipped_early as f64 / self.positions().max(1) as f64
    }

    /// Samples taken per second of wall time.
    pub fn samples_per_second(&self) -> f64 {
        self.samples as f64 / (self.millis * 1e-3).max(1e-9)
    }
}

/// What a renderer returns.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub width: usize,
    pub height: usize,
    /// Premultiplied colour and opacity per pixel, row 0 at the top.
    pub rgba: Vec<Vec4>,
    /// `rgba` composited over the background colour of the settings.
    pub image: HdrImage,
    pub stats: RenderStats,
}

impl RenderOutput {
    pub(crate) fn new(
        width: usize,
        height: usize,
        rgba: Vec<Vec4>,
        background: Rgb,
        stats: RenderStats,
    ) -> Self {
        let image = over(width, height, &rgba, background);
        RenderOutput { width, height, rgba, image, stats }
    }

    /// The image composited over another background.
    pub fn over(&self, background: Rgb) -> HdrImage {
        over(self.width, self.height, &self.rgba, background)
    }

    /// Opacity of pixel `(x, y)`.
    pub fn alpha(&self, x: usize, y: usize) -> f32 {
        self.rgba[y * self.width + x].w
    }

    /// Mean absolute difference of the premultiplied RGBA channels from another render of
    /// the same size.
    pub fn mean_abs_diff(&self, other: &RenderOutput) -> f32 {
        assert_eq!((self.width, self.height), (other.width, other.height), "image sizes differ");
        let s: f64 =
            self.rgba.iter().zip(&other.rgba).map(|(a, b)| (*a - *b).abs().element_sum() as f64).sum();
        (s / (4 * self.rgba.len().max(1)) as f64) as f32
    }

    /// Largest absolute difference of any premultiplied RGBA channel.
    pub fn max_abs_diff(&self, other: &RenderOutput) -> f32 {
        assert_eq!((self.width, self.height), (other.width, other.height), "image sizes differ");
        self.rgba.iter().zip(&other.rgba).map(|(a, b)| (*a - *b).abs().max_element()).fold(0.0, f32::max)
    }
}

fn over(width: usize, height: usize, rgba: &[Vec4], bg: Rgb) -> HdrImage {
    let pixels = rgba.iter().map(|p| p.truncate() + (1.0 - p.w) * bg).collect();
    HdrImage { width, height, pixels }
}

/// Where the light comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A light at the eye: `L = V`.
    Headlight,
    /// A distant light; the vector points from the scene toward the light (world space).
    Directional(Vec3),
    /// A point light at a world position: `L = normalize(position - P)` per sample.
    Point(Vec3),
}

/// Blinn-Phong local illumination of gradient normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shading {
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    /// Flip normals that face away from the viewer (volumes have no inside or outside).
    pub two_sided: bool,
    pub light: Light,
    pub light_color: Rgb,
}

impl Default for Shading {
    fn default() -> Self {
        Shading {
            ambient: 0.2,
            diffuse: 0.7,
            specular: 0.3,
            shininess: 24.0,
            two_sided: true,
            light: Light::Headlight,
            light_color: Rgb::ONE,
        }
    }
}

impl Shading {
    /// Shades a premultiplied colour `c` of opacity `a` at world point `p` seen along the
    /// unit world direction `dir`, with world gradient `g`.
    #[inline]
    pub(crate) fn shade(&self, c: Vec3A, a: f32, g: Vec3A, p: impl FnOnce() -> Vec3A, dir: Vec3A) -> Vec3A {
        let len2 = g.length_squared();
        // No gradient (or NaN): lit as if facing the light, no highlight.
        if len2.is_nan() || len2 <= 1e-20 {
            return c * (self.ambient + self.diffuse);
        }
        let v = -dir;
        let mut n = -g * len2.sqrt().recip();
        if self.two_sided && n.dot(v) < 0.0 {
            n = -n;
        }
        let l = match self.light {
            Light::Headlight => v,
            Light::Directional(d) => Vec3A::from(d).normalize_or_zero(),
            Light::Point(pos) => (Vec3A::from(pos) - p()).normalize_or_zero(),
        };
        let ndl = n.dot(l);
        let mut out = c * (self.ambient + self.diffuse * ndl.max(0.0));
        if ndl > 0.0 && self.specular > 0.0 {
            let h = (l + v).normalize_or_zero();
            let nh = n.dot(h).max(0.0);
            out += Vec3A::from(self.light_color) * (self.specular * a * pow(nh, self.shininess));
        }
        out
    }
}

/// `x^e`, by squaring when `e` is a small whole number.
#[inline]
fn pow(x: f32, e: f32) -> f32 {
    if (0.0..=256.0).contains(&e) && e.fract() == 0.0 {
        let mut n = e as u32;
        let (mut base, mut acc) = (x, 1.0f32);
        while n > 0 {
            if n & 1 == 1 {
                acc *= base;
            }
            base *= base;
            n >>= 1;
        }
        acc
    } else {
        x.powf(e)
    }
}

/// The ray through the centre of pixel `(x, y)`.
#[inline]
pub(crate) fn pixel_ray(camera: &Camera, x: usize, y: usize) -> Ray {
    camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.0)
}

/// Pixel rays in voxel space, cheaply: for pinhole and orthographic cameras the ray through
/// film point `(x, y)` is linear in `x` and `y` before normalisation, so a ray costs a few
/// multiply-adds and one square root instead of [`Camera::generate_ray`] and two transforms.
/// Other cameras fall back to those.
pub(crate) struct RayGen<'a> {
    camera: &'a Camera,
    pv: &'a PreparedVolume,
    fast: Option<FastRays>,
}

/// `world(x, y) = base + x dx + y dy` for the direction (pinhole) or the origin
/// (orthographic), and the same in voxel space.
struct FastRays {
    ortho: bool,
    base_w: Vec3A,
    dx_w: Vec3A,
    dy_w: Vec3A,
    base_v: Vec3A,
    dx_v: Vec3A,
    dy_v: Vec3A,
    /// Pinhole: the eye in voxel space; orthographic: the direction, world and voxel.
    eye_v: Vec3A,
    dir_w: Vec3A,
    dir_v: Vec3A,
}

impl<'a> RayGen<'a> {
    pub fn new(camera: &'a Camera, pv: &'a PreparedVolume) -> Self {
        let (w, h) = (camera.width.max(1) as f32, camera.height.max(1) as f32);
        let s = w.min(h);
        let half = |smaller: f32| Vec2::new(smaller * w / s, smaller * h / s);
        let m = camera.to_world.matrix3;
        let lv = pv.to_voxel.matrix3;
        let fast = match camera.kind {
            prism_core::CameraKind::Pinhole { fov } => {
                let e = half((fov * 0.5).tan());
                // Camera-space direction: ((2x/W - 1) e.x, (1 - 2y/H) e.y, -1).
                let base_w = m * Vec3A::new(-e.x, e.y, -1.0);
                let dx_w = m * Vec3A::new(2.0 * e.x / w, 0.0, 0.0);
                let dy_w = m * Vec3A::new(0.0, -2.0 * e.y / h, 0.0);
                Some(FastRays {
                    ortho: false,
                    base_w,
                    dx_w,
                    dy_w,
                    base_v: lv * base_w,
                    dx_v: lv * dx_w,
                    dy_v: lv * dy_w,
                    eye_v: pv.to_voxel.transform_point3a(camera.to_world.translation),
                    dir_w: Vec3A::ZERO,
                    dir_v: Vec3A::ZERO,
                })
            }
            prism_core::CameraKind::Orthographic { size } => {
                let e = half(size * 0.5);
                let base_w = camera.to_world.transform_point3a(Vec3A::new(-e.x, e.y, 0.0));
                let dx_w = m * Vec3A::new(2.0 * e.x / w, 0.0, 0.0);
                let dy_w = m * Vec3A::new(0.0, -2.0 * e.y / h, 0.0);
                let dir_w = (m * Vec3A::NEG_Z).normalize();
                Some(FastRays {
                    ortho: true,
                    base_w,
                    dx_w,
                    dy_w,
                    base_v: pv.to_voxel.transform_point3a(base_w),
                    dx_v: lv * dx_w,
                    dy_v: lv * dy_w,
                    eye_v: Vec3A::ZERO,
                    dir_w,
                    dir_v: lv * dir_w,
                })
            }
            _ => None,
        };
        RayGen { camera, pv, fast }
    }

    /// The clipped voxel-space ray through the centre of pixel `(x, y)`.
    #[inline]
    pub fn ray(&self, x: usize, y: usize) -> Option<VoxelRay> {
        let Some(f) = &self.fast else {
            return self.pv.voxel_ray(&pixel_ray(self.camera, x, y));
        };
        let (fx, fy) = (x as u32 as f32 + 0.5, y as u32 as f32 + 0.5);
        if f.ortho {
            let o = f.base_v + f.dx_v * fx + f.dy_v * fy;
            self.pv.clip(o.into(), f.dir_v.into(), f.dir_w.into(), 0.0, f32::INFINITY)
        } else {
            let dw = f.base_w + f.dx_w * fx + f.dy_w * fy;
            let inv = dw.length_recip();
            let dv = (f.base_v + f.dx_v * fx + f.dy_v * fy) * inv;
            self.pv.clip(f.eye_v.into(), dv.into(), (dw * inv).into(), 0.0, f32::INFINITY)
        }
    }
}

/// Side of the square tiles the image is split into for parallel rendering.
pub(crate) const TILE: usize = 16;

/// A flag that stops a frame in flight (see [`cancel`]); `None` never stops.
pub(crate) type Stop<'a> = Option<&'a std::sync::atomic::AtomicBool>;

/// Whether `stop` has been raised.
#[inline]
pub(crate) fn stopped(stop: Stop) -> bool {
    stop.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
}

/// Renders every pixel with `f(x, y, stats)`, in parallel over square tiles (those not yet
/// begun when `stop` is raised stay transparent).
pub(crate) fn render_pixels(
    width: usize,
    height: usize,
    stop: Stop,
    f: impl Fn(usize, usize, &mut RenderStats) -> Vec4 + Sync,
) -> (Vec<Vec4>, RenderStats) {
    render_tiles(width, height, stop, |(x0, y0, x1, y1), px, stats| {
        for y in y0..y1 {
            for x in x0..x1 {
                px[(y - y0) * (x1 - x0) + x - x0] = f(x, y, stats);
            }
        }
    })
}

/// Columns and rows of the ray packets of the SIMD ray caster: 4 x 2, so that the eight
/// rays of a packet stay close through the volume and read the same bricks.
pub(crate) const PACKET: (usize, usize) = (4, 2);

/// Splits the image into square tiles of [`TILE`] pixels (a multiple of the packet size),
/// fills each with `fill((x0, y0, x1, y1), pixels, stats)` in parallel and stitches them:
/// the same tiles whatever the thread count, so images and counters are deterministic.
/// Tiles not yet begun when `stop` is raised are left transparent.
pub(crate) fn render_tiles(
    width: usize,
    height: usize,
    stop: Stop,
    fill: impl Fn((usize, usize, usize, usize), &mut [Vec4], &mut RenderStats) + Sync,
) -> (Vec<Vec4>, RenderStats) {
    let tx = width.div_ceil(TILE);
    let ty = height.div_ceil(TILE);
    let tiles: Vec<(Vec<Vec4>, RenderStats)> = (0..tx * ty)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
            let (x1, y1) = ((x0 + TILE).min(width), (y0 + TILE).min(height));
            let mut stats = RenderStats::default();
            let mut px = vec![Vec4::ZERO; (x1 - x0) * (y1 - y0)];
            if !stopped(stop) {
                fill((x0, y0, x1, y1), &mut px, &mut stats);
            }
            (px, stats)
        })
        .collect();
    let mut out = vec![Vec4::ZERO; width * height];
    let mut stats = RenderStats::default();
    for (t, (px, s)) in tiles.into_iter().enumerate() {
        stats.add(&s);
        let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
        let w = (x0 + TILE).min(width) - x0;
        for (r, row) in px.chunks(w).enumerate() {
            out[(y0 + r) * width + x0..][..w].copy_from_slice(row);
        }
    }
    (out, stats)
}

/// Milliseconds since `t`.
pub(crate) fn millis_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The principal axis of a voxel-space direction (largest absolute component) and the two
/// others in memory order.
pub(crate) fn principal_axes(d: Vec3) -> [usize; 3] {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        [1, 2, 0]
    } else if a.y >= a.z {
        [0, 2, 1]
    } else {
        [0, 1, 2]
    }
}

/// The view direction of a camera at the volume: the voxel-space direction of the ray
/// through the image centre, or (for a pinhole camera) from the eye to the volume centre.
pub(crate) fn view_direction_voxel(pv: &PreparedVolume, camera: &Camera) -> Vec3 {
    let c = pixel_ray(camera, camera.width as usize / 2, camera.height as usize / 2);
    let dir = match camera.kind {
        prism_core::CameraKind::Orthographic { .. } => Vec3::from(c.dir),
        _ => (pv.center() - Vec3::from(camera.position())).normalize_or(Vec3::from(c.dir)),
    };
    pv.to_voxel.transform_vector3(dir)
}
