//! The polygon-aligned BSP tree of sections 11.5 and 11.6 of the notes: built by choosing a
//! polygon, putting it in a node, sorting every other polygon in front of, behind or into its
//! plane (splitting those that span it), and recursing on each side; traversed back to front
//! for the painter's algorithm, or front to back.
//!
//! Polygons are planar and convex, given by their vertices. A polygon's front is the side its
//! normal points to, the normal following the right-hand rule of the vertex order. Pieces
//! made by splitting remember the polygon they came from and are named as in the notes: a
//! polygon `B` cut in two gives `B1` (behind) and `B2` (in front); when a numbered piece is
//! cut again, the front part keeps its name and the back part takes the next number (`D2`
//! cut gives `D2` and `D3`).

mod geometry;

pub use geometry::{Side, polygon_area, split};

use geometry::{classify, fit_plane};
use glam::{Vec3, Vec3A};
use prism_core::Ray;
use prism_core::shape::{InsideTest, Plane, Polygon};

/// Which polygon of a list becomes the node (step 1 of the algorithm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplitChoice {
    /// The first polygon of the list, as in the notes' worked example.
    First,
    /// The candidate with the lowest `splits * split_weight + |front - back|`, where
    /// `splits` is how many polygons of the list its plane would cut and `front`, `back`
    /// count the polygons wholly on each side. `candidates` evenly spaced polygons of the
    /// list are scored (0, or at least the list's length, scores all of them); ties go to the
    /// earlier polygon.
    Balanced { split_weight: f32, candidates: usize },
}

impl SplitChoice {
    /// Splits weighted 8 against imbalance, scoring every polygon.
    pub const BALANCED: SplitChoice = SplitChoice::Balanced { split_weight: 8.0, candidates: 0 };
}

/// How to build a tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BspConfig {
    pub choice: SplitChoice,
    /// Vertices this close to a plane count as on it. `None`: 1e-5 of the scene's diagonal.
    pub epsilon: Option<f32>,
}

impl Default for BspConfig {
    fn default() -> Self {
        BspConfig { choice: SplitChoice::First, epsilon: None }
    }
}

impl From<SplitChoice> for BspConfig {
    fn from(choice: SplitChoice) -> Self {
        BspConfig { choice, epsilon: None }
    }
}

/// A polygon in the tree: an input polygon, or a piece of one cut by other polygons' planes.
/// Its id is its index in [`BspTree::pieces`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PieceId(pub u32);

/// An input polygon or a piece of one.
#[derive(Clone, Debug)]
pub struct Piece {
    pub vertices: Vec<Vec3>,
    /// Index of the input polygon it came from.
    pub source: usize,
    /// The source's name, plus a number if it was split: `B1`, `D3`.
    pub name: String,
    /// The source polygon's plane (the piece lies in it, within the tree's epsilon).
    pub plane: Plane,
    polygon: Option<Polygon>,
    numbered: bool,
}

impl Piece {
    /// The piece as a ray-testable polygon (`None` for a piece too thin to have a normal).
    pub fn polygon(&self) -> Option<&Polygon> {
        self.polygon.as_ref()
    }

    pub fn area(&self) -> f32 {
        polygon_area(&self.vertices)
    }
}

/// A node: the plane of the polygon chosen for it, that polygon and any coplanar ones, and
/// the subtrees of polygons in front of and behind the plane.
#[derive(Clone, Debug)]
pub struct BspNode {
    pub plane: Plane,
    /// The chosen piece first, then the coplanar ones in list order.
    pub pieces: Vec<PieceId>,
    pub front: Option<usize>,
    pub back: Option<usize>,
}

/// Size figures of a built tree.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BspStats {
    /// Input polygons.
    pub polygons: usize,
    /// Input polygons left out (fewer than 3 vertices, non-finite or without area).
    pub skipped: usize,
    /// Pieces in the tree: kept polygons plus one per split.
    pub pieces: usize,
    /// Polygons (or pieces) cut in two by a node's plane.
    pub splits: usize,
    pub nodes: usize,
    /// Nodes on the longest path from the root (0 for an empty tree, 1 for a lone node).
    pub depth: u32,
}

/// A polygon-aligned BSP tree.
#[derive(Clone, Debug)]
pub struct BspTree {
    nodes: Vec<BspNode>,
    pieces: Vec<Piece>,
    root: Option<usize>,
    stats: BspStats,
    eps: f32,
}

/// Default names: `A`..`Z`, then `AA`, `AB`, ...
fn default_name(mut i: usize) -> String {
    let mut s = Vec::new();
    loop {
        s.push(b'A' + (i % 26) as u8);
        if i < 26 {
            break;
        }
        i = i / 26 - 1;
    }
    s.reverse();
    String::from_utf8(s).unwrap()
}

struct Builder {
    pieces: Vec<Piece>,
    nodes: Vec<BspNode>,
    source_names: Vec<String>,
    next_number: Vec<u32>,
    choice: SplitChoice,
    eps: f32,
    splits: usize,
    depth: u32,
}

impl Builder {
    fn make_polygon(v: &[Vec3]) -> Option<Polygon> {
        Polygon::new(v.iter().map(|&p| Vec3A::from(p)).collect(), InsideTest::EdgeSide)
    }

    /// Step 1: the index in `list` of the polygon to put in the node.
    fn choose(&self, list: &[PieceId]) -> usize {
        let SplitChoice::Balanced { split_weight, candidates } = self.choice else {
            return 0;
        };
        let m = list.len();
        let c = if candidates == 0 || candidates >= m { m } else { candidates };
        let mut best = (f32::INFINITY, 0);
        for k in 0..c {
            let ci = k * m / c;
            let plane = self.pieces[list[ci].0 as usize].plane;
            let (mut front, mut back, mut spans) = (0i64, 0i64, 0i64);
            for (j, q) in list.iter().enumerate() {
                if j == ci {
                    continue;
                }
                match classify(&self.pieces[q.0 as usize].vertices, &plane, self.eps) {
                    Side::Front => front += 1,
                    Side::Behind => back += 1,
                    Side::Spanning => spans += 1,
                    Side::Coplanar => {}
                }
            }
            let score = spans as f32 * split_weight + (front - back).abs() as f32;
            if score < best.0 {
                best = (score, ci);
            }
        }
        best.1
    }

    /// Step 3c: cut piece `q` by `plane`. The front part keeps `q`'s id; the back part is a
    /// new piece.
    fn split_piece(&mut self, q: PieceId, plane: &Plane) -> (PieceId, PieceId) {
        let (fv, bv) = split(&self.pieces[q.0 as usize].vertices, plane, self.eps);
        let src = self.pieces[q.0 as usize].source;
        let mut number = || {
            let n = self.next_number[src];
            self.next_number[src] += 1;
            format!("{}{n}", self.source_names[src])
        };
        let back_name = number();
        let front_name = if self.pieces[q.0 as usize].numbered { None } else { Some(number()) };
        let old = &mut self.pieces[q.0 as usize];
        let back = Piece {
            polygon: Self::make_polygon(&bv),
            vertices: bv,
            source: src,
            name: back_name,
            plane: old.plane,
            numbered: true,
        };
        old.polygon = Self::make_polygon(&fv);
        old.vertices = fv;
        if let Some(n) = front_name {
            old.name = n;
        }
        old.numbered = true;
        self.pieces.push(back);
        self.splits += 1;
        (q, PieceId(self.pieces.len() as u32 - 1))
    }

    /// The algorithm of section 11.5, on an explicit stack (front lists first, as in the
    /// notes) so deep trees do not overflow the call stack. Returns the root.
    fn build(&mut self, list: Vec<PieceId>) -> Option<usize> {
        // (list, parent node and whether this is its front child, depth)
        let mut work = vec![(list, None::<(usize, bool)>, 1u32)];
        let mut root = None;
        while let Some((list, parent, depth)) = work.pop() {
            if list.is_empty() {
                continue;
            }
            self.depth = self.depth.max(depth);
            // 1-2: choose a polygon and make a node for it.
            let ci = self.choose(&list);
            let p = list[ci];
            let plane = self.pieces[p.0 as usize].plane;
            let mut node = BspNode { plane, pieces: vec![p], front: None, back: None };
            // 3: sort the others.
            let (mut front, mut back) = (Vec::new(), Vec::new());
            for (j, &q) in list.iter().enumerate() {
                if j == ci {
                    continue;
                }
                match classify(&self.pieces[q.0 as usize].vertices, &plane, self.eps) {
                    Side::Front => front.push(q),
                    Side::Behind => back.push(q),
                    Side::Coplanar => node.pieces.push(q),
                    Side::Spanning => {
                        let (f, b) = self.split_piece(q, &plane);
                        front.push(f);
                        back.push(b);
                    }
                }
            }
            let me = self.nodes.len();
            self.nodes.push(node);
            match parent {
                None => root = Some(me),
                Some((n, true)) => self.nodes[n].front = Some(me),
                Some((n, false)) => self.nodes[n].back = Some(me),
            }
            // 4-5: the front list, then the back list (popped in that order).
            work.push((back, Some((me, false)), depth + 1));
            work.push((front, Some((me, true)), depth + 1));
        }
        root
    }
}

/// A traversal work item.
enum Item {
    Visit(usize),
    Draw(usize),
}

impl BspTree {
    /// Build over `polygons` (planar, convex), named `A`, `B`, ... in input order.
    pub fn build(polygons: &[Vec<Vec3>], config: impl Into<BspConfig>) -> BspTree {
        let names: Vec<String> = (0..polygons.len()).map(default_name).collect();
        Self::build_named(polygons, &names, config)
    }

    /// Build with a name per polygon (pieces are named after their source).
    pub fn build_named(
        polygons: &[Vec<Vec3>],
        names: &[impl AsRef<str>],
        config: impl Into<BspConfig>,
    ) -> BspTree {
        assert_eq!(names.len(), polygons.len(), "one name per polygon");
        let config = config.into();
        let (lo, hi) = polygons
            .iter()
            .flatten()
            .filter(|p| p.is_finite())
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let diag = if lo.x <= hi.x { (hi - lo).length() } else { 0.0 };
        let eps = config.epsilon.unwrap_or(1e-5 * diag);
        let mut b = Builder {
            pieces: Vec::new(),
            nodes: Vec::new(),
            source_names: names.iter().map(|n| n.as_ref().to_owned()).collect(),
            next_number: vec![1; polygons.len()],
            choice: config.choice,
            eps,
            splits: 0,
            depth: 0,
        };
        for (i, v) in polygons.iter().enumerate() {
            if let Some(plane) = fit_plane(v) {
                b.pieces.push(Piece {
                    vertices: v.clone(),
                    source: i,
                    name: b.source_names[i].clone(),
                    plane,
                    polygon: Builder::make_polygon(v),
                    numbered: false,
                });
            }
        }
        let kept = b.pieces.len();
        let root = b.build((0..kept as u32).map(PieceId).collect());
        let stats = BspStats {
            polygons: polygons.len(),
            skipped: polygons.len() - kept,
            pieces: b.pieces.len(),
            splits: b.splits,
            nodes: b.nodes.len(),
            depth: b.depth,
        };
        BspTree { nodes: b.nodes, pieces: b.pieces, root, stats, eps }
    }

    pub fn root(&self) -> Option<usize> {
        self.root
    }

    /// Nodes in the order they were made (depth first, front before back; the root is 0).
    pub fn nodes(&self) -> &[BspNode] {
        &self.nodes
    }

    /// Every piece; each is in exactly one node.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    pub fn piece(&self, id: PieceId) -> &Piece {
        &self.pieces[id.0 as usize]
    }

    /// The piece called `name`, if any.
    pub fn find(&self, name: &str) -> Option<PieceId> {
        self.pieces.iter().position(|p| p.name == name).map(|i| PieceId(i as u32))
    }

    pub fn stats(&self) -> BspStats {
        self.stats
    }

    /// The distance under which a vertex counts as on a plane.
    pub fn epsilon(&self) -> f32 {
        self.eps
    }

    /// The tree as text: a node is its pieces' names joined by `/`, followed, if it has
    /// children, by `(front back)` with `.` for a missing child. The notes' example reads
    /// `A(B2(D2 C2(D3 .)) B1(D1 C1))`.
    pub fn outline(&self) -> String {
        fn rec(t: &BspTree, n: Option<usize>, out: &mut String) {
            let Some(n) = n else {
                out.push('.');
                return;
            };
            let node = &t.nodes[n];
            let names: Vec<&str> = node.pieces.iter().map(|&p| t.piece(p).name.as_str()).collect();
            out.push_str(&names.join("/"));
            if node.front.is_some() || node.back.is_some() {
                out.push('(');
                rec(t, node.front, out);
                out.push(' ');
                rec(t, node.back, out);
                out.push(')');
            }
        }
        let mut s = String::new();
        if self.root.is_some() {
            rec(self, self.root, &mut s);
        }
        s
    }

    /// Every piece in painter's order as seen from `eye`, farthest first (section 11.6): at
    /// each node, if the eye is in front of the plane, the back subtree, then the node's
    /// polygons, then the front subtree; if behind, the reverse. An eye exactly in the plane
    /// sees the node's polygons edge on: the notes draw the front subtree then the back one,
    /// and the (invisible) node polygons are listed between them so every piece appears once.
    pub fn back_to_front(&self, eye: Vec3) -> Vec<PieceId> {
        self.painter(eye, false)
    }

    /// The reverse of [`BspTree::back_to_front`], by the mirrored traversal: nearest first,
    /// for occlusion-style rendering that stops once the screen is covered.
    pub fn front_to_back(&self, eye: Vec3) -> Vec<PieceId> {
        self.painter(eye, true)
    }

    fn painter(&self, eye: Vec3, near_first: bool) -> Vec<PieceId> {
        let eye = Vec3A::from(eye);
        let mut out = Vec::with_capacity(self.pieces.len());
        let mut stack: Vec<Item> = self.root.map(Item::Visit).into_iter().collect();
        while let Some(item) = stack.pop() {
            match item {
                Item::Draw(n) => {
                    let p = &self.nodes[n].pieces;
                    if near_first {
                        out.extend(p.iter().rev());
                    } else {
                        out.extend(p.iter());
                    }
                }
                Item::Visit(n) => {
                    let node = &self.nodes[n];
                    let s = node.plane.signed_distance(eye);
                    let (far, near) = if s > 0.0 { (node.back, node.front) } else { (node.front, node.back) };
                    let (first, last) = if near_first { (near, far) } else { (far, near) };
                    // Pushed in reverse: `first` is popped first.
                    stack.extend(last.map(Item::Visit));
                    stack.push(Item::Draw(n));
                    stack.extend(first.map(Item::Visit));
                }
            }
        }
        out
    }

    /// The nearest piece the ray hits within its interval, and the distance. Walks the tree
    /// front to back along the ray, clipping the ray to each side of each plane, and stops
    /// once the best hit is nearer than the next cell. Exact ties go to the lower id.
    pub fn closest_hit(&self, ray: &Ray) -> Option<(PieceId, f32)> {
        enum Step {
            Node(usize, f32, f32),
            Pieces(usize),
        }
        let mut r = *ray;
        let mut best: Option<(PieceId, f32)> = None;
        let mut stack: Vec<Step> =
            self.root.map(|n| Step::Node(n, ray.t_min, ray.t_max)).into_iter().collect();
        let origin_scale = ray.origin.abs().max_element();
        while let Some(step) = stack.pop() {
            match step {
                Step::Pieces(n) => {
                    for &p in &self.nodes[n].pieces {
                        let Some(h) = self.piece(p).polygon().and_then(|poly| poly.intersect(&r)) else {
                            continue;
                        };
                        let better = best.is_none_or(|(bp, bt)| h.t < bt || (h.t == bt && p < bp));
                        if better && h.t >= r.t_min {
                            best = Some((p, h.t));
                            r.t_max = h.t;
                        }
                    }
                }
                Step::Node(n, tmin, tmax) => {
                    if tmin > r.t_max {
                        continue;
                    }
                    let node = &self.nodes[n];
                    let nd = node.plane.normal.dot(ray.dir);
                    let dist = node.plane.signed_distance(ray.origin);
                    // Pieces on a side may reach `eps` past the plane, and the pieces' own
                    // planes are fitted to their vertices: widen every decision.
                    let pos_slack = 2.0 * self.eps + 1e-6 * (dist.abs() + origin_scale);
                    let push = |stack: &mut Vec<Step>, c: Option<usize>, a: f32, b: f32| {
                        if let Some(c) = c {
                            stack.push(Step::Node(c, a, b));
                        }
                    };
                    if nd == 0.0 {
                        let (side, other) =
                            if dist >= 0.0 { (node.front, node.back) } else { (node.back, node.front) };
                        if dist.abs() <= pos_slack {
                            push(&mut stack, other, tmin, tmax);
                        }
                        stack.push(Step::Pieces(n));
                        push(&mut stack, side, tmin, tmax);
                        continue;
                    }
                    let tp = -dist / nd;
                    let sl = pos_slack / nd.abs() + 1e-6 * tp.abs();
                    let (first, second) =
                        if nd > 0.0 { (node.back, node.front) } else { (node.front, node.back) };
                    if tp >= tmax + sl {
                        push(&mut stack, first, tmin, tmax);
                    } else if tp <= tmin - sl {
                        push(&mut stack, second, tmin, tmax);
                    } else {
                        push(&mut stack, second, (tp - sl).max(tmin), tmax);
                        stack.push(Step::Pieces(n));
                        push(&mut stack, first, tmin, (tp + sl).min(tmax));
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_empty_trees() {
        assert_eq!(default_name(0), "A");
        assert_eq!(default_name(25), "Z");
        assert_eq!(default_name(26), "AA");
        assert_eq!(default_name(27), "AB");
        let t = BspTree::build(&[], SplitChoice::First);
        assert_eq!(t.root(), None);
        assert_eq!(t.outline(), "");
        assert!(t.back_to_front(Vec3::ZERO).is_empty());
        assert_eq!(t.closest_hit(&Ray::new(Vec3A::ZERO, Vec3A::X)), None);
        let t = BspTree::build(&[vec![Vec3::ZERO, Vec3::X]], SplitChoice::First);
        assert_eq!(t.stats().skipped, 1);
        assert_eq!(t.stats().depth, 0);
    }

    #[test]
    fn coplanar_polygons_share_a_node() {
        let quad = |x: f32, z: f32| {
            vec![Vec3::new(x, 0.0, z), Vec3::new(x + 1.0, 0.0, z), Vec3::new(x + 1.0, 1.0, z)]
        };
        let t = BspTree::build(&[quad(0.0, 0.0), quad(2.0, 0.0), quad(0.0, 1.0)], SplitChoice::First);
        assert_eq!(t.outline(), "A/B(C .)");
        assert_eq!(t.stats().depth, 2);
        // From above (+z, the normal's side): the lower pair first, then C.
        let order: Vec<_> =
            t.back_to_front(Vec3::new(0.5, 0.5, 5.0)).iter().map(|&p| t.piece(p).name.clone()).collect();
        assert_eq!(order, ["A", "B", "C"]);
        let order: Vec<_> =
            t.front_to_back(Vec3::new(0.5, 0.5, 5.0)).iter().map(|&p| t.piece(p).name.clone()).collect();
        assert_eq!(order, ["C", "B", "A"]);
    }
}
