//! Surface materials as the scene describes them. Renderers turn these into BRDFs.

use prism_core::Rgb;

/// Where a colour comes from: a constant, or a texture (an index into `Scene::textures`)
/// multiplied by the constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorSource {
    pub value: Rgb,
    pub texture: Option<u32>,
}

impl ColorSource {
    pub const fn constant(value: Rgb) -> Self {
        ColorSource { value, texture: None }
    }
}

/// A material in the classic ray-tracing vocabulary (diffuse + Phong specular + mirror +
/// transparency, as Whitted and the notes' Figure 3 use it), extended with the glTF
/// metallic-roughness parameters so imported PBR materials keep their meaning.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Lambertian reflectance (OBJ `Kd`, glTF base colour for dielectrics).
    pub diffuse: ColorSource,
    /// Phong specular colour (OBJ `Ks`).
    pub specular: Rgb,
    /// Phong exponent (OBJ `Ns`).
    pub shininess: f32,
    /// Weight of perfect mirror reflection.
    pub mirror: Rgb,
    /// Weight of transmission (1 = clear glass).
    pub transparency: f32,
    /// Index of refraction of the inside.
    pub ior: f32,
    /// Absorption coefficient of the inside per unit length (Beer-Lambert): light crossing a
    /// distance d of the material keeps exp(-absorption * d) of each channel.
    pub absorption: Rgb,
    /// Emitted radiance, W/(m^2 sr) per channel.
    pub emission: Rgb,
    /// Microfacet roughness in [0, 1] (glTF), for glossy BRDFs.
    pub roughness: f32,
    /// Microfacet roughness of the transmitting boundary in [0, 1], on the same scale as
    /// `roughness` (GGX alpha = roughness^2): 0 is smooth glass, more is frosted glass (a GGX
    /// rough dielectric). Only matters when `transparency > 0`.
    pub transmission_roughness: f32,
    /// Metalness in [0, 1] (glTF).
    pub metallic: f32,
    /// Whether the back side is shaded like the front (false: the back is black, as Mitsuba).
    pub two_sided: bool,
    /// A physically based model as pbrt-v4 or Mitsuba 3 defines it. The path tracer uses it
    /// instead of the classic fields above; those still hold an approximation of it for the
    /// renderers of local illumination (raycast, Whitted, radiosity, the rasterizer).
    pub bxdf: Option<Bxdf>,
    /// Bump or normal mapping: the shading normal bent by a texture (on mesh triangles).
    pub normal_map: Option<NormalMap>,
    /// A cut-out: where the surface is there at all (leaves, fences). `None` is opaque.
    pub alpha: Option<Alpha>,
}

/// Opacity for cut-outs (pbrt-v4's shape `alpha`, Mitsuba 3's `mask`): `value` times the
/// first channel of `texture` (if any). Where it is 0 rays pass through the surface, where
/// it is 1 they hit it, and in between they hit it with that probability, decided by a hash
/// of the ray so that images do not depend on threads (pbrt-v4's stochastic alpha).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alpha {
    pub value: f32,
    pub texture: Option<u32>,
}

/// How a material bends its shading normal by a texture: the detail a mesh lacks, lit as if
/// it were there (the geometry, and so the silhouette and shadows, stay flat).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalMap {
    /// A tangent-space normal map (pbrt-v4's and Mitsuba 3's `normalmap`): a texel (r, g, b)
    /// of linear values in [0, 1] is the normal 2 (r, g, b) - 1 in the frame (s, n x s, n),
    /// where n is the shading normal and s the direction of increasing u (dp/du made
    /// perpendicular to n). `texture` indexes the scene's textures.
    Tangent { texture: u32 },
    /// A bump map (pbrt-v4's `displacement`, Mitsuba 3's `bumpmap`): the surface displaced
    /// along its shading normal by `scale` times the first channel of `texture`; the shading
    /// normal is that of the displaced surface, n' = dp'/du x dp'/dv with
    /// dp'/du = dp/du + n dh/du (and likewise in v), the derivatives of h taken over one texel.
    Bump { texture: u32, scale: f32 },
}

/// Microfacet roughness: GGX alpha along the surface's two tangent directions, already
/// remapped (pbrt's `remaproughness`) where the file asked for it. Below 1e-3 a surface is
/// smooth (a delta), as in pbrt-v4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roughness {
    pub ax: f32,
    pub ay: f32,
}

impl Roughness {
    pub const SMOOTH: Roughness = Roughness { ax: 0.0, ay: 0.0 };
}

/// The medium between a coat and its base (pbrt-v4's layered materials).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coat {
    /// The coat's index of refraction.
    pub eta: f32,
    pub roughness: Roughness,
    /// Thickness in mean free paths of the medium (pbrt default 0.01).
    pub thickness: f32,
    /// Single-scattering albedo of the medium (0: it only absorbs).
    pub albedo: Rgb,
    pub g: f32,
    /// Longest random walk between coat and base, and walks per evaluation.
    pub max_depth: u32,
    pub n_samples: u32,
}

/// Physically based scattering models a scene file can name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bxdf {
    /// A metal: complex index of refraction `eta + i k` per channel, smooth or GGX rough.
    /// `separable` picks Mitsuba's masking (G1 G1) over pbrt's height-correlated one;
    /// `scale` multiplies the reflectance (Mitsuba's `specular_reflectance`).
    Conductor {
        eta: Rgb,
        k: Rgb,
        roughness: Roughness,
        separable: bool,
        scale: Rgb,
    },
    /// pbrt-v4 `coateddiffuse`: a dielectric coat over a diffuse base of the material's
    /// `diffuse` reflectance.
    CoatedDiffuse(Coat),
    /// pbrt-v4 `coatedconductor`: a dielectric coat over a conductor.
    CoatedConductor {
        coat: Coat,
        eta: Rgb,
        k: Rgb,
        roughness: Roughness,
    },
    /// Mitsuba 3 `plastic` (`alpha` 0: a smooth interface) or `roughplastic` (isotropic GGX
    /// `alpha`): a dielectric interface of index `eta` (inside / outside) over a diffuse base
    /// of the material's `diffuse` reflectance. `specular` multiplies the interface's
    /// reflection (Mitsuba's `specular_reflectance`); `nonlinear` accounts for the colour
    /// shift of internal scattering. The renderer tabulates the rough interface once per
    /// (alpha, eta).
    /// pbrt-v4 `thindielectric`: a thin sheet of index `eta` that reflects with its
    /// internal bounces summed and transmits undeflected.
    ThinDielectric {
        eta: f32,
    },
    /// pbrt-v4 `mix`: at each surface point one of two materials (indices into the scene's
    /// materials), `b` with probability `amount`, chosen by a hash of the point and the
    /// incoming direction as pbrt-v4 does, so the picture converges to the blend.
    Mix {
        a: u32,
        b: u32,
        amount: f32,
    },
    /// pbrt-v4 `diffusetransmission`: Lambertian reflection of the material's `diffuse`
    /// reflectance and Lambertian transmission of `t` through to the other side.
    DiffuseTransmission {
        t: Rgb,
    },
    Plastic {
        eta: f32,
        alpha: f32,
        specular: Rgb,
        nonlinear: bool,
    },
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: String::new(),
            diffuse: ColorSource::constant(Rgb::splat(0.8)),
            specular: Rgb::ZERO,
            shininess: 32.0,
            mirror: Rgb::ZERO,
            transparency: 0.0,
            ior: 1.5,
            absorption: Rgb::ZERO,
            emission: Rgb::ZERO,
            roughness: 1.0,
            transmission_roughness: 0.0,
            metallic: 0.0,
            two_sided: true,
            bxdf: None,
            normal_map: None,
            alpha: None,
        }
    }
}

impl Material {
    pub fn diffuse(name: &str, rgb: Rgb) -> Self {
        Material { name: name.into(), diffuse: ColorSource::constant(rgb), ..Default::default() }
    }

    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}
