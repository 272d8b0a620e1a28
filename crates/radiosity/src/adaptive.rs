//! Adaptive subdivision: small elements where the solution changes fast, large ones elsewhere
//! (section 8.2 of the notes, and pondering 2 of 8.5).
//!
//! Two passes, one before and one after solving:
//!
//! * [`presubdivide_shadows`] is the notes' ray-casting scheme: rays from the lights past the
//!   edges of potential occluders land where shadow boundaries will be, and only the elements
//!   holding those landing points are split, down to a minimum size. It needs no solution.
//! * [`refine`] compares each element's solved radiosity with its neighbours' (found across
//!   shared edges, T-junctions included, by [`Neighbours`]) and splits where the contrast is
//!   high; [`adapt`] alternates it with a solver for a number of rounds.
//!
//! [`element_size_for`] and [`split_to_count`] pick uniform discretisations of a given element
//! count, for benchmarks.

mod geom;
mod gradient;
mod neighbours;
mod shadow;
mod sizing;

pub use gradient::{Adapted, RefineReport, RefineSettings, adapt, refine};
pub use neighbours::Neighbours;
pub use shadow::{ShadowReport, ShadowSettings, presubdivide_shadows};
pub use sizing::{element_count, element_size_for, split_to_count};
