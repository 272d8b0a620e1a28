//! Density grids of heterogeneous media (pbrt-v4's `uniformgrid`, Mitsuba 3's `gridvolume`).
//!
//! A grid scales a medium's coefficients point by point: sigma(x) = density(x) sigma. Its
//! samples sit at the centres of `dims` cells that tile the unit cube of grid space, and
//! the density between them is trilinear, as both pbrt-v4's `SampledGrid` and Mitsuba 3's
//! trilinear `gridvolume` interpolate. They differ at the border, in the half cell outside
//! the outermost samples: pbrt fades to zero there ([`GridEdge::Zero`]), Mitsuba holds the
//! edge value ([`GridEdge::Clamp`]). Outside the unit cube the density is zero in both.

use glam::{Affine3A, Vec3, Vec3A};

/// What the density does past the outermost samples, within the grid's box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridEdge {
    /// Samples outside the grid are zero (pbrt-v4).
    Zero,
    /// Samples outside the grid repeat the edge (Mitsuba 3's default `clamp` wrap mode).
    Clamp,
}

/// Densities on a regular grid, placed in the world by a transform.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityGrid {
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// `dims[0] * dims[1] * dims[2]` densities, x fastest, then y, then z.
    pub values: Vec<f32>,
    /// From world space to grid space, where the grid fills the unit cube.
    pub to_grid: Affine3A,
    pub edge: GridEdge,
    /// The largest density.
    pub max: f32,
}

impl DensityGrid {
    /// A grid of `values` (x fastest), checked: the count must match `dims`, every value be
    /// finite and >= 0, and `to_grid` invertible and finite. The error names what is wrong.
    pub fn new(dims: [u32; 3], values: Vec<f32>, to_grid: Affine3A, edge: GridEdge) -> Result<Self, String> {
        if dims.contains(&0) {
            return Err(format!("grid dimensions {dims:?} must be at least 1"));
        }
        let n = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d as usize));
        if n != Some(values.len()) {
            return Err(format!(
                "a {} x {} x {} grid needs {} values, not {}",
                dims[0],
                dims[1],
                dims[2],
                n.map_or_else(|| "too many".to_string(), |n| n.to_string()),
                values.len()
            ));
        }
        if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(format!("grid density {v} is not a finite value >= 0"));
        }
        let det = to_grid.matrix3.determinant();
        if !(det.is_finite() && det.abs() > 1e-30 && to_grid.translation.is_finite()) {
            return Err("the grid's transform is not invertible".into());
        }
        let max = values.iter().copied().fold(0.0, f32::max);
        Ok(DensityGrid { dims, values, to_grid, edge, max })
    }

    /// The sample at integer position (i, j, k), following the edge rule outside the grid.
    #[inline]
    pub fn sample(&self, i: i32, j: i32, k: i32) -> f32 {
        let [nx, ny, nz] = self.dims.map(|d| d as i32);
        let (i, j, k) = match self.edge {
            GridEdge::Clamp => (i.clamp(0, nx - 1), j.clamp(0, ny - 1), k.clamp(0, nz - 1)),
            GridEdge::Zero => {
                if i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz {
                    return 0.0;
                }
                (i, j, k)
            }
        };
        self.values[((k * ny + j) * nx + i) as usize]
    }

    /// The trilinear density in the cell whose lowest corner is sample `cell`, at weights
    /// `w` in [0, 1]^3 towards its highest corner.
    #[inline]
    pub fn in_cell(&self, cell: [i32; 3], w: Vec3) -> f32 {
        let [i, j, k] = cell;
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let row = |j: i32, k: i32| lerp(self.sample(i, j, k), self.sample(i + 1, j, k), w.x);
        let plane = |k: i32| lerp(row(j, k), row(j + 1, k), w.y);
        lerp(plane(k), plane(k + 1), w.z)
    }

    /// The density at point `p` of grid space (the grid fills the unit cube).
    pub fn at_grid(&self, p: Vec3A) -> f32 {
        if p.min_element() < 0.0 || p.max_element() > 1.0 {
            return 0.0;
        }
        let q = Vec3::from(p) * Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32)
            - Vec3::splat(0.5);
        let c = q.floor();
        self.in_cell([c.x as i32, c.y as i32, c.z as i32], q - c)
    }

    /// The density at world point `x`.
    pub fn at(&self, x: Vec3A) -> f32 {
        self.at_grid(self.to_grid.transform_point3a(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(edge: GridEdge) -> DensityGrid {
        // 2 x 1 x 1: 1 at x = 0.25, 3 at x = 0.75.
        DensityGrid::new([2, 1, 1], vec![1.0, 3.0], Affine3A::IDENTITY, edge).unwrap()
    }

    #[test]
    fn samples_sit_at_cell_centres_and_interpolate_linearly() {
        for edge in [GridEdge::Zero, GridEdge::Clamp] {
            let g = grid(edge);
            let at = |x: f32| g.at_grid(Vec3A::new(x, 0.5, 0.5));
            assert!((at(0.25) - 1.0).abs() < 1e-6);
            assert!((at(0.75) - 3.0).abs() < 1e-6);
            assert!((at(0.5) - 2.0).abs() < 1e-6);
            assert_eq!(at(1.5), 0.0, "outside the box");
        }
    }

    #[test]
    fn the_border_fades_in_pbrt_and_holds_in_mitsuba() {
        let at = |g: &DensityGrid, x: f32| g.at_grid(Vec3A::new(x, 0.5, 0.5));
        // At the box's face, halfway from the last sample (x = 0.75, 3) to the next one.
        assert!((at(&grid(GridEdge::Zero), 1.0) - 1.5).abs() < 1e-6);
        assert!((at(&grid(GridEdge::Clamp), 1.0) - 3.0).abs() < 1e-6);
        assert!((at(&grid(GridEdge::Zero), 0.875) - 2.25).abs() < 1e-6);
        // y and z have one sample: pbrt fades in them too, to half at the faces.
        assert!((grid(GridEdge::Zero).at_grid(Vec3A::new(0.25, 1.0, 0.5)) - 0.5).abs() < 1e-6);
        assert!((grid(GridEdge::Clamp).at_grid(Vec3A::new(0.25, 1.0, 0.5)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_grids_are_refused_by_what_is_wrong() {
        let e = DensityGrid::new([2, 2, 2], vec![1.0; 7], Affine3A::IDENTITY, GridEdge::Zero);
        assert!(e.unwrap_err().contains("needs 8 values, not 7"));
        let e = DensityGrid::new([1, 1, 1], vec![-1.0], Affine3A::IDENTITY, GridEdge::Zero);
        assert!(e.unwrap_err().contains("-1"));
        let e = DensityGrid::new([1, 1, 1], vec![1.0], Affine3A::from_scale(Vec3::ZERO), GridEdge::Zero);
        assert!(e.unwrap_err().contains("invertible"));
        assert!(DensityGrid::new([0, 1, 1], vec![], Affine3A::IDENTITY, GridEdge::Zero).is_err());
    }
}
