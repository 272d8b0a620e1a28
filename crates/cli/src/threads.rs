//! The `--threads` option of every command: a worker count from 1 to [`MAX_THREADS`]
//! (thousands of threads on a few cores only thrash, and tens of thousands hang the start).

/// The most worker threads a command takes.
pub const MAX_THREADS: usize = 1024;

/// Parse a `--threads` value.
pub fn parse(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("expected a thread count from 1 to {MAX_THREADS}")),
    }
}
