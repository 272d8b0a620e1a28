//! The MPI side (feature `mpi`): the world of ranks, rank 0's tile queue and the workers'
//! loop, and the commands rank 0 sends to start a pass or stop.
//!
//! Only point-to-point messages are used, and every wait is a probe followed by a short
//! sleep: a rank that has run out of tiles then leaves its core to the ranks still tracing
//! (OpenMPI's blocking calls spin, which on a machine with as many ranks as cores would
//! slow the last tiles of every pass). MPI is called from the main thread only (rank 0
//! traces its own share on a second thread, which never touches MPI), so the funnelled
//! threading level is enough.

use crate::assemble::{add_splat_sums, assemble};
use crate::wire::{decode_tiles, decode_u32s, encode_tiles, encode_u32s};
use mpi::Tag;
use mpi::environment::Universe;
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use prism_trace::tiles::{TileSelection, tile_origins};
use prism_trace::{Method, RenderOutput, Renderer, RendererOptions};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// A worker's request for tiles, carrying the films of the tiles it traced last.
const TAG_TILES: Tag = 1;
/// Rank 0's reply: the next tiles (none: the pass is over).
const TAG_BATCH: Tag = 2;
/// A worker's splat sums at the end of a bidirectional pass.
const TAG_SPLATS: Tag = 3;
/// Rank 0's commands: a pass, or stop.
const TAG_COMMAND: Tag = 4;
/// Generic payloads (compositing, gathers).
pub(crate) const TAG_DATA: Tag = 5;

/// How long a waiting rank sleeps between probes: long enough that waiting costs little
/// system time (at 100 us the wake-ups cost 0.4 s of 7), short against a batch of tiles
/// (a worker asks for its next batch a whole batch ahead, so this latency is hidden).
const POLL: Duration = Duration::from_micros(500);

/// The ranks of this MPI job.
pub struct Cluster {
    // Finalises MPI when dropped.
    _universe: Universe,
    world: SimpleCommunicator,
    /// Rank 0: tiles traced by each rank over all passes so far.
    tiles_by_rank: std::cell::RefCell<Vec<usize>>,
}

/// What rank 0 tells the workers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Render `spp` samples per pixel starting at sample `first_sample`.
    Pass {
        spp: u32,
        first_sample: u32,
    },
    Stop,
}

impl Cluster {
    /// Start MPI. Refused when not started by an MPI launcher, and when MPI is already up.
    pub fn init() -> Result<Cluster, String> {
        if !crate::launched_by_mpirun() {
            return Err(
                "--distributed: not started by an MPI launcher: run `mpirun -n N prism ... --distributed`"
                    .into(),
            );
        }
        let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)
            .ok_or("--distributed: MPI could not be initialised")?;
        let world = universe.world();
        let tiles_by_rank = std::cell::RefCell::new(vec![0; world.size() as usize]);
        Ok(Cluster { _universe: universe, world, tiles_by_rank })
    }

    pub fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    pub fn size(&self) -> usize {
        self.world.size() as usize
    }

    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// Rank 0: how many tiles each rank traced over the passes so far (the load balance).
    pub fn tiles_by_rank(&self) -> Vec<usize> {
        self.tiles_by_rank.borrow().clone()
    }

    /// Send `bytes` to rank `to`.
    pub(crate) fn send(&self, to: usize, tag: Tag, bytes: &[u8]) {
        self.world.process_at_rank(to as i32).send_with_tag(bytes, tag);
    }

    /// The next message with `tag` from rank `from`, waited for by polling.
    pub(crate) fn receive(&self, from: usize, tag: Tag) -> Vec<u8> {
        let p = self.world.process_at_rank(from as i32);
        loop {
            if let Some(m) = p.immediate_matched_probe_with_tag(tag) {
                return m.matched_receive_vec::<u8>().0;
            }
            std::thread::sleep(POLL);
        }
    }

    /// Send to `to` while receiving from `from` (radix-k's ring shifts within a group; with
    /// `to == from` a pairwise exchange): the send is immediate, so no deadlock when every
    /// member sends a large image at once.
    pub(crate) fn shift(&self, to: usize, bytes: &[u8], from: usize) -> Vec<u8> {
        let p = self.world.process_at_rank(to as i32);
        mpi::request::scope(|scope| {
            let req = p.immediate_send_with_tag(scope, bytes, TAG_DATA);
            let got = self.receive(from, TAG_DATA);
            req.wait();
            got
        })
    }

    /// Rank 0: tell every worker.
    pub fn command(&self, c: Command) {
        let words = match c {
            Command::Pass { spp, first_sample } => [1, spp, first_sample],
            Command::Stop => [0, 0, 0],
        };
        let bytes = encode_u32s(&words);
        for r in 1..self.size() {
            self.send(r, TAG_COMMAND, &bytes);
        }
    }

    /// A worker: wait for rank 0's next command.
    pub fn next_command(&self) -> Command {
        match decode_u32s(&self.receive(0, TAG_COMMAND))[..] {
            [1, spp, first_sample] => Command::Pass { spp, first_sample },
            _ => Command::Stop,
        }
    }

    /// A worker: follow rank 0's passes until it says stop.
    pub fn serve(
        &self,
        renderer: &Renderer,
        base: &RendererOptions,
        cancel: &AtomicBool,
    ) -> Result<(), String> {
        while let Command::Pass { spp, first_sample } = self.next_command() {
            let mut opts = base.clone();
            opts.render.spp = spp;
            opts.render.first_sample = first_sample;
            self.render_pass(renderer, &opts, cancel, &|_| {})?;
        }
        Ok(())
    }

    /// One pass over the whole frame, every rank tracing the tiles it is handed. Every rank
    /// calls it with the same options; rank 0 gets the assembled output (the one the
    /// single-process render gives), the others `None`.
    pub fn render_pass(
        &self,
        renderer: &Renderer,
        opts: &RendererOptions,
        cancel: &AtomicBool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Option<RenderOutput>, String> {
        if !matches!(opts.method, Method::Raycast | Method::Whitted | Method::Path | Method::Bdpt) {
            return Err(format!("--distributed: --method {:?} is not rendered by tiles", opts.method));
        }
        let camera = &renderer.scene.camera;
        let (w, h) = (camera.width as usize, camera.height as usize);
        let total = tile_origins(w, h, opts.render.tile).len();
        let splatting = opts.method == Method::Bdpt;
        // A batch is as many tiles as the asking rank has threads.
        let want = rayon::current_num_threads().max(1) as u32;
        if !self.is_root() {
            // One request is always in flight: the next batch is asked for (with the films
            // of the last) before this one is traced, so a worker never waits for rank 0.
            let mut splats = splatting.then(|| vec![0u64; w * h * 3]);
            self.send(0, TAG_TILES, &encode_u32s(&[want]));
            let mut last = Vec::new();
            loop {
                let batch: Vec<usize> =
                    decode_u32s(&self.receive(0, TAG_BATCH)).into_iter().map(|i| i as usize).collect();
                let mut message = encode_u32s(&[if batch.is_empty() { 0 } else { want }]);
                encode_tiles(&last, &mut message);
                self.send(0, TAG_TILES, &message);
                if batch.is_empty() {
                    break;
                }
                let sel = TileSelection::new(batch);
                renderer.render_selected(opts, Some(&sel), cancel, progress);
                let (films, raw) = sel.take();
                if let (Some(acc), Some(raw)) = (splats.as_mut(), raw) {
                    add_splat_sums(acc, &raw);
                }
                last = films;
            }
            if let Some(s) = splats {
                let bytes: Vec<u8> = s.iter().flat_map(|v| v.to_le_bytes()).collect();
                self.send(0, TAG_SPLATS, &bytes);
            }
            return Ok(None);
        }
        // Rank 0: tiles handed out in order from a counter, to its own tracing thread and
        // to whichever worker asks.
        let next = AtomicUsize::new(0);
        let take = |n: usize| {
            let a = next.fetch_add(n, Ordering::Relaxed).min(total);
            (a..(a + n).min(total)).collect::<Vec<usize>>()
        };
        let local_splats = Mutex::new(splatting.then(|| vec![0u64; w * h * 3]));
        let filter = opts.render.filter;
        let (mut tiles, error) = std::thread::scope(|s| {
            let local = s.spawn(|| {
                let mut mine = Vec::new();
                loop {
                    let batch = take(want as usize);
                    if batch.is_empty() {
                        return mine;
                    }
                    let sel = TileSelection::new(batch);
                    renderer.render_selected(opts, Some(&sel), cancel, progress);
                    let (films, raw) = sel.take();
                    if let (Some(acc), Some(raw)) =
                        (local_splats.lock().unwrap_or_else(|e| e.into_inner()).as_mut(), raw)
                    {
                        add_splat_sums(acc, &raw);
                    }
                    mine.extend(films);
                }
            });
            let mut remote = Vec::new();
            let mut error = None;
            let mut active = self.size() - 1;
            while active > 0 {
                let Some(m) = self.world.any_process().immediate_matched_probe_with_tag(TAG_TILES) else {
                    std::thread::sleep(POLL);
                    continue;
                };
                let (bytes, status) = m.matched_receive_vec::<u8>();
                let from = status.source_rank() as usize;
                // 0: the worker's last films, after an empty batch told it the pass is over.
                let asked = bytes.get(..4).map_or(0, |b| decode_u32s(b)[0].min(1024) as usize);
                match decode_tiles(bytes.get(4..).unwrap_or(&[]), (w, h), filter) {
                    Ok(t) => {
                        for _ in &t {
                            progress(0);
                        }
                        if let Some(n) = self.tiles_by_rank.borrow_mut().get_mut(from) {
                            *n += t.len();
                        }
                        remote.extend(t);
                    }
                    Err(e) => error = Some(format!("--distributed: from rank {from}: {e}")),
                }
                if asked == 0 {
                    active -= 1;
                    continue;
                }
                let words: Vec<u32> = take(asked).iter().map(|&i| i as u32).collect();
                self.send(from, TAG_BATCH, &encode_u32s(&words));
            }
            let mut all = local.join().unwrap_or_default();
            self.tiles_by_rank.borrow_mut()[0] += all.len();
            all.extend(remote);
            (all, error)
        });
        let mut splats = local_splats.into_inner().unwrap_or_else(|e| e.into_inner());
        if let Some(acc) = splats.as_mut() {
            for r in 1..self.size() {
                let bytes = self.receive(r, TAG_SPLATS);
                if bytes.len() != acc.len() * 8 {
                    return Err(format!("--distributed: rank {r} sent splats of the wrong size"));
                }
                let raw: Vec<u64> = bytes
                    .chunks_exact(8)
                    .map(|c| u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                    .collect();
                add_splat_sums(acc, &raw);
            }
        }
        if let Some(e) = error {
            return Err(e);
        }
        tiles.sort_by_key(|t| t.index);
        tiles.dedup_by_key(|t| t.index);
        Ok(Some(assemble((w, h), filter, tiles, total, splats.as_deref().map(|s| (s, opts.render.spp)))))
    }
}

/// Sort-last compositing over MPI ([`crate::composite::radix_k`]).
impl crate::composite::Exchange for Cluster {
    fn rank(&self) -> usize {
        Cluster::rank(self)
    }
    fn size(&self) -> usize {
        Cluster::size(self)
    }
    fn shift(&self, to: usize, bytes: &[u8], from: usize) -> Vec<u8> {
        Cluster::shift(self, to, bytes, from)
    }
    fn send(&self, to: usize, bytes: &[u8]) {
        Cluster::send(self, to, TAG_DATA, bytes)
    }
    fn receive(&self, from: usize) -> Vec<u8> {
        Cluster::receive(self, from, TAG_DATA)
    }
}
