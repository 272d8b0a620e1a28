//! Pictures of a solution from any camera without solving again (section 8.3: the result is
//! view-independent), by casting rays into the [`ColouredMesh`].
//!
//! Every diffuse hit returns the solution's radiance there, Gouraud-interpolated from the
//! vertices or flat per element (the patches of the notes' Figure 12). Emitters show B / pi,
//! which includes their emission. Radiosity is solved for the front of each element only,
//! so the back of a one-sided material is black, as in the path tracer.
//!
//! **Specular on top** (pondering 8.5.1): radiosity cannot handle mirrors or glass, so an
//! optional ray-traced pass adds them. At a surface with `mirror > 0` the reflected ray's
//! radiance times `mirror` is added to the surface's own (diffuse) radiosity; transparent
//! objects, which are not patches, are taken from the scene and reflect and refract with the
//! dielectric Fresnel equations and Beer-Lambert absorption (as the Whitted tracer does).
//! Every ray ends on a diffuse hit, whose light the solution already knows.

use glam::{Vec2, Vec3A};
use prism_accel::Bvh;
use prism_core::camera::RayGenerator;
use prism_core::ray::offset_origin;
use prism_core::sampling::{Sampler, SamplerKind};
use prism_core::shape::{Triangle, TriangleHit, WatertightRay};
use prism_core::{Aabb, Camera, HdrImage, Ray, Rgb};
use prism_scene::tessellate::{Tessellation, tessellate};
use prism_scene::{Scene, Shape};
use prism_trace::envmap::EnvMap;
use prism_trace::optics::{FresnelMode, fresnel_dielectric, reflect, refract};
use rayon::prelude::*;

use crate::output::ColouredMesh;

/// How a hit on the solution is coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shading {
    /// Vertex radiances interpolated across each triangle (smooth; softens shadow edges).
    #[default]
    Gouraud,
    /// Each element's own value: shows the elements.
    Flat,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayOptions {
    pub shading: Shading,
    /// Camera samples per pixel: 1 is the pixel centre; more are stratified and averaged.
    pub spp: u32,
    pub seed: u64,
    /// Ray trace mirrors and glass on top of the solution.
    pub specular: bool,
    /// Most ray segments from the eye (1 = no reflection or refraction).
    pub max_depth: u32,
    /// Stop a specular path whose weight falls below this.
    pub min_weight: f32,
    pub fresnel: FresnelMode,
    /// How curved transparent objects are cut into triangles.
    pub tessellation: Tessellation,
}

impl Default for DisplayOptions {
    fn default() -> Self {
        DisplayOptions {
            shading: Shading::Gouraud,
            spp: 1,
            seed: 0,
            specular: true,
            max_depth: 8,
            min_weight: 1e-3,
            fresnel: FresnelMode::Exact,
            tessellation: Tessellation::default(),
        }
    }
}

/// What the display needs of a material.
#[derive(Clone, Copy, Debug)]
struct Optics {
    mirror: Rgb,
    transparency: f32,
    ior: f32,
    absorption: Rgb,
    emission: Rgb,
    two_sided: bool,
}

/// A triangle of a transparent object: its shading normals and material.
#[derive(Clone, Copy, Debug)]
struct Glass {
    normals: [Vec3A; 3],
    material: u32,
}

/// A solution ready to be looked at: one BVH over the coloured mesh's triangles followed
/// by the transparent objects' (when the specular pass is on).
pub struct Display<'a> {
    mesh: &'a ColouredMesh,
    triangles: Vec<Triangle>,
    glass: Vec<Glass>,
    bvh: Bvh,
    materials: Vec<Optics>,
    background: Rgb,
    env: Option<EnvMap>,
    opts: DisplayOptions,
}

impl<'a> Display<'a> {
    /// `mesh` must come from `scene` (its material ids index the scene's materials).
    pub fn new(scene: &Scene, mesh: &'a ColouredMesh, opts: &DisplayOptions) -> Display<'a> {
        let materials: Vec<Optics> = scene
            .materials
            .iter()
            .map(|m| Optics {
                mirror: m.mirror.max(Rgb::ZERO),
                transparency: m.transparency,
                ior: m.ior,
                absorption: m.absorption,
                emission: m.emission,
                two_sided: m.two_sided,
            })
            .collect();
        let mut triangles: Vec<Triangle> =
            (0..mesh.mesh.triangle_count()).map(|i| Triangle::from_array(mesh.mesh.triangle(i))).collect();
        let mut glass = Vec::new();
        if opts.specular {
            let clear = |m: u32| materials.get(m as usize).is_some_and(|o| o.transparency > 0.0);
            for object in &scene.objects {
                let maybe = match &object.shape {
                    Shape::Mesh(m) => clear(object.material) || m.material_ids.iter().any(|&i| clear(i)),
                    _ => clear(object.material),
                };
                let Some(t) = maybe.then(|| tessellate(object, &opts.tessellation)).flatten() else {
                    continue;
                };
                for i in 0..t.triangle_count() {
                    let material = t.material_ids.get(i).copied().unwrap_or(object.material);
                    if !clear(material) {
                        continue;
                    }
                    let tri = Triangle::from_array(t.triangle(i));
                    let normals = if t.normals.is_empty() {
                        [tri.normal(); 3]
                    } else {
                        t.indices[i].map(|v| Vec3A::from(t.normals[v as usize]))
                    };
                    triangles.push(tri);
                    glass.push(Glass { normals, material });
                }
            }
        }
        let bounds: Vec<Aabb> =
            triangles.iter().map(|t| Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])).collect();
        let env = scene.settings.environment.as_ref().map(|(img, scale)| EnvMap::new(img.clone(), *scale));
        Display {
            mesh,
            bvh: Bvh::build(&bounds),
            triangles,
            glass,
            materials,
            background: scene.settings.background,
            env,
            opts: *opts,
        }
    }

    /// The image seen by `camera`, rows in parallel; the same for any thread count.
    pub fn render(&self, camera: &Camera) -> HdrImage {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let mut img = HdrImage::new(w, h);
        let rays = camera.ray_generator();
        img.pixels.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                *px = self.pixel(&rays, w, x, y);
            }
        });
        img
    }

    fn pixel(&self, rays: &RayGenerator, width: usize, x: usize, y: usize) -> Rgb {
        let corner = Vec2::new(x as f32, y as f32);
        let n = self.opts.spp.max(1);
        if n == 1 {
            return self.radiance(&rays.generate(corner + 0.5, Vec2::splat(0.5), 0.5));
        }
        let pixel = (y * width + x) as u64;
        let mut sum = Rgb::ZERO;
        for (_, mut s) in Sampler::pixel_samples(SamplerKind::Stratified, self.opts.seed, pixel, 0..n, n) {
            let film = corner + s.next_2d();
            sum += self.radiance(&rays.sample(film, &mut s));
        }
        sum / n as f32
    }

    /// Radiance arriving along `ray`.
    pub fn radiance(&self, ray: &Ray) -> Rgb {
        self.trace(ray, 1, Rgb::ONE, Rgb::ZERO)
    }

    fn miss(&self, ray: &Ray) -> Rgb {
        self.env.as_ref().map_or(self.background, |e| e.radiance(ray.dir))
    }

    /// The nearest triangle with its hit, recomputed with the distance the traversal found.
    fn hit(&self, ray: &Ray) -> Option<(usize, TriangleHit)> {
        let wr = WatertightRay::new(ray);
        let (p, t) = self.bvh.closest_hit(ray, |p, r| {
            let mut w = wr;
            w.t_max = r.t_max;
            self.triangles[p as usize].intersect_watertight(&w).map(|h| h.t)
        })?;
        let mut w = wr;
        w.t_max = t;
        let h = self.triangles[p as usize]
            .intersect_watertight(&w)
            .unwrap_or(TriangleHit { t, b: [1.0 / 3.0; 3] });
        Some((p as usize, h))
    }

    fn trace(&self, ray: &Ray, depth: u32, weight: Rgb, absorption: Rgb) -> Rgb {
        let Some((p, h)) = self.hit(ray) else {
            return self.miss(ray);
        };
        let inside = (-absorption * h.t).exp();
        let point = ray.at(h.t);
        let ng = self.triangles[p].normal();
        let front = ng.dot(ray.dir) < 0.0;
        let more = self.opts.specular && depth < self.opts.max_depth;
        let next = |w: Rgb| more && (weight * w).max_element() >= self.opts.min_weight;
        let bounce = |dir: Vec3A, side: Vec3A, w: Rgb, abs: Rgb| {
            let r = Ray {
                origin: offset_origin(point, side),
                dir,
                t_min: 0.0,
                t_max: f32::INFINITY,
                time: ray.time,
            };
            w * self.trace(&r, depth + 1, weight * w, abs)
        };
        let nm = self.mesh.mesh.triangle_count();
        if p < nm {
            let m = self.material(self.mesh.mesh.material_ids.get(p).copied());
            if !front && !m.two_sided {
                return Rgb::ZERO;
            }
            let mut l = self.surface_radiance(p, h.b);
            let n = if front { ng } else { -ng };
            if next(m.mirror) {
                l += bounce(reflect(ray.dir, n), n, m.mirror, absorption);
            }
            return inside * l;
        }
        let g = &self.glass[p - nm];
        let m = self.material(Some(g.material));
        let mut l = m.emission;
        let ns = (g.normals[0] * h.b[0] + g.normals[1] * h.b[1] + g.normals[2] * h.b[2]).normalize_or(ng);
        let ns = if ns.dot(ng) < 0.0 { -ns } else { ns };
        let (ng, ns) = if front { (ng, ns) } else { (-ng, -ns) };
        let eta = if front { 1.0 / m.ior } else { m.ior };
        let f = fresnel_dielectric(ns.dot(-ray.dir), eta, self.opts.fresnel);
        let wt = Rgb::splat(m.transparency * (1.0 - f));
        if let Some(dir) = refract(ray.dir, ns, eta).filter(|d| f < 1.0 && d.dot(ng) < 0.0 && next(wt)) {
            l += bounce(dir, -ng, wt, if front { m.absorption } else { Rgb::ZERO });
        }
        let mirror = m.mirror + Rgb::splat(m.transparency * f);
        let dir = reflect(ray.dir, ns);
        if next(mirror) && dir.dot(ng) > 0.0 {
            l += bounce(dir, ng, mirror, absorption);
        }
        inside * l
    }

    fn material(&self, id: Option<u32>) -> Optics {
        id.and_then(|i| self.materials.get(i as usize)).copied().unwrap_or(Optics {
            mirror: Rgb::ZERO,
            transparency: 0.0,
            ior: 1.0,
            absorption: Rgb::ZERO,
            emission: Rgb::ZERO,
            two_sided: false,
        })
    }

    /// The solution's radiance at barycentrics `b` of coloured-mesh triangle `t`. Written
    /// as c0 + b1 (c1 - c0) + b2 (c2 - c0), so a constant field is reproduced exactly.
    #[inline]
    fn surface_radiance(&self, t: usize, b: [f32; 3]) -> Rgb {
        match self.opts.shading {
            Shading::Flat => self.mesh.element_radiance[self.mesh.element[t] as usize],
            Shading::Gouraud => {
                let [i, j, k] = self.mesh.mesh.indices[t].map(|v| v as usize);
                let c = &self.mesh.mesh.colors;
                c[i] + (c[j] - c[i]) * b[1] + (c[k] - c[i]) * b[2]
            }
        }
    }
}

/// The image of the solution `mesh` (made from `scene`) seen by `camera`.
pub fn render(scene: &Scene, camera: &Camera, mesh: &ColouredMesh, opts: &DisplayOptions) -> HdrImage {
    Display::new(scene, mesh, opts).render(camera)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::{Discrete, Hierarchy, Sizes};
    use crate::output::coloured_mesh;
    use crate::surface::scene_surfaces;
    use prism_core::shape::InsideTest;
    use prism_scene::Material;
    use prism_scene::builtin::builtin;

    #[test]
    fn backs_of_one_sided_surfaces_are_black() {
        for two_sided in [false, true] {
            let mut scene = builtin("cornell").unwrap();
            scene.objects.clear();
            scene.materials.clear();
            scene.camera.width = 9;
            scene.camera.height = 9;
            let m = scene.add_material(Material { two_sided, ..Material::diffuse("m", Rgb::ONE) });
            // Facing -z, away from the camera at z = 3.9.
            let vertices = [(-2.0, -2.0), (-2.0, 2.0), (2.0, 2.0), (2.0, -2.0)];
            let vertices = vertices.iter().map(|&(x, y)| glam::Vec3::new(x, y, 0.0)).collect();
            scene.add_object(
                "q",
                Shape::Polygon { vertices, test: InsideTest::EdgeSide },
                m,
                Default::default(),
            );
            let input = scene_surfaces(&scene, &Default::default()).unwrap();
            let h = Hierarchy::build(&scene, input, Sizes { patch: 1.0, element: 1.0 }).unwrap();
            let d = Discrete::new(&h);
            let mesh = coloured_mesh(&h, &d, &vec![Rgb::splat(2.0); d.len()]);
            let img = render(&scene, &scene.camera, &mesh, &DisplayOptions::default());
            let want = if two_sided { Rgb::splat(2.0 / std::f32::consts::PI) } else { Rgb::ZERO };
            assert!(img.pixels.iter().all(|&p| p == want), "two-sided {two_sided}: {:?}", img.pixels[40]);
        }
    }
}
