//! Lines over a rendered frame: the radiosity wireframe, the main camera's frustum in the
//! god view, acceleration-structure cells. World-space segments are clipped to the near
//! plane in camera space and to the screen in film space, then stepped pixel by pixel with
//! 1/depth interpolated linearly (as it is in screen space), and hidden behind nearer
//! surfaces of a depth buffer when one is given.

use glam::{Vec3, Vec3A};
use prism_core::{HdrImage, Rgb};
use prism_raster::RasterCamera;

/// A line is hidden where the depth buffer is nearer than its own depth by this share.
const DEPTH_SLACK: f32 = 0.01;

/// Draw world-space segments over `image`, each pixel coloured by `colour` of what is under
/// it, where no nearer surface is in `depth` when given (the rasterizer's view-axis depth,
/// 0 for background). Returns how many segments reached the screen.
pub fn draw_lines(
    image: &mut HdrImage,
    depth: Option<&HdrImage>,
    rc: &RasterCamera,
    near: f32,
    segments: &[[Vec3; 2]],
    colour: &dyn Fn(Rgb) -> Rgb,
) -> usize {
    let (w, h) = (image.width as f32, image.height as f32);
    let mut drawn = 0;
    for &[a, b] in segments {
        let (a, b) = (Vec3A::from(a), Vec3A::from(b));
        let (mut da, mut db) = (rc.depth(a), rc.depth(b));
        if da < near && db < near {
            continue;
        }
        // Clip to the near plane in camera space.
        let (mut pa, mut pb) = (a, b);
        if da < near {
            pa = a + (b - a) * ((near - da) / (db - da));
            da = near;
        } else if db < near {
            pb = b + (a - b) * ((near - db) / (da - db));
            db = near;
        }
        let (fa, fb) = (rc.clip_to_film(rc.to_clip(pa)), rc.clip_to_film(rc.to_clip(pb)));
        // Then to the screen (Liang-Barsky) in film space, where 1/depth is linear.
        let d = fb - fa;
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        let mut inside = true;
        for (p, q) in [(-d.x, fa.x), (d.x, w - fa.x), (-d.y, fa.y), (d.y, h - fa.y)] {
            if p == 0.0 {
                inside &= q >= 0.0;
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if !inside || t0 > t1 || !(fa.is_finite() && fb.is_finite()) {
            continue;
        }
        drawn += 1;
        let (ia, ib) = (1.0 / da, 1.0 / db);
        let span = (d.x.abs().max(d.y.abs()) * (t1 - t0)).ceil().max(1.0) as usize;
        for i in 0..=span {
            let t = t0 + (t1 - t0) * i as f32 / span as f32;
            let (x, y) = (fa.x + d.x * t, fa.y + d.y * t);
            let (px, py) = (x as isize, y as isize);
            if px < 0 || py < 0 || px as usize >= image.width || py as usize >= image.height {
                continue;
            }
            let k = py as usize * image.width + px as usize;
            let z = 1.0 / (ia + (ib - ia) * t);
            if let Some(depth) = depth {
                let zb = depth.pixels[k].x;
                if zb > 0.0 && z > zb * (1.0 + DEPTH_SLACK) {
                    continue;
                }
            }
            image.pixels[k] = colour(image.pixels[k]);
        }
    }
    drawn
}
