//! Indirect volume rendering (section 10.3 of the course notes): isolines on 2-D slices and
//! isosurfaces of volumes, both topologically consistent.
//!
//! # Isolines ([`lines`])
//!
//! Marching squares on a [`Field2`] (a z-slice of a [`Volume`](crate::Volume) or any 2-D grid
//! of floats) at one or several values. Each crossed grid edge gets one point (linear
//! interpolation); the segments of neighbouring cells meet at those points and are joined
//! into [`Polyline`]s: closed loops, and open chains that end on the grid's border. A saddle
//! cell (inside corners diagonal) is resolved by the *asymptotic decider*: the bilinear
//! interpolant's saddle value `(ac - bd) / (a + c - b - d)` is compared with the isovalue,
//! which comes down to joining the diagonal pair whose product of (value - isovalue) is the
//! larger. [`write_svg`] draws the lines; [`write_png`] draws them over the slice in grey.
//!
//! # Isosurfaces ([`surface`], [`mod@tables`])
//!
//! Marching cubes whose triangulation of every cube is topologically equivalent to the
//! trilinear interpolant's isosurface in that cube, in the spirit of Marching Cubes 33
//! (Chernyaev), but with its tables derived in code by a topological rule rather than typed
//! in ([`build_tables`], run once behind a `OnceLock`):
//!
//! 1. **Faces.** On each face of the cube, marching squares with the asymptotic decider
//!    gives one or two segments between the crossed edges. A face's decision depends only on
//!    its four samples, so the two cubes sharing it draw the same segments. A *configuration*
//!    is a sign mask plus a decision for each of its ambiguous faces: 656 of them.
//! 2. **Loops.** The segments, directed with the inside corners on their right seen from
//!    outside, chain into closed loops on the cube's boundary, and split the boundary into
//!    inside and outside patches.
//! 3. **Interior.** A trilinear function has no extremum inside the cube, so each connected
//!    piece of its isosurface there reaches the boundary, and each piece separates one
//!    connected inside region from one connected outside region; two loops bound the same
//!    piece exactly when they lie between the same two regions. The regions are found by
//!    sweeping z-slices: a slice is a bilinear square whose corners move linearly along the
//!    four z-edges, and two of its diagonal corners are joined when the decider quantity
//!    `D(t) = e_j e_k - e_l e_m` is positive. `D` is quadratic in `t`, so whether two
//!    boundary patches meet through the interior is one test at the vertex of a parabola
//!    (at most four tests per cube; this is the interior test, and it decides e.g. between
//!    the two separate corners and the tunnel of case 4, or cases 6, 7, 10, 12 and 13's
//!    variants). Each outcome of the tests has its own triangulation.
//! 4. **Triangulation.** A loop alone bounds a disk, triangulated by the cheapest (least
//!    area) polygon triangulation whose diagonals all go through the cube's interior; loops
//!    of more than six vertices, or with no such triangulation, get a fan around an interior
//!    vertex at the mean of their points. Two loops of one piece are joined by a tube: the
//!    cheapest band of triangles between them whose rungs cross the interior, or, when there
//!    is none (as in cases 6.1.2 and 7.4.2), two bands through a ring of three interior
//!    vertices. (A piece with three or more loops never arises from trilinear data; the
//!    tests check that on random cubes.) Since no diagonal lies in a face, the cubes on either
//!    side of a face share exactly its segments and nothing else: the mesh is a closed,
//!    consistently oriented 2-manifold wherever the surface does not leave the volume, with
//!    no degenerate or duplicate triangles.
//!
//! The 256 masks fall into the 15 classes of the notes' Figure 34 (14 and the empty cube)
//! under the 48 symmetries and complement; the tests check that the derived tables respect
//! those symmetries and that each triangulation separates inside from outside corners.
//!
//! **Orientation.** Samples at or above the isovalue are inside (as for CT densities);
//! triangles wind counter-clockwise seen from outside, and normals, from the gradient
//! (central differences interpolated to the vertex), point towards lower values.
//!
//! **Speed.** [`extract`] runs three passes, each parallel over the z-planes of rows with
//! rayon and without locks, reading samples of any type in place: (1) sign bits of every
//! sample, 64 to a word (SSE2 compares and `movmsk` on x86-64; integer samples are compared
//! as integers with `ceil(level)`); (2) per row, the crossed x-, y- and z-edges it owns
//! (popcounts of XORs of bit rows) and the triangles of the cube row (empty cubes skipped 64
//! at a time), with each row's offsets within its plane; a prefix sum over the planes then
//! places every row's vertices and triangles; (3) each row writes its vertices and, with
//! running ids over the eight edge rows its cubes touch (advanced by a per-mask table, four
//! lanes at a time), its triangles with shared vertex ids, straight into the output arrays,
//! which are not zeroed first. Almost every active cube is *plain* (no ambiguous face, no
//! interior test, at most four triangles) and takes a short path without loops through one
//! cache line of table; only cubes with an ambiguous face or an interior test read their
//! eight samples again.

pub mod cube;
pub mod lines;
mod signs;
pub mod surface;
pub mod tables;

pub use lines::{Field2, Isoline, PlotOptions, Polyline, isolines, write_png, write_svg};
pub use surface::{
    ColorBy, IsoOptions, IsoStats, IsoSurface, extract, extract_any, extract_any_until, extract_until,
    isosurface,
};
pub use tables::{Configuration, Resolved, Tables, build_tables, tables};
