//! The lighting model of Appendix C (ambient + diffuse + Blinn specular) and how each
//! shading mode evaluates it.
//!
//! Appendix C's shader computes `H = normalize(L + V)` before `L` is assigned. Here `L`, the
//! unit vector from the surface to the light, is taken from the light first and `H` is built
//! from it. The terms are scaled so that the result is the radiance the ray tracer's
//! `raycast` method computes with `--specular blinn-phong` (without shadows): Appendix C's
//! `lightCol` is the irradiance E a light delivers to a surface facing it, over pi (the
//! radiance a white Lambertian surface then reflects); `Ka` and `Kd` are the material's
//! diffuse reflectance (texture included); `Ks` is its specular colour times the Blinn-Phong
//! energy normalisation (n + 8) / 8. The specular term is also weighted by
//! `max(L . N, 0)` and lights below the geometric surface are skipped, so that (unlike
//! Appendix C) no highlight appears on a surface lit from behind:
//!
//! ```text
//! colour = emission + Kd * (ambient + sum E/pi max(L.N, 0))
//!                   + Ks (n+8)/8 * sum E/pi max(L.N, 0) max(H.N, 0)^n
//! ```

use crate::camera::RasterCamera;
use crate::lights::{LANES, LightSet, RasterLight};
use crate::options::{DebugView, RasterOptions, Shading};
use crate::scene::{RasterScene, Triangle};
use crate::setup::WeightPlanes;

use glam::{Vec2, Vec3, Vec3A};
use prism_core::Rgb;
use prism_scene::{Material, Texture};
use std::f32::consts::{FRAC_1_PI, PI, TAU};

/// Incoming light at a point, split so a texture can modulate the diffuse part afterwards.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lit {
    /// Ambient plus diffuse irradiance over pi: multiplied by the diffuse reflectance.
    pub diffuse: Rgb,
    /// Specular radiance, Ks included.
    pub specular: Rgb,
}

impl Lit {
    #[inline]
    fn weighted(l: &[Lit; 3], b: [f32; 3]) -> Lit {
        Lit {
            diffuse: l[0].diffuse * b[0] + l[1].diffuse * b[1] + l[2].diffuse * b[2],
            specular: l[0].specular * b[0] + l[1].specular * b[1] + l[2].specular * b[2],
        }
    }
}

/// Evaluate the lighting model at `p` with unit shading normal `n` (on the viewer's side) and
/// unit `v` toward the viewer. Unlike the ray tracer, lights below the geometric surface are
/// not skipped: without shadow rays there is no leak to prevent, and on a tessellated curved
/// surface that test would cut the light off facet by facet along the terminator.
pub fn lighting(lights: &[RasterLight], ambient: Rgb, m: &Material, p: Vec3A, n: Vec3A, v: Vec3A) -> Lit {
    lighting_with(&LightSet::new(lights), ambient, m, p, n, || v)
}

/// [`lighting`] with the lights prepared once a frame, and the view vector computed only if
/// the material is glossy (the diffuse terms never read it): no normalisation per pixel of
/// a matte surface.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // one index across the lanes' several arrays reads best
pub(crate) fn lighting_with(
    lights: &LightSet,
    ambient: Rgb,
    m: &Material,
    p: Vec3A,
    n: Vec3A,
    v: impl FnOnce() -> Vec3A,
) -> Lit {
    let mut diffuse = Rgb::ZERO;
    let mut specular = Rgb::ZERO;
    let glossy = m.specular.max_element() > 0.0;
    let v = if glossy { v() } else { Vec3A::ZERO };
    if lights.points > 0 {
        // Per lane: the cosine at p, and E cos / pi per unit intensity (zero when the light
        // is below the surface, or the lane unused).
        let mut w = [0f32; LANES];
        let (mut lx, mut ly, mut lz) = ([0f32; LANES], [0f32; LANES], [0f32; LANES]);
        for k in 0..LANES {
            let (dx, dy, dz) = (lights.x[k] - p.x, lights.y[k] - p.y, lights.z[k] - p.z);
            let r2 = dx * dx + dy * dy + dz * dz;
            let inv = 1.0 / r2.sqrt();
            (lx[k], ly[k], lz[k]) = (dx * inv, dy * inv, dz * inv);
            let cos = n.x * lx[k] + n.y * ly[k] + n.z * lz[k];
            w[k] = if cos > 0.0 && r2 > 0.0 { cos * FRAC_1_PI / r2 } else { 0.0 };
        }
        let (mut dr, mut dg, mut db) = (0f32, 0f32, 0f32);
        for k in 0..LANES {
            dr += w[k] * lights.r[k];
            dg += w[k] * lights.g[k];
            db += w[k] * lights.b[k];
        }
        diffuse += Rgb::new(dr, dg, db);
        if glossy {
            for k in (0..lights.points).filter(|&k| w[k] > 0.0) {
                let h = (Vec3A::new(lx[k], ly[k], lz[k]) + v).normalize_or_zero();
                let s = w[k] * n.dot(h).max(0.0).powf(m.shininess);
                specular += Rgb::new(lights.r[k], lights.g[k], lights.b[k]) * s;
            }
        }
    }
    for light in &lights.others {
        // L first: the unit vector to the light, and what the light delivers.
        let (l, e) = light.incident(p);
        let cos = n.dot(l);
        if cos <= 0.0 || e.max_element() <= 0.0 {
            continue;
        }
        let e = e * (cos * FRAC_1_PI);
        diffuse += e;
        if glossy {
            let h = (l + v).normalize_or_zero();
            specular += e * n.dot(h).max(0.0).powf(m.shininess);
        }
    }
    Lit { diffuse: ambient + diffuse, specular: specular * m.specular * ((m.shininess + 8.0) / 8.0) }
}

/// The weighted sum of three corner values.
#[inline]
fn mix(v: &[Vec3A; 3], b: [f32; 3]) -> Vec3A {
    v[0] * b[0] + v[1] * b[1] + v[2] * b[2]
}

/// A scene triangle's corners and material, as the pixel stage reads them.
pub struct Fetched<'a> {
    pub p: [Vec3A; 3],
    /// Vertex normals (`None`: shade with the face normal).
    pub n: Option<[Vec3A; 3]>,
    /// Vertex colours times the material's diffuse constant.
    pub color: [Vec3A; 3],
    pub uv: [Vec2; 3],
    pub material: &'a Material,
    pub texture: Option<&'a Texture>,
    /// Phong shading's light when it is the same at every pixel (face normal, matte
    /// material, directional lights; see [`Shader::fetch_for`]).
    pub uniform: Option<Lit>,
}

/// How a scene triangle is seen and lit, shared by the screen triangles it is clipped into.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// The scene triangle.
    pub source: u32,
    /// Unit geometric normal turned toward the viewer (a `Vec3`: 4-byte aligned keeps the
    /// per-triangle data small).
    pub ng: Vec3,
    /// Seen from its back.
    pub back: bool,
    /// Seen from the back of a one-sided material: black, as the ray tracer draws it.
    pub black: bool,
}

/// The light of flat shading (at the centroid, in `[0]`) or Gouraud shading (at the three
/// corners), kept apart from [`ShadeTri`] so Phong shading does not carry it.
pub type CornerLight = [Lit; 3];

/// What the pixel stage needs of a screen triangle.
#[derive(Clone, Copy, Debug)]
pub struct ShadeTri {
    pub weights: WeightPlanes,
    pub surface: Surface,
}

/// What every pixel of a frame reads.
pub struct Shader<'a> {
    pub scene: &'a RasterScene,
    pub camera: &'a RasterCamera,
    pub lights: &'a LightSet,
    pub options: &'a RasterOptions,
}

impl Shader<'_> {
    /// The per-triangle part: orientation, and the light for flat and Gouraud shading.
    pub fn surface(&self, source: u32) -> (Surface, CornerLight) {
        let s = self.scene;
        let tri = &s.triangles[source as usize];
        let p = s.positions(source as usize);
        let ng = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3A::Z);
        let back = ng.dot(self.camera.toward_viewer(p[0])) < 0.0;
        let ng = if back { -ng } else { ng };
        let m = &s.materials[tri.material as usize];
        let black = back && !m.two_sided;
        let mut lit = [Lit::default(); 3];
        if !black && self.options.debug.is_none() {
            match self.options.shading {
                Shading::Flat => {
                    let c = (p[0] + p[1] + p[2]) / 3.0;
                    lit[0] = lighting_with(self.lights, s.ambient, m, c, ng, || self.camera.toward_viewer(c));
                }
                Shading::Gouraud => {
                    for k in 0..3 {
                        let n = self.vertex_normal(tri, k, ng);
                        lit[k] = lighting_with(self.lights, s.ambient, m, p[k], n, || {
                            self.camera.toward_viewer(p[k])
                        });
                    }
                }
                Shading::Phong => {}
            }
        }
        (Surface { source, ng: ng.into(), back, black }, lit)
    }

    /// Vertex normal `k` of `tri`, on the side of the (viewer-facing) geometric normal.
    #[inline]
    fn vertex_normal(&self, tri: &Triangle, k: usize, ng: Vec3A) -> Vec3A {
        if tri.flags & Triangle::FLAT_NORMALS != 0 {
            return ng;
        }
        let n = Vec3A::from(self.scene.vertices[tri.v[k] as usize].normal);
        if n.dot(ng) < 0.0 { -n } else { n }
    }

    /// Fetch what shading reads of scene triangle `source` (done once per run of pixels
    /// that see the same triangle).
    #[inline]
    pub fn fetch(&self, source: u32) -> Fetched<'_> {
        let s = self.scene;
        let tri = &s.triangles[source as usize];
        let vx = tri.v.map(|i| &s.vertices[i as usize]);
        let m = &s.materials[tri.material as usize];
        let flat_normals = tri.flags & Triangle::FLAT_NORMALS != 0;
        Fetched {
            p: vx.map(|v| Vec3A::from(v.position)),
            n: (!flat_normals).then(|| vx.map(|v| Vec3A::from(v.normal))),
            color: vx.map(|v| Vec3A::from(v.color) * Vec3A::from(m.diffuse.value)),
            uv: if tri.flags & Triangle::BARYCENTRIC_UV != 0 {
                [Vec2::ZERO, Vec2::X, Vec2::Y]
            } else {
                vx.map(|v| v.uv)
            },
            material: m,
            texture: m.diffuse.texture.and_then(|i| s.textures.get(i as usize)),
            uniform: None,
        }
    }

    /// [`Shader::fetch`] for the pixels of surface `t`, with Phong shading's light evaluated
    /// once when no pixel can change it: the face normal (no vertex normals), a material
    /// without a highlight (the view vector is not read) and lights that do not depend on
    /// the point (`uniform_lights`, from [`LightSet::uniform`]). [`Shader::pixel`] then uses
    /// it: exactly the value the per-pixel evaluation would give, as its inputs are equal.
    #[inline]
    pub fn fetch_for(&self, t: &Surface, uniform_lights: bool) -> Fetched<'_> {
        let mut f = self.fetch(t.source);
        if uniform_lights
            && f.n.is_none()
            && !t.black
            && self.options.debug.is_none()
            && self.options.shading == Shading::Phong
            && f.material.specular.max_element() <= 0.0
        {
            let p = f.p[0];
            f.uniform =
                Some(lighting_with(self.lights, self.scene.ambient, f.material, p, t.ng.into(), || {
                    self.camera.toward_viewer(p)
                }));
        }
        f
    }

    /// The colour of pixel (x, y), covered by `st` (`f`: its triangle's [`Shader::fetch`];
    /// `lit`: its corner light, for flat and Gouraud shading).
    #[inline]
    pub fn pixel(&self, x: u32, y: u32, st: &ShadeTri, f: &Fetched, lit: &CornerLight) -> Rgb {
        let (b, inv_w) = st.weights.weights(x as f64 + 0.5, y as f64 + 0.5);
        let t = &st.surface;
        let uv = f.uv[0] * b[0] + f.uv[1] * b[1] + f.uv[2] * b[2];
        if let Some(view) = self.options.debug {
            return match view {
                DebugView::TriangleId => Rgb::splat(t.source as f32 + 1.0),
                DebugView::Depth => Rgb::splat(self.camera.depth(mix(&f.p, b))),
                DebugView::Normal => self.shading_normal(f, b, t).into(),
                DebugView::Uv => Rgb::new(uv.x, uv.y, 0.0),
                DebugView::Coverage => Rgb::ZERO, // counted by the tile, not shaded
            };
        }
        if t.black {
            return Rgb::ZERO;
        }
        let m = f.material;
        let mut kd = mix(&f.color, b);
        if let Some(tex) = f.texture {
            let footprint = if self.options.filter_textures {
                let (dbdx, dbdy) = st.weights.derivatives(b, inv_w);
                let (e1, e2) = (f.uv[1] - f.uv[0], f.uv[2] - f.uv[0]);
                let dx = e1 * dbdx[0] + e2 * dbdx[1];
                let dy = e1 * dbdy[0] + e2 * dbdy[1];
                dx.length().max(dy.length())
            } else {
                0.0
            };
            kd *= Vec3A::from(tex.eval_filtered(uv, footprint));
        }
        let lit = match self.options.shading {
            Shading::Flat => lit[0],
            Shading::Gouraud => Lit::weighted(lit, b),
            Shading::Phong => match f.uniform {
                Some(lit) => lit,
                None => {
                    let p = mix(&f.p, b);
                    let n = self.shading_normal(f, b, t);
                    lighting_with(self.lights, self.scene.ambient, m, p, n, || self.camera.toward_viewer(p))
                }
            },
        };
        m.emission + Rgb::from(kd) * lit.diffuse + lit.specular
    }

    /// [`Shader::pixel`] for the pixels `xs` of row `y`, all covered by `st`, written to
    /// `out` (one per pixel). When the light is the same at every pixel (flat shading, or
    /// Phong shading's [`Fetched::uniform`]) and there is no texture, the loop does only what
    /// varies (the weights and the interpolated colour), with the very operations of `pixel`;
    /// with one colour at every corner too, it is a fill.
    #[inline]
    pub fn run(
        &self,
        xs: std::ops::Range<u32>,
        y: u32,
        st: &ShadeTri,
        f: &Fetched,
        lit: &CornerLight,
        out: &mut [Rgb],
    ) {
        let constant = match self.options.shading {
            Shading::Flat => Some(lit[0]),
            Shading::Phong => f.uniform,
            Shading::Gouraud => None,
        };
        match constant {
            Some(lit) if self.options.debug.is_none() && !st.surface.black && f.texture.is_none() => {
                let m = f.material;
                if f.color[0] == f.color[1] && f.color[1] == f.color[2] {
                    // Not re-weighting equal corners also spares their rounding.
                    out.fill(m.emission + Rgb::from(f.color[0]) * lit.diffuse + lit.specular);
                    return;
                }
                for (p, x) in out.iter_mut().zip(xs) {
                    let (b, _) = st.weights.weights(x as f64 + 0.5, y as f64 + 0.5);
                    let kd = mix(&f.color, b);
                    *p = m.emission + Rgb::from(kd) * lit.diffuse + lit.specular;
                }
            }
            _ => {
                for (p, x) in out.iter_mut().zip(xs) {
                    *p = self.pixel(x, y, st, f, lit);
                }
            }
        }
    }

    /// The interpolated unit shading normal, on the viewer's side of the surface.
    #[inline]
    fn shading_normal(&self, f: &Fetched, b: [f32; 3], t: &Surface) -> Vec3A {
        let ng = Vec3A::from(t.ng);
        let Some(n) = &f.n else { return ng };
        // Turned to the side of the viewer-facing face normal: for a back face, and for a
        // mesh whose normals disagree with its winding (as the ray tracer does).
        let n = mix(n, b).normalize_or(ng);
        if n.dot(ng) < 0.0 { -n } else { n }
    }

    /// What [`Shader::background`] gives at every pixel when it does not depend on the
    /// pixel (no environment map): a run of empty pixels is then one fill.
    pub fn uniform_background(&self) -> Option<Rgb> {
        if self.options.debug.is_some() {
            return Some(Rgb::ZERO);
        }
        match &self.scene.environment {
            Some((img, _)) if img.width > 0 && img.height > 0 => None,
            _ => Some(self.scene.background),
        }
    }

    /// Radiance of an empty pixel: the environment seen through it, or the background colour.
    pub fn background(&self, x: u32, y: u32) -> Rgb {
        if self.options.debug.is_some() {
            return Rgb::ZERO;
        }
        match &self.scene.environment {
            Some((img, scale)) if img.width > 0 && img.height > 0 => {
                let d = self.camera.ray_direction(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                // As the ray tracer's environment: u = 0.5 looks down -z, row 0 is +y.
                let u = (0.5 + d.x.atan2(-d.z) / TAU).rem_euclid(1.0);
                let v = d.y.clamp(-1.0, 1.0).acos() / PI;
                let px = ((u * img.width as f32) as usize).min(img.width - 1);
                let py = ((v * img.height as f32) as usize).min(img.height - 1);
                img.get(px, py) * *scale
            }
            _ => self.scene.background,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use prism_scene::Light;

    #[test]
    fn appendix_c_terms_with_l_before_h() {
        let m = Material {
            specular: Rgb::splat(0.5),
            shininess: 20.0,
            ..Material::diffuse("m", Rgb::new(0.8, 0.4, 0.2))
        };
        // A point light of intensity 4 at distance 2 along (1, 1, 0)/sqrt2 from the origin.
        let lp = Vec3::new(1.0, 1.0, 0.0).normalize() * 2.0;
        let lights = [RasterLight::Scene(Light::Point { position: lp, intensity: Rgb::splat(4.0) })];
        let (p, n) = (Vec3A::ZERO, Vec3A::Y);
        let v = Vec3A::new(-1.0, 1.0, 0.0).normalize(); // the mirror direction of L
        let lit = lighting(&lights, Rgb::splat(0.1), &m, p, n, v);
        let e = 4.0 / 4.0;
        let cos = std::f32::consts::FRAC_1_SQRT_2;
        assert!((lit.diffuse - Rgb::splat(0.1 + e * cos / PI)).abs().max_element() < 1e-6);
        // H = normalize(L + V) = N: the highlight's peak, (N.H)^n = 1.
        let want = 0.5 * (28.0 / 8.0) * e * cos / PI;
        assert!((lit.specular - Rgb::splat(want)).abs().max_element() < 1e-6, "{}", lit.specular);
        // Off the mirror direction the highlight falls as (N.H)^n.
        let v2 = Vec3A::new(-0.2, 1.0, 0.3).normalize();
        let h = (Vec3A::from(lp.normalize()) + v2).normalize();
        let lit2 = lighting(&lights, Rgb::ZERO, &m, p, n, v2);
        assert!((lit2.specular.x - want * h.y.powf(20.0)).abs() < 1e-6);
        // A light below the surface adds nothing, not even a highlight.
        let below = [RasterLight::Scene(Light::Point { position: -lp, intensity: Rgb::splat(4.0) })];
        let lit3 = lighting(&below, Rgb::ZERO, &m, p, n, -v);
        assert_eq!(lit3, Lit::default());
    }

    /// Point lights go in lanes (at most `LANES`, the rest one by one): the light of a set
    /// is the sum of each light's alone, however many and of whatever kinds.
    #[test]
    fn lanes_sum_like_lights_one_by_one() {
        let m = Material { specular: Rgb::splat(0.5), shininess: 30.0, ..Material::diffuse("m", Rgb::ONE) };
        let mut s = prism_core::sampling::Sampler::new(3, 0, 0);
        let mut v3 = || Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 4.0 - Vec3::splat(2.0);
        let mut lights = Vec::new();
        for k in 0..12 {
            let position = v3();
            lights
                .push(RasterLight::Scene(Light::Point { position, intensity: Rgb::new(1.0, 0.5, k as f32) }));
        }
        lights.push(RasterLight::Scene(Light::Directional {
            direction: Vec3::new(0.2, -1.0, 0.1).normalize(),
            irradiance: Rgb::splat(0.7),
        }));
        lights.push(RasterLight::Scene(Light::Point { position: Vec3::Y, intensity: Rgb::ZERO }));
        let set = LightSet::new(&lights);
        assert_eq!((set.points, set.others.len()), (LANES, 12 - LANES + 2));
        assert!(!set.uniform() && LightSet::new(&lights[12..13]).uniform());
        for _ in 0..50 {
            let (p, n, v) = (Vec3A::from(v3()), Vec3A::from(v3()).normalize(), Vec3A::from(v3()).normalize());
            let all = lighting(&lights, Rgb::ZERO, &m, p, n, v);
            let mut sum = Lit::default();
            for l in &lights {
                let one = lighting(std::slice::from_ref(l), Rgb::ZERO, &m, p, n, v);
                sum.diffuse += one.diffuse;
                sum.specular += one.specular;
            }
            let close = |a: Rgb, b: Rgb| (a - b).abs().max_element() <= 1e-4 * (1.0 + b.max_element());
            assert!(
                close(all.diffuse, sum.diffuse) && close(all.specular, sum.specular),
                "{all:?} vs {sum:?}"
            );
        }
    }
}
