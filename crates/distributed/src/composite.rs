//! Sort-last compositing: every rank holds a premultiplied RGBA layer of the whole screen
//! (its brick's contribution), and the layers are joined with the *over* operator in
//! visibility order by **binary swap** (Ma et al. 1994): in round k each rank trades half
//! of its current region with the partner whose position in the order differs in bit k,
//! and composites the half it keeps, front over back. After log2(N) rounds every rank holds
//! one N-th of the final image, which rank 0 gathers.
//!
//! A rank count that is not a power of two is first folded down to one: the first 2r
//! positions (r = N - 2^floor(log2 N)) pair up with their neighbour in the order, the back
//! one sending its whole layer to the front one. That keeps the order (neighbours only), so
//! the result is still the sequential composite; it costs one full-image message for r
//! ranks, where radix-k (Peterka et al. 2009) would spread it (not built).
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
    /// Send `bytes` to `partner` and receive what it sends back (both call it).
    fn exchange(&self, partner: usize, bytes: &[u8]) -> Vec<u8>;
    fn send(&self, to: usize, bytes: &[u8]);
    fn receive(&self, from: usize) -> Vec<u8>;
}

/// Bytes this rank sent in each step of [`binary_swap`]: the fold (0 when it took no part),
/// each swap round, and the final gather.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CompositeStats {
    pub fold: usize,
    pub rounds: Vec<usize>,
    pub gather: usize,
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

/// Composite every rank's `layer` (all the same length) in the visibility `order` (ranks,
/// front first). Rank 0 gets the image; the others `None`. Every rank must call it.
pub fn binary_swap<E: Exchange>(
    e: &E,
    order: &[usize],
    layer: Vec<Rgba>,
) -> (Option<Vec<Rgba>>, CompositeStats) {
    let n = e.size();
    let mut stats = CompositeStats::default();
    let len = layer.len();
    let pos = order.iter().position(|&r| r == e.rank()).unwrap_or(0);
    let m = if n == 0 { 1 } else { 1usize << (usize::BITS - 1 - n.leading_zeros()) };
    let extra = n - m;
    let mut mine = layer;
    // Fold: positions 2i + 1 < 2 extra hand their layer to 2i, in front of them.
    let virtual_pos = if pos < 2 * extra {
        if pos % 2 == 1 {
            let b = to_bytes(&mine);
            stats.fold = b.len();
            e.send(order[pos - 1], &b);
            None
        } else {
            let back = from_bytes(&e.receive(order[pos + 1]));
            for (f, b) in mine.iter_mut().zip(back) {
                *f = over(*f, b);
            }
            Some(pos / 2)
        }
    } else {
        Some(pos - extra)
    };
    // The rank at each virtual position.
    let rank_at = |vp: usize| if vp < extra { order[2 * vp] } else { order[vp + extra] };
    let (mut lo, mut hi) = (0, len);
    if let Some(vp) = virtual_pos {
        let mut bit = 1;
        while bit < m {
            let partner = rank_at(vp ^ bit);
            let mid = lo + (hi - lo) / 2;
            let front = vp & bit == 0;
            let (keep, give) = if front { ((lo, mid), (mid, hi)) } else { ((mid, hi), (lo, mid)) };
            let b = to_bytes(&mine[give.0..give.1]);
            stats.rounds.push(b.len());
            let theirs = from_bytes(&e.exchange(partner, &b));
            for (f, t) in mine[keep.0..keep.1].iter_mut().zip(theirs) {
                *f = if front { over(*f, t) } else { over(t, *f) };
            }
            (lo, hi) = keep;
            bit <<= 1;
        }
    }
    // Gather each virtual position's region on rank 0.
    let region_of = |vp: usize| {
        let (mut lo, mut hi) = (0, len);
        let mut bit = 1;
        while bit < m {
            let mid = lo + (hi - lo) / 2;
            (lo, hi) = if vp & bit == 0 { (lo, mid) } else { (mid, hi) };
            bit <<= 1;
        }
        (lo, hi)
    };
    if e.rank() != 0 {
        if virtual_pos.is_some() {
            let b = to_bytes(&mine[lo..hi]);
            stats.gather = b.len();
            e.send(0, &b);
        }
        return (None, stats);
    }
    let mut image = vec![[0.0; 4]; len];
    for vp in 0..m {
        let (a, b) = region_of(vp);
        let r = rank_at(vp);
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
        fn exchange(&self, partner: usize, bytes: &[u8]) -> Vec<u8> {
            self.send(partner, bytes);
            self.receive(partner)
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
        let ends = threads::connect(n);
        let results: Vec<(Option<Vec<Rgba>>, CompositeStats)> = std::thread::scope(|s| {
            let handles: Vec<_> = ends
                .into_iter()
                .enumerate()
                .map(|(r, e)| {
                    let layer = layers[r].clone();
                    s.spawn(move || binary_swap(&e, order, layer))
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("rank thread")).collect()
        });
        let stats = results.iter().map(|r| r.1.clone()).collect();
        let image = results.into_iter().next().and_then(|r| r.0).expect("rank 0 gets the image");
        (image, stats)
    }

    /// Binary swap, with the fold for counts that are not powers of two, equals compositing
    /// the layers one after another in visibility order, for 1 to 8 ranks in a shuffled
    /// order and an image length that does not halve evenly.
    #[test]
    fn binary_swap_equals_sequential_over() {
        for n in 1..=8 {
            let len = 37 * 5;
            let all = layers(n, len, n as u64);
            // A visibility order that is not the rank order.
            let order: Vec<usize> = (0..n).map(|i| (n - i + n / 2) % n).collect();
            let front_first: Vec<Vec<Rgba>> = order.iter().map(|&r| all[r].clone()).collect();
            let want = sequential(&front_first);
            let (got, _) = run(n, &order, &all);
            for (g, w) in got.iter().zip(&want) {
                for c in 0..4 {
                    assert!((g[c] - w[c]).abs() < 1e-5, "{n} ranks: {g:?} vs {w:?}");
                }
            }
        }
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

    /// Each rank sends (1 - 1/N) of an image in the swap rounds (N a power of two), plus its
    /// 1/N share in the gather.
    #[test]
    fn binary_swap_sends_the_theoretical_bytes() {
        let (n, len) = (8, 1024);
        let all = layers(n, len, 3);
        let order: Vec<usize> = (0..n).collect();
        let (_, stats) = run(n, &order, &all);
        let image = len * 16;
        for (r, s) in stats.iter().enumerate() {
            assert_eq!(s.rounds.iter().sum::<usize>(), image - image / n, "rank {r}");
            assert_eq!(s.rounds.len(), 3);
            if r != 0 {
                assert_eq!(s.gather, image / n);
            }
        }
    }
}
