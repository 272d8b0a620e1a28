//! A reader for pbrt-v4 scene files: [`load_pbrt`].
//!
//! It covers the common core of the format and everything Bitterli's scenes use:
//!
//! - **Options** (before `WorldBegin`): `Camera "perspective"` (`fov`, which pbrt measures
//!   across the shorter image side, as Prism does; `lensradius` and `focaldistance` make a thin
//!   lens) and `"orthographic"`; `Film` (`xresolution`, `yresolution`); `Sampler`
//!   (`pixelsamples`, or `xsamples` x `ysamples` for `stratified`); `Integrator` (`maxdepth`; pbrt
//!   counts bounces, Prism path segments, so Prism's `max_depth` is `maxdepth + 1`);
//!   `PixelFilter` `box`, `triangle`, `gaussian`.
//! - **Transforms**: `Identity`, `Translate`, `Scale`, `Rotate`, `LookAt`, `Transform`,
//!   `ConcatTransform`, `CoordinateSystem`, `CoordSysTransform`, `ReverseOrientation`,
//!   `AttributeBegin`/`End` (and the older `TransformBegin`/`End`).
//! - **Materials**: `Material`, `MakeNamedMaterial`/`NamedMaterial` of types `diffuse`,
//!   `coateddiffuse` and `coatedconductor` (pbrt-v4's layered BSDF), `conductor`,
//!   `dielectric`, `thindielectric`, `diffusetransmission`, `mix` and `interface` (its shapes
//!   only bound media); each also keeps a classic approximation for the renderers of local
//!   illumination. `displacement` (a float texture) and `normalmap` bend the shading normal
//!   on meshes ([`crate::NormalMap`]). `Texture` `imagemap`, `checkerboard`, `constant` and
//!   `scale`, for colours and (their first channel) floats. The README's coverage table lists
//!   every parameter.
//! - **Media**: `MakeNamedMedium "homogeneous"` and `MediumInterface`: a surface light crosses
//!   with different media on its sides bounds the inner one ([`crate::Medium::inside`]).
//! - **Shapes**: `trianglemesh`, `plymesh`, `bilinearmesh` (planar patches as two triangles,
//!   others as an 8 x 8 grid), `sphere`, `disk`, `cylinder`; `ObjectBegin`/`End`/`ObjectInstance`.
//!   A shape's `alpha` (a float or a float texture) cuts it out ([`crate::Alpha`]).
//! - **Lights**: `AreaLightSource "diffuse"` (`L`, `scale`, `twosided`) makes the shapes after
//!   it emissive; `LightSource` `point`, `spot`, `distant`, `infinite` with a constant `L`
//!   (the background) or an image, and `goniometric` and `projection` with their images
//!   ([`crate::light_profile`]).
//! - `Include`/`Import`.
//!
//! Colours: `rgb` values are taken as linear sRGB as given. Spectra (`"spectrum"` as
//! wavelength-value pairs, `"blackbody"`) are reduced with [`spectrum`]: reflectances by the
//! white-balanced CIE projection, light spectra to their colour at luminance 1 (pbrt-v4
//! normalises light spectra to one nit before `scale`). Named spectra: `stdillum-D65` (white)
//! for lights, `metal-<X>-eta`/`-k` for conductors (a published RGB reflectance of the metal,
//! an approximation of the measured spectra), `glass-<name>` for dielectrics (its index at the
//! d line; dispersion is ignored). Any other named spectrum is an error.
//!
//! Anything else that would change the image is an error naming the file, the line and the
//! directive or parameter. Things that do not change the picture are skipped: `Option`,
//! `Accelerator`, `ColorSpace "srgb"`, output file names, sampler seeds and randomisation,
//! shutter times (no motion is supported, so they cannot matter), `WorldEnd`.
//!
//! Approximations worth knowing: pbrt materials are two-sided, but a one-sided emitter makes
//! its material one-sided in Prism (the back of a light is black instead of its reflectance);
//! anisotropic roughness is averaged; `coateddiffuse` ignores the coat's effect on the diffuse
//! layer; vertex colours of PLY files are ignored (as pbrt does).

pub mod envmap;
mod lexer;
mod params;
pub mod spectrum;

use crate::error::{Result, SceneError};
use crate::format::MAX_RESOLUTION;
use crate::light_profile::{Convention, LightProfile};
use crate::scene::{Object, RenderSettings, Scene, SceneIntegrator, SceneMethod, SceneSampler, Shape};
use crate::{Alpha, Bxdf, Coat, ColorSource, Light, Material, NormalMap, Roughness, Texture};
use glam::{Affine3A, DMat4, DVec3, DVec4, Vec2, Vec3};
use lexer::{Tok, Token};
use params::{Param, Params, Vals};
use prism_core::shape::Cylinder;
use prism_core::{Aperture, Camera, CameraKind, Filter, Mesh, Rgb};
use spectrum::Piecewise;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Read a pbrt-v4 scene file. Relative file names inside it (meshes, textures, includes) are
/// relative to its folder.
pub fn load_pbrt(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
    parse_pbrt(&text, path)
}

/// Read pbrt-v4 scene text; `path` names it in errors and anchors relative file names.
pub fn parse_pbrt(text: &str, path: &Path) -> Result<Scene> {
    let mut l = Loader::new(path);
    l.push_file(text, path.to_path_buf())?;
    l.run()?;
    l.finish()
}

/// Deepest nesting of `Include`s (a file including itself would otherwise never end).
const MAX_INCLUDE_DEPTH: usize = 32;

struct Stream {
    file: usize,
    toks: Vec<Token>,
    pos: usize,
}

/// Which material the shapes get.
#[derive(Clone, Copy, Debug)]
enum MatRef {
    /// Into `Loader::defs`.
    Def(usize),
    /// `interface`: the shapes are not drawn.
    Interface,
}

#[derive(Clone, Copy, Debug)]
struct AreaLight {
    l: Rgb,
    two_sided: bool,
    /// pbrt-v4's `power` in watts (lumens of the spectrum's colour): each shape's radiance
    /// becomes L / lum(L) * power / (pi area), halved again when two-sided.
    power: Option<f32>,
}

#[derive(Clone, Debug)]
struct GraphicsState {
    ctm: DMat4,
    reverse: bool,
    material: MatRef,
    area: Option<AreaLight>,
    /// The named material in force, for object names.
    material_name: Option<String>,
    /// The `MediumInterface` in force: (inside, outside) medium names, "" for none.
    medium: (String, String),
}

/// A medium from `MakeNamedMedium`: homogeneous, or scaled by a density grid.
#[derive(Clone, Debug)]
struct MediumDef {
    sigma_a: Rgb,
    sigma_s: Rgb,
    g: f32,
    density: Option<Arc<crate::DensityGrid>>,
}

/// A material as defined in the file; it enters the scene when a shape first uses it.
struct MatDef {
    material: Material,
    index: Option<u32>,
}

#[derive(Clone, Debug)]
enum TexDef {
    Color(ColorSource),
    /// A float texture: read as a colour texture whose first channel is its value (as
    /// pbrt-v4's float image textures read channel 0), or why it could not be (declaring one
    /// Prism cannot read is harmless; using it is an error). Only `displacement` uses them.
    Float(std::result::Result<ColorSource, String>),
}

enum CamKind {
    Perspective { fov: f64, lens_radius: f64, focus: f64 },
    Orthographic,
}

struct CameraDef {
    kind: CamKind,
    camera_from_world: DMat4,
    file: usize,
    line: u32,
}

struct Loader {
    dir: PathBuf,
    files: Vec<PathBuf>,
    streams: Vec<Stream>,
    /// File and line of the directive being read.
    loc: (usize, u32),
    scene: Scene,
    camera: Option<CameraDef>,
    resolution: (u32, u32),
    in_world: bool,
    gs: GraphicsState,
    stack: Vec<(GraphicsState, &'static str)>,
    named_coords: HashMap<String, DMat4>,
    defs: Vec<MatDef>,
    named_materials: HashMap<String, MatRef>,
    textures: HashMap<String, TexDef>,
    /// Whether a float texture is being defined: its `tex` may then name float textures
    /// (`scale` over a float image, the usual way to set a bump map's height).
    float_texture: bool,
    emissive: HashMap<(usize, [u32; 3], bool), u32>,
    instances: HashMap<String, Vec<Object>>,
    building: Option<(String, Vec<Object>)>,
    anonymous: usize,
    media: HashMap<String, MediumDef>,
    /// Materials that bound a medium inside them, by (material, medium name): Prism keys a
    /// closed surface's interior by its material.
    interiors: HashMap<(u32, String), u32>,
    /// Copies of materials with a shape's cut-out `alpha`, by (material, alpha).
    cut_outs: HashMap<(u32, u32, Option<u32>), u32>,
}

fn is_word(t: &Token, w: &str) -> bool {
    matches!(&t.tok, Tok::Word(x) if x == w)
}

impl Loader {
    fn new(path: &Path) -> Self {
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let settings = RenderSettings {
            spp: 16,
            filter: Filter::Gaussian { sigma: 0.5, radius: 1.5 },
            max_depth: 6,
            // pbrt-v4's defaults when the file names none: `volpath` and `zsobol`.
            integrator: Some(SceneIntegrator::exact(SceneMethod::Path)),
            sampler: Some(SceneSampler::Sobol),
            ..RenderSettings::default()
        };
        let camera = Camera::look_at(CameraKind::Pinhole { fov: 1.0 }, Vec3::ZERO, Vec3::Z, Vec3::Y, 1, 1)
            .expect("valid");
        let scene = Scene { settings, ..Scene::new(name, camera) };
        let default = Material {
            name: "default".into(),
            diffuse: ColorSource::constant(Rgb::splat(0.5)),
            ..Default::default()
        };
        Loader {
            dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            files: vec![],
            streams: vec![],
            loc: (0, 0),
            scene,
            camera: None,
            resolution: (1280, 720),
            in_world: false,
            gs: GraphicsState {
                ctm: DMat4::IDENTITY,
                reverse: false,
                material: MatRef::Def(0),
                area: None,
                material_name: None,
                medium: (String::new(), String::new()),
            },
            stack: vec![],
            named_coords: HashMap::new(),
            defs: vec![MatDef { material: default, index: None }],
            named_materials: HashMap::new(),
            textures: HashMap::new(),
            float_texture: false,
            emissive: HashMap::new(),
            instances: HashMap::new(),
            building: None,
            anonymous: 0,
            media: HashMap::new(),
            interiors: HashMap::new(),
            cut_outs: HashMap::new(),
        }
    }

    // ---- errors -------------------------------------------------------------------------

    fn err_at(&self, file: usize, line: u32, msg: impl std::fmt::Display) -> SceneError {
        let path = self.files.get(file).cloned().unwrap_or_default();
        SceneError::invalid(path, format!("line {line}: {msg}"))
    }

    /// An error at the directive being read.
    fn fail(&self, msg: impl std::fmt::Display) -> SceneError {
        self.err_at(self.loc.0, self.loc.1, msg)
    }

    /// An error about a parameter (its own line).
    fn perr(&self, e: params::ParamError) -> SceneError {
        self.err_at(self.loc.0, e.0, e.1)
    }

    fn param_fail(&self, p: &Param, msg: impl std::fmt::Display) -> SceneError {
        self.err_at(self.loc.0, p.line, format!("{}: {msg}", p.decl()))
    }

    /// Every parameter must have been read: report the first one that was not.
    fn check_unused(&self, p: &Params, what: &str) -> Result<()> {
        match p.unused() {
            None => Ok(()),
            Some(u) => Err(self.param_fail(u, format!("parameter not supported for {what}"))),
        }
    }

    // ---- tokens -------------------------------------------------------------------------

    fn push_file(&mut self, text: &str, path: PathBuf) -> Result<()> {
        if self.streams.len() >= MAX_INCLUDE_DEPTH {
            return Err(self.fail(format!("includes nested more than {MAX_INCLUDE_DEPTH} deep")));
        }
        let file = self.files.len();
        self.files.push(path);
        let toks = lexer::tokenize(text).map_err(|(line, m)| self.err_at(file, line, m))?;
        self.streams.push(Stream { file, toks, pos: 0 });
        Ok(())
    }

    /// The next token of the current file (never crossing into the including file).
    fn peek(&self) -> Option<&Token> {
        let s = self.streams.last()?;
        s.toks.get(s.pos)
    }

    fn take(&mut self) -> Option<Token> {
        let s = self.streams.last_mut()?;
        let t = s.toks.get(s.pos).cloned();
        if t.is_some() {
            s.pos += 1;
        }
        t
    }

    /// The next token anywhere: finished files are left for the ones that included them.
    fn next_directive(&mut self) -> Option<(usize, Token)> {
        while let Some(s) = self.streams.last_mut() {
            if let Some(t) = s.toks.get(s.pos) {
                s.pos += 1;
                return Some((s.file, t.clone()));
            }
            self.streams.pop();
        }
        None
    }

    fn line_here(&self) -> u32 {
        self.peek().map_or(self.loc.1, |t| t.line)
    }

    fn arg_string(&mut self, what: &str) -> Result<String> {
        match self.take() {
            Some(Token { tok: Tok::Str(s), .. }) => Ok(s),
            Some(t) => Err(self.err_at(
                self.loc.0,
                t.line,
                format!("{what}: expected a quoted string, found {}", t.tok.describe()),
            )),
            None => Err(self.fail(format!("{what}: expected a quoted string before the end of the file"))),
        }
    }

    /// `n` numbers, bare or in brackets.
    fn arg_nums(&mut self, n: usize, what: &str) -> Result<Vec<f64>> {
        let bracket = matches!(self.peek(), Some(Token { tok: Tok::Open, .. }));
        if bracket {
            self.take();
        }
        let mut v = Vec::with_capacity(n);
        while v.len() < n {
            match self.take() {
                Some(Token { tok: Tok::Num(x), .. }) => v.push(x),
                Some(t) => {
                    return Err(self.err_at(
                        self.loc.0,
                        t.line,
                        format!("{what}: expected {n} numbers, found {}", t.tok.describe()),
                    ));
                }
                None => return Err(self.fail(format!("{what}: expected {n} numbers"))),
            }
        }
        if bracket {
            match self.take() {
                Some(Token { tok: Tok::Close, .. }) => {}
                _ => {
                    return Err(self.err_at(
                        self.loc.0,
                        self.line_here(),
                        format!("{what}: expected {n} numbers and ']'"),
                    ));
                }
            }
        }
        Ok(v)
    }

    /// A parameter list: `"type name" value` or `"type name" [ values ]`, until the next
    /// directive.
    fn params(&mut self) -> Result<Params> {
        let mut out = Params::default();
        while let Some(Token { tok: Tok::Str(_), .. }) = self.peek() {
            let Some(Token { tok: Tok::Str(decl), line }) = self.take() else { unreachable!() };
            let words: Vec<&str> = decl.split_whitespace().collect();
            let [ty, name] = words[..] else {
                return Err(self.err_at(
                    self.loc.0,
                    line,
                    format!("\"{decl}\": expected a parameter declaration \"type name\""),
                ));
            };
            let bad = |s: &Self, l: u32| s.err_at(s.loc.0, l, format!("\"{decl}\": mixed or missing values"));
            let vals = match self.take() {
                Some(Token { tok: Tok::Open, .. }) => {
                    let mut items = vec![];
                    loop {
                        match self.take() {
                            Some(Token { tok: Tok::Close, .. }) => break,
                            Some(t @ Token { tok: Tok::Num(_) | Tok::Str(_), .. }) => items.push(t),
                            Some(t) if is_word(&t, "true") || is_word(&t, "false") => items.push(t),
                            Some(t) => return Err(bad(self, t.line)),
                            None => {
                                return Err(self.err_at(
                                    self.loc.0,
                                    line,
                                    format!("\"{decl}\": '[' is never closed"),
                                ));
                            }
                        }
                    }
                    collect_vals(items).ok_or_else(|| bad(self, line))?
                }
                Some(t @ Token { tok: Tok::Num(_) | Tok::Str(_), .. }) => collect_vals(vec![t]).expect("one"),
                Some(t) if is_word(&t, "true") || is_word(&t, "false") => collect_vals(vec![t]).expect("one"),
                _ => return Err(self.err_at(self.loc.0, line, format!("\"{decl}\": no value"))),
            };
            if out.has(name) {
                return Err(self.err_at(
                    self.loc.0,
                    line,
                    format!("\"{decl}\": parameter '{name}' given twice"),
                ));
            }
            out.list.push(Param::new(ty.to_string(), name.to_string(), vals, line));
        }
        Ok(out)
    }

    // ---- directives ---------------------------------------------------------------------

    fn run(&mut self) -> Result<()> {
        while let Some((file, t)) = self.next_directive() {
            self.loc = (file, t.line);
            let Tok::Word(d) = t.tok else {
                return Err(self.fail(format!("expected a directive, found {}", t.tok.describe())));
            };
            self.directive(&d)?;
        }
        if let Some((name, _)) = &self.building {
            return Err(self.fail(format!("ObjectBegin \"{name}\" is never ended")));
        }
        Ok(())
    }

    fn options_only(&self, d: &str) -> Result<()> {
        if self.in_world {
            return Err(self.fail(format!("{d} must come before WorldBegin")));
        }
        Ok(())
    }

    fn world_only(&self, d: &str) -> Result<()> {
        if !self.in_world {
            return Err(self.fail(format!("{d} must come after WorldBegin")));
        }
        Ok(())
    }

    fn concat(&mut self, m: DMat4) {
        self.gs.ctm *= m;
    }

    fn directive(&mut self, d: &str) -> Result<()> {
        match d {
            // -- transforms
            "Identity" => self.gs.ctm = DMat4::IDENTITY,
            "Translate" => {
                let v = self.arg_nums(3, d)?;
                self.concat(DMat4::from_translation(DVec3::new(v[0], v[1], v[2])));
            }
            "Scale" => {
                let v = self.arg_nums(3, d)?;
                self.concat(DMat4::from_scale(DVec3::new(v[0], v[1], v[2])));
            }
            "Rotate" => {
                let v = self.arg_nums(4, d)?;
                let axis = DVec3::new(v[1], v[2], v[3])
                    .try_normalize()
                    .ok_or_else(|| self.fail("Rotate: the axis is zero"))?;
                self.concat(DMat4::from_axis_angle(axis, v[0].to_radians()));
            }
            "LookAt" => {
                let v = self.arg_nums(9, d)?;
                let m = look_at(
                    DVec3::new(v[0], v[1], v[2]),
                    DVec3::new(v[3], v[4], v[5]),
                    DVec3::new(v[6], v[7], v[8]),
                )
                .ok_or_else(|| {
                    self.fail("LookAt: eye equals target, or up is parallel to the view direction")
                })?;
                self.concat(m);
            }
            "Transform" | "ConcatTransform" => {
                let v = self.arg_nums(16, d)?;
                // Column-major: the last four numbers hold the translation.
                let m = DMat4::from_cols_array(&v.try_into().expect("16"));
                if d == "Transform" {
                    self.gs.ctm = m;
                } else {
                    self.concat(m);
                }
            }
            "CoordinateSystem" => {
                let n = self.arg_string(d)?;
                self.named_coords.insert(n, self.gs.ctm);
            }
            "CoordSysTransform" => {
                let n = self.arg_string(d)?;
                self.gs.ctm = *self
                    .named_coords
                    .get(&n)
                    .ok_or_else(|| self.fail(format!("CoordSysTransform: no coordinate system \"{n}\"")))?;
            }
            "TransformTimes" => {
                // Only matters with ActiveTransform, which is refused below.
                self.arg_nums(2, d)?;
            }
            "ActiveTransform" => match self.take() {
                Some(t) if is_word(&t, "All") => {}
                Some(Token { tok: Tok::Word(w), .. }) => {
                    return Err(self.fail(format!(
                        "ActiveTransform {w}: animated transforms (motion blur) are not supported"
                    )));
                }
                _ => return Err(self.fail("ActiveTransform: expected All, StartTime or EndTime")),
            },
            "ReverseOrientation" => self.gs.reverse = !self.gs.reverse,

            // -- options
            "Option" => {
                // Renderer options (pixel jitter, seeds, render space, ...): Prism has no such
                // switches, and none of them changes what the scene looks like.
                self.params()?.ignore_all();
            }
            "ColorSpace" => {
                let n = self.arg_string(d)?;
                if n != "srgb" {
                    return Err(self.fail(format!(
                        "ColorSpace \"{n}\": only srgb is supported (Prism's colours are linear sRGB)"
                    )));
                }
            }
            "Accelerator" => {
                // The acceleration structure does not change the image.
                self.arg_string(d)?;
                self.params()?.ignore_all();
            }
            "Camera" => {
                self.options_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                if !self.gs.medium.0.is_empty() || !self.gs.medium.1.is_empty() {
                    return Err(self.fail("Camera: a camera inside a participating medium is not supported"));
                }
                self.camera_directive(&ty, &p)?;
            }
            "Film" => {
                self.options_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.film(&ty, &p)?;
            }
            "Sampler" => {
                self.options_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.sampler(&ty, &p)?;
            }
            "Integrator" => {
                self.options_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.integrator(&ty, &p)?;
            }
            "PixelFilter" => {
                self.options_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.pixel_filter(&ty, &p)?;
            }
            "WorldBegin" => {
                self.options_only(d)?;
                self.in_world = true;
                self.gs.ctm = DMat4::IDENTITY;
                self.named_coords.insert("world".into(), DMat4::IDENTITY);
            }
            "WorldEnd" => self.world_only(d)?, // pbrt-v3's end marker: nothing to do

            // -- attributes
            "AttributeBegin" | "TransformBegin" => {
                let kind = if d == "AttributeBegin" { "AttributeBegin" } else { "TransformBegin" };
                self.stack.push((self.gs.clone(), kind));
            }
            "AttributeEnd" | "TransformEnd" => {
                let want = if d == "AttributeEnd" { "AttributeBegin" } else { "TransformBegin" };
                match self.stack.pop() {
                    Some((gs, kind)) if kind == want => {
                        if kind == "AttributeBegin" {
                            self.gs = gs;
                        } else {
                            self.gs.ctm = gs.ctm;
                        }
                    }
                    Some((_, kind)) => return Err(self.fail(format!("{d} closes a {kind}"))),
                    None => return Err(self.fail(format!("{d} without a matching {want}"))),
                }
            }
            "Include" | "Import" => {
                let f = self.arg_string(d)?;
                let path = self.resolve(&f);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| self.fail(format!("{d} \"{f}\": {}: {e}", path.display())))?;
                self.push_file(&text, path)?;
            }

            // -- materials and textures
            "Material" => {
                self.world_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.anonymous += 1;
                let name = format!("material{}", self.anonymous);
                self.gs.material = self.define_material(&ty, &p, name)?;
                self.gs.material_name = None;
            }
            "MakeNamedMaterial" => {
                self.world_only(d)?;
                let name = self.arg_string(d)?;
                let p = self.params()?;
                let ty = p.string("type").map_err(|e| self.perr(e))?.ok_or_else(|| {
                    self.fail(format!("MakeNamedMaterial \"{name}\": missing \"string type\""))
                })?;
                if self.named_materials.contains_key(&name) {
                    return Err(self.fail(format!("MakeNamedMaterial \"{name}\": defined twice")));
                }
                let m = self.define_material(&ty, &p, name.clone())?;
                self.named_materials.insert(name, m);
            }
            "NamedMaterial" => {
                self.world_only(d)?;
                let name = self.arg_string(d)?;
                self.gs.material = *self
                    .named_materials
                    .get(&name)
                    .ok_or_else(|| self.fail(format!("NamedMaterial \"{name}\": no such material")))?;
                self.gs.material_name = Some(name);
            }
            "Texture" => {
                self.world_only(d)?;
                let name = self.arg_string(d)?;
                let ty = self.arg_string(d)?;
                let class = self.arg_string(d)?;
                let p = self.params()?;
                let t = self.texture(&ty, &class, &p)?;
                self.textures.insert(name, t);
            }

            // -- lights and shapes
            "AreaLightSource" => {
                self.world_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                if ty != "diffuse" {
                    return Err(
                        self.fail(format!("AreaLightSource \"{ty}\" is not supported (only diffuse)"))
                    );
                }
                let l = self.emission(&p, "L", Rgb::ONE)?;
                let scale = p.float("scale", 1.0).map_err(|e| self.perr(e))?;
                let two_sided = p.bool("twosided", false).map_err(|e| self.perr(e))?;
                let power = p.float_opt("power").map_err(|e| self.perr(e))?;
                self.check_unused(&p, "AreaLightSource \"diffuse\"")?;
                if scale < 0.0 {
                    return Err(self.fail("AreaLightSource: scale must be >= 0"));
                }
                if let Some(w) = power
                    && !(w >= 0.0 && w.is_finite() && prism_core::color::luminance(l) > 0.0)
                {
                    return Err(self.fail("AreaLightSource: power must be >= 0 (and L visible)"));
                }
                let power = power.map(|w| w as f32);
                self.gs.area = Some(AreaLight { l: l * scale as f32, two_sided, power });
            }
            "LightSource" => {
                self.world_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.light(&ty, &p)?;
            }
            "Shape" => {
                self.world_only(d)?;
                let ty = self.arg_string(d)?;
                let p = self.params()?;
                self.shape(&ty, &p)?;
            }
            "ObjectBegin" => {
                self.world_only(d)?;
                let name = self.arg_string(d)?;
                if self.building.is_some() {
                    return Err(self.fail("ObjectBegin inside another ObjectBegin"));
                }
                self.stack.push((self.gs.clone(), "AttributeBegin"));
                self.building = Some((name, vec![]));
            }
            "ObjectEnd" => {
                self.world_only(d)?;
                let Some((name, objects)) = self.building.take() else {
                    return Err(self.fail("ObjectEnd without ObjectBegin"));
                };
                self.instances.insert(name, objects);
                match self.stack.pop() {
                    Some((gs, "AttributeBegin")) => self.gs = gs,
                    _ => return Err(self.fail("ObjectEnd does not match its ObjectBegin")),
                }
            }
            "ObjectInstance" => {
                self.world_only(d)?;
                let name = self.arg_string(d)?;
                if self.building.is_some() {
                    return Err(self.fail("ObjectInstance inside ObjectBegin"));
                }
                let xf = self.affine(self.gs.ctm)?;
                let protos = self
                    .instances
                    .get(&name)
                    .ok_or_else(|| self.fail(format!("ObjectInstance \"{name}\": no such object")))?;
                let placed: Vec<Object> =
                    protos.iter().map(|o| Object { transform: xf * o.transform, ..o.clone() }).collect();
                self.scene.objects.extend(placed);
            }

            // -- media
            "MakeNamedMedium" => {
                let name = self.arg_string(d)?;
                let p = self.params()?;
                self.named_medium(name, &p)?;
            }
            "MediumInterface" => {
                let mut names = vec![];
                while let Some(Token { tok: Tok::Str(_), .. }) = self.peek() {
                    names.push(self.arg_string(d)?);
                }
                let (inside, outside) = match &names[..] {
                    [one] => (one.clone(), one.clone()),
                    [a, b] => (a.clone(), b.clone()),
                    _ => return Err(self.fail("MediumInterface: expected one or two medium names")),
                };
                for n in [&inside, &outside] {
                    if !n.is_empty() && !self.media.contains_key(n) {
                        return Err(self.fail(format!("MediumInterface: no medium named \"{n}\"")));
                    }
                }
                self.gs.medium = (inside, outside);
            }
            "Attribute" => {
                return Err(self.fail("Attribute (default parameters) is not supported"));
            }
            "CameraMedium" | "Medium" => {
                // (pbrt-v4 has no such directives: the camera's medium comes from the
                // MediumInterface in force at `Camera`.)
                return Err(self.fail(format!("{d}: participating media are not supported")));
            }
            other => return Err(self.fail(format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    fn resolve(&self, f: &str) -> PathBuf {
        let p = Path::new(f);
        if p.is_absolute() { p.to_path_buf() } else { self.dir.join(p) }
    }

    /// The CTM as an affine map (pbrt allows projective matrices; shapes cannot use them).
    fn affine(&self, m: DMat4) -> Result<Affine3A> {
        let row = m.row(3);
        if (row - DVec4::W).abs().max_element() > 1e-9 {
            return Err(self.fail("the current transform is projective (its last row is not 0 0 0 1)"));
        }
        let a = Affine3A::from_mat4(m.as_mat4());
        let det = a.matrix3.determinant();
        if det.abs() <= 1e-12 || !det.is_finite() || !a.translation.is_finite() {
            return Err(self.fail("the current transform is singular or not finite"));
        }
        Ok(a)
    }

    // ---- options ------------------------------------------------------------------------

    fn camera_directive(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        // Shutter times only matter for motion blur, which is refused (ActiveTransform).
        p.ignore(&["shutteropen", "shutterclose"]);
        let kind = match ty {
            "perspective" => {
                let fov = p.float("fov", 90.0).map_err(pe)?;
                let lens_radius = p.float("lensradius", 0.0).map_err(pe)?;
                let focus = p.float("focaldistance", 1e6).map_err(pe)?;
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(self.fail(format!("Camera: fov {fov} degrees is not in (0, 180)")));
                }
                if !(lens_radius >= 0.0 && focus > 0.0) {
                    return Err(self.fail("Camera: need lensradius >= 0 and focaldistance > 0"));
                }
                CamKind::Perspective { fov, lens_radius, focus }
            }
            "orthographic" => {
                let lens = p.float("lensradius", 0.0).map_err(pe)?;
                if lens != 0.0 {
                    return Err(self.fail("Camera \"orthographic\": a lens radius is not supported"));
                }
                p.ignore(&["focaldistance"]);
                CamKind::Orthographic
            }
            other => {
                return Err(
                    self.fail(format!("Camera \"{other}\" is not supported (perspective, orthographic)"))
                );
            }
        };
        self.check_unused(p, &format!("Camera \"{ty}\""))?;
        self.named_coords.insert("camera".into(), self.gs.ctm.inverse());
        self.camera =
            Some(CameraDef { kind, camera_from_world: self.gs.ctm, file: self.loc.0, line: self.loc.1 });
        Ok(())
    }

    fn film(&mut self, ty: &str, p: &Params) -> Result<()> {
        if !matches!(ty, "rgb" | "gbuffer" | "spectral") {
            return Err(self.fail(format!("Film \"{ty}\" is not supported (rgb)")));
        }
        let pe = |e| self.perr(e);
        let (w, h) = (p.int("xresolution", 1280).map_err(pe)?, p.int("yresolution", 720).map_err(pe)?);
        let max = MAX_RESOLUTION as i64;
        if !(1..=max).contains(&w) || !(1..=max).contains(&h) {
            return Err(self.fail(format!(
                "Film: resolution {w}x{h} must be between 1 and {MAX_RESOLUTION} on each side"
            )));
        }
        // Output settings that do not change the picture.
        p.ignore(&["filename", "savefp16", "diagonal", "writefp16"]);
        if let Some(s) = p.string("sensor").map_err(pe)?
            && s != "cie1931"
        {
            return Err(self.fail(format!("Film: sensor \"{s}\" is not supported (cie1931)")));
        }
        if p.float("iso", 100.0).map_err(pe)? != 100.0 || p.float("whitebalance", 0.0).map_err(pe)? != 0.0 {
            return Err(self.fail("Film: iso and whitebalance are not supported"));
        }
        self.check_unused(p, &format!("Film \"{ty}\""))?;
        self.resolution = (w as u32, h as u32);
        Ok(())
    }

    fn sampler(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        let known = [
            "halton",
            "independent",
            "pmj02bn",
            "paddedsobol",
            "sobol",
            "stratified",
            "zsobol",
            "lowdiscrepancy",
            "02sequence",
            "maxmindist",
            "random",
        ];
        if !known.contains(&ty) {
            return Err(self.fail(format!("Sampler \"{ty}\" is not known")));
        }
        // The sample pattern changes the noise, not the image it converges to.
        p.ignore(&["seed", "randomization", "jitter", "dimensions"]);
        let spp = if ty == "stratified" {
            p.int("xsamples", 4).map_err(pe)? * p.int("ysamples", 4).map_err(pe)?
        } else {
            p.int("pixelsamples", 16).map_err(pe)?
        };
        self.check_unused(p, &format!("Sampler \"{ty}\""))?;
        self.scene.settings.sampler = Some(match ty {
            "independent" | "random" => SceneSampler::Independent,
            "stratified" | "maxmindist" => SceneSampler::Stratified,
            "halton" => SceneSampler::Halton,
            _ => SceneSampler::Sobol,
        });
        if !(1..=1 << 24).contains(&spp) {
            return Err(self.fail(format!("Sampler: {spp} samples per pixel is not in 1..=16777216")));
        }
        self.scene.settings.spp = spp as u32;
        Ok(())
    }

    fn integrator(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        let global = [
            "path",
            "volpath",
            "bdpt",
            "mlt",
            "sppm",
            "simplepath",
            "simplevolpath",
            "lightpath",
            "randomwalk",
        ];
        if !global.contains(&ty) {
            return Err(self.fail(format!("Integrator \"{ty}\" is not supported (path, volpath, bdpt, ...)")));
        }
        let depth = p.int("maxdepth", 5).map_err(pe)?;
        if !(0..=100_000).contains(&depth) {
            return Err(self.fail(format!("Integrator: maxdepth {depth} is not in 0..=100000")));
        }
        if p.bool("regularize", false).map_err(pe)? {
            return Err(self.fail("Integrator: regularize is not supported"));
        }
        for flag in ["visualizestrategies", "visualizeweights"] {
            if p.bool(flag, false).map_err(pe)? {
                return Err(self.fail(format!("Integrator: {flag} is not supported")));
            }
        }
        // How lights are sampled, and the tuning of bdpt/mlt/sppm, change only the noise.
        p.ignore(&[
            "lightsampler",
            "samplelights",
            "samplebsdf",
            "seed",
            "mutationsperpixel",
            "largestepprobability",
            "sigma",
            "bootstrapsamples",
            "chains",
            "photonsperiteration",
            "iterations",
            "radius",
            "strategy",
        ]);
        if ty == "sppm" {
            let pe = |e| self.perr(e);
            let radius = p.float("radius", 1.0).map_err(pe)?;
            if !(radius.is_finite() && radius > 0.0) {
                return Err(
                    self.fail(format!("Integrator \"sppm\": radius {radius} must be a positive number"))
                );
            }
            let photons = p.int("photonsperiteration", -1).map_err(pe)?;
            if photons == 0 || !(-1..=1 << 32).contains(&photons) {
                return Err(self.fail(format!(
                    "Integrator \"sppm\": photonsperiteration {photons} is not -1 or in 1..=4294967296"
                )));
            }
            let iterations = p.int("iterations", -1).map_err(pe)?;
            let photons = (photons > 0).then_some(photons as u64);
            self.scene.settings.photon_radius = Some(radius as f32);
            self.scene.settings.photons = photons;
            if iterations > 0 && iterations <= 1 << 24 {
                self.scene.settings.spp = iterations as u32;
            }
        }
        self.check_unused(p, &format!("Integrator \"{ty}\""))?;
        // pbrt counts bounces (0: emitters only); Prism counts path segments (1: emitters only).
        self.scene.settings.max_depth = depth as u32 + 1;
        // Prism's path tracer solves what pbrt's path tracers solve, and its bidirectional path
        // tracer what pbrt's does. Photon mapping, Metropolis and light tracing converge to the
        // same image, which bidirectional path tracing renders too (the nearest kin: it finds
        // light through caustics and openings as they do); random walks to the path tracer.
        let (method, exact) = match ty {
            "path" | "volpath" | "simplepath" | "simplevolpath" => (SceneMethod::Path, true),
            "bdpt" => (SceneMethod::Bdpt, true),
            "sppm" => (SceneMethod::Sppm, true),
            "mlt" | "lightpath" => (SceneMethod::Bdpt, false),
            _ => (SceneMethod::Path, false),
        };
        self.scene.settings.integrator =
            Some(SceneIntegrator { method, fallback_from: (!exact).then(|| ty.to_string()) });

        Ok(())
    }

    fn pixel_filter(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        let radius = |d: f64| -> Result<f64> {
            let (x, y) = (p.float("xradius", d).map_err(pe)?, p.float("yradius", d).map_err(pe)?);
            if x != y {
                return Err(self.fail("PixelFilter: xradius and yradius must be equal"));
            }
            if !(x > 0.0 && x <= 16.0) {
                return Err(self.fail("PixelFilter: radius must be in (0, 16]"));
            }
            Ok(x)
        };
        let f = match ty {
            "box" => {
                if radius(0.5)? != 0.5 {
                    return Err(self.fail("PixelFilter \"box\": only radius 0.5 is supported"));
                }
                Filter::Box
            }
            "triangle" => Filter::Tent { radius: radius(2.0)? as f32 },
            "gaussian" => {
                let r = radius(1.5)?;
                let sigma = p.float("sigma", 0.5).map_err(pe)?;
                if sigma <= 0.0 {
                    return Err(self.fail("PixelFilter: sigma must be > 0"));
                }
                Filter::Gaussian { sigma: sigma as f32, radius: r as f32 }
            }
            other => {
                return Err(
                    self.fail(format!("PixelFilter \"{other}\" is not supported (box, triangle, gaussian)"))
                );
            }
        };
        self.check_unused(p, &format!("PixelFilter \"{ty}\""))?;
        self.scene.settings.filter = f;
        Ok(())
    }

    // ---- colours ------------------------------------------------------------------------

    /// A reflectance-like colour parameter: rgb, spectrum (pairs), float, or a texture.
    fn color(&self, p: &Params, name: &str, default: Rgb) -> Result<ColorSource> {
        let Some(param) = p.get(name) else { return Ok(ColorSource::constant(default)) };
        let c = match param.ty.as_str() {
            "rgb" | "color" => ColorSource::constant(self.rgb3(param)?),
            "float" => match param.nums() {
                Some(&[v]) if v >= 0.0 => ColorSource::constant(Rgb::splat(v as f32)),
                _ => return Err(self.param_fail(param, "expected one number >= 0")),
            },
            "spectrum" => {
                let s = self.spectrum_curve(param, false)?;
                ColorSource::constant(spectrum::reflectance_to_rgb(|l| s.eval(l)).clamp(Rgb::ZERO, Rgb::ONE))
            }
            "texture" => {
                let Some([t]) = param.strs() else {
                    return Err(self.param_fail(param, "expected a texture name"));
                };
                match self.textures.get(t) {
                    Some(TexDef::Color(c)) => *c,
                    Some(TexDef::Float(Ok(c))) if self.float_texture => *c,
                    Some(TexDef::Float(Err(e))) if self.float_texture => {
                        return Err(
                            self.param_fail(param, format!("float texture \"{t}\" could not be read: {e}"))
                        );
                    }
                    Some(TexDef::Float(_)) => {
                        return Err(self.param_fail(param, format!("texture \"{t}\" is a float texture")));
                    }
                    None => return Err(self.param_fail(param, format!("no texture \"{t}\""))),
                }
            }
            "blackbody" => return Err(self.param_fail(param, "a blackbody is not a reflectance")),
            _ => return Err(self.param_fail(param, "expected rgb, spectrum or texture")),
        };
        Ok(c)
    }

    fn rgb3(&self, param: &Param) -> Result<Rgb> {
        match param.nums() {
            Some(&[r, g, b]) if r >= 0.0 && g >= 0.0 && b >= 0.0 => {
                Ok(Rgb::new(r as f32, g as f32, b as f32))
            }
            Some(&[_, _, _]) => Err(self.param_fail(param, "colour values must be >= 0")),
            _ => Err(self.param_fail(param, "expected 3 numbers")),
        }
    }

    /// A `"spectrum"` parameter given as wavelength-value pairs.
    fn spectrum_curve(&self, param: &Param, hold: bool) -> Result<Piecewise> {
        match &param.vals {
            Vals::Nums(v) if v.len() >= 2 && v.len() % 2 == 0 => {
                let pts: Vec<(f64, f64)> = v.chunks(2).map(|c| (c[0], c[1])).collect();
                Piecewise::new(pts, hold).ok_or_else(|| self.param_fail(param, "wavelengths must increase"))
            }
            Vals::Nums(_) => Err(self.param_fail(param, "expected wavelength-value pairs")),
            Vals::Strs(s) => Err(self.param_fail(
                param,
                format!(
                    "named or file spectrum {:?} is not supported here",
                    s.first().cloned().unwrap_or_default()
                ),
            )),
            Vals::Bools(_) => Err(self.param_fail(param, "expected numbers")),
        }
    }

    /// An emitted radiance or intensity: rgb as given; spectra and blackbodies normalised to
    /// luminance 1, as pbrt-v4 does for lights.
    fn emission(&self, p: &Params, name: &str, default: Rgb) -> Result<Rgb> {
        let Some(param) = p.get(name) else { return Ok(default) };
        match param.ty.as_str() {
            "rgb" | "color" => self.rgb3(param),
            "blackbody" => match param.nums() {
                Some(&[t, ..]) => spectrum::blackbody_rgb(t)
                    .ok_or_else(|| self.param_fail(param, "the temperature must be > 0")),
                _ => Err(self.param_fail(param, "expected a temperature in kelvin")),
            },
            "spectrum" => {
                if let Some([n]) = param.strs() {
                    // D65 is the white of linear sRGB.
                    return if n == "stdillum-D65" {
                        Ok(Rgb::ONE)
                    } else {
                        Err(self.param_fail(
                            param,
                            format!("named spectrum \"{n}\" is not supported (stdillum-D65)"),
                        ))
                    };
                }
                let s = self.spectrum_curve(param, false)?;
                spectrum::spectrum_to_rgb_unit_luminance(|l| s.eval(l))
                    .map(|c| c.max(Rgb::ZERO))
                    .ok_or_else(|| self.param_fail(param, "the spectrum has no visible light"))
            }
            _ => Err(self.param_fail(param, "expected rgb, spectrum or blackbody")),
        }
    }

    // ---- materials ----------------------------------------------------------------------

    fn define_material(&mut self, ty: &str, p: &Params, name: String) -> Result<MatRef> {
        let Some(mut m) = self.material(ty, p, name)? else { return Ok(MatRef::Interface) };
        m.normal_map = self.normal_map(p)?;
        self.check_unused(p, &format!("material \"{ty}\""))?;
        self.defs.push(MatDef { material: m, index: None });
        Ok(MatRef::Def(self.defs.len() - 1))
    }

    /// A shape's `alpha`: a float in [0, 1] or a float texture; `None` when opaque.
    fn shape_alpha(&self, p: &Params) -> Result<Option<Alpha>> {
        let Some(param) = p.get("alpha") else { return Ok(None) };
        let a = match (param.ty.as_str(), param.strs(), param.nums()) {
            ("float", _, Some(&[v])) if (0.0..=1.0).contains(&v) => Alpha { value: v as f32, texture: None },
            ("texture", Some([name]), _) => match self.textures.get(name) {
                Some(TexDef::Float(Ok(c))) => Alpha { value: c.value.x, texture: c.texture },
                Some(TexDef::Float(Err(e))) => {
                    return Err(
                        self.param_fail(param, format!("float texture \"{name}\" could not be read: {e}"))
                    );
                }
                Some(TexDef::Color(_)) => {
                    return Err(self.param_fail(param, format!("texture \"{name}\" is not a float texture")));
                }
                None => return Err(self.param_fail(param, format!("no texture \"{name}\""))),
            },
            _ => return Err(self.param_fail(param, "expected one float in [0, 1] or a float texture")),
        };
        Ok((a.texture.is_some() || a.value < 1.0).then_some(a))
    }

    /// A copy of `material` cut out by `alpha`, made once per pair.
    fn cut_out(&mut self, material: u32, alpha: Alpha) -> u32 {
        let key = (material, alpha.value.to_bits(), alpha.texture);
        if let Some(&i) = self.cut_outs.get(&key) {
            return i;
        }
        let m = Material { alpha: Some(alpha), ..self.scene.materials[material as usize].clone() };
        let i = self.scene.add_material(m);
        // A cut-out surface that bounds a medium bounds it still.
        let bounded: Vec<_> =
            self.scene.media.iter().filter(|m| m.inside == Some(material)).cloned().collect();
        for mut m in bounded {
            m.inside = Some(i);
            self.scene.media.push(m);
        }
        self.cut_outs.insert(key, i);
        i
    }

    /// A material's `displacement` (a float texture: a bump map) or `normalmap` (an image
    /// file of linear values); pbrt-v4 uses the displacement when both are given.
    fn normal_map(&mut self, p: &Params) -> Result<Option<NormalMap>> {
        let pe = |e| self.perr(e);
        if let Some(param) = p.get("displacement") {
            p.ignore(&["normalmap"]);
            return match (param.ty.as_str(), param.strs(), param.nums()) {
                // A constant displacement moves the surface without bending it.
                ("float", _, Some(&[v])) if v.is_finite() => Ok(None),
                ("texture", Some([name]), _) => {
                    match self.textures.get(name) {
                        Some(TexDef::Float(Ok(c))) => match c.texture {
                            Some(texture) => Ok(Some(NormalMap::Bump { texture, scale: c.value.x })),
                            None => Ok(None),
                        },
                        Some(TexDef::Float(Err(e))) => Err(self
                            .param_fail(param, format!("float texture \"{name}\" could not be read: {e}"))),
                        Some(TexDef::Color(_)) => {
                            Err(self.param_fail(param, format!("texture \"{name}\" is not a float texture")))
                        }
                        None => Err(self.param_fail(param, format!("no texture \"{name}\""))),
                    }
                }
                _ => Err(self.param_fail(param, "expected a float texture or one float")),
            };
        }
        let Some(f) = p.string("normalmap").map_err(pe)? else { return Ok(None) };
        let path = self.resolve(&f);
        // pbrt-v4 reads normal maps as linear values, 8-bit files included.
        let img = prism_core::image_io::read_image_raw(&path)
            .map_err(|e| self.fail(format!("normalmap \"{f}\": {e}")))?;
        self.scene.textures.push(Texture::image(path, Arc::new(img)));
        Ok(Some(NormalMap::Tangent { texture: self.scene.textures.len() as u32 - 1 }))
    }

    /// pbrt's microfacet alphas from `{prefix}roughness` / `uroughness` / `vroughness` and
    /// `remaproughness` (pbrt-v4 remaps by the square root).
    fn roughness(&self, p: &Params, prefix: &str) -> Result<Roughness> {
        let pe = |e| self.perr(e);
        let r = p.float_opt(&format!("{prefix}roughness")).map_err(pe)?;
        let u = p.float_opt(&format!("{prefix}uroughness")).map_err(pe)?.or(r).unwrap_or(0.0);
        let v = p.float_opt(&format!("{prefix}vroughness")).map_err(pe)?.or(r).unwrap_or(0.0);
        let remap = p.bool("remaproughness", true).map_err(pe)?;
        if !(u >= 0.0 && v >= 0.0 && u.is_finite() && v.is_finite()) {
            return Err(self.fail("roughness must be >= 0 (and finite)"));
        }
        let a = |x: f64| (if remap { x.sqrt() } else { x }) as f32;
        Ok(Roughness { ax: a(u), ay: a(v) })
    }

    /// The single alpha the classic approximations use: the mean of the two.
    fn alpha(&self, p: &Params) -> Result<f64> {
        let r = self.roughness(p, "")?;
        Ok(0.5 * (r.ax + r.ay) as f64)
    }

    /// A layered material's coat: `{prefix}eta` and roughness, thickness, albedo, g, maxdepth,
    /// nsamples with pbrt-v4's defaults.
    fn coat(&self, p: &Params, prefix: &str) -> Result<Coat> {
        let pe = |e| self.perr(e);
        let roughness = self.roughness(p, prefix)?;
        let eta = self.dielectric_eta(p, &format!("{prefix}eta"))? as f32;
        let albedo = self.color(p, "albedo", Rgb::ZERO)?;
        if albedo.texture.is_some() {
            return Err(self.fail("a textured albedo of a coat is not supported"));
        }
        let thickness = p.float("thickness", 0.01).map_err(pe)?;
        let g = p.float("g", 0.0).map_err(pe)?;
        let max_depth = p.int("maxdepth", 10).map_err(pe)?;
        let n_samples = p.int("nsamples", 1).map_err(pe)?;
        if !(thickness > 0.0 && thickness.is_finite()) {
            return Err(self.fail("thickness must be > 0"));
        }
        if !(-1.0 < g && g < 1.0) {
            return Err(self.fail("g must be in (-1, 1)"));
        }
        if !(1..=1000).contains(&max_depth) || !(1..=64).contains(&n_samples) {
            return Err(self.fail("maxdepth must be in 1..=1000 and nsamples in 1..=64"));
        }
        Ok(Coat {
            eta,
            roughness,
            thickness: thickness as f32,
            albedo: albedo.value,
            g: g as f32,
            max_depth: max_depth as u32,
            n_samples: n_samples as u32,
        })
    }

    fn material(&mut self, ty: &str, p: &Params, name: String) -> Result<Option<Material>> {
        p.ignore(&["type"]);
        let base = Material { name, specular: Rgb::ZERO, two_sided: true, ..Default::default() };
        let m = match ty {
            "diffuse" => Material { diffuse: self.color(p, "reflectance", Rgb::splat(0.5))?, ..base },
            "coateddiffuse" => {
                let diffuse = self.color(p, "reflectance", Rgb::splat(0.5))?;
                let alpha = self.alpha(p)?;
                let coat = self.coat(p, "")?;
                let f0 = ((coat.eta - 1.0) / (coat.eta + 1.0)).powi(2);
                // The classic fields approximate it for the renderers of local illumination.
                let classic = if alpha == 0.0 {
                    Material { diffuse, mirror: Rgb::splat(f0), ..base }
                } else {
                    Material { diffuse, specular: Rgb::splat(f0), shininess: phong_exponent(alpha), ..base }
                };
                Material { bxdf: Some(Bxdf::CoatedDiffuse(coat)), ..classic }
            }
            "coatedconductor" => {
                let coat = self.coat(p, "interface.")?;
                let roughness = self.roughness(p, "conductor.")?;
                let (eta, k) = self.conductor_eta_k(p, "conductor.")?;
                let f0 = spectrum::conductor_f0_rgb(eta, k);
                Material {
                    diffuse: ColorSource::constant(f0),
                    metallic: 1.0,
                    roughness: (0.5 * (roughness.ax + roughness.ay)).sqrt(),
                    bxdf: Some(Bxdf::CoatedConductor { coat, eta, k, roughness }),
                    ..base
                }
            }
            "conductor" => {
                let alpha = self.alpha(p)?;
                let roughness = self.roughness(p, "")?;
                let textured = p.get("reflectance").is_some_and(|r| r.ty == "texture");
                let (eta, k) = self.conductor_eta_k(p, "")?;
                let f0 = spectrum::conductor_f0_rgb(eta, k);
                let diffuse = if textured {
                    self.color(p, "reflectance", Rgb::ONE)?
                } else {
                    ColorSource::constant(f0)
                };
                let bxdf = (!textured).then_some(Bxdf::Conductor {
                    eta,
                    k,
                    roughness,
                    separable: false,
                    scale: Rgb::ONE,
                });
                Material { diffuse, metallic: 1.0, roughness: alpha.sqrt() as f32, bxdf, ..base }
            }
            "mix" => {
                let pe = |e| self.perr(e);
                let Some(param) = p.get("materials") else {
                    return Err(self.fail("mix: missing \"string materials\" (two material names)"));
                };
                let names = match param.strs() {
                    Some([a, b]) if param.ty == "string" => [a.clone(), b.clone()],
                    _ => return Err(self.param_fail(param, "expected two material names")),
                };
                let amount = match p.get("amount") {
                    Some(a) if a.ty == "texture" => {
                        return Err(self.param_fail(a, "a textured amount is not supported (give a float)"));
                    }
                    _ => p.float("amount", 0.5).map_err(pe)?,
                };
                if !(0.0..=1.0).contains(&amount) {
                    return Err(self.fail("mix: amount must be in [0, 1]"));
                }
                let mut idx = [0u32; 2];
                for (i, n) in names.iter().enumerate() {
                    let d = match self.named_materials.get(n) {
                        Some(MatRef::Def(d)) => *d,
                        Some(MatRef::Interface) => {
                            return Err(
                                self.fail(format!("mix: \"{n}\" is an interface, which cannot be mixed"))
                            );
                        }
                        None => return Err(self.fail(format!("mix: no material named \"{n}\""))),
                    };
                    idx[i] = self.def_index(d);
                }
                if idx.iter().any(|&i| self.scene.materials[i as usize].normal_map.is_some()) {
                    return Err(
                        self.fail("mix: a bump- or normal-mapped material inside a mix is not supported")
                    );
                }
                // The classic fields (for the renderers of local illumination): the likelier one's.
                let like = self.scene.materials[idx[(amount >= 0.5) as usize] as usize].clone();
                Material {
                    name: base.name.clone(),
                    bxdf: Some(Bxdf::Mix { a: idx[0], b: idx[1], amount: amount as f32 }),
                    ..like
                }
            }
            "thindielectric" => {
                let eta = self.dielectric_eta(p, "eta")?;
                Material {
                    diffuse: ColorSource::constant(Rgb::ZERO),
                    // (For the renderers of local illumination: a thin sheet leaves
                    // directions unchanged, as index 1 does.)
                    transparency: 1.0,
                    ior: 1.0,
                    bxdf: Some(Bxdf::ThinDielectric { eta: eta as f32 }),
                    ..base
                }
            }
            "diffusetransmission" => {
                let pe = |e| self.perr(e);
                let s = p.float("scale", 1.0).map_err(pe)? as f32;
                let r = self.color(p, "reflectance", Rgb::splat(0.25))?;
                let t = self.color(p, "transmittance", Rgb::splat(0.25))?;
                if t.texture.is_some() {
                    return Err(self.fail("diffusetransmission: a textured transmittance is not supported"));
                }
                if !(s >= 0.0 && s.is_finite()) {
                    return Err(self.fail("diffusetransmission: scale must be >= 0"));
                }
                let diffuse = ColorSource { value: r.value * s, ..r };
                Material { diffuse, bxdf: Some(Bxdf::DiffuseTransmission { t: t.value * s }), ..base }
            }
            "dielectric" => {
                // pbrt-v4 treats alpha below 1e-3 as smooth (EffectivelySmooth); above, a GGX
                // (Trowbridge-Reitz) rough dielectric, Prism's `transmission_roughness` = sqrt(alpha).
                let alpha = self.alpha(p)?;
                let ior = self.dielectric_eta(p, "eta")?;
                Material {
                    diffuse: ColorSource::constant(Rgb::ZERO),
                    transparency: 1.0,
                    ior: ior as f32,
                    transmission_roughness: if alpha < 1e-3 { 0.0 } else { alpha.sqrt().min(1.0) as f32 },
                    ..base
                }
            }
            "interface" => {
                p.ignore_all();
                return Ok(None);
            }
            other => {
                return Err(self.fail(format!(
                    "material \"{other}\" is not supported (diffuse, coateddiffuse, coatedconductor, conductor, dielectric, thindielectric, diffusetransmission, mix, interface)"
                )));
            }
        };
        Ok(Some(m))
    }

    /// `eta` of a dielectric: a float, or a spectrum (named glass or pairs; dispersion is
    /// ignored: the value at 550 nm).
    fn dielectric_eta(&self, p: &Params, name: &str) -> Result<f64> {
        let Some(param) = p.get(name) else { return Ok(1.5) };
        let eta = match (param.ty.as_str(), &param.vals) {
            ("float", Vals::Nums(v)) if v.len() == 1 => v[0],
            ("spectrum", Vals::Strs(s)) if s.len() == 1 => glass_ior(&s[0]).ok_or_else(|| {
                self.param_fail(param, format!("named spectrum \"{}\" is not a known glass", s[0]))
            })?,
            ("spectrum", Vals::Nums(_)) => self.spectrum_curve(param, true)?.eval(550.0),
            _ => return Err(self.param_fail(param, "expected a float or a spectrum")),
        };
        if !(eta > 0.0 && eta.is_finite()) {
            return Err(self.param_fail(param, "the index of refraction must be > 0"));
        }
        Ok(eta)
    }

    /// A conductor's complex index of refraction per channel from `{prefix}eta` and
    /// `{prefix}k` (floats, rgb, named `metal-<X>` spectra, or wavelength-value pairs) or,
    /// as pbrt-v4 does it, from a `reflectance` r: eta 1 and k = 2 sqrt(r) / sqrt(1 - r).
    fn conductor_eta_k(&self, p: &Params, prefix: &str) -> Result<(Rgb, Rgb)> {
        let (eta_name, k_name) = (format!("{prefix}eta"), format!("{prefix}k"));
        if p.has("reflectance") {
            if p.has(&eta_name) || p.has(&k_name) {
                return Err(self.fail("conductor: give either reflectance or eta and k, not both"));
            }
            let r = self.color(p, "reflectance", Rgb::ONE)?.value.clamp(Rgb::ZERO, Rgb::splat(0.9999));
            let k = Rgb::new(r.x.sqrt(), r.y.sqrt(), r.z.sqrt()) * 2.0
                / Rgb::new((1.0 - r.x).sqrt(), (1.0 - r.y).sqrt(), (1.0 - r.z).sqrt());
            return Ok((Rgb::ONE, k));
        }
        let read = |name: &str, which: &str| -> Result<Rgb> {
            let Some(param) = p.get(name) else {
                let (eta, k) = spectrum::metal_eta_k("Cu").expect("copper is in the table");
                return Ok(if which == "eta" { eta } else { k });
            };
            Ok(match (param.ty.as_str(), &param.vals) {
                ("float", Vals::Nums(v)) if v.len() == 1 => Rgb::splat(v[0] as f32),
                ("rgb", Vals::Nums(_)) => self.rgb3(param)?,
                ("spectrum", Vals::Strs(s)) if s.len() == 1 => {
                    let metal = s[0]
                        .strip_prefix("metal-")
                        .and_then(|m| m.strip_suffix(&format!("-{which}")))
                        .and_then(spectrum::metal_eta_k)
                        .ok_or_else(|| {
                            self.param_fail(param, format!("\"{}\" is not a known metal spectrum", s[0]))
                        })?;
                    if which == "eta" { metal.0 } else { metal.1 }
                }
                ("spectrum", Vals::Nums(_)) => {
                    let c = self.spectrum_curve(param, true)?;
                    spectrum::reflectance_to_rgb(|l| c.eval(l))
                }
                _ => return Err(self.param_fail(param, "expected a float, rgb or spectrum")),
            })
        };
        let (eta, k) = (read(&eta_name, "eta")?, read(&k_name, "k")?);
        if !(eta.is_finite() && k.is_finite() && eta.min_element() > 0.0 && k.min_element() >= 0.0) {
            return Err(self.fail("conductor: eta must be > 0 and k >= 0"));
        }
        Ok((eta, k))
    }

    fn texture(&mut self, ty: &str, class: &str, p: &Params) -> Result<TexDef> {
        if ty == "float" {
            self.float_texture = true;
            let read = self.texture_body(class, p).map_err(|e| e.to_string());
            self.float_texture = false;
            p.ignore_all();
            return Ok(TexDef::Float(read));
        }
        if ty != "spectrum" && ty != "color" {
            return Err(self.fail(format!("Texture: type \"{ty}\" (spectrum or float)")));
        }
        Ok(TexDef::Color(self.texture_body(class, p)?))
    }

    /// A texture of class `class`, as a colour source.
    fn texture_body(&mut self, class: &str, p: &Params) -> Result<ColorSource> {
        let pe = |e| self.perr(e);
        let check_mapping = |p: &Params| -> Result<(f64, f64)> {
            if let Some(m) = p.string("mapping").map_err(pe)?
                && m != "uv"
            {
                return Err(self.fail(format!("Texture: mapping \"{m}\" is not supported (uv)")));
            }
            let (u, v) = (p.float("uscale", 1.0).map_err(pe)?, p.float("vscale", 1.0).map_err(pe)?);
            let (du, dv) = (p.float("udelta", 0.0).map_err(pe)?, p.float("vdelta", 0.0).map_err(pe)?);
            if du != 0.0 || dv != 0.0 {
                return Err(self.fail("Texture: udelta and vdelta are not supported"));
            }
            Ok((u, v))
        };
        let t = match class {
            "imagemap" => {
                let (u, v) = check_mapping(p)?;
                if u != 1.0 || v != 1.0 {
                    return Err(self.fail("Texture \"imagemap\": uscale and vscale are not supported"));
                }
                let f = p
                    .string("filename")
                    .map_err(pe)?
                    .ok_or_else(|| self.fail("imagemap: missing \"string filename\""))?;
                let path = self.resolve(&f);
                let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
                let eight_bit = matches!(ext.as_str(), "png" | "jpg" | "jpeg" | "tga" | "bmp");
                // pbrt-v4: 8-bit files are sRGB unless `encoding` says "linear" or "gamma G";
                // float files are linear whatever it says.
                let gamma = match p.string("encoding").map_err(pe)?.as_deref() {
                    None | Some("sRGB") => None,
                    Some("linear") => Some(1.0),
                    Some(e) => match e.strip_prefix("gamma ").and_then(|g| g.trim().parse::<f32>().ok()) {
                        Some(g) if g > 0.0 && g.is_finite() => Some(g),
                        _ => {
                            return Err(self.fail(format!(
                                "imagemap: encoding \"{e}\" is not sRGB, linear or gamma G (G > 0)"
                            )));
                        }
                    },
                };
                if let Some(w) = p.string("wrap").map_err(pe)?
                    && w != "repeat"
                {
                    return Err(self.fail(format!("imagemap: wrap \"{w}\" is not supported (repeat)")));
                }
                let invert = p.bool("invert", false).map_err(pe)?;
                let scale = p.float("scale", 1.0).map_err(pe)? as f32;
                if !scale.is_finite() {
                    return Err(self.fail("imagemap: scale must be finite"));
                }
                // The lookup filter changes the sharpness only.
                p.ignore(&["filter", "maxanisotropy"]);
                let read = match gamma {
                    Some(_) if eight_bit => prism_core::image_io::read_image_raw(&path),
                    _ => prism_core::image_io::read_image(&path),
                };
                let mut img = read.map_err(|e| self.fail(format!("imagemap \"{f}\": {e}")))?;
                // As pbrt-v4 looks a texel up: decode, scale, then invert, clamped at zero.
                for px in &mut img.pixels {
                    let mut c = *px;
                    if let Some(g) = gamma.filter(|_| eight_bit) {
                        c = Rgb::new(c.x.powf(g), c.y.powf(g), c.z.powf(g));
                    }
                    c *= scale;
                    if invert {
                        c = Rgb::ONE - c;
                    }
                    *px = c.max(Rgb::ZERO);
                }
                self.scene.textures.push(Texture::image(path, Arc::new(img)));
                let i = self.scene.textures.len() as u32 - 1;
                ColorSource { value: Rgb::ONE, texture: Some(i) }
            }
            "checkerboard" => {
                let (u, v) = check_mapping(p)?;
                if u != v {
                    return Err(self.fail("checkerboard: uscale and vscale must be equal"));
                }
                if p.int("dimension", 2).map_err(pe)? != 2 {
                    return Err(self.fail("checkerboard: only dimension 2 is supported"));
                }
                let a = self.color(p, "tex1", Rgb::ONE)?;
                let b = self.color(p, "tex2", Rgb::ZERO)?;
                if a.texture.is_some() || b.texture.is_some() {
                    return Err(self.fail("checkerboard: textured tex1/tex2 are not supported"));
                }
                self.scene.textures.push(Texture::Checker { a: a.value, b: b.value, scale: u as f32 });
                ColorSource { value: Rgb::ONE, texture: Some(self.scene.textures.len() as u32 - 1) }
            }
            "constant" => {
                let c = self.color(p, "value", Rgb::ONE)?;
                ColorSource::constant(c.value)
            }
            "scale" => {
                let t = self.color(p, "tex", Rgb::ONE)?;
                let s = self.color(p, "scale", Rgb::ONE)?;
                if s.texture.is_some() {
                    return Err(self.fail("Texture \"scale\": a textured scale is not supported"));
                }
                ColorSource { value: t.value * s.value, texture: t.texture }
            }
            other => {
                return Err(self.fail(format!(
                    "Texture \"{other}\" is not supported (imagemap, checkerboard, constant, scale)"
                )));
            }
        };
        self.check_unused(p, &format!("Texture \"{class}\""))?;
        Ok(t)
    }

    /// The scene material for the shapes being defined now (with the area light, if any).
    /// The scene's index of the material defined as `defs[d]`, entering it on first use.
    fn def_index(&mut self, d: usize) -> u32 {
        if let Some(i) = self.defs[d].index {
            return i;
        }
        let i = self.scene.add_material(self.defs[d].material.clone());
        self.defs[d].index = Some(i);
        i
    }

    fn current_material(&mut self) -> Option<u32> {
        let MatRef::Def(d) = self.gs.material else { return None };
        match self.gs.area {
            Some(a) if a.l.max_element() > 0.0 => {
                if matches!(self.defs[d].material.bxdf, Some(Bxdf::Mix { .. })) {
                    // (Checked in `shape`: an emitting mix is refused there.)
                    return Some(self.def_index(d));
                }
                let key = (d, a.l.to_array().map(f32::to_bits), a.two_sided);
                if let Some(&i) = self.emissive.get(&key) {
                    return Some(i);
                }
                let m = Material { emission: a.l, two_sided: a.two_sided, ..self.defs[d].material.clone() };
                let i = self.scene.add_material(m);
                self.emissive.insert(key, i);
                Some(i)
            }
            _ => Some(self.def_index(d)),
        }
    }

    // ---- lights -------------------------------------------------------------------------

    fn light(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        if self.building.is_some() {
            return Err(self.fail("LightSource inside ObjectBegin is not supported"));
        }
        match ty {
            "point" | "spot" if p.has("illuminance") => {
                return Err(self
                    .fail(format!("LightSource \"{ty}\": illuminance is for distant and infinite lights")));
            }
            "distant" | "infinite" if p.has("power") => {
                return Err(self.fail(format!("LightSource \"{ty}\": power is for point and spot lights")));
            }
            _ => {}
        }
        let scale = p.float("scale", 1.0).map_err(pe)? as f32;
        // pbrt-v4's photometric settings: `power` of a point or spot light and `illuminance`
        // of a distant light over the solid angle it spreads into (4 pi; a spot's
        // 2 pi (1 - (cos_start + cos_end) / 2)), in units of the light's spectrum normalised to
        // luminance one. pbrt-v4 normalises only the illuminant of an RGB value, not the RGB
        // itself ("we currently don't", its source says), so neither does Prism: `emission`
        // already gives spectra unit luminance and RGB values stay as given.
        let photometric = |c: Rgb, value: Option<f64>, k_e: f32| -> Result<Rgb> {
            let Some(v) = value else { return Ok(c) };
            if !(v >= 0.0 && v.is_finite()) {
                return Err(self.fail(format!("LightSource \"{ty}\": power and illuminance must be >= 0")));
            }
            Ok(c * (v as f32 / k_e))
        };
        let power = p.float_opt("power").map_err(pe)?;
        let xf = self.affine(self.gs.ctm)?;
        let point = |v: [f64; 3]| xf.transform_point3(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
        let vector = |v: [f64; 3]| xf.transform_vector3(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
        // Goniometric and projection lights sit at their frame's origin (no `from`).
        let from = if matches!(ty, "goniometric" | "projection") {
            [0.0; 3]
        } else {
            p.vec3("from", &["point3"], [0.0; 3]).map_err(pe)?
        };
        let light = match ty {
            "point" => {
                let i = photometric(self.emission(p, "I", Rgb::ONE)?, power, 4.0 * std::f32::consts::PI)?;
                Some(Light::Point { position: point(from), intensity: i * scale })
            }
            "spot" => {
                let to = p.vec3("to", &["point3"], [0.0, 0.0, 1.0]).map_err(pe)?;
                let cone = p.float("coneangle", 30.0).map_err(pe)?;
                let delta = p.float("conedelta", 5.0).map_err(pe)?;
                let (c0, c1) = ((cone - delta).max(0.0).to_radians().cos(), cone.to_radians().cos());
                let k_e = std::f32::consts::TAU * (1.0 - 0.5 * (c0 + c1)) as f32;
                let intensity = photometric(self.emission(p, "I", Rgb::ONE)?, power, k_e)? * scale;
                let dir = vector([to[0] - from[0], to[1] - from[1], to[2] - from[2]])
                    .try_normalize()
                    .ok_or_else(|| self.fail("LightSource \"spot\": from equals to"))?;
                if !(cone > 0.0 && cone <= 180.0 && delta >= 0.0) {
                    return Err(
                        self.fail("LightSource \"spot\": need 0 < coneangle <= 180 and conedelta >= 0")
                    );
                }
                let inner = (cone - delta).max(0.0).to_radians() as f32;
                Some(Light::Spot {
                    position: point(from),
                    direction: dir,
                    intensity,
                    inner,
                    outer: cone.to_radians() as f32,
                })
            }
            "distant" => {
                let to = p.vec3("to", &["point3"], [0.0, 0.0, 1.0]).map_err(pe)?;
                let e = p.float_opt("illuminance").map_err(pe)?;
                let irradiance = photometric(self.emission(p, "L", Rgb::ONE)?, e, 1.0)? * scale;
                let direction = vector([to[0] - from[0], to[1] - from[1], to[2] - from[2]])
                    .try_normalize()
                    .ok_or_else(|| self.fail("LightSource \"distant\": from equals to"))?;
                Some(Light::Directional { direction, irradiance })
            }
            "infinite" => {
                if p.has("portal") {
                    return Err(self.fail("LightSource \"infinite\": portals are not supported"));
                }
                match p.string("filename").map_err(pe)? {
                    None => {
                        if p.has("illuminance") {
                            return Err(self.fail("LightSource \"infinite\": illuminance needs an image map"));
                        }
                        let l = self.emission(p, "L", Rgb::ONE)? * scale;
                        self.scene.settings.background += l;
                    }
                    Some(f) => self.environment_map(p, &f, scale, xf)?,
                }
                None
            }
            "goniometric" | "projection" => {
                let f = p
                    .string("filename")
                    .map_err(pe)?
                    .ok_or_else(|| self.fail(format!("LightSource \"{ty}\": needs a filename (an image)")))?;
                let path = self.resolve(&f);
                let img = prism_core::image_io::read_image(&path)
                    .map_err(|e| self.fail(format!("LightSource \"{ty}\": {e}")))?;
                let frame = glam::Mat3::from(xf.matrix3);
                let profile = if ty == "goniometric" {
                    LightProfile::goniometric(&img, frame)
                } else {
                    let fov = p.float("fov", 90.0).map_err(pe)? as f32;
                    LightProfile::projection(&img, fov, frame, Convention::Pbrt)
                }
                .map_err(|e| self.fail(format!("LightSource \"{ty}\" \"{f}\": {e}")))?;
                let i = if ty == "goniometric" { self.emission(p, "I", Rgb::ONE)? } else { Rgb::ONE };
                let intensity = photometric(i, power, profile.power())? * scale;
                Some(Light::Profiled { position: point([0.0; 3]), intensity, profile: Arc::new(profile) })
            }
            other => {
                return Err(self.fail(format!(
                    "LightSource \"{other}\" is not supported (point, spot, distant, infinite, goniometric, projection)"
                )));
            }
        };
        self.check_unused(p, &format!("LightSource \"{ty}\""))?;
        self.scene.lights.extend(light);
        Ok(())
    }

    /// An image infinite light: the map resampled into Prism's environment through the
    /// light's transform (see [`envmap`]), scaled by `scale`, or to `illuminance` lux on a
    /// surface facing the light's +z as pbrt-v4 defines it.
    fn environment_map(&mut self, p: &Params, f: &str, scale: f32, xf: Affine3A) -> Result<()> {
        let pe = |e| self.perr(e);
        if self.scene.settings.environment.is_some() {
            return Err(self.fail("LightSource \"infinite\": only one image map is supported"));
        }
        if p.has("L") {
            return Err(self.fail("LightSource \"infinite\": give either L or filename, not both"));
        }
        let path = self.resolve(f);
        let img = prism_core::image_io::read_image(&path)
            .map_err(|e| self.fail(format!("LightSource \"infinite\": {e}")))?;
        let layout = envmap::layout_of(&img)
            .map_err(|e| self.fail(format!("LightSource \"infinite\" \"{f}\": {e}")))?;
        let mut scale = scale;
        if let Some(e) = p.float_opt("illuminance").map_err(pe)? {
            let k = envmap::upper_illuminance(&img, layout);
            if !(e >= 0.0 && k > 0.0) {
                return Err(self.fail(
                    "LightSource \"infinite\": illuminance needs a map that lights the +z hemisphere",
                ));
            }
            scale *= (e / k) as f32;
        }
        let rows = img.height.clamp(64, 2048);
        let env = envmap::to_prism_environment(&img, layout, xf, rows);
        self.scene.settings.environment = Some((Arc::new(env), scale));
        Ok(())
    }

    // ---- media --------------------------------------------------------------------------

    /// `MakeNamedMedium`: `homogeneous` (`sigma_a`, `sigma_s` as rgb or spectra, `scale`, `g`),
    /// and `uniformgrid`, the same scaled by a grid of densities (`density`, `nx`, `ny`, `nz`,
    /// between `p0` and `p1` of the medium's space, the CTM here); the other kinds are
    /// refused by name.
    fn named_medium(&mut self, name: String, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        let ty = p
            .string("type")
            .map_err(pe)?
            .ok_or_else(|| self.fail("MakeNamedMedium: missing \"string type\""))?;
        if ty != "homogeneous" && ty != "uniformgrid" {
            p.ignore_all();
            return Err(self.fail(format!(
                "MakeNamedMedium \"{name}\": medium type \"{ty}\" is not supported (homogeneous, uniformgrid)"
            )));
        }
        let density = if ty == "uniformgrid" { Some(Arc::new(self.density_grid(&name, p)?)) } else { None };
        if p.has("preset") {
            return Err(
                self.fail("MakeNamedMedium: named presets are not supported (give sigma_a and sigma_s)")
            );
        }
        let coefficient = |n: &str, default: Rgb| -> Result<Rgb> {
            let Some(param) = p.get(n) else { return Ok(default) };
            match (param.ty.as_str(), &param.vals) {
                ("rgb", _) => self.rgb3(param),
                ("float", Vals::Nums(v)) if v.len() == 1 => Ok(Rgb::splat(v[0] as f32)),
                ("spectrum", Vals::Nums(_)) => {
                    let c = self.spectrum_curve(param, true)?;
                    Ok(spectrum::reflectance_to_rgb(|l| c.eval(l)))
                }
                _ => Err(self.param_fail(param, "expected rgb, float or spectrum")),
            }
        };
        let scale = p.float("scale", 1.0).map_err(pe)? as f32;
        let sigma_a = coefficient("sigma_a", Rgb::ONE)? * scale;
        let sigma_s = coefficient("sigma_s", Rgb::ONE)? * scale;
        let g = p.float("g", 0.0).map_err(pe)? as f32;
        let le = coefficient("Le", Rgb::ZERO)?;
        p.ignore(&["Lescale"]);
        if le.max_element() > 0.0 {
            return Err(self.fail("MakeNamedMedium: emissive media (Le) are not supported"));
        }
        self.check_unused(p, &format!("MakeNamedMedium \"{name}\""))?;
        let ok = |c: Rgb| c.is_finite() && c.min_element() >= 0.0;
        if !ok(sigma_a) || !ok(sigma_s) {
            return Err(self.fail("MakeNamedMedium: sigma_a and sigma_s must be finite and >= 0"));
        }
        if !(-1.0 < g && g < 1.0) {
            return Err(self.fail("MakeNamedMedium: g must be in (-1, 1)"));
        }
        self.media.insert(name, MediumDef { sigma_a, sigma_s, g, density });
        Ok(())
    }

    /// A `uniformgrid` medium's densities, placed by `p0`, `p1` and the CTM. Emission and
    /// temperature grids are refused.
    fn density_grid(&self, name: &str, p: &Params) -> Result<crate::DensityGrid> {
        let pe = |e| self.perr(e);
        let what = format!("MakeNamedMedium \"{name}\"");
        for refused in ["temperature", "temperaturecutoff", "temperaturescale"] {
            if p.has(refused) {
                return Err(self.fail(format!("{what}: \"{refused}\" (emissive grids) is not supported")));
            }
        }
        let mut dims = [0u32; 3];
        for (d, axis) in dims.iter_mut().zip(["nx", "ny", "nz"]) {
            let n = p.int(axis, 1).map_err(pe)?;
            if !(1..=4096).contains(&n) {
                return Err(self.fail(format!("{what}: {axis} {n} is not in 1..4096")));
            }
            *d = n as u32;
        }
        let values = p
            .nums("density", &["float"], 1)
            .map_err(pe)?
            .ok_or_else(|| self.fail(format!("{what}: a uniformgrid needs \"float density\"")))?;
        let values: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        let p0 = DVec3::from(p.vec3("p0", &["point3", "point"], [0.0; 3]).map_err(pe)?);
        let p1 = DVec3::from(p.vec3("p1", &["point3", "point"], [1.0; 3]).map_err(pe)?);
        if !(p1 - p0).min_element().is_finite() || (p1 - p0).min_element() <= 0.0 {
            return Err(self.fail(format!("{what}: p1 must exceed p0 in x, y and z")));
        }
        // Grid space from the medium's: the box p0..p1 onto the unit cube.
        let from_medium = DMat4::from_scale(1.0 / (p1 - p0)) * DMat4::from_translation(-p0);
        let to_grid = self.affine(from_medium * self.gs.ctm.inverse())?;
        crate::DensityGrid::new(dims, values, to_grid, crate::GridEdge::Zero)
            .map_err(|e| self.fail(format!("{what}: {e}")))
    }

    /// The material index for `material` bounding the medium `inside` (a name, "" for
    /// vacuum): a copy of it that Prism's path tracer knows as the boundary of that medium,
    /// made once per pair.
    fn bounding(&mut self, material: u32, inside: &str) -> u32 {
        let key = (material, inside.to_string());
        if let Some(&i) = self.interiors.get(&key) {
            return i;
        }
        let def = match inside {
            "" => MediumDef { sigma_a: Rgb::ZERO, sigma_s: Rgb::ZERO, g: 0.0, density: None },
            n => self.media[n].clone(),
        };
        let i = self.scene.add_bounding_material(material, def.sigma_a, def.sigma_s, def.g, def.density);
        self.interiors.insert(key, i);
        i
    }

    /// The index-matched pass-through material of pbrt's `interface` shapes.
    fn interface_material(&mut self) -> u32 {
        // (Cached under a key no real material has.)
        let key = (u32::MAX, String::new());
        if let Some(&i) = self.interiors.get(&key) {
            return i;
        }
        let m = Material {
            name: "interface".into(),
            diffuse: ColorSource::constant(Rgb::ZERO),
            transparency: 1.0,
            ior: 1.0,
            ..Default::default()
        };
        let i = self.scene.add_material(m);
        self.interiors.insert(key, i);
        i
    }

    // ---- shapes -------------------------------------------------------------------------

    fn shape(&mut self, ty: &str, p: &Params) -> Result<()> {
        let pe = |e| self.perr(e);
        let (inside, outside) = self.gs.medium.clone();
        let bounds_medium = inside != outside;
        if matches!(self.gs.material, MatRef::Interface) && !bounds_medium {
            // pbrt does not draw shapes with the interface material (they only bound media).
            p.ignore_all();
            return Ok(());
        }
        let alpha = self.shape_alpha(p)?;
        if alpha.is_some() && self.gs.area.is_some_and(|a| a.l.max_element() > 0.0) {
            // Light sampling would pick points in the holes.
            return Err(self.fail("Shape: alpha on an area light is not supported"));
        }
        if alpha.is_some_and(|a| a.texture.is_none() && a.value <= 0.0) {
            p.ignore_all(); // fully cut out: invisible
            return Ok(());
        }
        let emissive = self.gs.area.is_some_and(|a| a.l.max_element() > 0.0);
        let one_sided_emitter = self.gs.area.is_some_and(|a| !a.two_sided) && emissive;
        if emissive && self.building.is_some() {
            return Err(self.fail("area lights inside ObjectBegin are not supported"));
        }
        let xf = self.affine(self.gs.ctm)?;
        let (shape, transform) = match ty {
            "trianglemesh" => (Shape::Mesh(Arc::new(self.triangle_mesh(p, xf)?)), Affine3A::IDENTITY),
            "plymesh" => (Shape::Mesh(Arc::new(self.ply_mesh(p, xf)?)), Affine3A::IDENTITY),
            "bilinearmesh" => (Shape::Mesh(Arc::new(self.bilinear_mesh(p, xf)?)), Affine3A::IDENTITY),
            "sphere" | "disk" | "cylinder" => {
                if self.gs.reverse && one_sided_emitter {
                    return Err(self.fail(format!(
                        "Shape \"{ty}\": ReverseOrientation of a one-sided emitting {ty} is not supported"
                    )));
                }
                let radius = p.float("radius", 1.0).map_err(pe)?;
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(self.fail(format!("Shape \"{ty}\": radius must be > 0")));
                }
                if p.float("phimax", 360.0).map_err(pe)? != 360.0 {
                    return Err(
                        self.fail(format!("Shape \"{ty}\": partial shapes (phimax) are not supported"))
                    );
                }
                let r = radius as f32;
                match ty {
                    "sphere" => {
                        let (z0, z1) =
                            (p.float("zmin", -radius).map_err(pe)?, p.float("zmax", radius).map_err(pe)?);
                        if z0 > -radius || z1 < radius {
                            return Err(
                                self.fail("Shape \"sphere\": partial spheres (zmin, zmax) are not supported")
                            );
                        }
                        (Shape::Sphere { center: Vec3::ZERO, radius: r }, xf)
                    }
                    "disk" => {
                        let h = p.float("height", 0.0).map_err(pe)? as f32;
                        if p.float("innerradius", 0.0).map_err(pe)? != 0.0 {
                            return Err(self.fail("Shape \"disk\": innerradius is not supported"));
                        }
                        (Shape::Disc { center: Vec3::new(0.0, 0.0, h), normal: Vec3::Z, radius: r }, xf)
                    }
                    _ => {
                        let (z0, z1) =
                            (p.float("zmin", -1.0).map_err(pe)?, p.float("zmax", 1.0).map_err(pe)?);
                        let (y_min, y_max) = (z0.min(z1) as f32, z0.max(z1) as f32);
                        if y_min == y_max {
                            return Err(self.fail("Shape \"cylinder\": zmin equals zmax"));
                        }
                        // Prism's cylinder runs along y; pbrt's along z.
                        let to_z = Affine3A::from_rotation_x(std::f32::consts::FRAC_PI_2);
                        (Shape::Cylinder(Cylinder { radius: r, y_min, y_max, capped: false }), xf * to_z)
                    }
                }
            }
            other => {
                return Err(self.fail(format!(
                    "Shape \"{other}\" is not supported (trianglemesh, plymesh, bilinearmesh, sphere, disk, cylinder)"
                )));
            }
        };
        self.check_unused(p, &format!("Shape \"{ty}\""))?;
        if let (MatRef::Def(d), Some(a)) = (self.gs.material, self.gs.area)
            && a.l.max_element() > 0.0
            && matches!(self.defs[d].material.bxdf, Some(Bxdf::Mix { .. }))
        {
            return Err(self.fail("AreaLightSource: an emitting shape with a mix material is not supported"));
        }
        // An area light given by its power: this shape's radiance from its area.
        let area_light = self.gs.area;
        if let Some(a) = area_light
            && let Some(w) = a.power
        {
            let area = self.shape_area(&shape, transform, ty)?;
            let k_e = std::f32::consts::PI * area * if a.two_sided { 2.0 } else { 1.0 };
            self.gs.area = Some(AreaLight { l: a.l * (w / k_e), ..a });
        }
        // A surface that light crosses (an interface, glass) and whose sides hold different
        // media bounds the medium inside it; Prism tracks which medium a path is in by the
        // closed surfaces it crosses, as pbrt does by their MediumInterface.
        let chosen = self.current_material();
        self.gs.area = area_light;
        let material = match chosen {
            Some(m) if !bounds_medium || self.scene.materials[m as usize].transparency <= 0.0 => m,
            Some(m) => self.bounding(m, &inside),
            None => {
                let i = self.interface_material();
                self.bounding(i, &inside)
            }
        };
        let material = match alpha {
            Some(a) => self.cut_out(material, a),
            None => material,
        };
        if self.scene.materials[material as usize].normal_map.is_some() && !matches!(shape, Shape::Mesh(_)) {
            return Err(self.fail(format!(
                "Shape \"{ty}\": bump and normal maps are supported on triangle meshes only"
            )));
        }
        let shape = match shape {
            Shape::Mesh(m) => {
                let mut m = Arc::try_unwrap(m).unwrap_or_else(|a| (*a).clone());
                m.material_ids = vec![material; m.indices.len()];
                Shape::Mesh(Arc::new(m))
            }
            s => s,
        };
        let name = self.gs.material_name.clone().unwrap_or_else(|| ty.to_string());
        let o = Object { name, shape, material, transform, motion: Vec3::ZERO };
        match &mut self.building {
            Some((_, list)) => list.push(o),
            None => self.scene.objects.push(o),
        }
        Ok(())
    }

    /// The world-space area of a shape (for an area light's `power`): meshes are already in
    /// world space; analytic shapes scale by the square of their transform's uniform scale.
    fn shape_area(&self, shape: &Shape, xf: Affine3A, ty: &str) -> Result<f32> {
        let local = match shape {
            Shape::Mesh(m) => return Ok(m.area() as f32),
            Shape::Sphere { radius, .. } => 4.0 * std::f32::consts::PI * radius * radius,
            Shape::Disc { radius, .. } => std::f32::consts::PI * radius * radius,
            Shape::Cylinder(c) => std::f32::consts::TAU * c.radius * (c.y_max - c.y_min).abs(),
            _ => return Err(self.fail(format!("AreaLightSource: power on a {ty} is not supported"))),
        };
        let m = xf.matrix3;
        let (a, b, c) = (m.x_axis.length(), m.y_axis.length(), m.z_axis.length());
        if (a - b).abs() > 1e-4 * a || (a - c).abs() > 1e-4 * a {
            return Err(self.fail(format!(
                "AreaLightSource: power on a non-uniformly scaled {ty} is not supported (its area is not in closed form)"
            )));
        }
        Ok(local * a * a)
    }

    fn finish_mesh(&self, mut m: Mesh, xf: Affine3A) -> Result<Mesh> {
        orient(&mut m, self.gs.reverse);
        m.transform(&xf);
        m.validate("mesh").map_err(|e| self.fail(e))?;
        Ok(m)
    }

    fn vec3s(&self, p: &Params, name: &str, types: &[&str]) -> Result<Option<Vec<Vec3>>> {
        Ok(p.nums(name, types, 3)
            .map_err(|e| self.perr(e))?
            .map(|v| v.chunks(3).map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)).collect()))
    }

    fn uvs(&self, p: &Params, n: usize) -> Result<Vec<Vec2>> {
        let Some(uv) = p.nums("uv", &["point2", "float"], 2).map_err(|e| self.perr(e))? else {
            return Ok(vec![]);
        };
        let uv: Vec<Vec2> = uv.chunks(2).map(|c| Vec2::new(c[0] as f32, c[1] as f32)).collect();
        if uv.len() != n {
            return Err(self.fail(format!("\"point2 uv\": {} values for {n} vertices", uv.len())));
        }
        Ok(uv)
    }

    fn indices(&self, p: &Params, n_vertices: usize, per: usize) -> Result<Vec<u32>> {
        let idx = match p.ints("indices").map_err(|e| self.perr(e))? {
            Some(v) => v,
            None if n_vertices == per => (0..per as i64).collect(),
            None => return Err(self.fail("missing \"integer indices\"")),
        };
        if idx.len() % per != 0 {
            return Err(
                self.fail(format!("\"integer indices\": {} values is not a multiple of {per}", idx.len()))
            );
        }
        if let Some(&bad) = idx.iter().find(|&&i| i < 0 || i as usize >= n_vertices) {
            return Err(
                self.fail(format!("\"integer indices\": index {bad} out of range ({n_vertices} vertices)"))
            );
        }
        Ok(idx.into_iter().map(|i| i as u32).collect())
    }

    fn mesh_attributes(&self, p: &Params) -> Result<(Vec<Vec3>, Vec<Vec3>, Vec<Vec2>)> {
        let positions = self.vec3s(p, "P", &["point3"])?.ok_or_else(|| self.fail("missing \"point3 P\""))?;
        let normals = self.vec3s(p, "N", &["normal"])?.unwrap_or_default();
        if !normals.is_empty() && normals.len() != positions.len() {
            return Err(self.fail(format!(
                "\"normal N\": {} normals for {} vertices",
                normals.len(),
                positions.len()
            )));
        }
        let uvs = self.uvs(p, positions.len())?;
        // Tangents only orient anisotropic BSDFs (Prism has none); face indices only index
        // per-face textures (ptex), which Prism has not.
        p.ignore(&["S", "faceIndices"]);
        Ok((positions, normals, uvs))
    }

    fn triangle_mesh(&self, p: &Params, xf: Affine3A) -> Result<Mesh> {
        let (positions, normals, uvs) = self.mesh_attributes(p)?;
        let idx = self.indices(p, positions.len(), 3)?;
        let indices = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        self.finish_mesh(Mesh { positions, normals, uvs, indices, ..Default::default() }, xf)
    }

    fn bilinear_mesh(&self, p: &Params, xf: Affine3A) -> Result<Mesh> {
        let (mut positions, mut normals, mut uvs) = self.mesh_attributes(p)?;
        let idx = self.indices(p, positions.len(), 4)?;
        let mut indices = vec![];
        const N: u32 = 8;
        for q in idx.chunks(4) {
            let [a, b, c, d] = [q[0], q[1], q[2], q[3]].map(|i| i as usize);
            let (p00, p10, p01, p11) = (positions[a], positions[b], positions[c], positions[d]);
            let n = (p10 - p00).cross(p01 - p00);
            let size = (p10 - p00).length().max((p01 - p00).length()).max(1e-30);
            let planar = n.try_normalize().is_none_or(|n| n.dot(p11 - p00).abs() <= 1e-5 * size);
            if planar {
                indices.push([a as u32, b as u32, d as u32]);
                indices.push([a as u32, d as u32, c as u32]);
                continue;
            }
            // A curved patch: an N x N grid of its bilinear interpolation.
            let base = positions.len() as u32;
            let lerp4 = |v: [Vec3; 4], s: f32, t: f32| {
                (v[0] * (1.0 - s) + v[1] * s) * (1.0 - t) + (v[2] * (1.0 - s) + v[3] * s) * t
            };
            for j in 0..=N {
                for i in 0..=N {
                    let (s, t) = (i as f32 / N as f32, j as f32 / N as f32);
                    positions.push(lerp4([p00, p10, p01, p11], s, t));
                    if !normals.is_empty() {
                        let nn = [normals[a], normals[b], normals[c], normals[d]];
                        normals.push(lerp4(nn, s, t).normalize_or(Vec3::Z));
                    }
                    if !uvs.is_empty() {
                        let u = [uvs[a], uvs[b], uvs[c], uvs[d]].map(|v| v.extend(0.0));
                        uvs.push(lerp4(u, s, t).truncate());
                    }
                }
            }
            let at = |i: u32, j: u32| base + j * (N + 1) + i;
            for j in 0..N {
                for i in 0..N {
                    indices.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                    indices.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
                }
            }
        }
        self.finish_mesh(Mesh { positions, normals, uvs, indices, ..Default::default() }, xf)
    }

    fn ply_mesh(&mut self, p: &Params, xf: Affine3A) -> Result<Mesh> {
        let f = p
            .string("filename")
            .map_err(|e| self.perr(e))?
            .ok_or_else(|| self.fail("Shape \"plymesh\": missing \"string filename\""))?;
        if p.has("displacement") {
            return Err(self.fail("Shape \"plymesh\": displacement is not supported"));
        }
        p.ignore(&["edgelength"]); // only used with displacement
        let path = self.resolve(&f);
        let imported = crate::ply::load_ply(&path).map_err(|e| self.fail(format!("plymesh: {e}")))?;
        self.scene.warnings.extend(imported.warnings);
        let mut m = imported.mesh;
        m.colors.clear(); // pbrt does not use vertex colours
        m.material_ids.clear();
        self.finish_mesh(m, xf)
    }

    // ---- the end ------------------------------------------------------------------------

    fn finish(mut self) -> Result<Scene> {
        let (w, h) = self.resolution;
        let def = self.camera.take().unwrap_or(CameraDef {
            kind: CamKind::Perspective { fov: 90.0, lens_radius: 0.0, focus: 1e6 },
            camera_from_world: DMat4::IDENTITY,
            file: 0,
            line: 1,
        });
        let cam_err = |m: &str| self.err_at(def.file, def.line, format!("Camera: {m}"));
        let world_from_camera = def.camera_from_world.inverse();
        if !world_from_camera.is_finite() || def.camera_from_world.determinant().abs() < 1e-300 {
            return Err(cam_err("the camera transform is singular"));
        }
        // pbrt's camera looks down +z (x right, y up on the image); Prism's down -z.
        let m = world_from_camera * DMat4::from_scale(DVec3::new(1.0, 1.0, -1.0));
        if (m.row(3) - DVec4::W).abs().max_element() > 1e-9 {
            return Err(cam_err("the camera transform is projective"));
        }
        let to_world = Affine3A::from_mat4(m.as_mat4());
        let kind = match def.kind {
            CamKind::Perspective { fov, lens_radius, focus } => {
                let fov = fov.to_radians() as f32;
                if lens_radius > 0.0 {
                    CameraKind::ThinLens {
                        fov,
                        lens_radius: lens_radius as f32,
                        focus_distance: focus as f32,
                        aperture: Aperture::Disc,
                    }
                } else {
                    CameraKind::Pinhole { fov }
                }
            }
            // pbrt's default screen window spans [-1, 1] across the shorter side.
            CamKind::Orthographic => CameraKind::Orthographic { size: 2.0 },
        };
        self.scene.camera = Camera { kind, to_world, width: w, height: h, shutter: (0.0, 0.0) };
        Ok(self.scene)
    }
}

fn collect_vals(items: Vec<Token>) -> Option<Vals> {
    let first = items.first().map(|t| t.tok.clone());
    match first {
        None => Some(Vals::Nums(vec![])),
        Some(Tok::Num(_)) => items
            .into_iter()
            .map(|t| if let Tok::Num(x) = t.tok { Some(x) } else { None })
            .collect::<Option<Vec<_>>>()
            .map(Vals::Nums),
        Some(Tok::Str(_)) => items
            .into_iter()
            .map(|t| if let Tok::Str(s) = t.tok { Some(s) } else { None })
            .collect::<Option<Vec<_>>>()
            .map(Vals::Strs),
        Some(Tok::Word(_)) => items
            .into_iter()
            .map(|t| match t.tok {
                Tok::Word(w) if w == "true" => Some(true),
                Tok::Word(w) if w == "false" => Some(false),
                _ => None,
            })
            .collect::<Option<Vec<_>>>()
            .map(Vals::Bools),
        _ => None,
    }
}

/// pbrt's `LookAt`: the camera-from-world matrix of a camera at `eye` looking at `target`.
fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - eye).try_normalize()?;
    let right = up.try_normalize()?.cross(dir).try_normalize()?;
    let new_up = dir.cross(right);
    let world_from_camera =
        DMat4::from_cols(right.extend(0.0), new_up.extend(0.0), dir.extend(0.0), eye.extend(1.0));
    Some(world_from_camera.inverse())
}

/// A Phong exponent with about the lobe width of microfacet roughness `alpha`
/// (Walter et al. 2007: n = 2 / alpha^2 - 2).
fn phong_exponent(alpha: f64) -> f32 {
    (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 10_000.0) as f32
}

/// Index of refraction at the d line of pbrt-v4's named glasses.
fn glass_ior(name: &str) -> Option<f64> {
    Some(match name {
        "glass-BK7" => 1.5168,
        "glass-BAF10" => 1.6700,
        "glass-FK51A" => 1.4866,
        "glass-LASF9" => 1.8503,
        // pbrt-v4's F5, F10 and F11 are Schott's SF5, SF10 and SF11.
        "glass-F5" => 1.6727,
        "glass-F10" => 1.7283,
        "glass-F11" => 1.7847,
        _ => return None,
    })
}

/// Make a mesh's winding give pbrt's surface orientation (its front is where its area light
/// shines): with normals, each triangle faces its vertex normals (pbrt-v4 flips the normals for
/// `ReverseOrientation`); without, `ReverseOrientation` flips every triangle. (A transform
/// that changes handedness is handled by `Mesh::transform`, as pbrt flips those too.)
fn orient(m: &mut Mesh, reverse: bool) {
    if !m.normals.is_empty() {
        if reverse {
            for n in &mut m.normals {
                *n = -*n;
            }
        }
        for t in &mut m.indices {
            let [a, b, c] = t.map(|i| i as usize);
            let ng = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
            if ng.dot(m.normals[a] + m.normals[b] + m.normals[c]) < 0.0 {
                t.swap(1, 2);
            }
        }
    } else if reverse {
        for t in &mut m.indices {
            t.swap(1, 2);
        }
    }
}

#[cfg(test)]
mod rough_dielectric_tests {
    use super::*;

    fn material(decl: &str) -> Result<Material> {
        let s = parse_pbrt(&format!("WorldBegin\n{decl}\nShape \"sphere\""), Path::new("test.pbrt"))?;
        Ok(s.materials[s.objects[0].material as usize].clone())
    }

    /// pbrt-v4's rough `dielectric`: alpha = sqrt(roughness) with `remaproughness` (the
    /// default), the roughness itself without; the anisotropic pair is averaged; alpha below
    /// 1e-3 is smooth. Prism keeps sqrt(alpha) as `transmission_roughness`.
    #[test]
    fn rough_dielectric_roughness() {
        let close = |m: Material, r: f32| (m.transmission_roughness - r).abs() < 1e-6;
        let m = material("Material \"dielectric\" \"float eta\" 1.33 \"float roughness\" 0.01").unwrap();
        assert_eq!((m.transparency, m.ior), (1.0, 1.33));
        assert!(close(m, 0.1f32.sqrt()));
        let m = material("Material \"dielectric\" \"float roughness\" 0.04 \"bool remaproughness\" false")
            .unwrap();
        assert!(close(m, 0.2));
        let m = material(
            "Material \"dielectric\" \"float uroughness\" 0.02 \"float vroughness\" 0.06 \"bool remaproughness\" false",
        )
        .unwrap();
        assert!(close(m, 0.2));
        assert!(close(material("Material \"dielectric\"").unwrap(), 0.0));
        assert!(close(material("Material \"dielectric\" \"float roughness\" 1e-7").unwrap(), 0.0));
        let e = material("Material \"dielectric\" \"float roughness\" -0.5").unwrap_err().to_string();
        assert!(e.contains("roughness must be >= 0"), "{e}");
        let e = material("Material \"dielectric\" \"string roughness\" \"x\"").unwrap_err().to_string();
        assert!(e.contains("roughness"), "{e}");
    }
}
