//! Accumulate stage: a finished wave's radiance into the tile's film, slot by slot, which
//! is the order the camera stage made the samples in (the scalar render loop's order), so
//! the film does not depend on how tiles are spread over threads.

use super::batch::PathBatch;
use prism_core::Film;

#[inline(never)] // (a stage of its own in profiles)
pub fn accumulate(batch: &PathBatch, film: &mut Film) {
    for (p, l) in batch.film.iter().zip(&batch.l) {
        film.add_sample(*p, *l);
    }
}
