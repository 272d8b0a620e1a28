//! Form factors (section 8.1): the fraction of the energy leaving one surface that arrives at
//! another. Three independent methods, geometry only (no patch data model), so they check one
//! another and the solvers can pick by cost and accuracy:
//!
//! * [`analytic`]: the exact contour integral (the Nusselt analogue in closed form), point to
//!   polygon and, by quadrature over the receiver, polygon to polygon. Unoccluded; the
//!   reference for the other two.
//! * [`hemicube`]: Cohen and Greenberg's hemicube, one point to every polygon at once with
//!   occlusion by z-buffering; fast, but aliases on small or grazing patches (section 8.2).
//! * [`raycast`]: Wallace's ray-cast form factors with shadow rays through a BVH; noisy but
//!   alias-free, and the analytic value times sampled visibility.
//!
//! Shared conventions: polygons are planar and wound counter-clockwise seen from their front;
//! a source seen from behind contributes 0; the part of a source behind the receiver's tangent
//! plane contributes nothing. Sums are accumulated in f64.

pub mod analytic;
pub mod hemicube;
mod polygon;
pub mod raycast;

pub use analytic::{point_to_polygon, polygon_to_polygon};
pub use hemicube::{
    ALIASING_RESOLUTIONS, AliasingRow, Hemicube, HemicubeScratch, aliasing_cases, aliasing_report,
    hemicube_frame,
};
pub use polygon::{MAX_VERTICES, MixedPolygons, PolygonList, polygon_area, polygon_normal};
pub use raycast::{Visibility, analytic_visible};

use std::fmt;
use std::str::FromStr;

/// Which method computes form factors (a command-line and configuration choice).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FormFactorMethod {
    /// The exact contour integral (unoccluded, or with shadow-ray visibility).
    Analytic,
    /// The hemicube (occlusion by z-buffer).
    #[default]
    Hemicube,
    /// Ray casting with shadow rays.
    RayCast,
}

impl FormFactorMethod {
    pub const ALL: [FormFactorMethod; 3] =
        [FormFactorMethod::Analytic, FormFactorMethod::Hemicube, FormFactorMethod::RayCast];

    pub fn name(self) -> &'static str {
        match self {
            FormFactorMethod::Analytic => "analytic",
            FormFactorMethod::Hemicube => "hemicube",
            FormFactorMethod::RayCast => "raycast",
        }
    }
}

impl fmt::Display for FormFactorMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name of an unknown form-factor method.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown form-factor method `{0}` (expected analytic, hemicube or raycast)")]
pub struct UnknownMethod(pub String);

impl FromStr for FormFactorMethod {
    type Err = UnknownMethod;

    /// Case-insensitive; `ray-cast` and `ray_cast` are accepted too.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "analytic" => Ok(FormFactorMethod::Analytic),
            "hemicube" => Ok(FormFactorMethod::Hemicube),
            "raycast" | "ray-cast" | "ray_cast" => Ok(FormFactorMethod::RayCast),
            _ => Err(UnknownMethod(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_parse_and_print_round_trip() {
        for m in FormFactorMethod::ALL {
            assert_eq!(m.to_string().parse::<FormFactorMethod>(), Ok(m));
        }
        assert_eq!("RayCast".parse(), Ok(FormFactorMethod::RayCast));
        assert_eq!("hemicube".parse::<FormFactorMethod>().unwrap().to_string(), "hemicube");
        let e = "radiosity".parse::<FormFactorMethod>().unwrap_err();
        assert!(e.to_string().contains("radiosity"));
    }
}
