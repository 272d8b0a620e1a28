//! Sort-last compositing: every rank holds a premultiplied RGBA layer of the whole screen
//! (its brick's contribution), and the layers are joined with the *over* operator in
//! visibility order by **radix-k** (Peterka et al. 2009), of which **binary swap** (Ma et
//! al. 1994) is the case of every factor 2. The rank count N is factored, N = k_0 k_1 ...
//! (its prime factors). A rank's position in the visibility order, written in that mixed
//! radix, names its group in each round: in round r the k_r ranks whose positions differ
//! only in digit r split their current region into k_r parts, each keeps the part of its
//! digit, receives that part from the others and composites the k_r pieces front to back.
//! Digit 0 is the lowest, so each round joins runs of positions that are consecutive in the
//! order, and the result is the sequential composite for any N. After the last round every
//! rank holds one N-th of the image, which rank 0 gathers.
//!
//! Every rank sends (1 - 1/N) of an image over the rounds, as binary swap does for powers of
//! two; a count that is not one no longer idles ranks (the fold that handed whole layers to
//! a neighbour first is gone). A prime count is one round of direct send.
//!
//! The algorithm runs over any [`Exchange`]: MPI in [`crate::cluster`], threads in the
//! tests, so the schedule is checked without MPI.

/// A premultiplied colour and opacity.
pub type Rgba = [f32; 4];

/// `front` over `back`, premultiplied: `c = f + (1 - a_f) b`.
#[inline]
pub fn over(front: Rgba, back: Rgba) -> Rgba {
    let k = 1.0 - front[3];
    [front[0] + k * back[0], front[1] + k * back[1], front[2] + k * back[2], front[3] + k * back[3]]
}

/// The layers, front first, composited one after another (the reference binary swap must
/// equal).
pub fn sequential(layers: &[Vec<Rgba>]) -> Vec<Rgba> {
    let n = layers.first().map_or(0, Vec::len);
    let mut out = vec![[0.0; 4]; n];
    for layer in layers.iter().rev() {
        for (o, &f) in out.iter_mut().zip(layer) {
            *o = over(f, *o);
        }
    }
    out
}

/// Messages between ranks: how compositing talks, whatever carries the bytes.
pub trait Exchange {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Send `bytes` to `to` while receiving the message from `from` (a ring shift within a
    /// group: no deadlock when every member sends a large image at once).
    fn shift(&self, to: usize, bytes: &[u8], from: usize) -> Vec<u8>;
    fn send(&self, to: usize, bytes: &[u8]);
    fn receive(&self, from: usize) -> Vec<u8>;
}

/// Bytes this rank sent in each round of [`radix_k`], and in the final gather.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CompositeStats {
    pub rounds: Vec<usize>,
    pub gather: usize,
}

/// The factors of `n` radix-k runs on: its prime factors, smallest first (all 2 for a power
/// of two: binary swap).
pub fn factors(n: usize) -> Vec<usize> {
    let (mut n, mut f, mut out) = (n.max(1), 2, Vec::new());
    while n > 1 {
        while n % f == 0 {
            out.push(f);
            n /= f;
        }
        f += 1;
        if f * f > n && n > 1 {
            out.push(n);
            break;
        }
    }
    out
}

fn to_bytes(p: &[Rgba]) -> Vec<u8> {
    p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect()
}

fn from_bytes(b: &[u8]) -> Vec<Rgba> {
    b.chunks_exact(16)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            [f(0), f(4), f(8), f(12)]
        })
        .collect()
}

/// Part `j` of `k` of the region `[lo, hi)`.
fn part(lo: usize, hi: usize, j: usize, k: usize) -> (usize, usize) {
    (lo + (hi - lo) * j / k, lo + (hi - lo) * (j + 1) / k)
}

/// The region the rank at visibility position `pos` holds after every round.
fn region_of(pos: usize, len: usize, factors: &[usize]) -> (usize, usize) {
    let (mut lo, mut hi, mut stride) = (0, len, 1);
    for &k in factors {
        (lo, hi) = part(lo, hi, (pos / stride) % k, k);
        stride *= k;
    }
    (lo, hi)
}

/// Composite every rank's `layer` (all the same length) in the visibility `order` (ranks,
/// front first) by radix-k over `factors` (their product the rank count; see
/// [`factors`]). Rank 0 gets the image; the others `None`. Every rank must call it.
pub fn radix_k<E: Exchange>(
    e: &E,
    order: &[usize],
    layer: Vec<Rgba>,
    factors: &[usize],
) -> (Option<Vec<Rgba>>, CompositeStats) {
    let n = e.size();
    assert_eq!(factors.iter().product::<usize>().max(1), n.max(1), "factors of {n}");
    let mut stats = CompositeStats::default();
    let len = layer.len();
    let pos = order.iter().position(|&r| r == e.rank()).unwrap_or(0);
    let mut mine = layer;
    let (mut lo, mut hi, mut stride) = (0, len, 1);
    for &k in factors {
        let digit = (pos / stride) % k;
        // The group: positions that differ from this one in this digit only.
        let member = |j: usize| order[pos - digit * stride + j * stride];
        let keep = part(lo, hi, digit, k);
        let mut pieces: Vec<Option<Vec<Rgba>>> = vec![None; k];
        let mut sent = 0;
        for s in 1..k {
            let (to, from) = ((digit + s) % k, (digit + k - s) % k);
            let (a, b) = part(lo, hi, to, k);
            let bytes = to_bytes(&mine[a..b]);
            sent += bytes.len();
            pieces[from] = Some(from_bytes(&e.shift(member(to), &bytes, member(from))));
        }
        stats.rounds.push(sent);
        // Front to back: the member with digit 0 is the front of the group's run.
        let own = mine[keep.0..keep.1].to_vec();
        pieces[digit] = Some(own);
        let mut acc = pieces.pop().flatten().unwrap_or_default();
        while let Some(p) = pieces.pop() {
            for (b, f) in acc.iter_mut().zip(p.unwrap_or_default()) {
                *b = over(f, *b);
            }
        }
        mine[keep.0..keep.1].copy_from_slice(&acc[..keep.1 - keep.0]);
        (lo, hi) = keep;
        stride *= k;
    }
    if e.rank() != 0 {
        let b = to_bytes(&mine[lo..hi]);
        stats.gather = b.len();
        e.send(0, &b);
        return (None, stats);
    }
    let mut image = vec![[0.0; 4]; len];
    for (p, &r) in order.iter().enumerate() {
        let (a, b) = region_of(p, len, factors);
        if r == 0 {
            image[a..b].copy_from_slice(&mine[a..b]);
        } else {
            let got = from_bytes(&e.receive(r));
            let k = got.len().min(b - a);
            image[a..a + k].copy_from_slice(&got[..k]);
        }
    }
    (Some(image), stats)
}

/// [`radix_k`] over the prime [`factors`] of the rank count.
pub fn composite<E: Exchange>(
    e: &E,
    order: &[usize],
    layer: Vec<Rgba>,
) -> (Option<Vec<Rgba>>, CompositeStats) {
    radix_k(e, order, layer, &factors(e.size()))
}

/// An [`Exchange`] between threads of one process (one channel per ordered pair of ranks),
/// for testing the schedule without MPI.
pub mod threads {
    use super::Exchange;
    use std::sync::mpsc::{Receiver, Sender, channel};

    pub struct ThreadExchange {
        rank: usize,
        to: Vec<Sender<Vec<u8>>>,
        from: Vec<Receiver<Vec<u8>>>,
    }

    /// `n` connected ends, one per rank.
    pub fn connect(n: usize) -> Vec<ThreadExchange> {
        let mut senders: Vec<Vec<Option<Sender<Vec<u8>>>>> =
            (0..n).map(|_| (0..n).map(|_| None).collect()).collect();
        let mut receivers: Vec<Vec<Option<Receiver<Vec<u8>>>>> =
            (0..n).map(|_| (0..n).map(|_| None).collect()).collect();
        for a in 0..n {
            for b in 0..n {
                let (s, r) = channel();
                senders[a][b] = Some(s); // a sends to b
                receivers[b][a] = Some(r); // b receives from a
            }
        }
        senders
            .into_iter()
            .zip(receivers)
            .enumerate()
            .map(|(rank, (to, from))| ThreadExchange {
                rank,
                to: to.into_iter().flatten().collect(),
                from: from.into_iter().flatten().collect(),
            })
            .collect()
    }

    impl Exchange for ThreadExchange {
        fn rank(&self) -> usize {
            self.rank
        }
        fn size(&self) -> usize {
            self.to.len()
        }
        fn shift(&self, to: usize, bytes: &[u8], from: usize) -> Vec<u8> {
            // (Channels do not block the sender, so sending first cannot deadlock.)
            self.send(to, bytes);
            self.receive(from)
        }
        fn send(&self, to: usize, bytes: &[u8]) {
            // (A receiver gone means its thread panicked; the test fails there.)
            let _ = self.to[to].send(bytes.to_vec());
        }
        fn receive(&self, from: usize) -> Vec<u8> {
            self.from[from].recv().unwrap_or_default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random premultiplied layers: colour at most the opacity.
    fn layers(n: usize, len: usize, seed: u64) -> Vec<Vec<Rgba>> {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                (0..len)
                    .map(|_| {
                        let a = next();
                        [a * next(), a * next(), a * next(), a]
                    })
                    .collect()
            })
            .collect()
    }

    fn run(n: usize, order: &[usize], layers: &[Vec<Rgba>]) -> (Vec<Rgba>, Vec<CompositeStats>) {
        run_with(n, order, layers, &factors(n))
    }

    fn run_with(
        n: usize,
        order: &[usize],
        layers: &[Vec<Rgba>],
        factors: &[usize],
    ) -> (Vec<Rgba>, Vec<CompositeStats>) {
        let ends = threads::connect(n);
        let results: Vec<(Option<Vec<Rgba>>, CompositeStats)> = std::thread::scope(|s| {
            let handles: Vec<_> = ends
                .into_iter()
                .enumerate()
                .map(|(r, e)| {
                    let layer = layers[r].clone();
                    s.spawn(move || radix_k(&e, order, layer, factors))
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("rank thread")).collect()
        });
        let stats = results.iter().map(|r| r.1.clone()).collect();
        let image = results.into_iter().next().and_then(|r| r.0).expect("rank 0 gets the image");
        (image, stats)
    }

    /// Radix-k equals compositing the layers one after another in visibility order, for 1
    /// to 12 ranks over their prime factors and over other factorings of 6, 8 and 12 (binary
    /// swap, direct send, mixed radices in both orders), in a shuffled order and an image
    /// length that does not divide evenly.
    #[test]
    fn radix_k_equals_sequential_over() {
        let mut cases: Vec<(usize, Vec<usize>)> = (1..=12).map(|n| (n, factors(n))).collect();
        cases.extend([
            (6, vec![6]),
            (6, vec![3, 2]),
            (8, vec![4, 2]),
            (8, vec![8]),
            (12, vec![4, 3]),
            (12, vec![3, 4]),
            (12, vec![2, 6]),
        ]);
        for (n, f) in cases {
            let len = 37 * 5;
            let all = layers(n, len, n as u64);
            // A visibility order that is not the rank order.
            let order: Vec<usize> = (0..n).map(|i| (n - i + n / 2) % n).collect();
            let front_first: Vec<Vec<Rgba>> = order.iter().map(|&r| all[r].clone()).collect();
            let want = sequential(&front_first);
            let (got, _) = run_with(n, &order, &all, &f);
            for (g, w) in got.iter().zip(&want) {
                for c in 0..4 {
                    assert!((g[c] - w[c]).abs() < 1e-5, "{n} ranks, factors {f:?}: {g:?} vs {w:?}");
                }
            }
        }
    }

    #[test]
    fn factors_are_the_prime_factors() {
        assert_eq!(factors(1), Vec::<usize>::new());
        assert_eq!(factors(8), vec![2, 2, 2]);
        assert_eq!(factors(12), vec![2, 2, 3]);
        assert_eq!(factors(9), vec![3, 3]);
        assert_eq!(factors(7), vec![7]);
        assert_eq!(factors(50), vec![2, 5, 5]);
    }

    /// The order matters: composited in the reverse order the image differs (so the test
    /// above would catch a swap that ignored it).
    #[test]
    fn compositing_order_matters() {
        let all = layers(4, 64, 7);
        let order = [0, 1, 2, 3];
        let (got, _) = run(4, &order, &all);
        let rev: Vec<Vec<Rgba>> = all.iter().rev().cloned().collect();
        let wrong = sequential(&rev);
        let max = got.iter().zip(&wrong).map(|(a, b)| (a[0] - b[0]).abs()).fold(0.0f32, f32::max);
        assert!(max > 0.05, "front-to-back and back-to-front agree ({max})");
    }

    /// Each rank sends (1 - 1/N) of an image over the rounds, plus its 1/N share in the
    /// gather: for a power of two (binary swap, one round per factor 2) and for counts that
    /// are not (where the old fold sent whole layers).
    #[test]
    fn radix_k_sends_the_theoretical_bytes() {
        let len = 2 * 720;
        for (n, rounds) in [(8, 3), (6, 2), (12, 3), (5, 1)] {
            let all = layers(n, len, 3);
            let order: Vec<usize> = (0..n).collect();
            let (_, stats) = run(n, &order, &all);
            let image = len * 16;
            for (r, s) in stats.iter().enumerate() {
                assert_eq!(s.rounds.iter().sum::<usize>(), image - image / n, "{n} ranks, rank {r}");
                assert_eq!(s.rounds.len(), rounds);
                if r != 0 {
                    assert_eq!(s.gather, image / n);
                }
            }
        }
    }
}
