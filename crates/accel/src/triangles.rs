//! A triangle soup as `Primitives`, with the watertight test: what ray casting on meshes uses.

use crate::query::Primitives;
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Mesh, Ray};

#[derive(Clone, Debug, Default)]
pub struct Triangles(pub Vec<Triangle>);

impl Triangles {
    /// The mesh's triangles in its own order (ids are mesh triangle indices).
    pub fn from_mesh(mesh: &Mesh) -> Self {
        Triangles((0..mesh.triangle_count()).map(|i| Triangle::from_array(mesh.triangle(i))).collect())
    }

    pub fn bounds(&self) -> Vec<Aabb> {
        self.0.iter().map(|t| Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])).collect()
    }
}

impl Primitives for Triangles {
    #[inline]
    fn count(&self) -> usize {
        self.0.len()
    }
    #[inline]
    fn bounds(&self, i: u32) -> Aabb {
        let t = &self.0[i as usize];
        Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
    }
    #[inline]
    fn intersect(&self, i: u32, ray: &Ray) -> Option<f32> {
        self.0[i as usize].intersect_watertight(&WatertightRay::new(ray)).map(|h| h.t)
    }
}
