//! `prism.Scene`: a scene loaded from a file or built-in name, or built from Python with
//! meshes from numpy arrays, materials, lights and a camera, for people who generate
//! geometry. Rendering it is `prism.render` (render.rs).

use crate::arrays::{vec2_rows, vec3_arg, vec3_rows};
use crate::errors::{require_exists, to_py, value_error};
use glam::{Affine3A, Vec3};
use prism_core::{Camera, CameraKind, Mesh, Rgb};
use prism_scene::{ColorSource, Light, Material, Scene, Shape};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;
use std::sync::Arc;

const MESH_EXTENSIONS: &[&str] = &["obj", "ply", "gltf", "glb"];

/// A scene for the ray tracers.
#[pyclass(name = "Scene", module = "prism")]
pub struct PyScene {
    pub scene: Scene,
}

/// A colour from three finite, non-negative numbers.
fn rgb_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Rgb> {
    if let Ok(v) = obj.extract::<f32>() {
        if !(v.is_finite() && v >= 0.0) {
            return Err(value_error(format!("{what}: must be a finite number >= 0, got {v}")));
        }
        return Ok(Rgb::splat(v));
    }
    let c = vec3_arg(obj, what)?;
    if c.min_element() < 0.0 {
        return Err(value_error(format!("{what}: no component may be negative, got {:?}", c.to_array())));
    }
    Ok(c)
}

fn unit(v: f32, what: &str) -> PyResult<f32> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(value_error(format!("{what} {v}: must be between 0 and 1")))
    }
}

/// A material from keyword arguments: `diffuse`, `specular`, `shininess`, `mirror`,
/// `transparency`, `ior`, `absorption`, `emission`, `roughness`, `metallic`, `two_sided`.
fn material_from(name: &str, kw: Option<&Bound<'_, PyDict>>) -> PyResult<Material> {
    let mut m = Material::diffuse(name, Rgb::splat(0.8));
    m.two_sided = true;
    let Some(kw) = kw else { return Ok(m) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let num = |what: &str| -> PyResult<f32> {
            let x: f32 = v.extract().map_err(|_| value_error(format!("{what}: expected a number")))?;
            if x.is_finite() { Ok(x) } else { Err(value_error(format!("{what} {x}: must be finite"))) }
        };
        match key.as_str() {
            "diffuse" => m.diffuse = ColorSource::constant(rgb_arg(&v, "diffuse")?),
            "specular" => m.specular = rgb_arg(&v, "specular")?,
            "shininess" => m.shininess = num("shininess")?.max(0.0),
            "mirror" => m.mirror = rgb_arg(&v, "mirror")?,
            "transparency" => m.transparency = unit(num("transparency")?, "transparency")?,
            "ior" => {
                let x = num("ior")?;
                if x <= 0.0 {
                    return Err(value_error(format!("ior {x}: must be positive")));
                }
                m.ior = x;
            }
            "absorption" => m.absorption = rgb_arg(&v, "absorption")?,
            "emission" => m.emission = rgb_arg(&v, "emission")?,
            "roughness" => m.roughness = unit(num("roughness")?, "roughness")?,
            "metallic" => m.metallic = unit(num("metallic")?, "metallic")?,
            "two_sided" => m.two_sided = v.is_truthy()?,
            other => {
                return Err(value_error(format!(
                    "material: unknown property {other:?} (diffuse, specular, shininess, mirror, transparency, ior, absorption, emission, roughness, metallic, two_sided)"
                )));
            }
        }
    }
    Ok(m)
}

/// Loads a scene file (.toml, .pbrt, Mitsuba .xml), a mesh file shown on a floor under a
/// light, or a built-in scene by name, as `prism render SCENE` does. Repairs the loaders
/// made are issued as Python warnings.
pub fn load(py: Python<'_>, arg: &str) -> PyResult<Scene> {
    let path = Path::new(arg);
    let scene = if path.exists() {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        py.detach(|| -> PyResult<Scene> {
            match ext.as_str() {
                "toml" => return prism_scene::load_scene_file(path).map_err(to_py),
                "pbrt" => return prism_scene::pbrt::load_pbrt(path).map_err(to_py),
                "xml" => return prism_scene::mitsuba_xml::load_mitsuba_xml(path).map_err(to_py),
                _ => {}
            }
            if MESH_EXTENSIONS.contains(&ext.as_str()) || arg.to_ascii_lowercase().ends_with(".ply.gz") {
                let imported = prism_scene::mesh_io::load_mesh_file(path).map_err(to_py)?;
                if imported.mesh.indices.is_empty() {
                    return Err(value_error(format!("{arg}: the mesh has no triangles, nothing to render")));
                }
                let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                return Ok(prism_scene::builtin::scene_from_mesh(&name, imported));
            }
            Err(value_error(format!(
                "{arg}: not a scene (.toml, .pbrt, Mitsuba .xml) or mesh ({}) file",
                MESH_EXTENSIONS.join(", ")
            )))
        })?
    } else if prism_scene::builtin::is_builtin(arg) {
        py.detach(|| prism_scene::builtin::builtin(arg)).map_err(to_py)?
    } else if let Some(w) = py.detach(|| prism_raster::worlds::world(arg)) {
        w.scene
    } else if path.extension().is_some() {
        require_exists(path)?;
        unreachable!("the path was checked not to exist")
    } else {
        let names: Vec<&str> =
            prism_scene::builtin::BUILTINS.iter().chain(prism_raster::worlds::WORLDS).map(|b| b.0).collect();
        return Err(value_error(format!(
            "{arg}: not a scene file or a built-in scene (built-ins: {})",
            names.join(", ")
        )));
    };
    if !scene.warnings.is_empty() {
        let warn = py.import("warnings")?;
        for w in scene.warnings.iter().take(8) {
            warn.call_method1("warn", (w.as_str(),))?;
        }
    }
    Ok(scene)
}

/// `prism.load_scene(path_or_builtin)`.
#[pyfunction]
pub fn load_scene(py: Python<'_>, path_or_builtin: std::path::PathBuf) -> PyResult<PyScene> {
    Ok(PyScene { scene: load(py, &path_or_builtin.to_string_lossy())? })
}

/// The names of the built-in scenes, with one line about each.
#[pyfunction]
pub fn builtin_scenes() -> Vec<(&'static str, &'static str)> {
    prism_scene::builtin::BUILTINS.iter().chain(prism_raster::worlds::WORLDS).copied().collect()
}

fn pinhole(eye: Vec3, target: Vec3, up: Vec3, fov: f32, w: u32, h: u32) -> PyResult<Camera> {
    if !(fov > 0.0 && fov < 180.0) {
        return Err(value_error(format!("fov {fov}: must be between 0 and 180 degrees")));
    }
    Camera::look_at(CameraKind::Pinhole { fov: fov.to_radians() }, eye, target, up, w, h).ok_or_else(|| {
        value_error("camera: eye and target coincide, or the view direction is parallel to up")
    })
}

fn check_size(v: u32, what: &str) -> PyResult<u32> {
    let max = prism_scene::format::MAX_RESOLUTION;
    if v == 0 || v > max {
        return Err(value_error(format!("{what} {v}: must be between 1 and {max}")));
    }
    Ok(v)
}

impl PyScene {
    /// A material index from an int (checked), a dict of properties (added), or None (a
    /// grey diffuse material, added once).
    fn material_arg(&mut self, m: Option<&Bound<'_, PyAny>>) -> PyResult<u32> {
        match m {
            None => {
                if let Some(i) = self.scene.materials.iter().position(|m| m.name == "default") {
                    return Ok(i as u32);
                }
                Ok(self.scene.add_material(material_from("default", None)?))
            }
            Some(obj) => {
                if let Ok(i) = obj.extract::<u32>() {
                    if (i as usize) < self.scene.materials.len() {
                        return Ok(i);
                    }
                    return Err(value_error(format!(
                        "material {i}: the scene has {} materials (add_material returns their indices)",
                        self.scene.materials.len()
                    )));
                }
                if let Ok(d) = obj.cast::<PyDict>() {
                    let name = format!("material {}", self.scene.materials.len());
                    return Ok(self.scene.add_material(material_from(&name, Some(d))?));
                }
                Err(value_error(format!(
                    "material: expected an index from add_material, a dict of properties or None, got {}",
                    crate::arrays::describe(obj)
                )))
            }
        }
    }
}

#[pymethods]
impl PyScene {
    /// An empty scene: no objects or lights, a pinhole camera at (0, 0, 5) looking at the
    /// origin with a 40 degree field of view, `width` x `height` pixels, 16 samples per pixel.
    #[new]
    #[pyo3(signature = (name="scene", width=256, height=256))]
    fn new(name: &str, width: u32, height: u32) -> PyResult<Self> {
        let cam = pinhole(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            40.0,
            check_size(width, "width")?,
            check_size(height, "height")?,
        )?;
        Ok(PyScene { scene: Scene::new(name, cam) })
    }

    /// Adds a material and returns its index. Properties as keyword arguments: `diffuse`,
    /// `specular`, `mirror`, `absorption`, `emission` (RGB triples or one number),
    /// `shininess`, `transparency`, `ior`, `roughness`, `metallic`, `two_sided`.
    #[pyo3(signature = (name=None, **properties))]
    fn add_material(&mut self, name: Option<&str>, properties: Option<&Bound<'_, PyDict>>) -> PyResult<u32> {
        let name =
            name.map(str::to_string).unwrap_or_else(|| format!("material {}", self.scene.materials.len()));
        Ok(self.scene.add_material(material_from(&name, properties)?))
    }

    /// Adds a triangle mesh: `vertices` float (N, 3), `faces` int (M, 3), optional
    /// `normals` float (N, 3) and `uvs` float (N, 2); `material` an index from
    /// `add_material`, a dict of material properties, or None for grey diffuse.
    #[pyo3(signature = (vertices, faces, material=None, normals=None, uvs=None, name="mesh"))]
    fn add_mesh(
        &mut self,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        normals: Option<&Bound<'_, PyAny>>,
        uvs: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<()> {
        let positions = vec3_rows(vertices, "vertices")?;
        let indices = crate::arrays::faces(faces, "faces", positions.len())?;
        let mut mesh = Mesh { positions, indices, ..Default::default() };
        if let Some(n) = normals.filter(|n| !n.is_none()) {
            mesh.normals = vec3_rows(n, "normals")?.into_iter().map(|n| n.normalize_or(Vec3::Z)).collect();
        }
        if let Some(t) = uvs.filter(|t| !t.is_none()) {
            mesh.uvs = vec2_rows(t, "uvs")?;
        }
        mesh.validate(name).map_err(to_py)?;
        let m = self.material_arg(material)?;
        mesh.material_ids = vec![m; mesh.indices.len()];
        self.scene.add_object(name, Shape::Mesh(Arc::new(mesh)), m, Affine3A::IDENTITY);
        Ok(())
    }

    /// Adds a sphere.
    #[pyo3(signature = (center, radius, material=None, name="sphere"))]
    fn add_sphere(
        &mut self,
        center: &Bound<'_, PyAny>,
        radius: f32,
        material: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<()> {
        let c = vec3_arg(center, "center")?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(value_error(format!("radius {radius}: must be a positive number")));
        }
        let m = self.material_arg(material)?;
        self.scene.add_object(name, Shape::Sphere { center: c, radius }, m, Affine3A::IDENTITY);
        Ok(())
    }

    /// Adds a point light of radiant intensity `intensity` (W/sr, RGB or one number).
    fn add_point_light(&mut self, position: &Bound<'_, PyAny>, intensity: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = vec3_arg(position, "position")?;
        self.scene.lights.push(Light::Point { position: p, intensity: rgb_arg(intensity, "intensity")? });
        Ok(())
    }

    /// Adds a directional light: `irradiance` (W/m^2) arriving along `direction` (the way
    /// the light travels).
    fn add_directional_light(
        &mut self,
        direction: &Bound<'_, PyAny>,
        irradiance: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let d = vec3_arg(direction, "direction")?
            .try_normalize()
            .ok_or_else(|| value_error("direction: must not be zero"))?;
        self.scene
            .lights
            .push(Light::Directional { direction: d, irradiance: rgb_arg(irradiance, "irradiance")? });
        Ok(())
    }

    /// Adds a spot light: full intensity within `inner` degrees of `direction`, none
    /// past `outer`.
    #[pyo3(signature = (position, direction, intensity, inner=20.0, outer=30.0))]
    fn add_spot_light(
        &mut self,
        position: &Bound<'_, PyAny>,
        direction: &Bound<'_, PyAny>,
        intensity: &Bound<'_, PyAny>,
        inner: f32,
        outer: f32,
    ) -> PyResult<()> {
        let p = vec3_arg(position, "position")?;
        let d = vec3_arg(direction, "direction")?
            .try_normalize()
            .ok_or_else(|| value_error("direction: must not be zero"))?;
        if !(0.0 <= inner && inner <= outer && outer < 180.0) {
            return Err(value_error(format!(
                "inner {inner}, outer {outer}: need 0 <= inner <= outer < 180 degrees"
            )));
        }
        self.scene.lights.push(Light::Spot {
            position: p,
            direction: d,
            intensity: rgb_arg(intensity, "intensity")?,
            inner: inner.to_radians(),
            outer: outer.to_radians(),
        });
        Ok(())
    }

    /// Places a pinhole camera at `eye` looking at `target`; `fov` in degrees across the
    /// smaller image side.
    #[pyo3(signature = (eye, target, up=None, fov=40.0, width=None, height=None))]
    fn set_camera(
        &mut self,
        eye: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        up: Option<&Bound<'_, PyAny>>,
        fov: f32,
        width: Option<u32>,
        height: Option<u32>,
    ) -> PyResult<()> {
        let up = match up {
            Some(u) => vec3_arg(u, "up")?,
            None => Vec3::Y,
        };
        let w = check_size(width.unwrap_or(self.scene.camera.width), "width")?;
        let h = check_size(height.unwrap_or(self.scene.camera.height), "height")?;
        self.scene.camera = pinhole(vec3_arg(eye, "eye")?, vec3_arg(target, "target")?, up, fov, w, h)?;
        Ok(())
    }

    #[getter]
    fn name(&self) -> &str {
        &self.scene.name
    }

    #[getter]
    fn width(&self) -> u32 {
        self.scene.camera.width
    }

    #[setter]
    fn set_width(&mut self, w: u32) -> PyResult<()> {
        self.scene.camera.width = check_size(w, "width")?;
        Ok(())
    }

    #[getter]
    fn height(&self) -> u32 {
        self.scene.camera.height
    }

    #[setter]
    fn set_height(&mut self, h: u32) -> PyResult<()> {
        self.scene.camera.height = check_size(h, "height")?;
        Ok(())
    }

    /// Samples per pixel the scene asks for (render's default).
    #[getter]
    fn spp(&self) -> u32 {
        self.scene.settings.spp
    }

    #[setter]
    fn set_spp(&mut self, spp: u32) -> PyResult<()> {
        if spp == 0 {
            return Err(value_error("spp: must be at least 1"));
        }
        self.scene.settings.spp = spp;
        Ok(())
    }

    /// Radiance of rays that leave the scene (RGB).
    #[getter]
    fn background(&self) -> (f32, f32, f32) {
        self.scene.settings.background.into()
    }

    #[setter]
    fn set_background(&mut self, c: &Bound<'_, PyAny>) -> PyResult<()> {
        self.scene.settings.background = rgb_arg(c, "background")?;
        Ok(())
    }

    #[getter]
    fn triangle_count(&self) -> usize {
        self.scene.triangle_count()
    }

    #[getter]
    fn object_count(&self) -> usize {
        self.scene.objects.len()
    }

    #[getter]
    fn light_count(&self) -> usize {
        self.scene.lights.len()
    }

    /// The materials' names, in index order.
    #[getter]
    fn materials(&self) -> Vec<String> {
        self.scene.materials.iter().map(|m| m.name.clone()).collect()
    }

    /// A copy of the scene.
    fn copy(&self) -> PyScene {
        PyScene { scene: self.scene.clone() }
    }

    fn __repr__(&self) -> String {
        self.scene.summary()
    }
}
