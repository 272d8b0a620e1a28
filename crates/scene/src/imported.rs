//! What a mesh or scene file loader returns: geometry with its materials, before it is
//! placed in a [`crate::Scene`].

use crate::{Light, Material, Texture};
use prism_core::Mesh;

/// The contents of one OBJ, PLY or glTF file, in world space (node transforms applied).
///
/// `mesh.material_ids` index `materials`; material texture indices index `textures`.
/// Triangles keep the file's order (a polygon with n vertices becomes n-2 triangles
/// (v0, vk, vk+1)), so triangle indices match other tools that read the same file.
#[derive(Clone, Debug, Default)]
pub struct Imported {
    pub mesh: Mesh,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// What the loader repaired, one line each (see `mesh_repair`).
    pub warnings: Vec<String>,
}
