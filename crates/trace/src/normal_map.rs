//! Bump and normal mapping ([`prism_scene::NormalMap`]): the shading normal at a mesh hit
//! bent by a texture, as pbrt-v4 and Mitsuba 3 bend it.
//!
//! Both need the surface's tangents along u and v (dp/du, dp/dv), which a triangle has from
//! its corners and their texture coordinates. They are computed only at hits on materials
//! with a map; nothing is stored per triangle.

use glam::{Vec2, Vec3A};
use prism_scene::{NormalMap, Texture};

/// dp/du and dp/dv of a triangle with corners `p` and texture coordinates `uv`, or `None`
/// when its uv triangle is degenerate.
pub fn triangle_tangents(p: [Vec3A; 3], uv: [Vec2; 3]) -> Option<(Vec3A, Vec3A)> {
    let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
    let (dp02, dp12) = (p[0] - p[2], p[1] - p[2]);
    let det = duv02.perp_dot(duv12);
    if det.is_nan() || det.abs() <= 1e-12 {
        return None;
    }
    let dpdu = (dp02 * duv12.y - dp12 * duv02.y) / det;
    let dpdv = (dp12 * duv02.x - dp02 * duv12.x) / det;
    (dpdu.is_finite() && dpdv.is_finite()).then_some((dpdu, dpdv))
}

/// The shading normal `ns` (unit, on the side of the geometric normal `ng`) bent by `map` at
/// texture coordinates `uv`, for a surface with tangents `dpdu`, `dpdv`. The result is a
/// unit vector on the side of `ng` (flipped there if a map turns it away, as pbrt-v4 does).
pub fn bend(
    map: NormalMap,
    textures: &[Texture],
    uv: Vec2,
    ns: Vec3A,
    ng: Vec3A,
    dpdu: Vec3A,
    dpdv: Vec3A,
) -> Vec3A {
    // Tangents made perpendicular to the shading normal.
    let (a, b) = (dpdu - ns * ns.dot(dpdu), dpdv - ns * ns.dot(dpdv));
    let bent = match map {
        NormalMap::Tangent { texture } => {
            let Some(t) = textures.get(texture as usize) else { return ns };
            let c = t.eval(uv);
            let local = Vec3A::new(2.0 * c.x - 1.0, 2.0 * c.y - 1.0, 2.0 * c.z - 1.0);
            let s = a.try_normalize().unwrap_or_else(|| ns.any_orthonormal_vector());
            let t = ns.cross(s);
            (s * local.x + t * local.y + ns * local.z).normalize_or(ns)
        }
        NormalMap::Bump { texture, scale } => {
            let Some(t) = textures.get(texture as usize) else { return ns };
            let (du, dv) = texel_steps(t);
            let h = |q: Vec2| t.eval(q).x * scale;
            let hu = (h(uv + Vec2::new(0.5 * du, 0.0)) - h(uv - Vec2::new(0.5 * du, 0.0))) / du;
            let hv = (h(uv + Vec2::new(0.0, 0.5 * dv)) - h(uv - Vec2::new(0.0, 0.5 * dv))) / dv;
            let n = (a + ns * hu).cross(b + ns * hv);
            // The displaced surface's normal has the orientation of a x b, whatever the
            // heights: face it the way the shading normal does.
            let n = if a.cross(b).dot(ns) < 0.0 { -n } else { n };
            n.normalize_or(ns)
        }
    };
    if bent.dot(ng) < 0.0 { -bent } else { bent }
}

/// The steps in u and v over which a bump map's slope is taken: one texel of an image,
/// a thousandth of the uv square for procedural textures.
fn texel_steps(t: &Texture) -> (f32, f32) {
    match t {
        Texture::Image { image, .. } if image.width > 0 && image.height > 0 => {
            (1.0 / image.width as f32, 1.0 / image.height as f32)
        }
        _ => (1e-3, 1e-3),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::{HdrImage, Rgb};
    use std::sync::Arc;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> Rgb) -> Texture {
        Texture::image("t", Arc::new(HdrImage::from_fn(w, h, f)))
    }

    /// A flat quad in z = 0 with u along x and v along y, and the shading normal +z.
    const FLAT: (Vec3A, Vec3A, Vec3A) = (Vec3A::Z, Vec3A::X, Vec3A::Y);

    #[test]
    fn tangents_of_a_triangle() {
        let p = [Vec3A::ZERO, Vec3A::new(2.0, 0.0, 0.0), Vec3A::new(0.0, 3.0, 0.0)];
        let uv = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let (du, dv) = triangle_tangents(p, uv).unwrap();
        assert!(
            (du - Vec3A::new(2.0, 0.0, 0.0)).length() < 1e-6
                && (dv - Vec3A::new(0.0, 3.0, 0.0)).length() < 1e-6
        );
        assert!(triangle_tangents(p, [Vec2::ZERO; 3]).is_none());
    }

    /// A constant normal-map texel (r, g, b) gives the normal 2 (r, g, b) - 1 in (u, v, n).
    #[test]
    fn a_flat_normal_map_tilts_the_normal_by_its_texel() {
        let (n, du, dv) = FLAT;
        let tilt = Vec3A::new(0.3, -0.2, 0.9).normalize();
        let c = (tilt + Vec3A::ONE) * 0.5;
        let tex = [image(2, 2, |_, _| Rgb::new(c.x, c.y, c.z))];
        let got = bend(NormalMap::Tangent { texture: 0 }, &tex, Vec2::new(0.3, 0.6), n, n, du, dv);
        assert!((got - tilt).length() < 1e-5, "{got}");
        // The map's (0.5, 0.5, 1) is the shading normal itself, whatever dp/du.
        let tex = [image(1, 1, |_, _| Rgb::new(0.5, 0.5, 1.0))];
        let skew = Vec3A::new(1.0, 0.5, 0.7);
        let got = bend(NormalMap::Tangent { texture: 0 }, &tex, Vec2::ZERO, n, n, skew, dv);
        assert!((got - n).length() < 1e-6);
    }

    /// A height ramp h = k u over a surface where dp/du has length L tilts the normal by
    /// atan(k / L) against +u.
    #[test]
    fn a_ramp_bump_tilts_the_normal_by_its_slope() {
        let (n, _, dv) = FLAT;
        let w = 64;
        // h(u) = u, sampled at texel centres: exact under bilinear lookup away from the seam.
        let tex = [image(w, 4, |x, _| Rgb::splat((x as f32 + 0.5) / w as f32))];
        for (k, len) in [(0.5f32, 1.0f32), (2.0, 1.0), (1.0, 4.0)] {
            let du = Vec3A::X * len;
            let got = bend(NormalMap::Bump { texture: 0, scale: k }, &tex, Vec2::new(0.4, 0.5), n, n, du, dv);
            let want = Vec3A::new(-k / len, 0.0, 1.0).normalize();
            assert!((got - want).length() < 1e-4, "k {k}, |dp/du| {len}: {got} vs {want}");
        }
        // With v running the other way (dp/dv = -y), the same bump bends the same way.
        let got =
            bend(NormalMap::Bump { texture: 0, scale: 1.0 }, &tex, Vec2::new(0.4, 0.5), n, n, Vec3A::X, -dv);
        assert!((got - Vec3A::new(-1.0, 0.0, 1.0).normalize()).length() < 1e-4, "{got}");
        // A constant height bends nothing.
        let flat = [image(8, 8, |_, _| Rgb::splat(0.7))];
        let got =
            bend(NormalMap::Bump { texture: 0, scale: 3.0 }, &flat, Vec2::new(0.2, 0.9), n, n, Vec3A::X, dv);
        assert!((got - n).length() < 1e-6);
    }

    #[test]
    fn a_map_that_turns_the_normal_under_the_surface_is_flipped_back() {
        let (n, du, dv) = FLAT;
        let tex = [image(1, 1, |_, _| Rgb::new(0.5, 0.5, 0.0))]; // (0, 0, -1)
        let got = bend(NormalMap::Tangent { texture: 0 }, &tex, Vec2::ZERO, n, n, du, dv);
        assert!(got.dot(n) > 0.0);
    }
}
