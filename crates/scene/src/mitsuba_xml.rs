//! A reader for Mitsuba 3 XML scenes: [`load_mitsuba_xml`].
//!
//! Supported (everything Mitsuba's `cbox.xml` and its `cbox-rgb.xml` / `cbox-spectral.xml`
//! variants use, and the common core around it):
//!
//! - `<scene version="2.x/3.x">`, `<default name value>` with `$name` substitution in every
//!   attribute, `<include filename>`, `<path value>` (more folders to find files in), `id` on
//!   any plugin and `<ref id>` to it.
//! - `<integrator>` `path`, `volpath`, `volpathmis` (`max_depth`, -1 meaning unlimited, which
//!   becomes 1024) and `direct` (depth 2). Mitsuba's `max_depth` counts path segments, as
//!   Prism's does.
//! - `<sensor type="perspective">` (`fov`, `fov_axis` x / y / diagonal / smaller / larger,
//!   `to_world`) and `thinlens` (`aperture_radius`, `focus_distance`), with `<film
//!   type="hdrfilm">` (`width`, `height`, `<rfilter>` box / tent / gaussian) and `<sampler>`
//!   (`sample_count`). `near_clip` and `far_clip` are read and ignored: Prism has no clipping
//!   planes (they rarely cut anything; the Cornell box's 10 and 2800 cut nothing).
//! - `<transform>` with `<lookat origin target up>`, `<matrix value>` (row-major, 4x4 or 3x3),
//!   `<translate>`, `<rotate>` (axis and `angle` in degrees) and `<scale>`, applied in order.
//! - `<bsdf>` `diffuse` (`reflectance`), `twosided` (one nested BSDF; different front and
//!   back BSDFs are refused), `blendbsdf` (a float `weight`, two nested or referenced BSDFs:
//!   each becomes a scene material and the blend a [`Bxdf::Mix`] that picks the second with
//!   probability `weight` per point, as Mitsuba's weight is the second's), `conductor` /
//!   `roughconductor` (`material` presets, `eta`/`k`, `specular_reflectance`, `alpha`),
//!   `dielectric` (`int_ior`/`ext_ior`, numbers or Mitsuba's named media) and `plastic` /
//!   `roughplastic` (diffuse under a Phong coat of Fresnel reflectance). Mitsuba's BSDFs are
//!   one-sided: `Material::two_sided` is false unless the BSDF is wrapped in `twosided`.
//! - `<shape>` `obj` (through [`crate::obj::load_obj_geometry`]: Mitsuba ignores `mtllib`),
//!   `ply`, `rectangle`, `cube`, `sphere`, `disk`, `cylinder`, with `to_world`,
//!   `flip_normals`, `face_normals`, a nested or referenced `<bsdf>` and `<emitter
//!   type="area">` (`radiance`), nested or referenced.
//! - `<emitter>` `point`, `spot`, `directional`, `constant` (the background) and `envmap`
//!   (`filename` of an EXR, HDR, PFM or PNG lat-long map, `scale`, `to_world`): resampled
//!   once through `to_world` into Prism's environment (`RenderSettings::environment`). Mitsuba's
//!   layout, measured with its `eval`: u = 0.5 looks down the emitter's +z and u = 0.25 down
//!   +x (Prism's turned half a turn about y); columns are texels, rows are samples from the
//!   pole (row 0, straight up +y) to the other pole (the last row). One envmap, and not with a
//!   `constant` emitter (Prism's environment replaces the background).
//! - `<texture>` `bitmap` (`filename`, `raw` for linear 8-bit values, else sRGB; `filter_type`
//!   bilinear, `wrap_mode` repeat, `to_uv` the identity) and `checkerboard` (`color0`,
//!   `color1`, `to_uv` a uniform scale by a multiple of 1/2) as a diffuse `reflectance` or a
//!   plastic's `diffuse_reflectance`, nested or a `<ref name id>` to a top-level texture.
//!   Mitsuba's v = 0 is a bitmap's top row, Prism's its bottom row (both measured): the images
//!   are kept as stored and Prism's geometry carries v = 1 - Mitsuba's v (the OBJ and PLY
//!   readers flip to it; a textured `rectangle` becomes a mesh with Mitsuba's uv so flipped).
//!   Textured `cube`, `sphere`, `disk` and `cylinder` are refused: Prism's analytic shapes have
//!   texture coordinates of their own. Other textured properties are refused.
//! - `<bsdf>` `bumpmap` and `normalmap` around one BSDF: [`crate::NormalMap`] (on meshes and
//!   rectangles, which become meshes).
//! - `<medium type="homogeneous">` and shapes' `interior` / `exterior` media, with `<bsdf
//!   type="null">` for surfaces that only bound a medium: see [`media`].
//!
//! Colours: `<rgb>` values are linear sRGB as given. `<spectrum value="λ:v, ...">` is reduced
//! to RGB as Mitsuba 3's RGB variants do: the equal-energy CIE 1931 projection of
//! [`crate::pbrt::spectrum`] (no white balance; reflectances clamped to [0, 1]); a single
//! `value` is a constant. Spectrum files and blackbody spectra are errors.
//!
//! An emitting shape's material is one-sided, as Mitsuba's area lights emit on the front only
//! (if its BSDF was `twosided`, its back is then black in Prism, not reflective). Everything
//! else that is not supported, plugin types and properties alike, is an error naming the file,
//! the line and the element.

use crate::error::{Result, SceneError};
use crate::format::MAX_RESOLUTION;
use crate::pbrt::envmap;
use crate::pbrt::spectrum::{self, Piecewise};
use crate::scene::{Object, RenderSettings, Scene, SceneIntegrator, SceneMethod, SceneSampler, Shape};
use crate::{Alpha, Bxdf, ColorSource, Light, Material, NormalMap, Roughness, Texture};
use glam::{Affine3A, DMat3, DMat4, DVec3, DVec4, Vec2, Vec3};
use prism_core::shape::{Cylinder, InsideTest};
use prism_core::{Aperture, Camera, CameraKind, Filter, Mesh, Rgb};
use roxmltree::Node;
use std::cell::Cell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod grid_volume;
mod media;
mod projector;
use media::{MediaState, Side};

/// Read a Mitsuba 3 XML scene. Relative file names are looked up in the scene's folder (and
/// the folders its `<path>` elements add).
pub fn load_mitsuba_xml(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
    parse_mitsuba_xml(&text, path)
}

/// Read Mitsuba 3 XML text; `path` names it in errors and anchors relative file names.
pub fn parse_mitsuba_xml(text: &str, path: &Path) -> Result<Scene> {
    let mut l = Loader::new(path);
    // Shapes may refer to BSDFs and emitters defined after them (Mitsuba resolves references
    // once the whole file is read): read the definitions first, then the shapes.
    l.document(text, path, 0, Pass::Definitions)?;
    l.search.truncate(1);
    l.document(text, path, 0, Pass::Shapes)?;
    l.finish()
}

/// `max_depth = -1` (unlimited) becomes this many path segments.
pub const UNLIMITED_DEPTH: u32 = 1024;

const MAX_INCLUDE_DEPTH: usize = 16;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    Definitions,
    Shapes,
}

/// One XML document being read, for error positions.
struct Doc<'a, 'input> {
    file: &'a Path,
    doc: &'a roxmltree::Document<'input>,
}

impl Doc<'_, '_> {
    fn line(&self, n: Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// `<tag type="...">` or `<tag name="...">`, for messages.
    fn describe(&self, n: Node) -> String {
        let tag = n.tag_name().name();
        match (n.attribute("type"), n.attribute("name")) {
            (Some(t), _) => format!("<{tag} type=\"{t}\">"),
            (None, Some(m)) => format!("<{tag} name=\"{m}\">"),
            _ => format!("<{tag}>"),
        }
    }

    fn err(&self, n: Node, msg: impl std::fmt::Display) -> SceneError {
        SceneError::invalid(self.file, format!("line {}: {}: {msg}", self.line(n), self.describe(n)))
    }
}

/// The value of a property element.
#[derive(Clone, Debug)]
enum Val {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
    Rgb(Rgb),
    /// A constant spectrum.
    Flat(f64),
    Curve(Piecewise),
    Point(DVec3),
    Transform(DMat4),
}

impl Val {
    fn kind(&self) -> &'static str {
        match self {
            Val::Int(_) => "integer",
            Val::Float(_) => "float",
            Val::Bool(_) => "boolean",
            Val::Str(_) => "string",
            Val::Rgb(_) => "rgb",
            Val::Flat(_) | Val::Curve(_) => "spectrum",
            Val::Point(_) => "point/vector",
            Val::Transform(_) => "transform",
        }
    }
}

struct Prop<'a, 'input> {
    name: String,
    val: Val,
    node: Node<'a, 'input>,
    used: Cell<bool>,
}

/// A plugin element: its type, properties and nested plugins / references.
struct Plugin<'a, 'input> {
    node: Node<'a, 'input>,
    ty: String,
    props: Vec<Prop<'a, 'input>>,
    /// Nested plugin elements and `<ref>`s, in order.
    children: Vec<Node<'a, 'input>>,
}

/// A material as defined by a `<bsdf>`; it enters the scene when a shape uses it.
#[derive(Clone, Debug)]
struct BsdfDef {
    material: Material,
    index: Option<u32>,
}

struct Loader {
    dir: PathBuf,
    search: Vec<PathBuf>,
    defaults: HashMap<String, String>,
    scene: Scene,
    bsdfs: HashMap<String, usize>,
    defs: Vec<BsdfDef>,
    /// Area emitters defined at the top level with an id: their radiance.
    emitters: HashMap<String, Rgb>,
    /// Textures defined at the top level with an id: their index in the scene's textures.
    textures: HashMap<String, u32>,
    emissive: HashMap<(usize, [u32; 3]), u32>,
    /// Camera: to_world, kind parameters, and film.
    sensor_seen: bool,
    camera: Option<(Affine3A, SensorKind)>,
    resolution: (u32, u32),
    fov_axis: String,
    anonymous: usize,
    media: MediaState,
}

#[derive(Clone, Copy)]
enum SensorKind {
    Perspective { fov: f64 },
    ThinLens { fov: f64, radius: f64, focus: f64 },
}

impl Loader {
    fn new(path: &Path) -> Self {
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let settings = RenderSettings {
            spp: 4,
            filter: Filter::Gaussian { sigma: 0.5, radius: 2.0 },
            max_depth: UNLIMITED_DEPTH,
            // Mitsuba's defaults when the file names none: `path` and `independent`.
            integrator: Some(SceneIntegrator::exact(SceneMethod::Path)),
            sampler: Some(SceneSampler::Independent),
            ..RenderSettings::default()
        };
        let camera =
            Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 1, 1)
                .expect("valid");
        let scene = Scene { settings, ..Scene::new(name, camera) };
        Loader {
            dir: dir.clone(),
            search: vec![dir],
            defaults: HashMap::new(),
            scene,
            bsdfs: HashMap::new(),
            defs: vec![],
            emitters: HashMap::new(),
            textures: HashMap::new(),
            emissive: HashMap::new(),
            sensor_seen: false,
            camera: None,
            resolution: (768, 576),
            fov_axis: "x".into(),
            anonymous: 0,
            media: MediaState::default(),
        }
    }

    /// Find a file named in the scene: absolute, or in the first search folder holding it.
    fn find(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        for d in self.search.iter().rev() {
            let c = d.join(p);
            if c.exists() {
                return c;
            }
        }
        self.dir.join(p)
    }

    /// An attribute with `$name` parameters substituted.
    fn attr(&self, d: &Doc, n: Node, name: &str) -> Result<Option<String>> {
        let Some(v) = n.attribute(name) else { return Ok(None) };
        if !v.contains('$') {
            return Ok(Some(v.to_string()));
        }
        let mut out = String::new();
        let mut rest = v;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let len = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
            let key = &after[..len];
            let val = self
                .defaults
                .get(key)
                .ok_or_else(|| d.err(n, format!("${key} is not defined (no <default name=\"{key}\">)")))?;
            out.push_str(val);
            rest = &after[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    fn req_attr(&self, d: &Doc, n: Node, name: &str) -> Result<String> {
        self.attr(d, n, name)?.ok_or_else(|| d.err(n, format!("missing attribute '{name}'")))
    }

    /// Refuse attributes other than `allowed`.
    fn only_attrs(&self, d: &Doc, n: Node, allowed: &[&str]) -> Result<()> {
        for a in n.attributes() {
            if !allowed.contains(&a.name()) {
                return Err(d.err(n, format!("attribute '{}' is not supported here", a.name())));
            }
        }
        Ok(())
    }

    // ---- documents ----------------------------------------------------------------------

    fn document(&mut self, text: &str, path: &Path, depth: usize, pass: Pass) -> Result<()> {
        if depth > MAX_INCLUDE_DEPTH {
            return Err(SceneError::invalid(
                path,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
            ));
        }
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| SceneError::invalid(path, format!("line {}: not valid XML: {e}", e.pos().row)))?;
        let d = Doc { file: path, doc: &doc };
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(d.err(root, "the root element must be <scene>"));
        }
        self.only_attrs(&d, root, &["version"])?;
        if let Some(v) = root.attribute("version") {
            let major: u32 = v.split('.').next().and_then(|m| m.parse().ok()).unwrap_or(0);
            if major < 2 {
                return Err(
                    d.err(root, format!("scene version {v}: only Mitsuba 2 and 3 scenes are supported"))
                );
            }
        }
        for n in root.children().filter(|n| n.is_element()) {
            self.top_level(&d, n, depth, pass)?;
        }
        Ok(())
    }

    fn top_level(&mut self, d: &Doc, n: Node, depth: usize, pass: Pass) -> Result<()> {
        let tag = n.tag_name().name();
        let both = matches!(tag, "path" | "include");
        if !both && (pass == Pass::Shapes) != (tag == "shape") {
            return Ok(());
        }
        match tag {
            "default" => {
                self.only_attrs(d, n, &["name", "value"])?;
                let name = self.req_attr(d, n, "name")?;
                let value = self.req_attr(d, n, "value")?;
                // A default never overrides a value set before (Mitsuba: command-line values win).
                self.defaults.entry(name).or_insert(value);
            }
            "path" => {
                self.only_attrs(d, n, &["value"])?;
                let v = self.req_attr(d, n, "value")?;
                let base = d.file.parent().unwrap_or(Path::new("."));
                self.search.push(base.join(v));
            }
            "include" => {
                self.only_attrs(d, n, &["filename"])?;
                let f = self.req_attr(d, n, "filename")?;
                let path = self.find(&f);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| d.err(n, format!("{}: {e}", path.display())))?;
                self.document(&text, &path, depth + 1, pass)?;
            }
            "integrator" => self.integrator(d, n)?,
            "sensor" => self.sensor(d, n)?,
            "bsdf" => {
                let id = self.attr(d, n, "id")?;
                let name = id.clone().unwrap_or_else(|| "bsdf".into());
                let m = self.bsdf(d, n, &name)?;
                // Without an id nothing can use it: it is only checked.
                if let Some(id) = id {
                    if self.bsdfs.contains_key(&id) {
                        return Err(d.err(n, format!("id \"{id}\" is defined twice")));
                    }
                    self.defs.push(BsdfDef { material: m, index: None });
                    self.bsdfs.insert(id, self.defs.len() - 1);
                }
            }
            "emitter" => self.emitter(d, n)?,
            "shape" => self.shape(d, n)?,
            "texture" => {
                let id = self.attr(d, n, "id")?;
                let t = self.texture(d, n)?;
                // Without an id nothing can use it: it is only checked.
                if let Some(id) = id {
                    if self.textures.contains_key(&id) {
                        return Err(d.err(n, format!("id \"{id}\" is defined twice")));
                    }
                    self.textures.insert(id, t);
                }
            }
            "medium" => {
                let id = self.attr(d, n, "id")?;
                let m = self.medium(d, n)?;
                // Without an id nothing can use it: it is only checked.
                if let Some(id) = id {
                    if self.media.defs.contains_key(&id) {
                        return Err(d.err(n, format!("id \"{id}\" is defined twice")));
                    }
                    self.media.defs.insert(id, m);
                }
            }
            "volume" => {
                return Err(d.err(n, "grid volumes (heterogeneous media) are not supported"));
            }
            "phase" => return Err(d.err(n, "a <phase> belongs inside a <medium>")),
            other => return Err(d.err(n, format!("unknown element <{other}> in <scene>"))),
        }
        Ok(())
    }

    // ---- plugins and properties ----------------------------------------------------------

    /// Read a plugin element's properties and nested elements.
    fn plugin<'a, 'input>(&self, d: &Doc, n: Node<'a, 'input>) -> Result<Plugin<'a, 'input>> {
        self.only_attrs(d, n, &["type", "id", "name"])?;
        let ty = self.attr(d, n, "type")?.unwrap_or_default();
        let mut props: Vec<Prop> = vec![];
        let mut children = vec![];
        for c in n.children().filter(|c| c.is_element()) {
            let tag = c.tag_name().name();
            match tag {
                "bsdf" | "emitter" | "sampler" | "film" | "rfilter" | "texture" | "ref" | "shape"
                | "integrator" | "medium" | "phase" | "volume" | "sensor" => children.push(c),
                _ => {
                    let name = self.req_attr(d, c, "name")?;
                    let val = self.value(d, c)?;
                    if props.iter().any(|p| p.name == name) {
                        return Err(d.err(c, format!("property '{name}' given twice")));
                    }
                    props.push(Prop { name, val, node: c, used: Cell::new(false) });
                }
            }
        }
        Ok(Plugin { node: n, ty, props, children })
    }

    fn value(&self, d: &Doc, c: Node) -> Result<Val> {
        let tag = c.tag_name().name();
        let nums = |s: &str| -> Result<Vec<f64>> {
            s.split(|ch: char| ch == ',' || ch.is_whitespace())
                .filter(|w| !w.is_empty())
                .map(|w| {
                    w.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| d.err(c, format!("'{w}' is not a finite number")))
                })
                .collect()
        };
        Ok(match tag {
            "integer" => {
                self.only_attrs(d, c, &["name", "value"])?;
                let v = self.req_attr(d, c, "value")?;
                Val::Int(v.trim().parse().map_err(|_| d.err(c, format!("'{v}' is not an integer")))?)
            }
            "float" => {
                self.only_attrs(d, c, &["name", "value"])?;
                match nums(&self.req_attr(d, c, "value")?)?[..] {
                    [v] => Val::Float(v),
                    _ => return Err(d.err(c, "expected one number")),
                }
            }
            "boolean" => {
                self.only_attrs(d, c, &["name", "value"])?;
                match self.req_attr(d, c, "value")?.trim() {
                    "true" => Val::Bool(true),
                    "false" => Val::Bool(false),
                    v => return Err(d.err(c, format!("'{v}' is not true or false"))),
                }
            }
            "string" => {
                self.only_attrs(d, c, &["name", "value"])?;
                Val::Str(self.req_attr(d, c, "value")?)
            }
            "rgb" | "color" => {
                self.only_attrs(d, c, &["name", "value"])?;
                match nums(&self.req_attr(d, c, "value")?)?[..] {
                    [v] => Val::Rgb(Rgb::splat(v as f32)),
                    [r, g, b] => Val::Rgb(Rgb::new(r as f32, g as f32, b as f32)),
                    _ => return Err(d.err(c, "expected 1 or 3 numbers")),
                }
            }
            "spectrum" => {
                if c.has_attribute("filename") || c.has_attribute("type") {
                    return Err(
                        d.err(c, "spectrum files and spectrum plugins (blackbody, ...) are not supported")
                    );
                }
                self.only_attrs(d, c, &["name", "value"])?;
                let v = self.req_attr(d, c, "value")?;
                if v.contains(':') {
                    let mut pts = vec![];
                    for pair in v.split(',').map(str::trim).filter(|p| !p.is_empty()) {
                        let (l, x) = pair
                            .split_once(':')
                            .ok_or_else(|| d.err(c, format!("'{pair}' is not wavelength:value")))?;
                        let (l, x) = (nums(l)?, nums(x)?);
                        let (&[l], &[x]) = (&l[..], &x[..]) else {
                            return Err(d.err(c, format!("'{pair}' is not wavelength:value")));
                        };
                        pts.push((l, x));
                    }
                    Val::Curve(
                        Piecewise::new(pts, false).ok_or_else(|| d.err(c, "wavelengths must increase"))?,
                    )
                } else {
                    match nums(&v)?[..] {
                        [x] => Val::Flat(x),
                        _ => return Err(d.err(c, "expected one value or wavelength:value pairs")),
                    }
                }
            }
            "point" | "vector" => {
                self.only_attrs(d, c, &["name", "value", "x", "y", "z"])?;
                if let Some(v) = self.attr(d, c, "value")? {
                    match nums(&v)?[..] {
                        [x, y, z] => Val::Point(DVec3::new(x, y, z)),
                        _ => return Err(d.err(c, "expected 3 numbers")),
                    }
                } else {
                    let mut p = [0.0; 3];
                    for (k, a) in ["x", "y", "z"].iter().enumerate() {
                        if let Some(v) = self.attr(d, c, a)? {
                            p[k] = match nums(&v)?[..] {
                                [x] => x,
                                _ => return Err(d.err(c, format!("{a}: expected a number"))),
                            };
                        }
                    }
                    Val::Point(DVec3::from(p))
                }
            }
            "transform" => {
                self.only_attrs(d, c, &["name"])?;
                Val::Transform(self.transform(d, c, &nums)?)
            }
            other => return Err(d.err(c, format!("unknown element <{other}>"))),
        })
    }

    /// The operations of a `<transform>`, each applied after (left of) the ones before.
    fn transform(&self, d: &Doc, t: Node, nums: &dyn Fn(&str) -> Result<Vec<f64>>) -> Result<DMat4> {
        let mut m = DMat4::IDENTITY;
        let xyz = |n: Node, default: f64| -> Result<DVec3> {
            let mut p = [default; 3];
            for (k, a) in ["x", "y", "z"].iter().enumerate() {
                if let Some(v) = self.attr(d, n, a)? {
                    p[k] = match nums(&v)?[..] {
                        [x] => x,
                        _ => return Err(d.err(n, format!("{a}: expected a number"))),
                    };
                }
            }
            Ok(DVec3::from(p))
        };
        let vec3 = |n: Node, name: &str| -> Result<DVec3> {
            match nums(&self.req_attr(d, n, name)?)?[..] {
                [x, y, z] => Ok(DVec3::new(x, y, z)),
                _ => Err(d.err(n, format!("{name}: expected 3 numbers"))),
            }
        };
        for op in t.children().filter(|c| c.is_element()) {
            let step = match op.tag_name().name() {
                "translate" => {
                    self.only_attrs(d, op, &["x", "y", "z", "value"])?;
                    let v = if op.has_attribute("value") { vec3(op, "value")? } else { xyz(op, 0.0)? };
                    DMat4::from_translation(v)
                }
                "scale" => {
                    self.only_attrs(d, op, &["x", "y", "z", "value"])?;
                    let v = match self.attr(d, op, "value")? {
                        Some(v) => match nums(&v)?[..] {
                            [s] => DVec3::splat(s),
                            [x, y, z] => DVec3::new(x, y, z),
                            _ => return Err(d.err(op, "value: expected 1 or 3 numbers")),
                        },
                        None => xyz(op, 1.0)?,
                    };
                    DMat4::from_scale(v)
                }
                "rotate" => {
                    self.only_attrs(d, op, &["x", "y", "z", "value", "angle"])?;
                    let axis = if op.has_attribute("value") { vec3(op, "value")? } else { xyz(op, 0.0)? };
                    let angle = match nums(&self.req_attr(d, op, "angle")?)?[..] {
                        [a] => a,
                        _ => return Err(d.err(op, "angle: expected a number")),
                    };
                    let axis = axis.try_normalize().ok_or_else(|| d.err(op, "the rotation axis is zero"))?;
                    DMat4::from_axis_angle(axis, angle.to_radians())
                }
                "matrix" => {
                    self.only_attrs(d, op, &["value"])?;
                    let v = nums(&self.req_attr(d, op, "value")?)?;
                    match v.len() {
                        // Row-major, as written.
                        16 => DMat4::from_cols_array(&v.try_into().expect("16")).transpose(),
                        9 => DMat4::from_mat3(DMat3::from_cols_array(&v.try_into().expect("9")).transpose()),
                        n => return Err(d.err(op, format!("expected 16 or 9 numbers, found {n}"))),
                    }
                }
                "lookat" => {
                    self.only_attrs(d, op, &["origin", "target", "up"])?;
                    let (o, t) = (vec3(op, "origin")?, vec3(op, "target")?);
                    let up = if op.has_attribute("up") { vec3(op, "up")? } else { DVec3::Y };
                    let dir = (t - o).try_normalize().ok_or_else(|| d.err(op, "origin equals target"))?;
                    let left = up
                        .try_normalize()
                        .and_then(|u| u.cross(dir).try_normalize())
                        .ok_or_else(|| d.err(op, "up is zero or parallel to the view direction"))?;
                    let new_up = dir.cross(left);
                    DMat4::from_cols(left.extend(0.0), new_up.extend(0.0), dir.extend(0.0), o.extend(1.0))
                }
                other => return Err(d.err(op, format!("unknown transform operation <{other}>"))),
            };
            m = step * m;
        }
        Ok(m)
    }

    /// Every property must have been read: report the first one that was not.
    fn check_unused(&self, d: &Doc, p: &Plugin) -> Result<()> {
        match p.props.iter().find(|q| !q.used.get()) {
            None => Ok(()),
            Some(q) => {
                Err(d
                    .err(q.node, format!("property '{}' is not supported by {}", q.name, d.describe(p.node))))
            }
        }
    }

    fn no_children(&self, d: &Doc, p: &Plugin) -> Result<()> {
        match p.children.first() {
            None => Ok(()),
            Some(&c) => Err(d.err(c, format!("not supported inside {}", d.describe(p.node)))),
        }
    }

    // ---- scene-wide plugins --------------------------------------------------------------

    fn integrator(&mut self, d: &Doc, n: Node) -> Result<()> {
        let p = self.plugin(d, n)?;
        self.no_children(d, &p)?;
        let depth = match p.ty.as_str() {
            "path" | "volpath" | "volpathmis" | "prb" | "prbvolpath" => {
                let depth = p.int(d, "max_depth", -1)?;
                // Russian roulette changes the noise only.
                p.ignore(&["rr_depth"]);
                match depth {
                    -1 => UNLIMITED_DEPTH,
                    0..=100_000 => depth as u32,
                    _ => return Err(d.err(n, format!("max_depth {depth} is not -1 or in 0..=100000"))),
                }
            }
            "direct" => {
                p.ignore(&["emitter_samples", "bsdf_samples", "shading_samples"]);
                2
            }
            // Bidirectional, light tracing: the same image, which the path tracer renders too.
            "bdpt" | "ptracer" => {
                let depth = p.int(d, "max_depth", -1)?;
                p.ignore(&["rr_depth", "samples_per_pass"]);
                match depth {
                    -1 => UNLIMITED_DEPTH,
                    0..=100_000 => depth as u32,
                    _ => return Err(d.err(n, format!("max_depth {depth} is not -1 or in 0..=100000"))),
                }
            }
            other => {
                return Err(d.err(
                    n,
                    format!("integrator \"{other}\" is not supported (path, volpath, volpathmis, direct, bdpt, ptracer)"),
                ));
            }
        };
        // Mitsuba's particle tracer (light tracing) renders what bidirectional path tracing does.
        self.scene.settings.integrator = Some(SceneIntegrator {
            method: if matches!(p.ty.as_str(), "bdpt" | "ptracer") {
                SceneMethod::Bdpt
            } else {
                SceneMethod::Path
            },
            fallback_from: (p.ty == "ptracer").then(|| p.ty.clone()),
        });
        if p.bool(d, "hide_emitters", false)? {
            return Err(d.err(n, "hide_emitters is not supported"));
        }
        self.check_unused(d, &p)?;
        self.scene.settings.max_depth = depth;
        Ok(())
    }

    fn sensor(&mut self, d: &Doc, n: Node) -> Result<()> {
        if self.sensor_seen {
            return Err(d.err(n, "only one <sensor> is supported"));
        }
        self.sensor_seen = true;
        let p = self.plugin(d, n)?;
        if p.has("focal_length") {
            return Err(d.err(n, "focal_length is not supported (give fov)"));
        }
        let fov = p.float(d, "fov", 90.0)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(d.err(n, format!("fov {fov} degrees is not in (0, 180)")));
        }
        let axis = p.string(d, "fov_axis", "x")?;
        if !matches!(axis.as_str(), "x" | "y" | "diagonal" | "smaller" | "larger") {
            return Err(d.err(n, format!("fov_axis \"{axis}\" (x, y, diagonal, smaller, larger)")));
        }
        for k in ["principal_point_offset_x", "principal_point_offset_y"] {
            if p.float(d, k, 0.0)? != 0.0 {
                return Err(d.err(n, format!("{k} is not supported")));
            }
        }
        // Prism has no clipping planes; srf (spectral response) does not apply to RGB.
        p.ignore(&["near_clip", "far_clip"]);
        let kind = match p.ty.as_str() {
            "perspective" => {
                p.ignore(&["focus_distance"]); // a pinhole has no focus
                SensorKind::Perspective { fov }
            }
            "thinlens" => {
                let radius = p.float(d, "aperture_radius", 0.03)?;
                let focus = p.float(d, "focus_distance", 0.0)?;
                if !(radius >= 0.0 && focus > 0.0) {
                    return Err(d.err(n, "thinlens: need aperture_radius >= 0 and focus_distance > 0"));
                }
                SensorKind::ThinLens { fov, radius, focus }
            }
            other => {
                return Err(d.err(n, format!("sensor \"{other}\" is not supported (perspective, thinlens)")));
            }
        };
        let to_world = p.transform(d, "to_world")?;
        self.check_unused(d, &p)?;
        for &c in &p.children {
            match c.tag_name().name() {
                "film" => self.film(d, c)?,
                "sampler" => self.sampler(d, c)?,
                "medium" | "ref" => {
                    return Err(d.err(c, "a camera inside a participating medium is not supported"));
                }
                _ => return Err(d.err(c, "not supported inside <sensor>")),
            }
        }
        // Mitsuba's camera looks down +z with +x to the image's left; Prism's down -z, +x right.
        let m = to_world * DMat4::from_scale(DVec3::new(-1.0, 1.0, -1.0));
        let a = affine(m).ok_or_else(|| d.err(n, "to_world is singular or projective"))?;
        self.camera = Some((a, kind));
        self.fov_axis = axis;
        Ok(())
    }

    fn film(&mut self, d: &Doc, n: Node) -> Result<()> {
        let p = self.plugin(d, n)?;
        if p.ty != "hdrfilm" {
            return Err(d.err(n, format!("film \"{}\" is not supported (hdrfilm)", p.ty)));
        }
        let (w, h) = (p.int(d, "width", 768)?, p.int(d, "height", 576)?);
        let max = MAX_RESOLUTION as i64;
        if !(1..=max).contains(&w) || !(1..=max).contains(&h) {
            return Err(
                d.err(n, format!("resolution {w}x{h} must be between 1 and {MAX_RESOLUTION} on each side"))
            );
        }
        for k in ["crop_offset_x", "crop_offset_y", "crop_width", "crop_height"] {
            if p.has(k) {
                return Err(d.err(n, format!("{k}: cropping is not supported")));
            }
        }
        // Output format only.
        p.ignore(&[
            "pixel_format",
            "component_format",
            "file_format",
            "sample_border",
            "compensate",
            "banner",
        ]);
        self.check_unused(d, &p)?;
        for &c in &p.children {
            if c.tag_name().name() != "rfilter" {
                return Err(d.err(c, "not supported inside <film>"));
            }
            let f = self.plugin(d, c)?;
            self.no_children(d, &f)?;
            let filter = match f.ty.as_str() {
                "box" => Filter::Box,
                "tent" => Filter::Tent { radius: f.float(d, "radius", 1.0)? as f32 },
                "gaussian" => {
                    let s = f.float(d, "stddev", 0.5)?;
                    Filter::Gaussian { sigma: s as f32, radius: (4.0 * s) as f32 }
                }
                other => {
                    return Err(
                        d.err(c, format!("rfilter \"{other}\" is not supported (box, tent, gaussian)"))
                    );
                }
            };
            self.check_unused(d, &f)?;
            let r = filter.radius();
            if !(r > 0.0 && r <= 16.0) {
                return Err(d.err(c, "the filter radius must be in (0, 16]"));
            }
            self.scene.settings.filter = filter;
        }
        self.resolution = (w as u32, h as u32);
        Ok(())
    }

    fn sampler(&mut self, d: &Doc, n: Node) -> Result<()> {
        let p = self.plugin(d, n)?;
        self.no_children(d, &p)?;
        let known = ["independent", "stratified", "multijitter", "orthogonal", "ldsampler"];
        if !known.contains(&p.ty.as_str()) {
            return Err(d.err(n, format!("sampler \"{}\" is not known", p.ty)));
        }
        let spp = p.int(d, "sample_count", 4)?;
        p.ignore(&["seed", "jitter", "strength"]); // the noise pattern only
        self.scene.settings.sampler = Some(match p.ty.as_str() {
            "independent" => SceneSampler::Independent,
            "ldsampler" => SceneSampler::Sobol,
            _ => SceneSampler::Stratified,
        });
        self.check_unused(d, &p)?;
        if !(1..=1 << 24).contains(&spp) {
            return Err(d.err(n, format!("sample_count {spp} is not in 1..=16777216")));
        }
        self.scene.settings.spp = spp as u32;
        Ok(())
    }

    // ---- colours -------------------------------------------------------------------------

    /// A reflectance: rgb, spectrum (projected and clamped to [0, 1]) or float.
    fn reflectance(&self, d: &Doc, p: &Plugin, name: &str, default: Rgb) -> Result<Rgb> {
        let Some(q) = p.get(name) else {
            if let Some(&c) = p.children.iter().find(|c| c.attribute("name") == Some(name)) {
                return Err(d.err(c, "textures are not supported by the Mitsuba reader"));
            }
            return Ok(default);
        };
        Ok(match &q.val {
            Val::Rgb(c) => *c,
            Val::Float(v) | Val::Flat(v) => Rgb::splat(*v as f32),
            Val::Curve(s) => spectrum::spectrum_to_rgb(|l| s.eval(l)).clamp(Rgb::ZERO, Rgb::ONE),
            v => return Err(d.err(q.node, format!("expected rgb, spectrum or float, not {}", v.kind()))),
        })
    }

    /// A reflectance that may be textured: a nested `<texture name>` or a `<ref name id>` to
    /// a top-level one (multiplied by 1), else as [`Self::reflectance`].
    fn color_source(&mut self, d: &Doc, p: &Plugin, name: &str, default: Rgb) -> Result<ColorSource> {
        let Some(&c) = p.children.iter().find(|c| c.attribute("name") == Some(name)) else {
            return Ok(ColorSource::constant(self.reflectance(d, p, name, default)?));
        };
        if p.has(name) {
            return Err(d.err(c, format!("'{name}' given twice")));
        }
        let t = match c.tag_name().name() {
            "texture" => self.texture(d, c)?,
            "ref" => {
                self.only_attrs(d, c, &["id", "name"])?;
                let id = self.req_attr(d, c, "id")?;
                *self.textures.get(&id).ok_or_else(|| d.err(c, format!("no <texture> with id \"{id}\"")))?
            }
            _ => return Err(d.err(c, format!("not supported as '{name}'"))),
        };
        Ok(ColorSource { value: Rgb::ONE, texture: Some(t) })
    }

    /// A `<texture>`: `bitmap` or `checkerboard`, added to the scene's textures.
    ///
    /// Mitsuba looks a bitmap up with v = 0 at the image's top row (measured with its `eval`:
    /// texel (x, y) is centred at ((x + 0.5) / w, (y + 0.5) / h)); Prism's textures put v = 0
    /// at the bottom row. The image is kept as it is and the geometry carries Prism's v, which
    /// is 1 - Mitsuba's: the mesh readers already flip to it (see `shape`), and a textured
    /// `rectangle` becomes a mesh with those coordinates.
    fn texture(&mut self, d: &Doc, n: Node) -> Result<u32> {
        let p = self.plugin(d, n)?;
        self.no_children(d, &p)?;
        let to_uv = p.transform(d, "to_uv")?;
        let t = match p.ty.as_str() {
            "bitmap" => {
                if to_uv != DMat4::IDENTITY {
                    return Err(d.err(n, "bitmap: a to_uv other than the identity is not supported"));
                }
                let f = p.filename(d)?;
                let raw = p.bool(d, "raw", false)?;
                // Prism's lookup is bilinear (with mip-maps where a footprint is wide):
                // Mitsuba's default `bilinear` is what it does up close.
                p.only(d, "filter_type", "bilinear")?;
                p.only(d, "wrap_mode", "repeat")?;
                self.check_unused(d, &p)?;
                let path = self.find(&f);
                // `raw` keeps 8-bit values as stored; otherwise they are sRGB, as in Mitsuba.
                let img = if raw {
                    prism_core::image_io::read_image_raw(&path)
                } else {
                    prism_core::image_io::read_image(&path)
                }
                .map_err(|e| d.err(n, e))?;
                Texture::image(path, Arc::new(img))
            }
            "checkerboard" => {
                let a = self.reflectance(d, &p, "color0", Rgb::splat(0.4))?;
                let b = self.reflectance(d, &p, "color1", Rgb::splat(0.2))?;
                self.check_unused(d, &p)?;
                // Mitsuba: color0 where frac(u') and frac(v') are on the same side of 1/2, for
                // (u', v') = to_uv (u, v); Prism's checker has squares of 1 / scale from its
                // origin. In Prism's v (1 - Mitsuba's) the two agree for a scale s when 2 s is
                // an integer, with the colours swapped when it is even.
                let (sx, sy) = (to_uv.x_axis.x, to_uv.y_axis.y);
                let mut rest = to_uv;
                rest.x_axis.x = 1.0;
                rest.y_axis.y = 1.0;
                rest.z_axis.z = 1.0;
                let two_s = 2.0 * sx;
                if rest != DMat4::IDENTITY || sx != sy || !(two_s >= 1.0 && two_s == two_s.round()) {
                    return Err(d.err(n, "checkerboard: to_uv must be a uniform scale by a multiple of 1/2"));
                }
                let (a, b) = if (two_s as i64) % 2 == 0 { (b, a) } else { (a, b) };
                Texture::Checker { a, b, scale: two_s as f32 }
            }
            other => {
                return Err(d.err(n, format!("texture \"{other}\" is not supported (bitmap, checkerboard)")));
            }
        };
        self.scene.textures.push(t);
        Ok(self.scene.textures.len() as u32 - 1)
    }

    /// An emitted radiance or intensity: rgb, spectrum (projected, negatives cut) or float.
    fn radiance(&self, d: &Doc, p: &Plugin, name: &str) -> Result<Rgb> {
        let Some(q) = p.get(name) else {
            return Err(d.err(p.node, format!("missing '{name}'")));
        };
        let c = match &q.val {
            Val::Rgb(c) => *c,
            Val::Float(v) | Val::Flat(v) => Rgb::splat(*v as f32),
            Val::Curve(s) => spectrum::spectrum_to_rgb(|l| s.eval(l)).max(Rgb::ZERO),
            v => return Err(d.err(q.node, format!("expected rgb, spectrum or float, not {}", v.kind()))),
        };
        if c.min_element() < 0.0 {
            return Err(d.err(q.node, "must be >= 0"));
        }
        Ok(c)
    }

    /// An index of refraction: a number or one of Mitsuba's named media.
    fn ior(&self, d: &Doc, p: &Plugin, name: &str, default: f64) -> Result<f64> {
        let Some(q) = p.get(name) else { return Ok(default) };
        let v = match &q.val {
            Val::Float(v) => *v,
            Val::Int(v) => *v as f64,
            Val::Str(s) => {
                named_ior(s).ok_or_else(|| d.err(q.node, format!("\"{s}\" is not a known medium")))?
            }
            v => return Err(d.err(q.node, format!("expected a float or a name, not {}", v.kind()))),
        };
        if v <= 0.0 {
            return Err(d.err(q.node, "must be > 0"));
        }
        Ok(v)
    }

    /// Mitsuba's alpha (microfacet roughness); the anisotropic pair is averaged.
    fn alpha(&self, d: &Doc, p: &Plugin) -> Result<f64> {
        let r = self.roughness(d, p)?;
        Ok(0.5 * (r.ax + r.ay) as f64)
    }

    /// `alpha`, or `alpha_u` and `alpha_v`, of a microfacet BSDF (Mitsuba's default 0.1).
    fn roughness(&self, d: &Doc, p: &Plugin) -> Result<Roughness> {
        if let Some(dist) = p.get("distribution") {
            match &dist.val {
                // Prism's microfacet lobes are GGX; a Beckmann lobe of the same alpha is close.
                Val::Str(s) if s == "beckmann" || s == "ggx" => {}
                _ => return Err(d.err(dist.node, "distribution: beckmann or ggx")),
            }
        }
        p.ignore(&["sample_visible"]); // sampling only
        let (u, v) = if p.has("alpha_u") || p.has("alpha_v") {
            (p.float(d, "alpha_u", 0.1)?, p.float(d, "alpha_v", 0.1)?)
        } else {
            let a = p.float(d, "alpha", 0.1)?;
            (a, a)
        };
        if !(u >= 0.0 && v >= 0.0 && u.is_finite() && v.is_finite()) {
            return Err(d.err(p.node, "alpha must be >= 0 (and finite)"));
        }
        Ok(Roughness { ax: u as f32, ay: v as f32 })
    }

    // ---- BSDFs ---------------------------------------------------------------------------

    fn bsdf(&mut self, d: &Doc, n: Node, name: &str) -> Result<Material> {
        let p = self.plugin(d, n)?;
        let base =
            Material { name: name.into(), specular: Rgb::ZERO, two_sided: false, ..Default::default() };
        let m = match p.ty.as_str() {
            "twosided" => {
                self.check_unused(d, &p)?;
                let inner = match p.children[..] {
                    [c] if c.tag_name().name() == "bsdf" => self.bsdf(d, c, name)?,
                    [c] if c.tag_name().name() == "ref" => {
                        let id = self.req_attr(d, c, "id")?;
                        let &i = self
                            .bsdfs
                            .get(&id)
                            .ok_or_else(|| d.err(c, format!("no <bsdf> with id \"{id}\"")))?;
                        Material { name: name.into(), ..self.defs[i].material.clone() }
                    }
                    [] => return Err(d.err(n, "twosided needs one nested <bsdf>")),
                    _ => {
                        return Err(d.err(n, "twosided with different front and back BSDFs is not supported"));
                    }
                };
                return Ok(self.two_sided(inner));
            }
            "blendbsdf" => {
                let weight = match p.get("weight") {
                    None => {
                        if let Some(&c) = p.children.iter().find(|c| c.attribute("name") == Some("weight")) {
                            return Err(d.err(c, "blendbsdf: a textured weight is not supported"));
                        }
                        return Err(d.err(n, "blendbsdf: missing 'weight'"));
                    }
                    Some(Prop { val: Val::Float(v), .. }) => *v,
                    Some(Prop { val: Val::Int(v), .. }) => *v as f64,
                    Some(q) => return Err(d.err(q.node, format!("expected a float, not {}", q.val.kind()))),
                };
                if !(0.0..=1.0).contains(&weight) {
                    return Err(d.err(n, format!("blendbsdf: weight {weight} is not in [0, 1]")));
                }
                self.check_unused(d, &p)?;
                let [first, second] = p.children[..] else {
                    return Err(d.err(n, "blendbsdf needs two nested <bsdf> (or <ref>) elements"));
                };
                // Each half becomes a scene material of its own, which the blend names; the
                // path tracer picks the second with probability `weight` per point, the blend
                // Mitsuba computes, in expectation.
                let a = self.nested_bsdf(d, first, &format!("{name}.0"))?;
                let b = self.nested_bsdf(d, second, &format!("{name}.1"))?;
                if [a, b].iter().any(|&i| {
                    self.defs[i].material.normal_map.is_some() || self.defs[i].material.alpha.is_some()
                }) {
                    return Err(d.err(
                        n,
                        "blendbsdf: a bump map, normal map or mask inside a blend is not supported",
                    ));
                }
                let (ia, ib) = (self.bsdf_material(a, None), self.bsdf_material(b, None));
                // Renderers of local illumination see the likelier half.
                let like = self.defs[if weight >= 0.5 { b } else { a }].material.clone();
                return Ok(Material {
                    name: name.into(),
                    bxdf: Some(Bxdf::Mix { a: ia, b: ib, amount: weight as f32 }),
                    ..like
                });
            }
            "diffuse" => {
                Material { diffuse: self.color_source(d, &p, "reflectance", Rgb::splat(0.5))?, ..base }
            }
            "bumpmap" | "normalmap" => return self.normal_mapped(d, &p, name),
            "mask" => return self.masked(d, &p, name),
            "null" => {
                // Index-matched and clear: light crosses it unchanged (it only bounds media).
                self.no_children(d, &p)?;
                Material {
                    diffuse: ColorSource::constant(Rgb::ZERO),
                    transparency: 1.0,
                    ior: 1.0,
                    two_sided: true,
                    ..base
                }
            }
            "conductor" | "roughconductor" => {
                let roughness =
                    if p.ty == "roughconductor" { self.roughness(d, &p)? } else { Roughness::SMOOTH };
                let alpha = 0.5 * (roughness.ax + roughness.ay);
                let (eta, k) = self.conductor_eta_k(d, &p)?;
                let f0 = spectrum::conductor_f0_rgb(eta, k);
                let tint = self.reflectance(d, &p, "specular_reflectance", Rgb::ONE)?;
                Material {
                    diffuse: ColorSource::constant(f0 * tint),
                    metallic: 1.0,
                    roughness: alpha.sqrt(),
                    bxdf: Some(Bxdf::Conductor { eta, k, roughness, separable: true, scale: tint }),
                    ..base
                }
            }
            "dielectric" | "roughdielectric" => {
                let alpha = if p.ty == "roughdielectric" {
                    // Mitsuba's default distribution is Beckmann; Prism's rough dielectric is GGX.
                    match p.get("distribution") {
                        None => {
                            return Err(d.err(
                                n,
                                "roughdielectric: distribution beckmann (Mitsuba's default) is not supported; give <string name=\"distribution\" value=\"ggx\"/>",
                            ));
                        }
                        Some(Prop { val: Val::Str(s), .. }) if s == "ggx" => {}
                        Some(q) => {
                            let what = match &q.val {
                                Val::Str(s) => format!("\"{s}\""),
                                v => v.kind().to_string(),
                            };
                            return Err(d.err(
                                q.node,
                                format!("roughdielectric: distribution {what} is not supported (ggx)"),
                            ));
                        }
                    }
                    self.alpha(d, &p)?
                } else {
                    0.0
                };
                let int = self.ior(d, &p, "int_ior", 1.5046)?;
                let ext = self.ior(d, &p, "ext_ior", 1.000277)?;
                for k in ["specular_reflectance", "specular_transmittance"] {
                    if self.reflectance(d, &p, k, Rgb::ONE)? != Rgb::ONE {
                        return Err(d.err(n, format!("{k} other than 1 is not supported")));
                    }
                }
                Material {
                    diffuse: ColorSource::constant(Rgb::ZERO),
                    transparency: 1.0,
                    ior: (int / ext) as f32,
                    transmission_roughness: alpha.sqrt().min(1.0) as f32,
                    two_sided: true,
                    ..base
                }
            }
            "plastic" | "roughplastic" => {
                // Prism's plastic is GGX: a roughplastic of Mitsuba's default Beckmann
                // distribution keeps the classic approximation only.
                let ggx = p.ty == "roughplastic"
                    && matches!(p.get("distribution"), Some(Prop { val: Val::Str(s), .. }) if s == "ggx");
                let alpha = if p.ty == "roughplastic" {
                    let r = self.roughness(d, &p)?;
                    if r.ax != r.ay {
                        return Err(d.err(n, "roughplastic does not support anisotropic roughness (alpha_u != alpha_v), as in Mitsuba"));
                    }
                    r.ax as f64
                } else {
                    0.0
                };
                let kd = self.color_source(d, &p, "diffuse_reflectance", Rgb::splat(0.5))?;
                let int = self.ior(d, &p, "int_ior", 1.49)?;
                let ext = self.ior(d, &p, "ext_ior", 1.000277)?;
                let ks = self.reflectance(d, &p, "specular_reflectance", Rgb::ONE)?;
                let nonlinear = p.bool(d, "nonlinear", false)?;
                let eta = int / ext;
                let f0 = ks * (((eta - 1.0) / (eta + 1.0)).powi(2)) as f32;
                let bxdf = (p.ty == "plastic" || ggx).then(|| Bxdf::Plastic {
                    eta: eta as f32,
                    // Mitsuba clamps a microfacet alpha to 1e-4: a roughplastic is never a delta.
                    alpha: if p.ty == "plastic" { 0.0 } else { (alpha as f32).max(1e-4) },
                    specular: ks,
                    nonlinear,
                });
                if alpha == 0.0 {
                    Material { diffuse: kd, mirror: f0, bxdf, ..base }
                } else {
                    let shininess = (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 10_000.0) as f32;
                    Material { diffuse: kd, specular: f0, shininess, bxdf, ..base }
                }
            }
            other => {
                return Err(d.err(
                    n,
                    format!("bsdf \"{other}\" is not supported (diffuse, null, bumpmap, normalmap, mask, twosided, blendbsdf, conductor, roughconductor, dielectric, roughdielectric, plastic, roughplastic)"),
                ));
            }
        };
        self.check_unused(d, &p)?;
        // Textures read as a reflectance are used children; any other is not supported.
        let textured = match p.ty.as_str() {
            "diffuse" => "reflectance",
            "plastic" | "roughplastic" => "diffuse_reflectance",
            _ => "",
        };
        if let Some(&c) =
            p.children.iter().find(|c| textured.is_empty() || c.attribute("name") != Some(textured))
        {
            return Err(d.err(c, format!("not supported inside {}", d.describe(p.node))));
        }
        Ok(m)
    }

    /// Whether `m` (or a half of it, for a blend) has a textured reflectance.
    fn textured(&self, m: &Material) -> bool {
        m.diffuse.texture.is_some()
            || m.normal_map.is_some()
            || m.alpha.is_some_and(|a| a.texture.is_some())
            || match m.bxdf {
                Some(Bxdf::Mix { a, b, .. }) => {
                    [a, b].iter().any(|&i| self.textured(&self.scene.materials[i as usize]))
                }
                _ => false,
            }
    }

    /// `m` made two-sided. A blend is two-sided through its halves, since the renderer
    /// shades with the half it picks: those enter the scene again as two-sided copies.
    fn two_sided(&mut self, m: Material) -> Material {
        let mut m = Material { two_sided: true, ..m };
        if let Some(Bxdf::Mix { a, b, amount }) = m.bxdf {
            let ha = self.two_sided(self.scene.materials[a as usize].clone());
            let hb = self.two_sided(self.scene.materials[b as usize].clone());
            let (a, b) = (self.scene.add_material(ha), self.scene.add_material(hb));
            m.bxdf = Some(Bxdf::Mix { a, b, amount });
        }
        m
    }

    /// A BSDF nested in another (`<bsdf>` or `<ref id>`) as a definition of its own.
    /// `bumpmap` (a nested texture, `scale`) or `normalmap` (a nested texture named
    /// `normalmap`) around one nested or referenced BSDF: that BSDF with its shading normal
    /// bent ([`NormalMap`]). A bump map's height is Mitsuba's `eval_1` of the texture, the
    /// luminance of an RGB bitmap: Prism keeps a grey copy of it.
    fn normal_mapped(&mut self, d: &Doc, p: &Plugin, name: &str) -> Result<Material> {
        let bump = p.ty == "bumpmap";
        let scale = if bump { p.float(d, "scale", 1.0)? } else { 1.0 };
        self.check_unused(d, p)?;
        if !scale.is_finite() {
            return Err(d.err(p.node, "bumpmap: scale must be finite"));
        }
        let (mut texture, mut inner) = (None, None);
        for &c in &p.children {
            match c.tag_name().name() {
                "texture" if texture.is_none() => {
                    if !bump && c.attribute("name") != Some("normalmap") {
                        return Err(d.err(c, "normalmap: the texture must be named \"normalmap\""));
                    }
                    texture = Some(self.texture(d, c)?);
                }
                "ref" if texture.is_none() && self.textures.contains_key(c.attribute("id").unwrap_or("")) => {
                    texture = Some(self.textures[c.attribute("id").unwrap_or("")]);
                }
                "bsdf" | "ref" if inner.is_none() => inner = Some(self.nested_bsdf(d, c, name)?),
                _ => return Err(d.err(c, format!("not supported inside {}", d.describe(p.node)))),
            }
        }
        let (Some(texture), Some(inner)) = (texture, inner) else {
            return Err(d.err(p.node, format!("{} needs a nested texture and a nested BSDF", p.ty)));
        };
        let mut m = Material { name: name.into(), ..self.defs[inner].material.clone() };
        if m.normal_map.is_some() {
            return Err(d.err(p.node, "bump or normal maps inside one another are not supported"));
        }
        m.normal_map = Some(if bump {
            NormalMap::Bump { texture: self.grey_copy(texture), scale: scale as f32 }
        } else {
            NormalMap::Tangent { texture }
        });
        Ok(m)
    }

    /// A grey copy of texture `t`, its luminance in every channel: what Mitsuba's `eval_1`
    /// reads from a colour texture, where Prism's float uses read the first channel.
    fn grey_copy(&mut self, t: u32) -> u32 {
        let l = |c: &Rgb| Rgb::splat(0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z);
        let grey = match &self.scene.textures[t as usize] {
            Texture::Image { path, image, .. } => {
                let mut g = (**image).clone();
                g.pixels.iter_mut().for_each(|px| *px = l(px));
                Texture::image(path.clone(), Arc::new(g))
            }
            Texture::Checker { a, b, scale } => Texture::Checker { a: l(a), b: l(b), scale: *scale },
            other => other.clone(),
        };
        self.scene.textures.push(grey);
        self.scene.textures.len() as u32 - 1
    }

    /// `mask` (an `opacity` float or texture) around one nested or referenced BSDF: that BSDF
    /// cut out ([`crate::Alpha`]): rays pass through with probability 1 - opacity, as
    /// Mitsuba's mask blends its BSDF with a null one.
    fn masked(&mut self, d: &Doc, p: &Plugin, name: &str) -> Result<Material> {
        let value = match p.get("opacity") {
            None => None,
            Some(Prop { val: Val::Float(v), .. }) => Some(*v),
            Some(Prop { val: Val::Int(v), .. }) => Some(*v as f64),
            Some(q) => return Err(d.err(q.node, format!("opacity: expected a float, not {}", q.val.kind()))),
        };
        self.check_unused(d, p)?;
        let (mut texture, mut inner) = (None, None);
        for &c in &p.children {
            let named_opacity = c.attribute("name") == Some("opacity");
            match c.tag_name().name() {
                "texture" if named_opacity && texture.is_none() && value.is_none() => {
                    texture = Some(self.texture(d, c)?)
                }
                "ref" if named_opacity && texture.is_none() && value.is_none() => {
                    let id = self.req_attr(d, c, "id")?;
                    let &t = self
                        .textures
                        .get(&id)
                        .ok_or_else(|| d.err(c, format!("no <texture> with id \"{id}\"")))?;
                    texture = Some(t);
                }
                "bsdf" | "ref" if inner.is_none() => inner = Some(self.nested_bsdf(d, c, name)?),
                _ => return Err(d.err(c, format!("not supported inside {}", d.describe(p.node)))),
            }
        }
        let Some(inner) = inner else { return Err(d.err(p.node, "mask needs a nested BSDF")) };
        let value = value.unwrap_or(0.5);
        if !(0.0..=1.0).contains(&value) {
            return Err(d.err(p.node, format!("mask: opacity {value} is not in [0, 1]")));
        }
        let mut m = Material { name: name.into(), ..self.defs[inner].material.clone() };
        if m.alpha.is_some() {
            return Err(d.err(p.node, "masks inside one another are not supported"));
        }
        let texture = texture.map(|t| self.grey_copy(t));
        m.alpha = Some(Alpha { value: if texture.is_some() { 1.0 } else { value as f32 }, texture });
        Ok(m)
    }

    fn nested_bsdf(&mut self, d: &Doc, c: Node, name: &str) -> Result<usize> {
        match c.tag_name().name() {
            "bsdf" => {
                let m = self.bsdf(d, c, name)?;
                self.defs.push(BsdfDef { material: m, index: None });
                Ok(self.defs.len() - 1)
            }
            "ref" => {
                self.only_attrs(d, c, &["id", "name"])?;
                let id = self.req_attr(d, c, "id")?;
                self.bsdfs.get(&id).copied().ok_or_else(|| d.err(c, format!("no <bsdf> with id \"{id}\"")))
            }
            _ => Err(d.err(c, "expected a nested <bsdf> or <ref>")),
        }
    }

    /// A conductor's complex index of refraction per channel: `eta` and `k` (rgb, float or
    /// spectrum, projected to RGB), or a named `material` (Mitsuba's default `none` is a
    /// perfect mirror: eta 0, k 1, for which the Fresnel equations give 1 at every angle).
    fn conductor_eta_k(&self, d: &Doc, p: &Plugin) -> Result<(Rgb, Rgb)> {
        if p.has("eta") || p.has("k") {
            if p.has("material") {
                return Err(d.err(p.node, "give either material or eta and k"));
            }
            let read = |name: &str| -> Result<Rgb> {
                let Some(q) = p.get(name) else { return Err(d.err(p.node, format!("missing '{name}'"))) };
                Ok(match &q.val {
                    Val::Rgb(c) => *c,
                    Val::Float(v) | Val::Flat(v) => Rgb::splat(*v as f32),
                    Val::Curve(c) => {
                        let c = Piecewise { hold: true, ..c.clone() };
                        spectrum::reflectance_to_rgb(|l| c.eval(l))
                    }
                    v => {
                        return Err(
                            d.err(q.node, format!("expected rgb, spectrum or float, not {}", v.kind()))
                        );
                    }
                })
            };
            let (eta, k) = (read("eta")?, read("k")?);
            if !(eta.is_finite() && k.is_finite() && eta.min_element() >= 0.0 && k.min_element() >= 0.0) {
                return Err(d.err(p.node, "eta and k must be finite and >= 0"));
            }
            return Ok((eta, k));
        }
        let m = p.string(d, "material", "none")?;
        if m == "none" {
            return Ok((Rgb::ZERO, Rgb::ONE));
        }
        spectrum::metal_eta_k(&m)
            .ok_or_else(|| d.err(p.node, format!("conductor material \"{m}\" is not known")))
    }

    fn bsdf_material(&mut self, def: usize, emission: Option<Rgb>) -> u32 {
        match emission {
            Some(e) => {
                let key = (def, e.to_array().map(f32::to_bits));
                if let Some(&i) = self.emissive.get(&key) {
                    return i;
                }
                // Mitsuba's area lights emit on the front only.
                let m = Material { emission: e, two_sided: false, ..self.defs[def].material.clone() };
                let i = self.scene.add_material(m);
                self.emissive.insert(key, i);
                i
            }
            None => {
                if let Some(i) = self.defs[def].index {
                    return i;
                }
                let i = self.scene.add_material(self.defs[def].material.clone());
                self.defs[def].index = Some(i);
                i
            }
        }
    }

    // ---- emitters ------------------------------------------------------------------------

    fn emitter(&mut self, d: &Doc, n: Node) -> Result<()> {
        let p = self.plugin(d, n)?;
        let to_world = p.transform(d, "to_world")?;
        let xf = affine(to_world).ok_or_else(|| d.err(n, "to_world is singular or projective"))?;
        if p.ty == "projector" {
            return self.projector(d, &p, xf);
        }
        self.no_children(d, &p)?;
        match p.ty.as_str() {
            "area" => {
                let l = self.radiance(d, &p, "radiance")?;
                self.check_unused(d, &p)?;
                let id = self
                    .attr(d, n, "id")?
                    .ok_or_else(|| d.err(n, "an area emitter outside a <shape> needs an id"))?;
                self.emitters.insert(id, l);
            }
            "point" => {
                let i = self.radiance(d, &p, "intensity")?;
                let pos = match p.get("position") {
                    Some(q) => match q.val {
                        Val::Point(v) => v.as_vec3(),
                        _ => return Err(d.err(q.node, "expected a point")),
                    },
                    None => xf.transform_point3(Vec3::ZERO),
                };
                self.check_unused(d, &p)?;
                self.scene.lights.push(Light::Point { position: pos, intensity: i });
            }
            "spot" => {
                let i = self.radiance(d, &p, "intensity")?;
                let cutoff = p.float(d, "cutoff_angle", 20.0)?;
                let beam = p.float(d, "beam_width", cutoff * 0.75)?;
                if !(0.0 <= beam && beam <= cutoff && cutoff <= 180.0) {
                    return Err(d.err(n, "need 0 <= beam_width <= cutoff_angle <= 180"));
                }
                self.check_unused(d, &p)?;
                let direction =
                    xf.transform_vector3(Vec3::Z).try_normalize().ok_or_else(|| d.err(n, "bad to_world"))?;
                self.scene.lights.push(Light::Spot {
                    position: xf.transform_point3(Vec3::ZERO),
                    direction,
                    intensity: i,
                    inner: beam.to_radians() as f32,
                    outer: cutoff.to_radians() as f32,
                });
            }
            "directional" => {
                let e = self.radiance(d, &p, "irradiance")?;
                let dir = match p.get("direction") {
                    Some(q) => match q.val {
                        Val::Point(v) => v.as_vec3(),
                        _ => return Err(d.err(q.node, "expected a vector")),
                    },
                    None => xf.transform_vector3(Vec3::Z),
                };
                self.check_unused(d, &p)?;
                let direction = dir.try_normalize().ok_or_else(|| d.err(n, "the direction is zero"))?;
                self.scene.lights.push(Light::Directional { direction, irradiance: e });
            }
            "constant" => {
                let l = self.radiance(d, &p, "radiance")?;
                self.check_unused(d, &p)?;
                if self.scene.settings.environment.is_some() {
                    return Err(d.err(n, "a constant emitter together with an envmap is not supported"));
                }
                self.scene.settings.background += l;
            }
            "envmap" => self.envmap(d, &p, xf)?,
            other => {
                return Err(d.err(
                    n,
                    format!(
                        "emitter \"{other}\" is not supported (area, point, spot, directional, constant, envmap, projector)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `<emitter type="envmap">`: the file's lat-long map (Mitsuba's layout, see
    /// [`envmap::Layout::MitsubaLatLong`]) resampled once through `to_world` into Prism's
    /// environment, so that the path tracer keeps its one convention and importance sampler.
    /// Prism has one environment and it replaces the background: a second envmap, or a
    /// `constant` emitter beside it, is refused rather than summed wrongly.
    fn envmap(&mut self, d: &Doc, p: &Plugin, xf: Affine3A) -> Result<()> {
        let n = p.node;
        if self.scene.settings.environment.is_some() {
            return Err(d.err(n, "only one envmap emitter is supported"));
        }
        if self.scene.settings.background != Rgb::ZERO {
            return Err(d.err(n, "an envmap together with a constant emitter is not supported"));
        }
        let f = p.filename(d)?;
        let scale = p.float(d, "scale", 1.0)?;
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(d.err(n, "scale must be >= 0 (and finite)"));
        }
        self.check_unused(d, p)?;
        let path = self.find(&f);
        // 8-bit files are sRGB-decoded to linear, as Mitsuba converts them.
        let img = prism_core::image_io::read_image(&path).map_err(|e| d.err(n, e))?;
        if img.width < 2 || img.height < 2 {
            return Err(d.err(n, format!("{f}: a {} x {} map is too small", img.width, img.height)));
        }
        // Four rows per row of the file (at least 256): Prism's bilinear lookup of the
        // resampled map then adds little blur to the file's own bilinear filtering.
        let rows = (4 * img.height).clamp(256, 2048);
        let env = envmap::to_prism_environment(&img, envmap::Layout::MitsubaLatLong, xf, rows);
        self.scene.settings.environment = Some((Arc::new(env), scale as f32));
        Ok(())
    }

    // ---- shapes --------------------------------------------------------------------------

    fn shape(&mut self, d: &Doc, n: Node) -> Result<()> {
        let p = self.plugin(d, n)?;
        let to_world = p.transform(d, "to_world")?;
        let xf = affine(to_world).ok_or_else(|| d.err(n, "to_world is singular or projective"))?;
        let flip = p.bool(d, "flip_normals", false)?;
        // Material and emitter: nested or referenced.
        let mut bsdf: Option<usize> = None;
        let mut emission: Option<Rgb> = None;
        let (mut interior, mut exterior) = (None, None);
        for &c in &p.children {
            if let Some((side, medium)) = self.shape_medium(d, c)? {
                let slot = if side == Side::Interior { &mut interior } else { &mut exterior };
                if slot.replace(medium).is_some() {
                    return Err(d.err(c, "a shape can have only one interior and one exterior medium"));
                }
                continue;
            }
            match c.tag_name().name() {
                "bsdf" => {
                    if bsdf.is_some() {
                        return Err(d.err(c, "a shape can have only one BSDF"));
                    }
                    self.anonymous += 1;
                    let name = match self.attr(d, c, "id")? {
                        Some(id) => id,
                        None => format!("{}-bsdf{}", p.ty, self.anonymous),
                    };
                    let m = self.bsdf(d, c, &name)?;
                    self.defs.push(BsdfDef { material: m, index: None });
                    bsdf = Some(self.defs.len() - 1);
                    // A nested BSDF with an id can be referenced by later shapes.
                    if let Some(id) = self.attr(d, c, "id")? {
                        self.bsdfs.entry(id).or_insert(self.defs.len() - 1);
                    }
                }
                "emitter" => {
                    let e = self.plugin(d, c)?;
                    self.no_children(d, &e)?;
                    if e.ty != "area" {
                        return Err(d.err(c, "only area emitters can be attached to shapes"));
                    }
                    emission = Some(self.radiance(d, &e, "radiance")?);
                    self.check_unused(d, &e)?;
                }
                "ref" => {
                    self.only_attrs(d, c, &["id", "name"])?;
                    let id = self.req_attr(d, c, "id")?;
                    if let Some(&i) = self.bsdfs.get(&id) {
                        if bsdf.is_some() {
                            return Err(d.err(c, "a shape can have only one BSDF"));
                        }
                        bsdf = Some(i);
                    } else if let Some(&e) = self.emitters.get(&id) {
                        emission = Some(e);
                    } else {
                        return Err(d.err(c, format!("no <bsdf> or area <emitter> with id \"{id}\"")));
                    }
                }
                _ => return Err(d.err(c, "not supported inside <shape>")),
            }
        }
        let emission = emission.filter(|e| e.max_element() > 0.0);
        let def = match bsdf {
            Some(b) => b,
            None => {
                // Mitsuba's default BSDF: one-sided diffuse 0.5.
                let m = Material {
                    name: "default".into(),
                    diffuse: ColorSource::constant(Rgb::splat(0.5)),
                    two_sided: false,
                    ..Default::default()
                };
                self.defs.push(BsdfDef { material: m, index: None });
                self.defs.len() - 1
            }
        };
        let file_stem = p.props.iter().find(|q| q.name == "filename").and_then(|q| match &q.val {
            Val::Str(f) => Path::new(f).file_stem().map(|s| s.to_string_lossy().into_owned()),
            _ => None,
        });
        let name = match (self.attr(d, n, "id")?, file_stem) {
            (Some(id), _) => id,
            (None, Some(stem)) => stem,
            (None, None) => format!("{}{}", p.ty, self.scene.objects.len()),
        };
        // Prism's analytic shapes have texture coordinates of their own, not Mitsuba's.
        let textured = self.textured(&self.defs[def].material);
        if textured && matches!(p.ty.as_str(), "cube" | "sphere" | "disk" | "cylinder") {
            return Err(d.err(
                n,
                format!("a textured {} is not supported (textures on obj, ply and rectangle)", p.ty),
            ));
        }
        let (shape, transform) = match p.ty.as_str() {
            "rectangle" if textured => {
                // Mitsuba's uv is ((x + 1) / 2, (y + 1) / 2); Prism's v is 1 - Mitsuba's.
                let m = Mesh {
                    positions: vec![
                        Vec3::new(-1.0, -1.0, 0.0),
                        Vec3::new(1.0, -1.0, 0.0),
                        Vec3::new(1.0, 1.0, 0.0),
                        Vec3::new(-1.0, 1.0, 0.0),
                    ],
                    normals: vec![Vec3::Z; 4],
                    uvs: vec![
                        Vec2::new(0.0, 1.0),
                        Vec2::new(1.0, 1.0),
                        Vec2::new(1.0, 0.0),
                        Vec2::new(0.0, 0.0),
                    ],
                    indices: vec![[0, 1, 2], [0, 2, 3]],
                    ..Default::default()
                };
                mesh_shape(m, flip, xf)
            }
            "obj" | "ply" => {
                let f = p.filename(d)?;
                let path = self.find(&f);
                let face_normals = p.bool(d, "face_normals", false)?;
                let mut mesh = if p.ty == "obj" {
                    let flip_uv = p.bool(d, "flip_tex_coords", true)?;
                    let mut m = crate::obj::load_obj_geometry(&path).map_err(|e| d.err(n, e))?.mesh;
                    // Mitsuba flips OBJ's v by default, to its own top-down convention, which
                    // is Prism's OBJ convention again; not flipping means the other way round.
                    if !flip_uv {
                        m.uvs.iter_mut().for_each(|uv| uv.y = 1.0 - uv.y);
                    }
                    m
                } else {
                    let mut m = crate::ply::load_ply(&path).map_err(|e| d.err(n, e))?.mesh;
                    m.uvs.iter_mut().for_each(|uv| uv.y = 1.0 - uv.y);
                    m
                };
                mesh.colors.clear();
                if face_normals {
                    mesh.normals.clear();
                } else if mesh.normals.is_empty() {
                    // Mitsuba computes vertex normals for meshes without them.
                    mesh.compute_smooth_normals();
                }
                mesh_shape(mesh, flip, xf)
            }
            "cube" => mesh_shape(prism_core::mesh::cube(), flip, xf),
            "rectangle" => {
                let mut v = vec![
                    Vec3::new(-1.0, -1.0, 0.0),
                    Vec3::new(1.0, -1.0, 0.0),
                    Vec3::new(1.0, 1.0, 0.0),
                    Vec3::new(-1.0, 1.0, 0.0),
                ];
                if flip {
                    v.reverse();
                }
                (Shape::Polygon { vertices: v, test: InsideTest::EdgeSide }, xf)
            }
            "sphere" | "disk" | "cylinder" => {
                if flip {
                    return Err(d.err(n, format!("flip_normals on a {} is not supported", p.ty)));
                }
                match p.ty.as_str() {
                    "sphere" => {
                        let center = p.point(d, "center", DVec3::ZERO)?.as_vec3();
                        let radius = p.float(d, "radius", 1.0)?;
                        if radius <= 0.0 {
                            return Err(d.err(n, "radius must be > 0"));
                        }
                        (Shape::Sphere { center, radius: radius as f32 }, xf)
                    }
                    "disk" => (Shape::Disc { center: Vec3::ZERO, normal: Vec3::Z, radius: 1.0 }, xf),
                    _ => {
                        let p0 = p.point(d, "p0", DVec3::ZERO)?;
                        let p1 = p.point(d, "p1", DVec3::Z)?;
                        let radius = p.float(d, "radius", 1.0)?;
                        let axis = p1 - p0;
                        let len = axis.length();
                        if !(radius > 0.0 && len > 0.0) {
                            return Err(d.err(n, "need radius > 0 and p0 != p1"));
                        }
                        // Prism's cylinder runs along +y from 0 to len.
                        let rot = glam::DQuat::from_rotation_arc(DVec3::Y, axis / len);
                        let local = DMat4::from_rotation_translation(rot, p0);
                        let xf = affine(to_world * local).ok_or_else(|| d.err(n, "bad to_world"))?;
                        let c =
                            Cylinder { radius: radius as f32, y_min: 0.0, y_max: len as f32, capped: false };
                        (Shape::Cylinder(c), xf)
                    }
                }
            }
            other => {
                return Err(d.err(n, format!("shape \"{other}\" is not supported (obj, ply, rectangle, cube, sphere, disk, cylinder)")));
            }
        };
        self.check_unused(d, &p)?;
        if emission.is_some() && matches!(self.defs[def].material.bxdf, Some(Bxdf::Mix { .. })) {
            return Err(d.err(n, "an emitting shape with a blendbsdf is not supported"));
        }
        // An index-matched clear surface (a `null` BSDF) with the same media on both sides
        // changes nothing: Mitsuba draws nothing there.
        let pass_through = |m: &Material| {
            m.bxdf.is_none() && m.transparency >= 1.0 && m.ior == 1.0 && m.diffuse.value == Rgb::ZERO
        };
        if emission.is_none() && interior == exterior && pass_through(&self.defs[def].material) {
            return Ok(());
        }
        let material = self.bsdf_material(def, emission);
        // (Only built for shapes with an exterior: finding a node's line scans the file.)
        let unbounded = exterior.as_ref().map(|e| {
            d.err(
                n,
                format!(
                    "medium \"{e}\" is this shape's exterior, but no shape that light crosses (null or \
                     dielectric) has it as its interior: Prism keeps a medium inside the closed \
                     surface that bounds it"
                ),
            )
        });
        if emission.is_some() && self.defs[def].material.alpha.is_some() {
            return Err(d.err(n, "a mask on an emitting shape is not supported"));
        }
        let material = self.with_media(material, interior, exterior, unbounded);
        let shape = match shape {
            Shape::Mesh(m) => {
                let mut m = Arc::try_unwrap(m).unwrap_or_else(|a| (*a).clone());
                m.material_ids = vec![material; m.indices.len()];
                m.validate(&name).map_err(|e| d.err(n, e))?;
                Shape::Mesh(Arc::new(m))
            }
            s => s,
        };
        self.scene.objects.push(Object { name, shape, material, transform, motion: Vec3::ZERO });
        Ok(())
    }

    fn finish(mut self) -> Result<Scene> {
        self.check_media_bounded()?;
        let (w, h) = self.resolution;
        let (to_world, kind) = self.camera.unwrap_or((
            Affine3A::from_scale(Vec3::new(-1.0, 1.0, -1.0)),
            SensorKind::Perspective { fov: 90.0 },
        ));
        let fov_of = |fov: f64| -> f32 {
            // Prism's fov spans the smaller side.
            let t = (fov.to_radians() * 0.5).tan();
            let (w, h) = (w as f64, h as f64);
            let s = w.min(h);
            let t_small = match self.fov_axis.as_str() {
                "x" => t * s / w,
                "y" => t * s / h,
                "diagonal" => t * s / (w * w + h * h).sqrt(),
                "larger" => t * s / w.max(h),
                _ => t,
            };
            (2.0 * t_small.atan()) as f32
        };
        let kind = match kind {
            SensorKind::Perspective { fov } => CameraKind::Pinhole { fov: fov_of(fov) },
            SensorKind::ThinLens { fov, radius, focus } => CameraKind::ThinLens {
                fov: fov_of(fov),
                lens_radius: radius as f32,
                focus_distance: focus as f32,
                aperture: Aperture::Disc,
            },
        };
        self.scene.camera = Camera { kind, to_world, width: w, height: h, shutter: (0.0, 0.0) };
        Ok(self.scene)
    }
}

/// A mesh in the shape's local frame, placed by `xf` (baked into the vertices).
fn mesh_shape(mut m: Mesh, flip: bool, xf: Affine3A) -> (Shape, Affine3A) {
    if flip {
        for t in &mut m.indices {
            t.swap(1, 2);
        }
        for n in &mut m.normals {
            *n = -*n;
        }
    }
    m.transform(&xf);
    (Shape::Mesh(Arc::new(m)), Affine3A::IDENTITY)
}

fn affine(m: DMat4) -> Option<Affine3A> {
    if !m.is_finite() || (m.row(3) - DVec4::W).abs().max_element() > 1e-9 {
        return None;
    }
    let a = Affine3A::from_mat4(m.as_mat4());
    (a.matrix3.determinant().abs() > 1e-12).then_some(a)
}

/// Mitsuba's named indices of refraction.
fn named_ior(name: &str) -> Option<f64> {
    Some(match name {
        "vacuum" => 1.0,
        "helium" => 1.000036,
        "hydrogen" => 1.000132,
        "air" => 1.000277,
        "carbon dioxide" => 1.00045,
        "water" => 1.3330,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.52045,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.470,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.5750,
        "diamond" => 2.419,
        _ => return None,
    })
}

impl Plugin<'_, '_> {
    fn get(&self, name: &str) -> Option<&Prop<'_, '_>> {
        let p = self.props.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    fn has(&self, name: &str) -> bool {
        self.props.iter().any(|p| p.name == name)
    }

    fn ignore(&self, names: &[&str]) {
        for p in &self.props {
            if names.contains(&p.name.as_str()) {
                p.used.set(true);
            }
        }
    }

    fn int(&self, d: &Doc, name: &str, default: i64) -> Result<i64> {
        match self.get(name) {
            None => Ok(default),
            Some(Prop { val: Val::Int(v), .. }) => Ok(*v),
            Some(q) => Err(d.err(q.node, format!("expected an integer, not {}", q.val.kind()))),
        }
    }

    fn float(&self, d: &Doc, name: &str, default: f64) -> Result<f64> {
        match self.get(name) {
            None => Ok(default),
            Some(Prop { val: Val::Float(v), .. }) => Ok(*v),
            Some(Prop { val: Val::Int(v), .. }) => Ok(*v as f64),
            Some(q) => Err(d.err(q.node, format!("expected a float, not {}", q.val.kind()))),
        }
    }

    fn bool(&self, d: &Doc, name: &str, default: bool) -> Result<bool> {
        match self.get(name) {
            None => Ok(default),
            Some(Prop { val: Val::Bool(v), .. }) => Ok(*v),
            Some(q) => Err(d.err(q.node, format!("expected a boolean, not {}", q.val.kind()))),
        }
    }

    /// The `filename` of a plugin that reads a file; a plugin without one is an error.
    fn filename(&self, d: &Doc) -> Result<String> {
        let f = self.string(d, "filename", "")?;
        if f.is_empty() {
            return Err(d.err(self.node, "missing 'filename'"));
        }
        Ok(f)
    }

    /// Refuse a string option (`filter_type`, `wrap_mode`) other than `only`, its default
    /// and the one value Prism does.
    fn only(&self, d: &Doc, name: &str, only: &str) -> Result<()> {
        let v = self.string(d, name, only)?;
        if v != only {
            return Err(d.err(self.node, format!("{}: {name} \"{v}\" is not supported ({only})", self.ty)));
        }
        Ok(())
    }

    fn string(&self, d: &Doc, name: &str, default: &str) -> Result<String> {
        match self.get(name) {
            None => Ok(default.into()),
            Some(Prop { val: Val::Str(v), .. }) => Ok(v.clone()),
            Some(q) => Err(d.err(q.node, format!("expected a string, not {}", q.val.kind()))),
        }
    }

    fn point(&self, d: &Doc, name: &str, default: DVec3) -> Result<DVec3> {
        match self.get(name) {
            None => Ok(default),
            Some(Prop { val: Val::Point(v), .. }) => Ok(*v),
            Some(q) => Err(d.err(q.node, format!("expected a point, not {}", q.val.kind()))),
        }
    }

    fn transform(&self, d: &Doc, name: &str) -> Result<DMat4> {
        match self.get(name) {
            None => Ok(DMat4::IDENTITY),
            Some(Prop { val: Val::Transform(m), .. }) => Ok(*m),
            Some(q) => Err(d.err(q.node, format!("expected a transform, not {}", q.val.kind()))),
        }
    }
}

#[cfg(test)]
mod rough_dielectric_tests {
    use super::*;

    fn material(bsdf: &str) -> Result<Material> {
        let text = format!("<scene version=\"3.0.0\"><shape type=\"sphere\">{bsdf}</shape></scene>");
        let s = parse_mitsuba_xml(&text, Path::new("test.xml"))?;
        Ok(s.materials[s.objects[0].material as usize].clone())
    }

    /// `roughdielectric` with the GGX distribution: `transmission_roughness` = sqrt(alpha),
    /// the index int_ior / ext_ior; Beckmann (also the default) and unknown parameters fail.
    #[test]
    fn roughdielectric() {
        let m = material(
            r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/>
               <float name="alpha" value="0.09"/><float name="int_ior" value="1.5"/>
               <float name="ext_ior" value="1.25"/></bsdf>"#,
        )
        .unwrap();
        assert_eq!((m.transparency, m.ior, m.two_sided), (1.0, 1.2, true));
        assert!((m.transmission_roughness - 0.3).abs() < 1e-6, "{}", m.transmission_roughness);
        // Mitsuba's default alpha is 0.1; the anisotropic pair is averaged.
        let m = material(r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/></bsdf>"#)
            .unwrap();
        assert!((m.transmission_roughness - 0.1f32.sqrt()).abs() < 1e-6);
        let m = material(
            r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/>
               <float name="alpha_u" value="0.02"/><float name="alpha_v" value="0.06"/></bsdf>"#,
        )
        .unwrap();
        assert!((m.transmission_roughness - 0.2).abs() < 1e-6);
        assert_eq!(material(r#"<bsdf type="dielectric"/>"#).unwrap().transmission_roughness, 0.0);
        for (bsdf, want) in [
            (r#"<bsdf type="roughdielectric"/>"#, "beckmann"),
            (
                r#"<bsdf type="roughdielectric"><string name="distribution" value="beckmann"/></bsdf>"#,
                "\"beckmann\" is not supported",
            ),
            (
                r#"<bsdf type="roughdielectric"><float name="distribution" value="1"/></bsdf>"#,
                "not supported",
            ),
            (
                r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="alpha" value="-1"/></bsdf>"#,
                "alpha must be >= 0",
            ),
            (
                r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="sigma" value="1"/></bsdf>"#,
                "sigma",
            ),
            (
                r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><rgb name="specular_transmittance" value="0.5"/></bsdf>"#,
                "specular_transmittance",
            ),
        ] {
            let e = material(bsdf).unwrap_err().to_string();
            assert!(e.contains(want), "{bsdf}: {e}");
        }
    }
}
