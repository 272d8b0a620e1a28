//! The unit cube of eight samples: how its corners, edges and faces are numbered, and its
//! 48 symmetries. Shared by the case tables and the extractor.
//!
//! * Corner `c` is at `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`: bit 0 is x, bit 1 is y, bit 2 is z.
//! * Edge `e` runs along axis `a = e / 4`; `e % 4 = u + 2 v` where `u` and `v` are the
//!   coordinates of the edge along the other two axes in increasing order (y and z for an
//!   x-edge, x and z for a y-edge, x and y for a z-edge). Its first corner is the one with
//!   the lower coordinate along `a`.
//! * Face `f = 2 a + s` is the face perpendicular to axis `a` at coordinate `s`. Its four
//!   corners are listed counter-clockwise as seen from outside the cube, and face edge `k`
//!   joins face corner `k` to face corner `k + 1`.

/// The coordinates of corner `c`.
#[inline]
pub const fn corner_coords(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The corner at coordinates `p` (each 0 or 1).
#[inline]
pub const fn corner_at(p: [usize; 3]) -> usize {
    p[0] | (p[1] << 1) | (p[2] << 2)
}

/// The two corners of edge `e`, lower coordinate along the edge's axis first.
pub const fn edge_corners(e: usize) -> [usize; 2] {
    let a = e / 4;
    let u = e & 1;
    let v = (e >> 1) & 1;
    let c0 = match a {
        0 => corner_at([0, u, v]),
        1 => corner_at([u, 0, v]),
        _ => corner_at([u, v, 0]),
    };
    [c0, c0 | (1 << a)]
}

/// The edge joining corners `c0` and `c1`, if they are neighbours.
pub fn edge_between(c0: usize, c1: usize) -> Option<usize> {
    (0..12).find(|&e| {
        let [a, b] = edge_corners(e);
        (a == c0 && b == c1) || (a == c1 && b == c0)
    })
}

/// The four corners of face `f`, counter-clockwise as seen from outside the cube.
pub fn face_corners(f: usize) -> [usize; 4] {
    let a = f / 2;
    let s = f & 1;
    // (u, v) = the next two axes in cyclic order, so that u x v points along +a.
    let (ua, va) = ((a + 1) % 3, (a + 2) % 3);
    let at = |u: usize, v: usize| {
        let mut p = [0; 3];
        p[a] = s;
        p[ua] = u;
        p[va] = v;
        corner_at(p)
    };
    if s == 1 { [at(0, 0), at(1, 0), at(1, 1), at(0, 1)] } else { [at(0, 0), at(0, 1), at(1, 1), at(1, 0)] }
}

/// The four edges of face `f`: edge `k` joins face corners `k` and `k + 1`.
pub fn face_edges(f: usize) -> [usize; 4] {
    let c = face_corners(f);
    std::array::from_fn(|k| edge_between(c[k], c[(k + 1) % 4]).expect("face corners are neighbours"))
}

/// The faces (a bit set) that edge `e` lies on.
pub fn edge_faces(e: usize) -> u8 {
    static TABLE: std::sync::OnceLock<[u8; 12]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|e| (0..6).filter(|&f| face_edges(f).contains(&e)).fold(0, |m, f| m | (1 << f)))
    })[e]
}

/// True when two edges lie on a common face.
pub fn share_face(e0: usize, e1: usize) -> bool {
    edge_faces(e0) & edge_faces(e1) != 0
}

/// The midpoint of edge `e` in cube coordinates.
pub fn edge_midpoint(e: usize) -> [f64; 3] {
    let [c0, c1] = edge_corners(e);
    let (p, q) = (corner_coords(c0), corner_coords(c1));
    std::array::from_fn(|i| 0.5 * (p[i] + q[i]) as f64)
}

/// One of the 48 symmetries of the cube: `p'[i] = p[perm[i]]`, then coordinate `i` flipped
/// when bit `i` of `flip` is set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Symmetry {
    pub perm: [usize; 3],
    pub flip: u8,
}

impl Symmetry {
    /// All 48 symmetries, the identity first.
    pub fn all() -> Vec<Symmetry> {
        const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        PERMS.iter().flat_map(|&perm| (0..8).map(move |flip| Symmetry { perm, flip })).collect()
    }

    /// True when the symmetry keeps orientation (a rotation), false for a reflection.
    pub fn is_rotation(&self) -> bool {
        let odd_perm = matches!(self.perm, [0, 2, 1] | [1, 0, 2] | [2, 1, 0]);
        odd_perm == (self.flip.count_ones() % 2 == 1)
    }

    /// The image of corner `c`.
    pub fn corner(&self, c: usize) -> usize {
        let p = corner_coords(c);
        let q: [usize; 3] = std::array::from_fn(|i| p[self.perm[i]] ^ ((self.flip >> i) & 1) as usize);
        corner_at(q)
    }

    /// The image of edge `e`.
    pub fn edge(&self, e: usize) -> usize {
        let [a, b] = edge_corners(e);
        edge_between(self.corner(a), self.corner(b)).expect("symmetries keep edges")
    }

    /// The image of face `f`.
    pub fn face(&self, f: usize) -> usize {
        let mut img = face_corners(f).map(|c| self.corner(c));
        img.sort_unstable();
        (0..6)
            .find(|&g| {
                let mut h = face_corners(g);
                h.sort_unstable();
                h == img
            })
            .expect("symmetries keep faces")
    }

    /// The image of a corner sign mask (bit `c` = corner `c`).
    pub fn mask(&self, mask: u8) -> u8 {
        (0..8).filter(|&c| mask >> c & 1 == 1).fold(0, |m, c| m | (1 << self.corner(c)))
    }
}
