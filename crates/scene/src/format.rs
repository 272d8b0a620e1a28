//! The TOML scene format. `docs/scene-format.md` documents every key; unknown keys and wrong
//! types are errors (with the line), so a typo never silently renders the wrong scene.

use crate::error::{Result, SceneError};
use crate::scene::{Object, RenderSettings, Scene, SceneIntegrator, SceneMethod, Shape};
use crate::{ColorSource, Light, Material, Texture};
use glam::{Affine3A, Quat, Vec3};
use prism_core::shape::{Cone, Cylinder, InsideTest};
use prism_core::{Aperture, Camera, CameraKind, Filter, HdrImage};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileScene {
    camera: FileCamera,
    #[serde(default)]
    film: FileFilm,
    #[serde(default)]
    render: FileRender,
    #[serde(default)]
    materials: BTreeMap<String, FileMaterial>,
    #[serde(default)]
    lights: Vec<FileLight>,
    #[serde(default)]
    objects: Vec<FileObject>,
    #[serde(default)]
    media: Vec<FileMedium>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMedium {
    #[serde(default)]
    min: Option<[f32; 3]>,
    #[serde(default)]
    max: Option<[f32; 3]>,
    /// Fill the inside of the closed surfaces of this material instead of a box.
    #[serde(default)]
    material: Option<String>,
    #[serde(default)]
    sigma_a: [f32; 3],
    #[serde(default)]
    sigma_s: [f32; 3],
    #[serde(default)]
    g: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileCamera {
    #[serde(default = "default_camera_type", rename = "type")]
    kind: String,
    eye: [f32; 3],
    target: [f32; 3],
    #[serde(default = "default_up")]
    up: [f32; 3],
    /// Degrees, across the smaller film side.
    #[serde(default = "default_fov")]
    fov: f32,
    /// Orthographic: world extent across the smaller side.
    size: Option<f32>,
    lens_radius: Option<f32>,
    focus_distance: Option<f32>,
    aperture: Option<FileAperture>,
    shutter: Option<[f32; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "kebab-case")]
enum FileAperture {
    Disc,
    Polygon {
        blades: u32,
        #[serde(default)]
        rotation: f32,
    },
    Mask {
        image: PathBuf,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFilm {
    #[serde(default = "default_res")]
    width: u64,
    #[serde(default = "default_res")]
    height: u64,
    #[serde(default = "default_filter")]
    filter: String,
    filter_radius: Option<f32>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileRender {
    spp: Option<u32>,
    max_depth: Option<u32>,
    background: Option<[f32; 3]>,
    ambient: Option<[f32; 3]>,
    environment: Option<PathBuf>,
    environment_scale: Option<f32>,
    /// The method to render with unless `--method` says otherwise.
    method: Option<String>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum FileTexture {
    File(PathBuf),
    Checker {
        checker: [[f32; 3]; 2],
        scale: f32,
    },
    Noise {
        noise: [[f32; 3]; 2],
        scale: f32,
        #[serde(default = "default_octaves")]
        octaves: u32,
    },
}

fn default_octaves() -> u32 {
    4
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileMaterial {
    diffuse: Option<[f32; 3]>,
    diffuse_texture: Option<FileTexture>,
    specular: Option<[f32; 3]>,
    shininess: Option<f32>,
    mirror: Option<[f32; 3]>,
    transparency: Option<f32>,
    ior: Option<f32>,
    absorption: Option<[f32; 3]>,
    emission: Option<[f32; 3]>,
    roughness: Option<f32>,
    transmission_roughness: Option<f32>,
    metallic: Option<f32>,
    two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "kebab-case")]
enum FileLight {
    Point {
        position: [f32; 3],
        intensity: [f32; 3],
    },
    Directional {
        direction: [f32; 3],
        irradiance: [f32; 3],
    },
    Spot {
        position: [f32; 3],
        direction: [f32; 3],
        intensity: [f32; 3],
        inner_angle: f32,
        outer_angle: f32,
    },
    /// An emissive quad `corner + s u + t v` (s, t in [0, 1]) or disc, facing along its
    /// normal (u x v for the quad).
    Quad {
        corner: [f32; 3],
        u: [f32; 3],
        v: [f32; 3],
        radiance: [f32; 3],
        #[serde(default)]
        two_sided: bool,
    },
    Disc {
        center: [f32; 3],
        normal: [f32; 3],
        radius: f32,
        radiance: [f32; 3],
        #[serde(default)]
        two_sided: bool,
    },
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileTransform {
    matrix: Option<[f32; 16]>,
    scale: Option<FileScale>,
    /// Degrees about the x, y and z axes, applied in that order.
    rotate: Option<[f32; 3]>,
    translate: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum FileScale {
    Uniform(f32),
    Axes([f32; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "kebab-case")]
enum FileShape {
    Sphere {
        #[serde(default)]
        center: [f32; 3],
        radius: f32,
    },
    Plane {
        normal: [f32; 3],
        #[serde(default)]
        d: f32,
    },
    Polygon {
        vertices: Vec<[f32; 3]>,
        #[serde(default)]
        inside_test: Option<String>,
    },
    Box {
        min: [f32; 3],
        max: [f32; 3],
    },
    Disc {
        #[serde(default)]
        center: [f32; 3],
        normal: [f32; 3],
        radius: f32,
    },
    Cylinder {
        radius: f32,
        y_min: f32,
        y_max: f32,
        #[serde(default = "yes")]
        capped: bool,
    },
    Cone {
        radius: f32,
        height: f32,
        #[serde(default = "yes")]
        capped: bool,
    },
    Mesh {
        file: PathBuf,
        #[serde(default)]
        smooth: bool,
    },
}

#[derive(Deserialize)]
struct FileObject {
    #[serde(default)]
    name: Option<String>,
    material: Option<String>,
    #[serde(default)]
    transform: Option<FileTransform>,
    /// Displacement per unit of time, for motion blur.
    #[serde(default)]
    motion: Option<[f32; 3]>,
    #[serde(flatten)]
    shape: FileShape,
}

fn default_camera_type() -> String {
    "pinhole".into()
}
fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f32 {
    40.0
}
fn default_res() -> u64 {
    512
}
fn default_filter() -> String {
    "gaussian".into()
}
fn yes() -> bool {
    true
}

impl Default for FileFilm {
    fn default() -> Self {
        FileFilm {
            width: default_res(),
            height: default_res(),
            filter: default_filter(),
            filter_radius: None,
        }
    }
}

/// Largest film side accepted, so a typo cannot ask for a terabyte of film.
pub const MAX_RESOLUTION: u32 = 65_536;

/// Parse a scene file. Relative paths inside (meshes, textures) are relative to its folder.
pub fn load_scene_file(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
    parse_scene(&text, path)
}

/// Parse scene text; `path` names it in errors and anchors relative paths.
pub fn parse_scene(text: &str, path: &Path) -> Result<Scene> {
    let file: FileScene = toml::from_str(text).map_err(|e| {
        let span = e.span().map(|s| {
            let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: ")
        });
        SceneError::invalid(path, format!("{}{}", span.unwrap_or_default(), e.message().replace('\n', " ")))
    })?;
    Builder { path, dir: path.parent().unwrap_or(Path::new(".")).to_path_buf() }.build(file)
}

struct Builder<'a> {
    path: &'a Path,
    dir: PathBuf,
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from(a)
}

impl Builder<'_> {
    fn err(&self, msg: impl Into<String>) -> SceneError {
        SceneError::invalid(self.path, msg)
    }

    fn finite(&self, what: &str, vals: &[f32]) -> Result<()> {
        if vals.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(self.err(format!("{what}: values must be finite")))
        }
    }

    fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() { p.to_path_buf() } else { self.dir.join(p) }
    }

    fn build(&self, f: FileScene) -> Result<Scene> {
        let camera = self.camera(&f.camera, &f.film)?;
        let filter = match (f.film.filter.as_str(), f.film.filter_radius) {
            ("box", _) => Filter::Box,
            ("tent", r) => Filter::Tent { radius: r.unwrap_or(1.0) },
            ("gaussian", r) => Filter::Gaussian { sigma: 0.5, radius: r.unwrap_or(2.0) },
            (other, _) => {
                return Err(self.err(format!("film.filter: unknown filter '{other}' (box, tent, gaussian)")));
            }
        };
        if filter.radius() <= 0.0 || !filter.radius().is_finite() || filter.radius() > 16.0 {
            return Err(self.err("film.filter_radius must be in (0, 16]"));
        }
        let d = RenderSettings::default();
        let integrator = match f.render.method.as_deref() {
            None => None,
            Some(m) => Some(SceneIntegrator::exact(match m {
                "raycast" => SceneMethod::Raycast,
                "whitted" => SceneMethod::Whitted,
                "path" => SceneMethod::Path,
                "bdpt" => SceneMethod::Bdpt,
                "sppm" => SceneMethod::Sppm,
                "radiosity" => SceneMethod::Radiosity,
                "raster" => SceneMethod::Raster,
                other => {
                    return Err(self.err(format!(
                        "render.method: unknown method '{other}' (raycast, whitted, path, bdpt, sppm, radiosity, raster)"
                    )));
                }
            })),
        };
        let settings = RenderSettings {
            integrator,
            sampler: None,
            photon_radius: None,
            photons: None,
            spp: f.render.spp.unwrap_or(d.spp),
            filter,
            background: f.render.background.map(v3).unwrap_or(d.background),
            ambient: f.render.ambient.map(v3).unwrap_or(d.ambient),
            max_depth: f.render.max_depth.unwrap_or(d.max_depth),
            environment: match &f.render.environment {
                None => None,
                Some(p) => {
                    let p = self.resolve(p);
                    let img = prism_core::image_io::read_image(&p)
                        .map_err(|e| self.err(format!("render.environment: {e}")))?;
                    let scale = f.render.environment_scale.unwrap_or(1.0);
                    self.finite("render.environment_scale", &[scale])?;
                    Some((Arc::new(img), scale))
                }
            },
        };
        self.finite("render.background", &settings.background.to_array())?;
        self.finite("render.ambient", &settings.ambient.to_array())?;
        let name = self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let mut scene = Scene { settings, ..Scene::new(name, camera) };
        let mut by_name = BTreeMap::new();
        for (name, m) in &f.materials {
            let mat = self.material(name, m, &mut scene.textures)?;
            by_name.insert(name.clone(), scene.add_material(mat));
        }
        for (i, m) in f.media.iter().enumerate() {
            let what = format!("media[{i}]");
            self.finite(&what, &[m.sigma_a, m.sigma_s, [m.g, 0.0, 0.0]].concat())?;
            if m.sigma_a.iter().chain(&m.sigma_s).any(|&c| c < 0.0) || !(m.g > -1.0 && m.g < 1.0) {
                return Err(self.err(format!("{what}: need sigma_a, sigma_s >= 0 and -1 < g < 1")));
            }
            let (min, max, inside) = match (m.min, m.max, &m.material) {
                (Some(lo), Some(hi), None) => {
                    self.finite(&what, &[lo, hi].concat())?;
                    if (0..3).any(|k| lo[k] >= hi[k]) {
                        return Err(self.err(format!("{what}: min must be below max on every axis")));
                    }
                    (v3(lo), v3(hi), None)
                }
                (None, None, Some(n)) => {
                    let id = *by_name.get(n).ok_or_else(|| {
                        self.err(format!("{what}: unknown material '{n}' (defined: {:?})", by_name.keys()))
                    })?;
                    (Vec3::ZERO, Vec3::ZERO, Some(id))
                }
                _ => return Err(self.err(format!("{what}: give either min and max (a box) or material"))),
            };
            scene.media.push(crate::scene::Medium {
                min,
                max,
                inside,
                sigma_a: v3(m.sigma_a),
                sigma_s: v3(m.sigma_s),
                g: m.g,
                density: None,
            });
        }
        let default_material = scene.add_material(Material { name: "default".into(), ..Default::default() });
        for (i, l) in f.lights.iter().enumerate() {
            self.light(i, l, &mut scene)?;
        }
        for (i, o) in f.objects.iter().enumerate() {
            let material = match &o.material {
                None => default_material,
                Some(n) => *by_name.get(n).ok_or_else(|| {
                    self.err(format!("objects[{i}]: unknown material '{n}' (defined: {:?})", by_name.keys()))
                })?,
            };
            let transform = match &o.transform {
                None => Affine3A::IDENTITY,
                Some(t) => self.transform(&format!("objects[{i}].transform"), t)?,
            };
            let name = o.name.clone().unwrap_or_else(|| format!("object{i}"));
            let shape =
                self.shape(&format!("objects[{i}]"), &o.shape, o.material.is_some(), material, &mut scene)?;
            let motion = o.motion.map(v3).unwrap_or(Vec3::ZERO);
            self.finite(&format!("objects[{i}].motion"), &motion.to_array())?;
            scene.objects.push(Object { name, shape, material, transform, motion });
        }
        Ok(scene)
    }

    fn camera(&self, c: &FileCamera, film: &FileFilm) -> Result<Camera> {
        let max = MAX_RESOLUTION as u64;
        if film.width == 0 || film.height == 0 || film.width > max || film.height > max {
            return Err(self.err(format!(
                "film: resolution {}x{} must be between 1 and {MAX_RESOLUTION} on each side",
                film.width, film.height
            )));
        }
        self.finite("camera", &[c.eye, c.target, c.up].concat())?;
        self.finite("camera.fov", &[c.fov])?;
        if !(c.fov > 0.0 && c.fov < 180.0) {
            return Err(self.err(format!("camera.fov: {} degrees is not in (0, 180)", c.fov)));
        }
        let fov = c.fov.to_radians();
        let kind = match c.kind.as_str() {
            "pinhole" => CameraKind::Pinhole { fov },
            "orthographic" => CameraKind::Orthographic {
                size: c.size.ok_or_else(|| self.err("camera.size is required for orthographic"))?,
            },
            "thin-lens" => {
                let aperture = match &c.aperture {
                    None | Some(FileAperture::Disc) => Aperture::Disc,
                    Some(FileAperture::Polygon { blades, rotation }) => {
                        if *blades < 3 || *blades > 64 {
                            return Err(
                                self.err(format!("camera.aperture.blades: {blades} is not in 3..=64"))
                            );
                        }
                        Aperture::Polygon { blades: *blades, rotation: rotation.to_radians() }
                    }
                    Some(FileAperture::Mask { image }) => {
                        let p = self.resolve(image);
                        let img = prism_core::image_io::read_image(&p)
                            .map_err(|e| self.err(format!("camera.aperture: {e}")))?;
                        let mask = prism_core::camera::ApertureMask::from_image(&img).ok_or_else(|| {
                            self.err(format!("camera.aperture: mask {} is entirely black", p.display()))
                        })?;
                        Aperture::Mask(Arc::new(mask))
                    }
                };
                let focus = c.focus_distance.unwrap_or_else(|| (v3(c.target) - v3(c.eye)).length());
                let lens_radius = c.lens_radius.unwrap_or(0.05);
                if !(focus > 0.0 && focus.is_finite() && lens_radius >= 0.0 && lens_radius.is_finite()) {
                    return Err(self.err("camera: focus_distance must be > 0 and lens_radius >= 0"));
                }
                CameraKind::ThinLens { fov, lens_radius, focus_distance: focus, aperture }
            }
            other => {
                return Err(
                    self.err(format!("camera.type: unknown '{other}' (pinhole, orthographic, thin-lens)"))
                );
            }
        };
        let (w, h) = (film.width as u32, film.height as u32);
        let mut cam = Camera::look_at(kind, v3(c.eye), v3(c.target), v3(c.up), w, h)
            .ok_or_else(|| self.err("camera: eye equals target, or up is parallel to the view direction"))?;
        if let Some([a, b]) = c.shutter {
            if !(a.is_finite() && b.is_finite() && a <= b) {
                return Err(self.err("camera.shutter: need finite [open, close] with open <= close"));
            }
            cam.shutter = (a, b);
        }
        Ok(cam)
    }

    fn material(&self, name: &str, m: &FileMaterial, textures: &mut Vec<Texture>) -> Result<Material> {
        let d = Material::default();
        let mut mat = Material {
            name: name.into(),
            diffuse: ColorSource { value: m.diffuse.map(v3).unwrap_or(d.diffuse.value), texture: None },
            specular: m.specular.map(v3).unwrap_or(d.specular),
            shininess: m.shininess.unwrap_or(d.shininess),
            mirror: m.mirror.map(v3).unwrap_or(d.mirror),
            transparency: m.transparency.unwrap_or(d.transparency),
            ior: m.ior.unwrap_or(d.ior),
            absorption: m.absorption.map(v3).unwrap_or(d.absorption),
            emission: m.emission.map(v3).unwrap_or(d.emission),
            roughness: m.roughness.unwrap_or(d.roughness),
            transmission_roughness: m.transmission_roughness.unwrap_or(d.transmission_roughness),
            metallic: m.metallic.unwrap_or(d.metallic),
            two_sided: m.two_sided.unwrap_or(d.two_sided),
            bxdf: None,
            normal_map: None,
            alpha: None,
        };
        let what = format!("materials.{name}");
        self.finite(
            &what,
            &[mat.diffuse.value, mat.specular, mat.mirror, mat.emission, mat.absorption]
                .map(|c| c.to_array())
                .concat(),
        )?;
        self.finite(
            &what,
            &[
                mat.shininess,
                mat.transparency,
                mat.ior,
                mat.roughness,
                mat.transmission_roughness,
                mat.metallic,
            ],
        )?;
        if mat.ior <= 0.0
            || mat.shininess < 0.0
            || !(0.0..=1.0).contains(&mat.transparency)
            || mat.absorption.min_element() < 0.0
        {
            return Err(self.err(format!(
                "{what}: need ior > 0, shininess >= 0, transparency in [0, 1], absorption >= 0"
            )));
        }
        if !(0.0..=1.0).contains(&mat.transmission_roughness) {
            return Err(self.err(format!("{what}: need transmission_roughness in [0, 1]")));
        }
        if let Some(t) = &m.diffuse_texture {
            let tex = match t {
                FileTexture::File(p) => {
                    let p = self.resolve(p);
                    let image: HdrImage = prism_core::image_io::read_image(&p)
                        .map_err(|e| self.err(format!("{what}.diffuse_texture: {e}")))?;
                    Texture::image(p, Arc::new(image))
                }
                FileTexture::Checker { checker, scale } => {
                    self.finite(&what, &[checker.concat(), vec![*scale]].concat())?;
                    Texture::Checker { a: v3(checker[0]), b: v3(checker[1]), scale: *scale }
                }
                FileTexture::Noise { noise, scale, octaves } => {
                    self.finite(&what, &[noise.concat(), vec![*scale]].concat())?;
                    if *octaves == 0 || *octaves > crate::texture::noise::MAX_OCTAVES {
                        return Err(self.err(format!(
                            "{what}: noise octaves must be in 1..={}",
                            crate::texture::noise::MAX_OCTAVES
                        )));
                    }
                    Texture::Noise { a: v3(noise[0]), b: v3(noise[1]), scale: *scale, octaves: *octaves }
                }
            };
            textures.push(tex);
            mat.diffuse.texture = Some(textures.len() as u32 - 1);
            if m.diffuse.is_none() {
                mat.diffuse.value = Vec3::ONE;
            }
        }
        Ok(mat)
    }

    fn light(&self, i: usize, l: &FileLight, scene: &mut Scene) -> Result<()> {
        let what = format!("lights[{i}]");
        let emitter = |scene: &mut Scene, radiance: [f32; 3], two_sided: bool| {
            scene.add_material(Material {
                name: format!("light{i}"),
                diffuse: ColorSource::constant(Vec3::ZERO),
                emission: v3(radiance),
                two_sided,
                ..Default::default()
            })
        };
        match *l {
            FileLight::Point { position, intensity } => {
                self.finite(&what, &[position, intensity].concat())?;
                scene.lights.push(Light::Point { position: v3(position), intensity: v3(intensity) });
            }
            FileLight::Directional { direction, irradiance } => {
                self.finite(&what, &[direction, irradiance].concat())?;
                let direction = v3(direction)
                    .try_normalize()
                    .ok_or_else(|| self.err(format!("{what}: zero direction")))?;
                scene.lights.push(Light::Directional { direction, irradiance: v3(irradiance) });
            }
            FileLight::Spot { position, direction, intensity, inner_angle, outer_angle } => {
                self.finite(&what, &[position, direction, intensity].concat())?;
                let direction = v3(direction)
                    .try_normalize()
                    .ok_or_else(|| self.err(format!("{what}: zero direction")))?;
                if !(0.0 <= inner_angle && inner_angle <= outer_angle && outer_angle <= 180.0) {
                    return Err(self.err(format!("{what}: need 0 <= inner_angle <= outer_angle <= 180")));
                }
                let (inner, outer) = (inner_angle.to_radians(), outer_angle.to_radians());
                scene.lights.push(Light::Spot {
                    position: v3(position),
                    direction,
                    intensity: v3(intensity),
                    inner,
                    outer,
                });
            }
            FileLight::Quad { corner, u, v, radiance, two_sided } => {
                self.finite(&what, &[corner, u, v, radiance].concat())?;
                let (c, u, v) = (v3(corner), v3(u), v3(v));
                if u.cross(v).length_squared() == 0.0 {
                    return Err(self.err(format!("{what}: quad edges u and v are parallel or zero")));
                }
                let m = emitter(scene, radiance, two_sided);
                let vertices = vec![c, c + u, c + u + v, c + v];
                let shape = Shape::Polygon { vertices, test: InsideTest::EdgeSide };
                scene.add_object(&what, shape, m, Affine3A::IDENTITY);
            }
            FileLight::Disc { center, normal, radius, radiance, two_sided } => {
                self.finite(&what, &[center, normal, radiance].concat())?;
                let normal =
                    v3(normal).try_normalize().ok_or_else(|| self.err(format!("{what}: zero normal")))?;
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(self.err(format!("{what}: radius must be > 0")));
                }
                let m = emitter(scene, radiance, two_sided);
                scene.add_object(
                    &what,
                    Shape::Disc { center: v3(center), normal, radius },
                    m,
                    Affine3A::IDENTITY,
                );
            }
        }
        Ok(())
    }

    fn transform(&self, what: &str, t: &FileTransform) -> Result<Affine3A> {
        let m = if let Some(m) = t.matrix {
            if t.scale.is_some() || t.rotate.is_some() || t.translate.is_some() {
                return Err(
                    self.err(format!("{what}: give either matrix or scale/rotate/translate, not both"))
                );
            }
            self.finite(what, &m)?;
            // Row-major in the file, as written on paper.
            let m = glam::Mat4::from_cols_array(&m).transpose();
            if m.row(3) != glam::Vec4::W {
                return Err(self.err(format!("{what}: the last matrix row must be 0 0 0 1")));
            }
            Affine3A::from_mat4(m)
        } else {
            let s = match t.scale {
                None => Vec3::ONE,
                Some(FileScale::Uniform(s)) => Vec3::splat(s),
                Some(FileScale::Axes(a)) => v3(a),
            };
            let r = t.rotate.map(v3).unwrap_or(Vec3::ZERO);
            let tr = t.translate.map(v3).unwrap_or(Vec3::ZERO);
            self.finite(what, &[s.to_array(), r.to_array(), tr.to_array()].concat())?;
            let q = Quat::from_rotation_z(r.z.to_radians())
                * Quat::from_rotation_y(r.y.to_radians())
                * Quat::from_rotation_x(r.x.to_radians());
            Affine3A::from_scale_rotation_translation(s, q, tr)
        };
        if m.matrix3.determinant().abs() < 1e-12 {
            return Err(self.err(format!("{what}: the transform is singular (zero scale?)")));
        }
        Ok(m)
    }

    fn shape(
        &self,
        what: &str,
        s: &FileShape,
        has_material: bool,
        material: u32,
        scene: &mut Scene,
    ) -> Result<Shape> {
        let positive = |name: &str, v: f32| -> Result<()> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(self.err(format!("{what}: {name} must be > 0")))
            }
        };
        Ok(match s {
            FileShape::Sphere { center, radius } => {
                self.finite(what, center)?;
                positive("radius", *radius)?;
                Shape::Sphere { center: v3(*center), radius: *radius }
            }
            FileShape::Plane { normal, d } => {
                self.finite(what, &[normal[0], normal[1], normal[2], *d])?;
                let n = v3(*normal);
                let len = n.length();
                if len == 0.0 {
                    return Err(self.err(format!("{what}: plane normal is zero")));
                }
                Shape::Plane { normal: n / len, d: d / len }
            }
            FileShape::Polygon { vertices, inside_test } => {
                self.finite(what, &vertices.concat())?;
                let test = match inside_test.as_deref() {
                    None | Some("crossing") => InsideTest::Crossing,
                    Some("edge-side") => InsideTest::EdgeSide,
                    Some(o) => {
                        return Err(self.err(format!("{what}: inside_test '{o}' (crossing, edge-side)")));
                    }
                };
                let vs: Vec<Vec3> = vertices.iter().map(|&v| v3(v)).collect();
                if prism_core::shape::Polygon::new(vs.iter().map(|&v| v.into()).collect(), test).is_none() {
                    return Err(
                        self.err(format!("{what}: a polygon needs at least 3 vertices spanning an area"))
                    );
                }
                Shape::Polygon { vertices: vs, test }
            }
            FileShape::Box { min, max } => {
                self.finite(what, &[*min, *max].concat())?;
                if (0..3).any(|k| min[k] >= max[k]) {
                    return Err(self.err(format!("{what}: box min must be below max on every axis")));
                }
                Shape::Box { min: v3(*min), max: v3(*max) }
            }
            FileShape::Disc { center, normal, radius } => {
                self.finite(what, &[*center, *normal].concat())?;
                positive("radius", *radius)?;
                let normal =
                    v3(*normal).try_normalize().ok_or_else(|| self.err(format!("{what}: zero normal")))?;
                Shape::Disc { center: v3(*center), normal, radius: *radius }
            }
            FileShape::Cylinder { radius, y_min, y_max, capped } => {
                positive("radius", *radius)?;
                if !(y_min.is_finite() && y_max.is_finite() && y_min < y_max) {
                    return Err(self.err(format!("{what}: need finite y_min < y_max")));
                }
                Shape::Cylinder(Cylinder { radius: *radius, y_min: *y_min, y_max: *y_max, capped: *capped })
            }
            FileShape::Cone { radius, height, capped } => {
                positive("radius", *radius)?;
                positive("height", *height)?;
                Shape::Cone(Cone { radius: *radius, height: *height, capped: *capped })
            }
            FileShape::Mesh { file, smooth } => {
                let p = self.resolve(file);
                let imported =
                    crate::mesh_io::load_mesh_file(&p).map_err(|e| self.err(format!("{what}: mesh: {e}")))?;
                let keep_file_materials = !has_material && !imported.materials.is_empty();
                let (mut mesh, lights) = if keep_file_materials {
                    scene.absorb(imported)
                } else {
                    let mut m = imported.mesh;
                    m.material_ids = vec![material; m.indices.len()];
                    (m, imported.lights)
                };
                scene.lights.extend(lights);
                if *smooth && mesh.normals.is_empty() {
                    mesh.compute_smooth_normals();
                }
                Shape::Mesh(Arc::new(mesh))
            }
        })
    }
}

#[cfg(test)]
mod transmission_roughness_tests {
    use super::*;

    fn scene(material: &str) -> Result<Scene> {
        let text = format!(
            "[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[materials.glass]\n{material}\n\
             [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"glass\"\n"
        );
        parse_scene(&text, Path::new("x.toml"))
    }

    #[test]
    fn transmission_roughness_key() {
        let s = scene("transparency = 1\ntransmission_roughness = 0.3").unwrap();
        let m = s.materials.iter().find(|m| m.name == "glass").unwrap();
        assert_eq!((m.transparency, m.transmission_roughness), (1.0, 0.3));
        let s = scene("transparency = 1").unwrap();
        assert_eq!(s.materials.iter().find(|m| m.name == "glass").unwrap().transmission_roughness, 0.0);
        for bad in
            ["transmission_roughness = 1.5", "transmission_roughness = -0.1", "transmission_roughness = nan"]
        {
            let e = scene(bad).unwrap_err().to_string();
            assert!(e.contains("transmission_roughness") || e.contains("finite"), "{bad}: {e}");
        }
    }
}

#[cfg(test)]
mod media_tests {
    use super::*;

    fn scene(media: &str) -> Result<Scene> {
        let text = format!(
            "[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[materials.cloud]\ntransparency = 1\nior = 1\n\
             [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"cloud\"\n\
             [[media]]\nsigma_s = [1, 1, 1]\n{media}\n"
        );
        parse_scene(&text, Path::new("x.toml"))
    }

    #[test]
    fn media_fill_a_box_or_a_material() {
        let s = scene("min = [-1, -1, -1]\nmax = [1, 1, 1]").unwrap();
        assert_eq!(s.media[0].inside, None);
        let s = scene("material = \"cloud\"").unwrap();
        let cloud = s.materials.iter().position(|m| m.name == "cloud").unwrap() as u32;
        assert_eq!(s.media[0].inside, Some(cloud));
        for (bad, says) in [
            ("material = \"smoke\"", "unknown material 'smoke'"),
            ("min = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = \"cloud\"", "either min and max"),
            ("min = [0, 0, 0]", "either min and max"),
            ("", "either min and max"),
        ] {
            let e = scene(bad).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("media[0]"), "{bad}: {e}");
        }
    }
}
