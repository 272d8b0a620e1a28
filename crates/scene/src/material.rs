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
