//! Repairs for what real mesh files get wrong, each with one warning line: scenes from public
//! collections carry non-finite normals, degenerate triangles and vertices no face uses, and
//! refusing them would refuse the scene over nothing that changes the picture.

use prism_core::Mesh;

/// Repair `mesh` in place and say what was found in `warnings`, naming `what` (the file):
/// - normals that are not finite (or of zero length) are recomputed from the geometry, all
///   of them, so that the mesh stays smooth;
/// - triangles with a repeated vertex or no area, and vertices no triangle uses, are
///   reported but kept: no ray can hit the first and nothing reads the second, and keeping
///   them keeps the file's numbering, by which other tools (Embree's hit files, the peers'
///   scripts) name triangles and vertices.
///
/// Positions that are not finite, and indices out of range, are left for
/// [`Mesh::validate`] to refuse.
pub fn repair(mesh: &mut Mesh, what: &str, warnings: &mut Vec<String>) {
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return;
    }
    let n = mesh.positions.len();
    let bad_normals = mesh.normals.iter().filter(|v| !v.is_finite() || v.length_squared() == 0.0).count();
    if mesh.indices.iter().any(|t| t.iter().any(|&v| v as usize >= n)) {
        return;
    }
    if bad_normals > 0 && mesh.normals.len() == n {
        warnings.push(format!(
            "{what}: {bad_normals} vertex normal(s) are not finite or have no length; the normals are recomputed from the geometry"
        ));
        mesh.compute_smooth_normals();
    }
    let degenerate = mesh
        .indices
        .iter()
        .filter(|&&[a, b, c]| {
            let [p, q, r] = [a, b, c].map(|i| mesh.positions[i as usize]);
            a == b || b == c || a == c || (q - p).cross(r - p).length_squared() == 0.0
        })
        .count();
    if degenerate > 0 {
        warnings.push(format!(
            "{what}: {degenerate} degenerate triangle(s) (a repeated vertex or no area), never hit"
        ));
    }
    let mut used = vec![false; n];
    for t in &mesh.indices {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let unused = used.iter().filter(|u| !**u).count();
    if unused > 0 {
        warnings.push(format!("{what}: {unused} vertex(es) that no triangle uses"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn bad_normals_are_recomputed_and_degenerate_triangles_and_unused_vertices_reported() {
        let mut m = prism_core::mesh::cube();
        m.compute_smooth_normals();
        let good = m.clone();
        m.normals[2] = Vec3::new(f32::NAN, 0.0, 1.0);
        let extra = m.positions.len() as u32;
        m.positions.push(Vec3::splat(9.0)); // unused
        m.normals.push(Vec3::Z);
        if !m.uvs.is_empty() {
            m.uvs.push(glam::Vec2::ZERO);
        }
        if !m.colors.is_empty() {
            m.colors.push(Vec3::ONE);
        }
        m.indices.push([0, 0, 1]); // repeated vertex
        m.indices.push([0, 1, 1]);
        m.indices.push([extra - 1, extra - 1, extra - 2]);
        let mut w = vec![];
        repair(&mut m, "m.ply", &mut w);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].contains("m.ply") && w[0].contains("1 vertex normal"), "{w:?}");
        assert!(w[1].contains("3 degenerate"), "{w:?}");
        assert!(w[2].contains("1 vertex"), "{w:?}");
        // The numbering is kept: the file's triangles and vertices, in order.
        assert_eq!(m.indices[..good.indices.len()], good.indices[..]);
        assert_eq!(m.positions[..good.positions.len()], good.positions[..]);
        assert!(m.normals.iter().all(|n| n.is_finite()));
        assert_eq!(m.normals[..good.normals.len()], good.normals[..]);
        m.validate("m").unwrap();
        // A clean mesh is left alone, without a word.
        let mut c = good.clone();
        repair(&mut c, "c", &mut w);
        assert_eq!((c, w.len()), (good, 3));
    }
}
