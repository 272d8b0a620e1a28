//! Prism past one process: the pieces of distributed rendering (issue 23).
//!
//! * Image-parallel ray tracing: rank 0 hands out tiles from a queue; whichever rank traces
//!   a tile sends its film back ([`wire`]), and rank 0 merges every tile in tile order
//!   ([`assemble`]), so the image is the single-process one bit for bit.
//! * Sort-last volume rendering: the volume split into one brick per rank ([`bricks`]),
//!   each brick ray cast into premultiplied RGBA, the layers composited in visibility order
//!   by binary swap ([`composite`]).
//!
//! Everything but the transport builds without MPI, so `cargo test --workspace` checks the
//! assembly, the brick split and the compositing schedule (over an in-process transport of
//! threads) on any machine. The `mpi` feature adds [`cluster`]: the same algorithms over
//! rsmpi and the system's MPI library.

pub mod assemble;
pub mod bricks;
pub mod composite;
pub mod sortlast;
pub mod wire;

#[cfg(feature = "mpi")]
pub mod cluster;

/// Whether this process was started by an MPI launcher (mpirun, mpiexec, srun), judged by
/// the environment variables they set: without one, `--distributed` is refused rather than
/// silently rendering alone.
pub fn launched_by_mpirun() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_RANK", "PMIX_RANK", "PMI_SIZE"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}
