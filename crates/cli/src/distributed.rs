//! `prism render --distributed`: the progressive render loop with each pass traced by every
//! rank of an MPI job (tiles from rank 0's queue) and assembled on rank 0, which alone
//! writes images and checkpoints. Without the `mpi` feature the option is refused in one
//! line, so the default build needs no MPI library.

use crate::progressive::{Accumulation, Plan};
use anyhow::Result;
use prism_trace::{Renderer, RendererOptions};
use std::sync::atomic::AtomicBool;

/// What this rank did in a distributed render.
pub enum Role {
    /// Rank 0: the render finished (true) or was cancelled; the accumulation holds the film.
    /// With it, the tiles each rank traced.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))] // (made only with MPI)
    Root(bool, Vec<usize>),
    /// Any other rank: it traced the tiles it was given and has nothing to write.
    Worker,
}

/// One line on how the tiles were shared: per rank, and the most over the mean (1 is an
/// even share).
pub fn balance_line(tiles: &[usize]) -> String {
    let mean = tiles.iter().sum::<usize>() as f64 / tiles.len().max(1) as f64;
    let max = tiles.iter().copied().max().unwrap_or(0) as f64;
    format!(
        "distributed: {} ranks, tiles per rank {tiles:?}, load balance (max over mean) {:.3}",
        tiles.len(),
        max / mean.max(1e-9)
    )
}

/// Refuse `--distributed` early when it cannot work: no MPI compiled in, or not started
/// by an MPI launcher.
pub fn check() -> Result<()> {
    #[cfg(not(feature = "mpi"))]
    anyhow::bail!(
        "--distributed: this prism was built without MPI support; rebuild with `cargo build --release --features mpi` (needs libopenmpi-dev and libclang-dev)"
    );
    #[cfg(feature = "mpi")]
    if !prism_distributed::launched_by_mpirun() {
        anyhow::bail!(
            "--distributed: not started by an MPI launcher; run `mpirun -n N prism ... --distributed`"
        );
    }
    #[allow(unreachable_code)]
    Ok(())
}

/// Run the passes of `plan` across the MPI job.
#[cfg(feature = "mpi")]
pub fn render(
    renderer: &Renderer,
    opts: &RendererOptions,
    plan: &Plan,
    acc: &mut Accumulation,
    cancel: &AtomicBool,
    progress: &(dyn Fn(usize) + Sync),
    write: &dyn Fn(&prism_core::Film) -> Result<()>,
) -> Result<Role> {
    use prism_distributed::cluster::{Cluster, Command};
    let cluster = Cluster::init().map_err(anyhow::Error::msg)?;
    if !cluster.is_root() {
        cluster.serve(renderer, opts, cancel).map_err(anyhow::Error::msg)?;
        return Ok(Role::Worker);
    }
    let mut pass = |o: &RendererOptions| -> Result<prism_trace::RenderOutput> {
        cluster.command(Command::Pass { spp: o.render.spp, first_sample: o.render.first_sample });
        let out = cluster.render_pass(renderer, o, cancel, progress).map_err(anyhow::Error::msg)?;
        out.ok_or_else(|| anyhow::anyhow!("--distributed: rank 0 assembled no image"))
    };
    let result = crate::progressive::run_passes(opts, plan, acc, cancel, &mut pass, write);
    // Whatever happened, the workers are waiting for the next command.
    cluster.command(Command::Stop);
    result.map(|complete| Role::Root(complete, cluster.tiles_by_rank()))
}

#[cfg(not(feature = "mpi"))]
pub fn render(
    _renderer: &Renderer,
    _opts: &RendererOptions,
    _plan: &Plan,
    _acc: &mut Accumulation,
    _cancel: &AtomicBool,
    _progress: &(dyn Fn(usize) + Sync),
    _write: &dyn Fn(&prism_core::Film) -> Result<()>,
) -> Result<Role> {
    check().map(|()| Role::Worker)
}

/// `prism volume render --distributed`: sort-last frames across the MPI job.
pub struct VolumeSession {
    #[cfg(feature = "mpi")]
    cluster: prism_distributed::cluster::Cluster,
    /// This rank's brick, cut once for every frame.
    #[cfg(feature = "mpi")]
    brick: Option<prism_distributed::sortlast::PreparedBrick>,
}

impl VolumeSession {
    /// Start MPI (refused in one line without it, as [`check`]).
    pub fn start() -> Result<VolumeSession> {
        check()?;
        #[cfg(feature = "mpi")]
        return Ok(VolumeSession {
            cluster: prism_distributed::cluster::Cluster::init().map_err(anyhow::Error::msg)?,
            brick: None,
        });
        #[allow(unreachable_code)]
        Err(anyhow::anyhow!("--distributed: no MPI"))
    }

    pub fn is_root(&self) -> bool {
        #[cfg(feature = "mpi")]
        return self.cluster.is_root();
        #[allow(unreachable_code)]
        true
    }

    /// Cut this rank's brick of `pv` for `settings` (on `pool`), before the frames.
    #[allow(unused_variables)]
    pub fn prepare(
        &mut self,
        pool: &rayon::ThreadPool,
        pv: &prism_volume::render::PreparedVolume,
        settings: &prism_volume::render::RayCastSettings,
    ) -> Result<()> {
        #[cfg(feature = "mpi")]
        {
            let (rank, size) = (self.cluster.rank(), self.cluster.size());
            let b = pool
                .install(|| prism_distributed::sortlast::prepare_brick(rank, size, pv, settings))
                .map_err(|e| anyhow::anyhow!("--distributed: {e}"))?;
            self.brick = Some(b);
        }
        Ok(())
    }

    /// One frame: this rank's brick (see [`VolumeSession::prepare`]) ray cast on `pool`,
    /// the layers composited by binary swap (MPI from this thread only); rank 0 gets the
    /// image, the others `None`.
    #[allow(unused_variables)]
    pub fn frame(
        &self,
        pool: &rayon::ThreadPool,
        pv: &prism_volume::render::PreparedVolume,
        tf: &prism_volume::transfer::TransferFunction,
        camera: &prism_core::Camera,
        settings: &prism_volume::render::RayCastSettings,
    ) -> Result<Option<prism_volume::render::RenderOutput>> {
        #[cfg(feature = "mpi")]
        {
            use prism_distributed::sortlast::{composite_layers, render_brick};
            let b = self.brick.as_ref().ok_or_else(|| anyhow::anyhow!("--distributed: no brick prepared"))?;
            let layer = pool.install(|| render_brick(b, pv, tf, camera, settings));
            Ok(composite_layers(&self.cluster, layer, settings.background).output)
        }
        #[cfg(not(feature = "mpi"))]
        Ok(None)
    }
}
