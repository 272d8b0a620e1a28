//! Progressive rendering: passes of samples accumulated into two films (even and odd passes,
//! whose difference estimates the noise), stopped by a sample count or a time budget,
//! checkpointed to disk and resumable, so a long render that stops loses nothing.

use anyhow::{Context, Result, bail};
use prism_core::{Film, Filter};
use prism_trace::{RayStats, Renderer, RendererOptions};
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The accumulated result of the passes so far.
pub struct Accumulation {
    pub even: Film,
    pub odd: Film,
    pub spp_done: u32,
    pub passes: u32,
    pub stats: RayStats,
}

impl Accumulation {
    pub fn new(w: usize, h: usize, filter: Filter) -> Self {
        Accumulation {
            even: Film::new(w, h, filter),
            odd: Film::new(w, h, filter),
            spp_done: 0,
            passes: 0,
            stats: RayStats::default(),
        }
    }

    /// Both halves merged.
    pub fn film(&self) -> Film {
        let mut f = self.even.clone();
        f.merge(&self.odd);
        f
    }

    /// Relative RMS noise of the combined image, from the even/odd half difference:
    /// the error of a mean of two halves is half their difference.
    pub fn noise(&self) -> Option<f64> {
        if self.passes < 2 {
            return None;
        }
        let (a, b) = (self.even.resolve(), self.odd.resolve());
        let (mut se, mut mean) = (0.0f64, 0.0f64);
        for (p, q) in a.pixels.iter().zip(&b.pixels) {
            let (x, y) = (prism_core::color::luminance(*p) as f64, prism_core::color::luminance(*q) as f64);
            se += ((x - y) * 0.5).powi(2);
            mean += 0.5 * (x + y);
        }
        let n = a.pixels.len().max(1) as f64;
        Some((se / n).sqrt() / (mean / n).max(1e-9))
    }
}

/// What identifies a render, so a checkpoint is only resumed into the same one.
pub fn identity(scene: &str, w: usize, h: usize, opts: &RendererOptions) -> Value {
    json!({"scene": scene, "width": w, "height": h, "seed": opts.render.seed,
        "method": format!("{:?}", opts.method), "sampler": format!("{:?}", opts.render.sampler),
        "filter": format!("{:?}", opts.render.filter), "total_spp": opts.render.total_spp})
}

const MAGIC: &[u8; 8] = b"PRISMCK1";

/// Write a checkpoint atomically (to a temporary file, then renamed).
pub fn save(path: &Path, id: &Value, acc: &Accumulation) -> Result<()> {
    let header = json!({"identity": id, "spp_done": acc.spp_done, "passes": acc.passes}).to_string();
    let tmp = path.with_extension("ckpt.tmp");
    let mut f =
        std::io::BufWriter::new(std::fs::File::create(&tmp).with_context(|| format!("{}", tmp.display()))?);
    f.write_all(MAGIC)?;
    f.write_all(&(header.len() as u32).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    for film in [&acc.even, &acc.odd] {
        let (sum, weight) = film.raw();
        for s in sum {
            for c in s {
                f.write_all(&c.to_le_bytes())?;
            }
        }
        for w in weight {
            f.write_all(&w.to_le_bytes())?;
        }
    }
    // Light splatted by bidirectional methods: per film its samples per pixel, then (when
    // not 0) its sums.
    for film in [&acc.even, &acc.odd] {
        let (splat, spp) = film.splats();
        f.write_all(&spp.to_le_bytes())?;
        if spp > 0 {
            for s in splat {
                for c in s {
                    f.write_all(&c.to_le_bytes())?;
                }
            }
        }
    }
    f.flush()?;
    drop(f);
    std::fs::rename(&tmp, path).with_context(|| format!("{}", path.display()))?;
    Ok(())
}

/// Read a checkpoint made for the render `id`.
pub fn load(path: &Path, id: &Value, w: usize, h: usize, filter: Filter) -> Result<Accumulation> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot resume", path.display()))?;
    let bad = |m: &str| anyhow::anyhow!("{}: {m}", path.display());
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(bad("not a Prism checkpoint"));
    }
    let hl = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    let header: Value =
        serde_json::from_slice(bytes.get(12..12 + hl).ok_or_else(|| bad("truncated header"))?)
            .map_err(|_| bad("unreadable header"))?;
    if &header["identity"] != id {
        bail!(
            "{}: made for a different render ({}), not this one ({id})",
            path.display(),
            header["identity"]
        );
    }
    let n = w * h;
    let mut data = &bytes[12 + hl..];
    if data.len() < 2 * n * 16 {
        return Err(bad("truncated pixel data"));
    }
    let mut take = || {
        let v = f32::from_le_bytes([data[0], data[1], data[2], data[3]]);
        data = &data[4..];
        v
    };
    let mut films = Vec::new();
    for _ in 0..2 {
        let sum: Vec<[f32; 3]> = (0..n).map(|_| [take(), take(), take()]).collect();
        let weight: Vec<f32> = (0..n).map(|_| take()).collect();
        films.push(Film::from_raw(w, h, filter, sum, weight).ok_or_else(|| bad("size mismatch"))?);
    }
    // The splat layers (absent from checkpoints of methods that do not splat).
    for film in films.iter_mut() {
        if data.is_empty() {
            break;
        }
        if data.len() < 4 {
            return Err(bad("truncated splat data"));
        }
        let spp = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
        data = &data[4..];
        if spp > 0 {
            if data.len() < n * 12 {
                return Err(bad("truncated splat data"));
            }
            let mut take = || {
                let v = f32::from_le_bytes([data[0], data[1], data[2], data[3]]);
                data = &data[4..];
                v
            };
            let splat: Vec<[f32; 3]> = (0..n).map(|_| [take(), take(), take()]).collect();
            film.add_splats(&splat, spp);
        }
    }
    if !data.is_empty() {
        return Err(bad("unexpected data after the pixels"));
    }
    let (Some(odd), Some(even)) = (films.pop(), films.pop()) else { return Err(bad("missing films")) };
    Ok(Accumulation {
        even,
        odd,
        spp_done: header["spp_done"].as_u64().unwrap_or(0) as u32,
        passes: header["passes"].as_u64().unwrap_or(0) as u32,
        stats: RayStats::default(),
    })
}

pub struct Plan {
    /// Stop after this many samples per pixel (None: only the time limit stops).
    pub spp: Option<u32>,
    pub pass_spp: u32,
    pub time_limit: Option<f64>,
    /// Write the image and the checkpoint every this many seconds.
    pub checkpoint_every: Option<f64>,
    pub checkpoint_path: PathBuf,
    /// What the checkpoint is for (see `identity`).
    pub identity: Value,
    pub quiet: bool,
}

/// Run passes until the plan says stop or `cancel` is set. `write` is called with the film
/// at each checkpoint. Returns whether the render completed (not cancelled).
pub fn run(
    renderer: &Renderer,
    base: &RendererOptions,
    plan: &Plan,
    acc: &mut Accumulation,
    cancel: &AtomicBool,
    progress: &(dyn Fn(usize) + Sync),
    write: &dyn Fn(&Film) -> Result<()>,
) -> Result<bool> {
    run_passes(base, plan, acc, cancel, &mut |opts| Ok(renderer.render(opts, cancel, progress)), write)
}

/// [`run`] with each pass rendered by `pass` (the whole frame at the options given): one
/// process, or every rank of a distributed render with rank 0 assembling the film.
pub fn run_passes(
    base: &RendererOptions,
    plan: &Plan,
    acc: &mut Accumulation,
    cancel: &AtomicBool,
    pass: &mut dyn FnMut(&RendererOptions) -> Result<prism_trace::RenderOutput>,
    write: &dyn Fn(&Film) -> Result<()>,
) -> Result<bool> {
    let t0 = Instant::now();
    let mut last_checkpoint = Instant::now();
    loop {
        let remaining = plan.spp.map(|s| s.saturating_sub(acc.spp_done));
        if remaining == Some(0) || plan.time_limit.is_some_and(|t| t0.elapsed().as_secs_f64() >= t) {
            return Ok(true);
        }
        let spp = remaining.map_or(plan.pass_spp, |r| r.min(plan.pass_spp)).max(1);
        let mut opts = base.clone();
        opts.render.spp = spp;
        opts.render.first_sample = acc.spp_done;
        let out = pass(&opts)?;
        if !out.complete {
            // Keep the finished tiles of the interrupted pass in the image, not in the
            // checkpoint (which only holds whole passes).
            let mut f = acc.film();
            f.merge(&out.film);
            write(&f)?;
            return Ok(false);
        }
        if acc.passes.is_multiple_of(2) {
            acc.even.merge(&out.film);
        } else {
            acc.odd.merge(&out.film);
        }
        acc.passes += 1;
        acc.spp_done += spp;
        acc.stats += out.stats;
        if !plan.quiet && plan.pass_spp < plan.spp.unwrap_or(u32::MAX) {
            let noise = acc.noise().map_or("-".into(), |n| format!("{:.4}", n));
            eprintln!(
                "pass {}: {} spp, {:.1} s, relative noise {noise}",
                acc.passes,
                acc.spp_done,
                t0.elapsed().as_secs_f64()
            );
        }
        if let Some(every) = plan.checkpoint_every
            && last_checkpoint.elapsed().as_secs_f64() >= every
        {
            write(&acc.film())?;
            save(&plan.checkpoint_path, &plan.identity, acc)?;
            last_checkpoint = Instant::now();
        }
        if cancel.load(Ordering::Relaxed) {
            write(&acc.film())?;
            return Ok(false);
        }
    }
}
