//! The state of a wave of paths as structure-of-arrays: one array per quantity, indexed by
//! the path's slot, so each stage reads only what it needs. Paths stay in their slots for
//! the whole wave; the stages work on lists of live slots (compaction by index), and the
//! film takes the slots in order at the end, which is the order the camera stage made them.

use crate::world::Hit;
use glam::Vec2;
use prism_core::sampling::Sampler;
use prism_core::{Ray, Rgb};

/// A shadow feeler queued by the shading stages: where it goes and what it adds to its
/// path's radiance when nothing blocks it.
#[derive(Clone, Copy, Debug)]
pub struct Shadow {
    pub ray: Ray,
    pub path: u32,
    pub contribution: Rgb,
}

/// One wave of paths (see the module docs). Allocated once per worker and reused.
#[derive(Default)]
pub struct PathBatch {
    /// The ray each live path traces next.
    pub ray: Vec<Ray>,
    /// Throughput.
    pub beta: Vec<Rgb>,
    /// Radiance gathered so far.
    pub l: Vec<Rgb>,
    /// Whether the last vertex scattered by a delta lobe (no MIS against light sampling).
    pub specular: Vec<bool>,
    /// The last vertex's BSDF pdf (for the MIS weight of an emitter the path hits).
    pub prev_pdf: Vec<f32>,
    /// Segments from the eye, counting the one being traced.
    pub depth: Vec<u32>,
    /// Distance travelled from the camera (the texture footprint's growth).
    pub travelled: Vec<f32>,
    /// Where the camera sample lies on the film.
    pub film: Vec<Vec2>,
    pub sampler: Vec<Sampler>,
    /// The closest hit of each path that found one (valid for the slots in the shading
    /// queues of the current bounce).
    pub hit: Vec<Option<Hit>>,
    /// Live slots, in slot order.
    pub live: Vec<u32>,
    /// Slots whose hit scatters by a single constant Lambertian lobe (the SIMD kernel's),
    /// and the rest (shaded one lane at a time), this bounce.
    pub lambertian: Vec<u32>,
    pub general: Vec<u32>,
    /// The live slots of the next bounce.
    pub next: Vec<u32>,
    pub shadows: Vec<Shadow>,
}

impl PathBatch {
    /// Start a wave: every slot empty.
    pub fn clear(&mut self) {
        self.ray.clear();
        self.beta.clear();
        self.l.clear();
        self.specular.clear();
        self.prev_pdf.clear();
        self.depth.clear();
        self.travelled.clear();
        self.film.clear();
        self.sampler.clear();
        self.hit.clear();
        self.live.clear();
    }

    pub fn len(&self) -> usize {
        self.ray.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ray.is_empty()
    }

    /// A new camera path in the next slot: its ray, film position and sampler. The other
    /// quantities start at their camera-path values in [`PathBatch::start_paths`], once for
    /// the wave (whole-array fills, not a push per array and path).
    #[inline]
    pub fn push(&mut self, ray: Ray, film: Vec2, sampler: Sampler) {
        self.ray.push(ray);
        self.film.push(film);
        self.sampler.push(sampler);
    }

    /// Give every path pushed since [`PathBatch::clear`] its starting state (unit
    /// throughput, no radiance, a camera vertex of depth 1) and make them all live.
    pub fn start_paths(&mut self) {
        let n = self.ray.len();
        self.beta.resize(n, Rgb::ONE);
        self.l.resize(n, Rgb::ZERO);
        self.specular.resize(n, true);
        self.prev_pdf.resize(n, 0.0);
        self.depth.resize(n, 1);
        self.travelled.resize(n, 0.0);
        self.hit.resize(n, None);
        self.live.extend(0..n as u32);
    }
}
