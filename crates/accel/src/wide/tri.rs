//! The triangle-specialised wide BVH: triangles copied into leaf order, four to a
//! structure-of-arrays packet, tested four at a time.

use super::lanes::{F4, LaneMath, Lanes};
use super::{
    BoxRay, Closest, MAX_ITEMS, WideBvhN, WideNodeN, any_core, closest_core, is_leaf_ref, leaf_parts,
    leaf_ref,
};
use crate::bvh::Bvh;
use prism_core::shape::{Triangle, WatertightRay};
use prism_core::{Aabb, Ray};

/// Four triangles, structure-of-arrays: `v[vertex][axis][lane]`. Unused lanes hold NaN
/// vertices, which no ray hits, and the id `u32::MAX`.
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tri4 {
    pub(crate) v: [[[f32; 4]; 3]; 3],
    pub(crate) ids: [u32; 4],
}

const _: () = assert!(size_of::<Tri4>() == 160);

impl Tri4 {
    const UNUSED: Tri4 = Tri4 { v: [[[f32::NAN; 4]; 3]; 3], ids: [u32::MAX; 4] };

    fn set(&mut self, lane: usize, t: &Triangle, id: u32) {
        for (j, v) in t.v.iter().enumerate() {
            for a in 0..3 {
                self.v[j][a][lane] = v[a];
            }
        }
        self.ids[lane] = id;
    }

    #[inline]
    pub(crate) fn triangle(&self, lane: usize) -> Triangle {
        let v = |j: usize| [self.v[j][0][lane], self.v[j][1][lane], self.v[j][2][lane]];
        Triangle::new(v(0), v(1), v(2))
    }
}

/// The per-ray part of the watertight test (as [`WatertightRay::new`] computes it), with
/// the origin's coordinates permuted into the sheared frame and broadcast to the lanes.
#[derive(Clone, Copy)]
pub(crate) struct TriRay<L> {
    /// The axes `kx, ky, kz`: `kz` is the direction's dominant axis.
    pub(crate) k: [usize; 3],
    pub(crate) o: [L; 3],
    pub(crate) s: [L; 3],
    /// The ray, for lanes that need the scalar test's f64 recomputation (rare: its
    /// [`WatertightRay`] is only made then).
    pub(crate) ray: Ray,
}

impl<L: LaneMath> TriRay<L> {
    #[inline(always)]
    pub(crate) fn new(ray: &Ray) -> Self {
        Self::sheared(ray, prism_core::shape::watertight_shear(ray.dir))
    }

    /// The lanes for `ray` given its shear `(k, s)` (from `watertight_shear`), which rays
    /// prepared at two widths compute once.
    #[inline(always)]
    pub(crate) fn sheared(ray: &Ray, (k, s): ([usize; 3], [f32; 3])) -> Self {
        let o = [ray.origin.x, ray.origin.y, ray.origin.z, 0.0];
        TriRay {
            k,
            o: [L::splat(o[k[0] & 3]), L::splat(o[k[1] & 3]), L::splat(o[k[2] & 3])],
            s: s.map(L::splat),
            ray: *ray,
        }
    }
}

/// The vectorised watertight test: the same operations in the same order as
/// [`Triangle::intersect_watertight`], so every lane's answer is bit-identical to it.
/// Returns the lanes hit within `[t_min, t_max]`, the lanes whose edge functions came out
/// exactly zero (the scalar test redoes those in f64; the caller must ask it), and `t`.
#[inline(always)]
pub(crate) fn hit4<L: Lanes>(p: &Tri4, r: &TriRay<L>, t_min: L, t_max: L) -> (u32, u32, L) {
    hit_lanes(|j, a| L::load(&p.v[j][a]), r, t_min, t_max)
}

/// A vertex `[x, y, z]` (in the ray's permuted axes) in the ray's sheared frame.
#[inline(always)]
fn shear_vertex<L: LaneMath>([x, y, z]: [L; 3], r: &TriRay<L>) -> (L, L, L) {
    let (x, y, z) = (x - r.o[0], y - r.o[1], z - r.o[2]);
    (x - r.s[0] * z, y - r.s[1] * z, z)
}

/// [`hit4`] over any lanes: `load(j, axis)` gives that coordinate of vertex `j` per lane
/// (one packet's four, or two packets' eight).
#[inline(always)]
pub(crate) fn hit_lanes<L: LaneMath>(
    load: impl Fn(usize, usize) -> L,
    r: &TriRay<L>,
    t_min: L,
    t_max: L,
) -> (u32, u32, L) {
    let [kx, ky, kz] = r.k;
    let sz = r.s[2];
    // (No closure here: a closure is compiled without the AVX2 feature of the callers that
    // inline this, and LLVM then left the `Avx` intrinsics inside it as calls.)
    let (ax, ay, az) = shear_vertex([load(0, kx), load(0, ky), load(0, kz)], r);
    let (bx, by, bz) = shear_vertex([load(1, kx), load(1, ky), load(1, kz)], r);
    let (cx, cy, cz) = shear_vertex([load(2, kx), load(2, ky), load(2, kz)], r);
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = L::splat(0.0);
    let exact_zero = (u.eq(zero) | v.eq(zero) | w.eq(zero)).bits();
    let neg = u.lt(zero) | v.lt(zero) | w.lt(zero);
    let pos = u.gt(zero) | v.gt(zero) | w.gt(zero);
    let det = u + v + w;
    let t_scaled = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
    let t = t_scaled * (L::splat(1.0) / det);
    let in_range = t_min.le(t) & t.le(t_max);
    let ok = in_range.bits() & !(neg & pos).bits() & !det.eq(zero).bits() & !exact_zero;
    (ok, exact_zero, t)
}

/// A `W`-wide BVH over triangles stored in its leaves (see the [module docs](super)); use
/// it as [`WideTriangleBvh`] (4-wide) or [`WideTriangleBvh8`].
///
/// Triangle ids are positions in the slice given to [`WideTriangleBvh::build`];
/// triangles with non-finite vertices are left out. Answers are those of the watertight
/// test ([`Triangle::intersect_watertight`]) over the ray's interval.
#[derive(Clone, Default, Debug)]
pub struct WideTriangleBvhN<const W: usize> {
    pub(crate) nodes: Vec<WideNodeN<W>>,
    pub(crate) packets: Vec<Tri4>,
    tri_count: usize,
    /// Whether traversals use the AVX2 box test (8-wide trees on CPUs with AVX2).
    pub(crate) avx2: bool,
}

/// The 4-wide triangle BVH.
pub type WideTriangleBvh = WideTriangleBvhN<4>;
/// The 8-wide triangle BVH.
pub type WideTriangleBvh8 = WideTriangleBvhN<8>;

/// The box around a triangle; [`Aabb::EMPTY`] (left out of trees) if a vertex is not
/// finite.
#[inline]
pub fn triangle_bounds(t: &Triangle) -> Aabb {
    if !t.v.iter().all(|v| v.is_finite()) {
        return Aabb::EMPTY;
    }
    Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])
}

impl<const W: usize> WideTriangleBvhN<W> {
    /// Build a binary SAH tree over the triangles' boxes (with the wide module's fast
    /// builder), collapse it by the SAH with the cost of four-triangle packets (see
    /// [`WideTriangleBvhN::from_bvh`]) and copy the triangles into leaf order.
    pub fn build(tris: &[Triangle]) -> Self {
        let (nodes, ids) = super::build::build(&Self::triangle_boxes(tris));
        let wide = WideBvhN::<W>::from_binary(&nodes, ids, super::collapse::Plan::Sah(super::costs::<W>(4)));
        Self::from_wide(&wide, tris)
    }

    /// Build with spatial splits (SBVH, Stich et al. 2009): triangles that straddle a
    /// splitting plane may sit in two leaves. Slower to build; faster to trace where long
    /// triangles overlap (architecture), about the same on fine meshes.
    pub fn build_spatial(tris: &[Triangle]) -> Self {
        let (nodes, ids) = super::spatial::build_spatial(tris);
        let wide = WideBvhN::<W>::from_binary(&nodes, ids, super::collapse::Plan::Sah(super::costs::<W>(4)));
        Self::from_wide(&wide, tris)
    }

    /// The boxes the builders use: [`triangle_bounds`] of each triangle.
    pub fn triangle_boxes(tris: &[Triangle]) -> Vec<Aabb> {
        if tris.len() >= 4096 {
            use rayon::prelude::*;
            tris.par_iter().with_min_len(1024).map(triangle_bounds).collect()
        } else {
            tris.iter().map(triangle_bounds).collect()
        }
    }

    /// Collapse `bvh` (built over [`WideTriangleBvhN::triangle_boxes`] of `tris`) with the SAH,
    /// pricing leaves by their packets of four triangles (leaves of up to 12 triangles).
    pub fn from_bvh(bvh: &Bvh, tris: &[Triangle]) -> Self {
        Self::from_wide(&WideBvhN::<W>::collapse(bvh, super::collapse::Plan::Sah(super::costs::<W>(4))), tris)
    }

    /// Build with the greedy collapse, subtrees of up to `merge` triangles merged into one
    /// leaf (0 keeps the binary tree's leaves).
    pub fn build_greedy(tris: &[Triangle], merge: usize) -> Self {
        let bvh = Bvh::build(&Self::triangle_boxes(tris));
        Self::from_wide(&WideBvhN::<W>::from_bvh_greedy(&bvh, merge), tris)
    }

    /// Copy `tris` into the leaf order of `wide` (built over their boxes, one per triangle,
    /// or by spatial splits, whose leaves may name a triangle more than once).
    pub fn from_wide(wide: &WideBvhN<W>, tris: &[Triangle]) -> Self {
        let mut nodes = wide.nodes().to_vec();
        let ids = wide.prim_indices();
        // Number the packets leaf by leaf in node order, then gather the triangles (the
        // scattered reads) in parallel: `pk` holds each packet's first index into `ids`
        // and its triangle count.
        let mut pk: Vec<(u32, u32)> = Vec::with_capacity(ids.len() / 2 + 1);
        for n in &mut nodes {
            for r in &mut n.refs {
                if *r == super::EMPTY_REF || !is_leaf_ref(*r) {
                    continue;
                }
                let (first, count) = leaf_parts(*r);
                *r = leaf_ref(pk.len(), count);
                pk.extend(
                    (first..first + count).step_by(4).map(|f| (f as u32, (first + count - f).min(4) as u32)),
                );
                assert!(pk.len() <= MAX_ITEMS, "too many triangles for a wide BVH");
            }
        }
        let pack = |&(first, n): &(u32, u32)| {
            let mut p = Tri4::UNUSED;
            for (lane, &id) in ids[first as usize..(first + n) as usize].iter().enumerate() {
                p.set(lane, &tris[id as usize], id);
            }
            p
        };
        let packets: Vec<Tri4> = if pk.len() >= 4096 {
            use rayon::prelude::*;
            pk.par_iter().with_min_len(1024).map(pack).collect()
        } else {
            pk.iter().map(pack).collect()
        };
        let at = pk.len();
        debug_assert_eq!(packets.len(), at);
        WideTriangleBvhN { nodes, packets, tri_count: tris.len(), avx2: super::use_avx2::<W>() }
    }

    /// Whether traversals use the AVX2 box test (8-wide trees on CPUs that have it).
    pub fn uses_avx2(&self) -> bool {
        self.avx2
    }

    /// Turn the AVX2 box test off (or back on, where available): the answers are the same,
    /// only the speed differs.
    pub fn with_avx2(mut self, on: bool) -> Self {
        self.avx2 = on && super::use_avx2::<W>();
        self
    }

    pub fn nodes(&self) -> &[WideNodeN<W>] {
        &self.nodes
    }

    /// Number of triangles in the slice it was built over.
    pub fn triangle_count(&self) -> usize {
        self.tri_count
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, WideNodeN::bounds)
    }

    /// Shape of the tree (`bytes` counts nodes and triangle packets).
    pub fn stats(&self) -> super::WideStats {
        super::node_stats(&self.nodes, self.packets.len() * size_of::<Tri4>())
    }

    /// Memory of nodes and triangle packets.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * size_of::<WideNodeN<W>>() + self.packets.len() * size_of::<Tri4>()
    }

    /// Test the packets of leaf `(first, count)`, offering hits to `st`.
    #[inline(always)]
    pub(crate) fn leaf_closest(&self, first: usize, count: usize, tr: &TriRay<F4>, st: &mut Closest) {
        for p in &self.packets[first..first + count.div_ceil(4)] {
            let (ok, zero, t) = hit4(p, tr, F4::splat(st.ray.t_min), F4::splat(st.ray.t_max));
            if ok | zero != 0 {
                offer_lanes(p, ok, zero, &t.store(), &tr.ray, st);
            }
        }
    }

    /// The nearest hit `(triangle id, t)` within the ray's interval; exact ties go to the
    /// lowest id (as in [`Bvh::closest_hit`]).
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<(u32, f32)> {
        #[cfg(target_arch = "x86_64")]
        if W == 8 && self.avx2 {
            // SAFETY: `avx2` is only set on CPUs with AVX2 (`use_avx2`).
            return unsafe { super::tri_avx::closest_hit(self, ray) };
        }
        let tr = TriRay::<F4>::new(ray);
        // (AVX2 took the ray above: the baseline box test is the one left.)
        closest_core::<BoxRay<F4>, W>(
            &self.nodes,
            ray,
            |first, count, st| self.leaf_closest(first, count, &tr, st),
            |first, _| super::prefetch(self.packets.as_ptr().wrapping_add(first), 3),
        )
    }

    /// Whether any triangle of leaf `(first, count)` is hit within the ray's interval.
    #[inline(always)]
    pub(crate) fn leaf_any(&self, first: usize, count: usize, tr: &TriRay<F4>) -> bool {
        let (t_min, t_max) = (F4::splat(tr.ray.t_min), F4::splat(tr.ray.t_max));
        self.packets[first..first + count.div_ceil(4)].iter().any(|p| {
            let (ok, zero, _) = hit4(p, tr, t_min, t_max);
            ok != 0 || zero_lanes_hit(p, zero, &tr.ray)
        })
    }

    /// Whether any triangle is hit within the ray's interval.
    #[inline]
    pub fn any_hit(&self, ray: &Ray) -> bool {
        #[cfg(target_arch = "x86_64")]
        if W == 8 && self.avx2 {
            // SAFETY: as in `closest_hit`.
            return unsafe { super::tri_avx::any_hit(self, ray) };
        }
        // Made at the first leaf: many shadow rays enter none.
        let mut tr = None;
        any_core::<BoxRay<F4>, W>(&self.nodes, ray, |first, count| {
            self.leaf_any(first, count, tr.get_or_insert_with(|| TriRay::<F4>::new(ray)))
        })
    }
}

/// Offer packet `p`'s lanes in `ok | zero` (their distances in `t`) to `st`, in lane
/// order; the lanes in `zero` are decided by the scalar test (in f64) over `st`'s interval.
#[inline(always)]
pub(crate) fn offer_lanes(p: &Tri4, ok: u32, zero: u32, t: &[f32], ray: &Ray, st: &mut Closest) {
    let mut m = (ok | zero) & 0xf;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        let ti = if zero >> i & 1 == 0 {
            Some(t[i])
        } else {
            let mut w = WatertightRay::new(ray);
            (w.t_min, w.t_max) = (st.ray.t_min, st.ray.t_max);
            p.triangle(i).intersect_watertight(&w).map(|h| h.t)
        };
        if let Some(ti) = ti {
            st.offer(p.ids[i], ti);
        }
    }
}

/// Whether one of packet `p`'s lanes in `zero` (exact zeros of the edge functions) is hit,
/// by the scalar test.
#[inline(always)]
pub(crate) fn zero_lanes_hit(p: &Tri4, mut zero: u32, ray: &Ray) -> bool {
    zero &= 0xf;
    while zero != 0 {
        let i = zero.trailing_zeros() as usize;
        zero &= zero - 1;
        if p.triangle(i).intersect_watertight(&WatertightRay::new(ray)).is_some() {
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::lanes::Scalar;
    use glam::Vec3A;
    use prism_core::sampling::{Sampler, uniform_sphere};

    /// Every lane of the vectorised test equals the scalar watertight test, bit for bit,
    /// on both lane implementations, including rays through shared vertices and edges.
    #[test]
    fn packet_test_is_the_scalar_test() {
        let mut s = Sampler::new(3, 0, 0);
        let mut v = || Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0;
        let mut tris: Vec<Triangle> = (0..64).map(|_| Triangle { v: [v(), v(), v()] }).collect();
        // Integer grids give exact zeros in the edge functions.
        for i in 0..16 {
            let (x, y) = ((i % 4) as f32 - 2.0, (i / 4) as f32 - 2.0);
            tris.push(Triangle::new([x, y, 0.0], [x + 1.0, y, 0.0], [x, y + 1.0, 0.0]));
        }
        let mut packs = Vec::new();
        for (c, chunk) in tris.chunks(4).enumerate() {
            let mut p = Tri4::UNUSED;
            for (l, t) in chunk.iter().enumerate() {
                p.set(l, t, (c * 4 + l) as u32);
            }
            packs.push(p);
        }
        let mut s = Sampler::new(4, 0, 0);
        for i in 0..20_000 {
            let ray = if i % 2 == 0 {
                let o = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32()) * 6.0 - 3.0;
                Ray::new(o, uniform_sphere(s.next_2d()))
            } else {
                let (x, y) =
                    ((s.next_f32() * 8.0).floor() * 0.5 - 2.0, (s.next_f32() * 8.0).floor() * 0.5 - 2.0);
                let d = if i % 4 == 1 { Vec3A::NEG_Z } else { Vec3A::new(s.next_f32() - 0.5, 0.0, -1.0) };
                Ray::new(Vec3A::new(x, y, 1.0), d)
            }
            .with_t_max(if i % 3 == 0 { 2.0 } else { f32::INFINITY });
            let wr = WatertightRay::new(&ray);
            let a = TriRay::<F4>::new(&ray);
            let b = TriRay::<Scalar>::new(&ray);
            for p in &packs {
                let (ok, zero, t) = hit4(p, &a, F4::splat(ray.t_min), F4::splat(ray.t_max));
                let (ok2, zero2, t2) = hit4(p, &b, Scalar::splat(ray.t_min), Scalar::splat(ray.t_max));
                assert_eq!((ok, zero), (ok2, zero2));
                for l in 0..4 {
                    let want = p.triangle(l).intersect_watertight(&wr).map(|h| h.t);
                    if zero >> l & 1 == 1 {
                        continue;
                    }
                    let got = (ok >> l & 1 == 1).then(|| t.store()[l]);
                    assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "lane {l} ray {ray:?}");
                    assert_eq!(got.map(f32::to_bits), (ok2 >> l & 1 == 1).then(|| t2.store()[l].to_bits()));
                }
            }
        }
    }
}
