//! Scenes for Prism: the TOML scene format, loaders for OBJ/MTL, glTF 2.0 and PLY, mesh
//! writers, and the built-in scenes (`cornell`, `whitted`, ...).

pub mod density_grid;
pub mod error;
pub mod gltf_io;
pub mod imported;
pub mod light;
pub mod light_profile;
pub mod material;
pub mod mesh_io;
pub mod mesh_repair;
pub mod mitsuba_xml;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod texture;

pub use density_grid::{DensityGrid, GridEdge};
pub use error::{Result, SceneError};
pub use imported::Imported;
pub use light::Light;
pub use light_profile::LightProfile;
pub use material::{Alpha, Bxdf, Coat, ColorSource, Material, NormalMap, Roughness};
pub use texture::Texture;
pub mod builtin;
pub mod format;
pub mod scene;
pub mod tessellate;

pub use format::{load_scene_file, parse_scene};
pub use scene::{Medium, Object, RenderSettings, Scene, SceneIntegrator, SceneMethod, SceneSampler, Shape};
