//! The k-d split of a volume into one brick per rank, for sort-last rendering: the longest
//! axis is cut at a sample plane, the ranks shared between the halves in proportion, and so
//! on down. Neighbouring bricks share their cut plane (both hold its samples, so every ray
//! segment interpolates inside one brick), and each brick also keeps a ghost layer of one
//! more sample plane beyond every cut for central-difference gradients.
//!
//! The tree gives the visibility order from any eye: at each cut, the side the eye is on
//! comes first. Bricks are convex and disjoint, so that order is a correct front-to-back
//! order for the *over* compositing of their images.

/// A brick: the samples `lo..=hi` (inclusive, per axis) whose box it renders, and the
/// samples `ghost_lo..=ghost_hi` it must hold (the box plus the ghost layer, clipped to the
/// volume).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Brick {
    pub lo: [usize; 3],
    pub hi: [usize; 3],
    pub ghost_lo: [usize; 3],
    pub ghost_hi: [usize; 3],
}

enum Node {
    Leaf(usize),
    Cut { axis: usize, plane: usize, front: Box<Node>, back: Box<Node> },
}

/// The split of a `dims` volume into `n` bricks.
pub struct KdSplit {
    pub bricks: Vec<Brick>,
    root: Node,
}

impl KdSplit {
    /// Refused when some brick would be less than two samples (one cell) across.
    pub fn new(dims: [usize; 3], n: usize) -> Result<KdSplit, String> {
        if n == 0 {
            return Err("no ranks to split the volume over".into());
        }
        let mut bricks = Vec::new();
        let full =
            Brick { lo: [0; 3], hi: dims.map(|d| d.saturating_sub(1)), ghost_lo: [0; 3], ghost_hi: [0; 3] };
        let root = split(full, n, &mut bricks).ok_or_else(|| {
            format!(
                "a {}x{}x{} volume is too small to split into {n} bricks of at least one cell",
                dims[0], dims[1], dims[2]
            )
        })?;
        for b in &mut bricks {
            b.ghost_lo = b.lo.map(|v| v.saturating_sub(1));
            b.ghost_hi = std::array::from_fn(|a| (b.hi[a] + 1).min(dims[a].saturating_sub(1)));
        }
        Ok(KdSplit { bricks, root })
    }

    /// Brick indices front to back as seen from `eye` (in voxel coordinates).
    pub fn visibility_order(&self, eye: [f32; 3]) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.bricks.len());
        let mut stack = vec![&self.root];
        while let Some(node) = stack.pop() {
            match node {
                Node::Leaf(i) => out.push(*i),
                Node::Cut { axis, plane, front, back } => {
                    let (near, far) = if eye[*axis] < *plane as f32 { (front, back) } else { (back, front) };
                    stack.push(far);
                    stack.push(near);
                }
            }
        }
        out
    }
}

fn split(b: Brick, n: usize, out: &mut Vec<Brick>) -> Option<Node> {
    if n == 1 {
        if (0..3).any(|a| b.hi[a] <= b.lo[a]) {
            return None;
        }
        out.push(b);
        return Some(Node::Leaf(out.len() - 1));
    }
    let axis = (0..3).max_by_key(|&a| (b.hi[a] - b.lo[a], 2 - a))?;
    let cells = b.hi[axis] - b.lo[axis];
    let n1 = n / 2;
    let plane = b.lo[axis] + (cells * n1 + n / 2) / n;
    if plane <= b.lo[axis] || plane >= b.hi[axis] {
        return None;
    }
    let (mut f, mut k) = (b, b);
    f.hi[axis] = plane;
    k.lo[axis] = plane;
    let front = split(f, n1, out)?;
    let back = split(k, n - n1, out)?;
    Some(Node::Cut { axis, plane, front: Box::new(front), back: Box::new(back) })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bricks tile the volume's cells exactly once, for 1 to 9 bricks.
    #[test]
    fn bricks_cover_every_cell_once() {
        let dims = [17, 12, 9];
        for n in 1..=9 {
            let s = KdSplit::new(dims, n).expect("splits");
            assert_eq!(s.bricks.len(), n);
            let mut count = vec![0u8; 16 * 11 * 8];
            for b in &s.bricks {
                for z in b.lo[2]..b.hi[2] {
                    for y in b.lo[1]..b.hi[1] {
                        for x in b.lo[0]..b.hi[0] {
                            count[(z * 11 + y) * 16 + x] += 1;
                        }
                    }
                }
                for a in 0..3 {
                    assert!(b.ghost_lo[a] <= b.lo[a] && b.ghost_hi[a] >= b.hi[a]);
                }
            }
            assert!(count.iter().all(|&c| c == 1), "{n} bricks");
        }
    }

    /// Front to back: a brick nearer the eye along the cut comes first.
    #[test]
    fn visibility_order_follows_the_eye() {
        let s = KdSplit::new([33, 9, 9], 2).expect("splits");
        assert_eq!(s.bricks[0].hi[0], 16);
        assert_eq!(s.visibility_order([-10.0, 4.0, 4.0]), vec![0, 1]);
        assert_eq!(s.visibility_order([50.0, 4.0, 4.0]), vec![1, 0]);
        let s4 = KdSplit::new([33, 33, 9], 4).expect("splits");
        let o = s4.visibility_order([40.0, -5.0, 4.0]);
        assert_eq!(o.len(), 4);
        // The first brick holds the corner nearest the eye.
        let first = s4.bricks[o[0]];
        assert!(first.hi[0] == 32 && first.lo[1] == 0, "{first:?}");
    }

    #[test]
    fn too_small_volumes_are_refused() {
        assert!(KdSplit::new([3, 2, 2], 4).is_err());
        assert!(KdSplit::new([5, 2, 2], 4).is_ok());
    }
}
