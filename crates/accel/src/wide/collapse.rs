//! Collapsing the binary tree into a wide one, greedily or by the surface-area heuristic.
//!
//! Both keep the binary tree's topology: a wide node's children are binary nodes below the
//! binary node it was made from, and a wide leaf is a whole binary subtree (its primitives
//! are one contiguous range, since binary leaves cover the index array in order).

use super::{MAX_ITEMS, MAX_WIDE_LEAF, WideNodeN, leaf_ref};
use crate::build::area64;
use crate::node::BvhNode;

/// Binary subtrees with more primitives than this are collapsed as parallel tasks.
const PAR_PRIMS: u32 = 1 << 15;

/// How to collapse.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Plan {
    /// Open the child with the largest area until the node is full; subtrees of at most
    /// `merge` primitives become leaves.
    Greedy { merge: usize },
    /// The partition of the binary tree into wide nodes and leaves of least expected cost
    /// (dynamic programming over the binary tree, after Ylitie, Karras and Laine 2017).
    Sah(Costs),
}

/// The SAH cost model, in units of one box test of a whole wide node.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Costs {
    /// Cost of entering a leaf at all (the traversal step, fetching its data).
    pub(crate) leaf: f32,
    /// Cost per group of `group` primitives tested together (1 for one at a time, 4 for
    /// triangle packets).
    pub(crate) per_group: f32,
    pub(crate) group: u32,
    /// Largest leaf (at most [`MAX_WIDE_LEAF`]).
    pub(crate) max_leaf: u32,
}

/// The wide node array, depth-first (a node's children follow it), root first.
pub(crate) fn collapse<const W: usize>(bin: &[BvhNode], prims: usize, plan: Plan) -> Vec<WideNodeN<W>> {
    if bin.is_empty() {
        return Vec::new();
    }
    assert!(prims <= MAX_ITEMS, "too many primitives for a wide BVH");
    // First primitive and primitive count of every binary subtree: children follow their
    // parent and leaves cover the index array in order, so a subtree is one range.
    let ranges = bottom_up(bin, (0u32, 0u32), &|i, kids| match kids {
        None => (bin[i].prim_range().start as u32, bin[i].prim_count()),
        Some((l, r)) => (l.0, l.1 + r.1),
    });
    let (leafy, cost) = match plan {
        Plan::Greedy { merge } => {
            let merge = merge.min(MAX_WIDE_LEAF) as u32;
            ((0..bin.len()).map(|i| bin[i].is_leaf() || ranges[i].1 <= merge).collect(), Vec::new())
        }
        Plan::Sah(costs) => sah::<W>(bin, &ranges, &costs),
    };
    let c = Collapser { bin, ranges: &ranges, leafy, cost };
    let chunks = c.node(0);
    let mut out = Vec::with_capacity(chunks.iter().map(Vec::len).sum());
    for ch in chunks {
        out.extend(ch);
    }
    out
}

/// The dynamic programme: `cost[n][j - 1]` is the least expected cost of representing binary
/// subtree `n` by at most `j` slots of a wide node (`j = 1`: one slot, a leaf or a wide node
/// of its own), and `leafy[n]` whether that one slot is best a leaf. Areas are relative to
/// the root's, so costs are expected box tests per ray.
fn sah<const W: usize>(bin: &[BvhNode], ranges: &[(u32, u32)], c: &Costs) -> (Vec<bool>, Vec<[f32; W]>) {
    let root_area = area64(&bin[0].bounds()).max(f64::MIN_POSITIVE);
    let max_leaf = c.max_leaf.min(MAX_WIDE_LEAF as u32);
    let both = bottom_up(bin, (false, [0f32; W]), &|i, kids| {
        let n = &bin[i];
        let a = (area64(&n.bounds()) / root_area) as f32;
        let p = ranges[i].1;
        // Binary leaves hold at most 8 primitives, within every `max_leaf`.
        let leaf = if p <= max_leaf || n.is_leaf() {
            a * (c.leaf + c.per_group * p.div_ceil(c.group) as f32)
        } else {
            f32::INFINITY
        };
        let Some(((_, l), (_, r))) = kids else {
            return (true, [leaf; W]);
        };
        // split[j - 1]: the children share j slots.
        let mut split = [f32::INFINITY; W];
        for j in 2..=W {
            for k in 1..j {
                split[j - 1] = split[j - 1].min(l[k - 1] + r[j - k - 1]);
            }
        }
        let node = a + split[W - 1];
        let one = leaf.min(node);
        let mut cost = [one; W];
        for j in 2..=W {
            cost[j - 1] = one.min(split[j - 1]);
        }
        (leaf <= node, cost)
    });
    both.into_iter().unzip()
}

/// Binary subtrees of at least this many nodes run the bottom-up passes as parallel tasks.
const PAR_NODES: usize = 1 << 14;

/// `f(i, children's values)` for every binary node `i`, children first (`None` for leaves).
/// A subtree is a contiguous range of the depth-first array, so large ones are computed as
/// parallel tasks on disjoint slices.
fn bottom_up<T, F>(bin: &[BvhNode], fill: T, f: &F) -> Vec<T>
where
    T: Copy + Send,
    F: Fn(usize, Option<(&T, &T)>) -> T + Sync,
{
    fn subtree<T: Copy + Send, F: Fn(usize, Option<(&T, &T)>) -> T + Sync>(
        bin: &[BvhNode],
        base: usize,
        out: &mut [T],
        f: &F,
    ) {
        if out.len() < PAR_NODES {
            for j in (0..out.len()).rev() {
                let n = &bin[base + j];
                out[j] = if n.is_leaf() {
                    f(base + j, None)
                } else {
                    let (l, r) = (out[j + 1], out[j + n.right_offset() as usize]);
                    f(base + j, Some((&l, &r)))
                };
            }
            return;
        }
        // More than one node, so `base` is interior.
        let ro = bin[base].right_offset() as usize;
        let (head, rest) = out.split_at_mut(1);
        let (left, right) = rest.split_at_mut(ro - 1);
        rayon::join(|| subtree(bin, base + 1, left, f), || subtree(bin, base + ro, right, f));
        head[0] = f(base, Some((&left[0], &right[0])));
    }
    let mut out = vec![fill; bin.len()];
    subtree(bin, 0, &mut out, f);
    out
}

struct Collapser<'a, const W: usize> {
    bin: &'a [BvhNode],
    ranges: &'a [(u32, u32)],
    /// Whether a binary node, as one slot, becomes a leaf.
    leafy: Vec<bool>,
    /// The SAH programme's costs (empty for the greedy plan).
    cost: Vec<[f32; W]>,
}

impl<const W: usize> Collapser<'_, W> {
    fn is_leaf(&self, i: usize) -> bool {
        self.leafy[i]
    }

    /// Up to `W` binary nodes that become the children of the wide node made from `i`.
    fn children(&self, i: usize) -> ([usize; W], usize) {
        let mut kids = [i; W];
        if self.is_leaf(i) {
            // Only the root gets here as a leaf: a tree that is one leaf holds it as the
            // root's only child.
            return (kids, 1);
        }
        if !self.cost.is_empty() {
            let mut n = 0;
            let (l, r) = self.split(i, W);
            self.distribute(i + 1, l, &mut kids, &mut n);
            self.distribute(i + self.bin[i].right_offset() as usize, r, &mut kids, &mut n);
            return (kids, n);
        }
        let mut n = 1;
        // Open `i` itself, then keep opening the interior child with the largest area.
        loop {
            if n == W {
                break;
            }
            let pick = (0..n).filter(|&k| !self.is_leaf(kids[k])).max_by(|&a, &b| {
                area64(&self.bin[kids[a]].bounds()).total_cmp(&area64(&self.bin[kids[b]].bounds()))
            });
            let Some(k) = pick else { break };
            let c = kids[k];
            kids[k] = c + 1;
            kids[n] = c + self.bin[c].right_offset() as usize;
            n += 1;
        }
        (kids, n)
    }

    /// How interior node `i`'s children best share `j` slots: `(left's, right's)`.
    fn split(&self, i: usize, j: usize) -> (usize, usize) {
        let (l, r) = (&self.cost[i + 1], &self.cost[i + self.bin[i].right_offset() as usize]);
        let k =
            (1..j).min_by(|&a, &b| (l[a - 1] + r[j - a - 1]).total_cmp(&(l[b - 1] + r[j - b - 1]))).unwrap();
        (k, j - k)
    }

    /// The slots binary subtree `n` takes when given at most `j` of them.
    fn distribute(&self, n: usize, j: usize, kids: &mut [usize; W], count: &mut usize) {
        let c = &self.cost[n];
        if j == 1 || self.bin[n].is_leaf() || c[j - 1] >= c[0] {
            kids[*count] = n;
            *count += 1;
            return;
        }
        let (l, r) = self.split(n, j);
        self.distribute(n + 1, l, kids, count);
        self.distribute(n + self.bin[n].right_offset() as usize, r, kids, count);
    }

    /// The wide subtree made from binary node `i`, as chunks whose concatenation is its
    /// depth-first array, with node references relative to its first node. Large subtrees
    /// collapse their children as parallel tasks.
    fn node(&self, i: usize) -> Vec<Vec<WideNodeN<W>>> {
        if self.ranges[i].1 < PAR_PRIMS {
            let mut out = Vec::new();
            self.node_serial(i, &mut out);
            return vec![out];
        }
        let (kids, n) = self.children(i);
        let mut sub: [Option<Vec<Vec<WideNodeN<W>>>>; W] = std::array::from_fn(|_| None);
        rayon::scope(|s| {
            for (slot, out) in sub.iter_mut().enumerate().take(n) {
                let k = kids[slot];
                if !self.is_leaf(k) {
                    s.spawn(move |_| *out = Some(self.node(k)));
                }
            }
        });
        let mut me = WideNodeN::<W>::EMPTY;
        let mut chunks = vec![Vec::new()];
        let mut next = 1usize;
        for slot in 0..n {
            let k = kids[slot];
            let (first, count) = self.ranges[k];
            let b = self.bin[k].bounds();
            match sub[slot].take() {
                None => me.set_child(slot, &b, leaf_ref(first as usize, count as usize), count),
                Some(mut child) => {
                    let len: usize = child.iter().map(Vec::len).sum();
                    rebase(&mut child, next as u32);
                    me.set_child(slot, &b, next as u32, count);
                    next += len;
                    chunks.extend(child);
                }
            }
        }
        chunks[0].push(me);
        chunks
    }

    /// Append the wide subtree made from binary node `i` to `out` (references relative to
    /// the start of `out`).
    fn node_serial(&self, i: usize, out: &mut Vec<WideNodeN<W>>) {
        let (kids, n) = self.children(i);
        let me = out.len();
        out.push(WideNodeN::<W>::EMPTY);
        for (slot, &k) in kids.iter().enumerate().take(n) {
            let (first, count) = self.ranges[k];
            let b = self.bin[k].bounds();
            if self.is_leaf(k) {
                out[me].set_child(slot, &b, leaf_ref(first as usize, count as usize), count);
            } else {
                let at = out.len();
                out[me].set_child(slot, &b, at as u32, count);
                self.node_serial(k, out);
            }
        }
    }
}

/// Shift the node references of a subtree built on its own by `by` (its position in the
/// parent's array).
fn rebase<const W: usize>(chunks: &mut [Vec<WideNodeN<W>>], by: u32) {
    for ch in chunks {
        for n in ch {
            for r in &mut n.refs {
                if !super::is_leaf_ref(*r) {
                    *r += by;
                }
            }
        }
    }
}
