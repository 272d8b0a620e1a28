//! Each strategy (s, t) as its own image, weighted and unweighted, for short paths: the
//! debugging view pbrt-v4 writes with `--write-partial-images`. The weighted images of one
//! path length sum to that length's share of the render; each unweighted one is on its own
//! an estimate of it (where its strategy can find the light at all).

use super::splat::SplatBuffer;
use glam::Vec2;
use prism_core::{Filter, HdrImage, Rgb};

pub struct StrategyImages {
    width: usize,
    height: usize,
    /// Longest path (in segments) kept.
    pub max_len: usize,
    weighted: Vec<SplatBuffer>,
    unweighted: Vec<SplatBuffer>,
}

/// One strategy's images, normalised by the samples per pixel.
pub struct StrategyImage {
    pub s: usize,
    pub t: usize,
    pub weighted: HdrImage,
    pub unweighted: HdrImage,
}

/// Position of (s, t) among the strategies of paths of up to its length: paths of n
/// segments have the n + 1 strategies s = 0..=n.
#[inline]
fn index(s: usize, t: usize) -> usize {
    let n = s + t - 1;
    (n - 1) * (n + 2) / 2 + s
}

impl StrategyImages {
    pub fn new(width: usize, height: usize, max_len: usize) -> Self {
        let count = index(max_len, 1) + 1;
        let make = || (0..count).map(|_| SplatBuffer::new(width, height, Filter::Box)).collect();
        StrategyImages { width, height, max_len, weighted: make(), unweighted: make() }
    }

    /// Add strategy (s, t)'s unweighted contribution `c` with MIS weight `w` at film point `p`.
    #[inline]
    pub fn add(&self, s: usize, t: usize, p: Vec2, c: Rgb, w: f32) {
        if s + t < 2 || s + t - 1 > self.max_len || c.max_element() <= 0.0 {
            return;
        }
        let i = index(s, t);
        self.weighted[i].add(p, c * w);
        self.unweighted[i].add(p, c);
    }

    /// Every strategy's images after `spp` samples per pixel.
    pub fn images(&self, spp: u32) -> Vec<StrategyImage> {
        let k = 1.0 / spp.max(1) as f32;
        let image = |b: &SplatBuffer| HdrImage {
            width: self.width,
            height: self.height,
            pixels: b.to_rgb().iter().map(|p| Rgb::new(p[0], p[1], p[2]) * k).collect(),
        };
        let mut out = Vec::new();
        for n in 1..=self.max_len {
            for s in 0..=n {
                let t = n + 1 - s;
                let i = index(s, t);
                out.push(StrategyImage {
                    s,
                    t,
                    weighted: image(&self.weighted[i]),
                    unweighted: image(&self.unweighted[i]),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::index;

    #[test]
    fn strategies_have_consecutive_indices() {
        let mut next = 0;
        for n in 1..8 {
            for s in 0..=n {
                assert_eq!(index(s, n + 1 - s), next);
                next += 1;
            }
        }
    }
}
