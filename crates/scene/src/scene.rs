//! The scene: a camera, materials, textures, objects and lights, all in world space except
//! analytic shapes, which keep a local frame and a transform.

use crate::{Light, Material, Texture};
use glam::{Affine3A, Vec3};
use prism_core::shape::{Cone, Cylinder, InsideTest};
use prism_core::{Camera, Filter, Mesh, Rgb};
use std::sync::Arc;

/// The geometry of one object, in the object's local frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// The infinite plane `normal . p + d = 0`.
    Plane {
        normal: Vec3,
        d: f32,
    },
    /// A planar polygon with any number of vertices, convex or concave.
    Polygon {
        vertices: Vec<Vec3>,
        test: InsideTest,
    },
    /// An axis-aligned box in local space (rotated by the transform).
    Box {
        min: Vec3,
        max: Vec3,
    },
    Disc {
        center: Vec3,
        normal: Vec3,
        radius: f32,
    },
    Cylinder(Cylinder),
    Cone(Cone),
    /// A triangle mesh; its `material_ids` index the scene's materials (already offset).
    Mesh(Arc<Mesh>),
}

impl Shape {
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Plane { .. } => "plane",
            Shape::Polygon { .. } => "polygon",
            Shape::Box { .. } => "box",
            Shape::Disc { .. } => "disc",
            Shape::Cylinder(_) => "cylinder",
            Shape::Cone(_) => "cone",
            Shape::Mesh(_) => "mesh",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub shape: Shape,
    /// Index into `Scene::materials` (meshes may override it per triangle).
    pub material: u32,
    pub transform: Affine3A,
    /// Displacement per unit of time (motion blur): at time t the object is moved by
    /// `motion * t`. Zero for still objects.
    pub motion: Vec3,
}

/// A participating medium (fog, smoke) filling an axis-aligned box, or the inside of every
/// closed surface of one material; homogeneous, or scaled by a density grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// The box it fills (ignored when `inside` is set).
    pub min: Vec3,
    pub max: Vec3,
    /// A material index: the medium fills the inside of the closed surfaces made of it
    /// (glass for a smoke-filled ball, or an index-matched boundary, `transparency = 1`,
    /// `ior = 1`, for a bare cloud). Closed surfaces of it must not overlap; those of
    /// different media may nest, up to 4 deep (the path tracer keeps a stack of them).
    pub inside: Option<u32>,
    /// Absorption and scattering coefficients per unit length.
    pub sigma_a: Rgb,
    pub sigma_s: Rgb,
    /// Henyey-Greenstein asymmetry in (-1, 1): 0 scatters evenly, > 0 forward.
    pub g: f32,
    /// A heterogeneous medium's densities, which scale `sigma_a` and `sigma_s` point by
    /// point (only for media inside closed surfaces); `None` for a homogeneous one.
    pub density: Option<std::sync::Arc<crate::DensityGrid>>,
}

/// Render settings that travel with a scene; the command line may override them.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub spp: u32,
    pub filter: Filter,
    /// Radiance of rays that leave the scene.
    pub background: Rgb,
    /// The ambient term of local illumination (notes, section 7.3 question 4).
    pub ambient: Rgb,
    pub max_depth: u32,
    /// An equirectangular environment map around the scene (replaces `background`), with a
    /// radiance scale. Row 0 is straight up (+y); u = 0.5 looks down -z.
    pub environment: Option<(Arc<prism_core::HdrImage>, f32)>,
    /// The method the scene asks for (a pbrt-v4 `Integrator`, a Mitsuba `<integrator>`, a
    /// built-in's own choice); `None` leaves it to the renderer's default. The command line's
    /// `--method` overrides it.
    pub integrator: Option<SceneIntegrator>,
    /// The sample pattern the scene asks for (pbrt-v4 `Sampler`, Mitsuba `<sampler>`).
    pub sampler: Option<SceneSampler>,
    /// Photon mapping's initial search radius (world units) and photons per iteration, when
    /// the file sets them (pbrt-v4 `sppm`'s `radius` and `photonsperiteration`).
    pub photon_radius: Option<f32>,
    pub photons: Option<u64>,
}

/// The rendering method a scene file names, mapped to one Prism has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneMethod {
    Raycast,
    Whitted,
    Path,
    /// Bidirectional path tracing.
    Bdpt,
    /// Stochastic progressive photon mapping.
    Sppm,
    Radiosity,
    Raster,
}

/// A scene's integrator: the method Prism uses for it, and, when the file named one Prism
/// lacks (pbrt's `bdpt`, `sppm`, `mlt`, Mitsuba's `bdpt`, `ptracer`, ...), that name, so that
/// the renderer can say in one line what it fell back from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneIntegrator {
    pub method: SceneMethod,
    pub fallback_from: Option<String>,
}

impl SceneIntegrator {
    pub fn exact(method: SceneMethod) -> Self {
        SceneIntegrator { method, fallback_from: None }
    }
}

/// Sample patterns a scene can ask for, as Prism's samplers. Names Prism has no exact match
/// for map to the nearest kind (pbrt's `zsobol`, `paddedsobol` and `pmj02bn` are Sobol-like
/// low-discrepancy patterns; Mitsuba's `multijitter` and `orthogonal` are stratified).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneSampler {
    Independent,
    Stratified,
    Halton,
    Sobol,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            spp: 16,
            filter: Filter::default(),
            background: Rgb::ZERO,
            ambient: Rgb::ZERO,
            max_depth: 8,
            environment: None,
            integrator: None,
            sampler: None,
            photon_radius: None,
            photons: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub name: String,
    pub camera: Camera,
    pub settings: RenderSettings,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    pub media: Vec<Medium>,
    /// What the loaders repaired or approximated, one line each (non-finite normals
    /// recomputed, degenerate triangles dropped, ...), for the command line to print.
    pub warnings: Vec<String>,
}

impl Scene {
    /// A scene with nothing in it yet: default settings, no materials, objects, lights or
    /// media.
    pub fn new(name: impl Into<String>, camera: Camera) -> Scene {
        Scene {
            name: name.into(),
            camera,
            settings: RenderSettings::default(),
            materials: vec![],
            textures: vec![],
            objects: vec![],
            lights: vec![],
            media: vec![],
            warnings: vec![],
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| if let Shape::Mesh(m) = &o.shape { m.triangle_count() } else { 0 }).sum()
    }

    /// Add a material and return its index.
    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        self.materials.len() as u32 - 1
    }

    /// A copy of `material` whose closed surfaces hold a homogeneous medium inside them (as
    /// [`Medium::inside`] describes): how the scene readers express a surface with different
    /// media on its two sides (pbrt's `MediumInterface`, Mitsuba's `interior`/`exterior`).
    /// A zero medium is vacuum inside (a glass ball in fog).
    pub fn add_bounding_material(
        &mut self,
        material: u32,
        sigma_a: Rgb,
        sigma_s: Rgb,
        g: f32,
        density: Option<std::sync::Arc<crate::DensityGrid>>,
    ) -> u32 {
        let m = self.materials[material as usize].clone();
        let i = self.add_material(m);
        self.media.push(Medium {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            inside: Some(i),
            sigma_a,
            sigma_s,
            g,
            density,
        });
        i
    }

    pub fn add_object(&mut self, name: &str, shape: Shape, material: u32, transform: Affine3A) {
        self.objects.push(Object { name: name.into(), shape, material, transform, motion: Vec3::ZERO });
    }

    /// Bring an imported file's materials and textures into the scene, returning the mesh with
    /// its material ids rebased onto the scene's tables.
    pub fn absorb(&mut self, imported: crate::Imported) -> (Mesh, Vec<Light>) {
        self.warnings.extend(imported.warnings);
        let tex_base = self.textures.len() as u32;
        let mat_base = self.materials.len() as u32;
        self.textures.extend(imported.textures);
        for mut m in imported.materials {
            if let Some(t) = &mut m.diffuse.texture {
                *t += tex_base;
            }
            self.materials.push(m);
        }
        let mut mesh = imported.mesh;
        if mat_base > 0 {
            for id in &mut mesh.material_ids {
                *id += mat_base;
            }
        }
        (mesh, imported.lights)
    }

    /// A multi-line summary for `prism info`.
    pub fn summary(&self) -> String {
        let mut kinds = std::collections::BTreeMap::new();
        for o in &self.objects {
            *kinds.entry(o.shape.kind()).or_insert(0) += 1;
        }
        let kinds: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let emissive = self.materials.iter().filter(|m| m.is_emissive()).count();
        let grids: Vec<String> = self
            .media
            .iter()
            .filter_map(|m| m.density.as_ref())
            .map(|g| format!("{}x{}x{}", g.dims[0], g.dims[1], g.dims[2]))
            .collect();
        let media = match grids.len() {
            0 => String::new(),
            _ => format!(
                " ({} density grid{}: {})",
                grids.len(),
                if grids.len() > 1 { "s" } else { "" },
                grids.join(", ")
            ),
        };
        format!(
            "scene {}\n  camera: {:?} at {:?}, {}x{}\n  objects: {} ({})\n  triangles: {}\n  materials: {} ({} emissive)\n  textures: {}\n  lights: {} (+ emissive objects)\n  media: {}{}",
            self.name,
            self.camera.kind,
            self.camera.position(),
            self.camera.width,
            self.camera.height,
            self.objects.len(),
            kinds.join(", "),
            self.triangle_count(),
            self.materials.len(),
            emissive,
            self.textures.len(),
            self.lights.len(),
            self.media.len(),
            media,
        )
    }
}
