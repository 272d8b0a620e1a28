"""Ray queries: against a brute-force numpy ray-triangle test, against Embree's shipped hits
on the bunny, and the argument checks."""

from __future__ import annotations

import numpy as np
import pytest

import prism
from conftest import peer_ref


def brute_force(verts, faces, o, d):
    """Closest hit of every ray against every triangle (Moller-Trumbore, float64): t in
    units of |d|, triangle id, (u, v)."""
    v = verts.astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    e1, e2 = b - a, c - a
    t_best = np.full(len(o), np.inf)
    id_best = np.full(len(o), -1)
    uv_best = np.zeros((len(o), 2))
    for i in range(len(o)):
        p = np.cross(d[i], e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o[i] - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        w = (q @ d[i]) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t >= 0)
        if hit.any():
            t = np.where(hit, t, np.inf)
            k = int(np.argmin(t))
            t_best[i], id_best[i], uv_best[i] = t[k], k, (u[k], w[k])
    return t_best, id_best, uv_best


def random_mesh(rng, n_tris=300):
    centers = rng.uniform(-1, 1, (n_tris, 3))
    verts = (centers[:, None, :] + rng.normal(0, 0.4, (n_tris, 3, 3))).reshape(-1, 3).astype(np.float32)
    faces = np.arange(3 * n_tris, dtype=np.int64).reshape(-1, 3)
    return verts, faces


@pytest.mark.parametrize("structure", prism.accel.STRUCTURES)
def test_intersect_matches_brute_force(structure):
    rng = np.random.default_rng(7)
    verts, faces = random_mesh(rng)
    o = rng.uniform(-2, 2, (400, 3))
    d = rng.normal(0, 1, (400, 3)) * rng.uniform(0.5, 3.0, (400, 1))  # not unit length
    scene = prism.accel.Scene(verts, faces, structure=structure)
    t, tri, uv = scene.intersect(o, d)
    t_ref, id_ref, uv_ref = brute_force(verts, faces, o, d)
    hit_ref = np.isfinite(t_ref)
    assert hit_ref.sum() > 100
    assert np.array_equal(np.isfinite(t), hit_ref)
    assert (tri[hit_ref] == id_ref[hit_ref]).mean() > 0.99
    np.testing.assert_allclose(t[hit_ref], t_ref[hit_ref], rtol=1e-4)
    same = hit_ref & (tri == id_ref)
    np.testing.assert_allclose(uv[same], uv_ref[same], atol=1e-3)
    assert np.all(tri[~hit_ref] == -1)
    occ = scene.occluded(o, d)
    assert np.array_equal(occ, hit_ref)


def test_tmin_tmax_bound_the_hits():
    rng = np.random.default_rng(3)
    verts, faces = random_mesh(rng)
    o = rng.uniform(-2, 2, (300, 3)).astype(np.float32)
    d = rng.normal(0, 1, (300, 3)).astype(np.float32)
    scene = prism.accel.Scene(verts, faces)
    t, _, _ = scene.intersect(o, d)
    hit = np.isfinite(t)
    # A tmax just short of each hit removes it from occlusion; per-ray arrays work.
    tmax = np.where(hit, t * 0.999, np.inf).astype(np.float32)
    t2, _, _ = scene.intersect(o, d, tmax=tmax)
    assert not np.any(np.isfinite(t2) & (t2 > tmax))
    assert np.all(~np.isfinite(t2[hit]) | (t2[hit] < t[hit]))
    # tmin past the first hit finds a later one or none.
    t3, _, _ = scene.intersect(o, d, tmin=np.where(hit, t * 1.001, 0).astype(np.float32))
    assert np.all(~np.isfinite(t3[hit]) | (t3[hit] > t[hit]))


def test_bunny_agrees_with_embree(bunny):
    rays = np.load(peer_ref("bun_zipper.rays.npy"))
    ref = np.load(peer_ref("bun_zipper.hits.npy"))
    scene = prism.accel.Scene(bunny.vertices, bunny.faces)
    for structure in ("bvh", "bvh-wide"):
        scene = prism.accel.Scene(bunny.vertices, bunny.faces, structure=structure)
        t, tri, _ = scene.intersect(rays[:, 0:3], rays[:, 3:6], rays[:, 6], rays[:, 7])
        ours_hit, ref_hit = np.isfinite(t), np.isfinite(ref[:, 0])
        both = ours_hit & ref_hit
        t_ok = np.abs(t[both] - ref[both, 0]) <= 1e-4 * np.abs(ref[both, 0])
        agree = ((~ours_hit & ~ref_hit).sum() + t_ok.sum()) / len(rays)
        assert agree >= 0.9999, (structure, agree)
        assert (tri[both] == ref[both, 1]).mean() > 0.999


def test_bad_arguments_raise_value_error():
    verts = np.zeros((3, 3), np.float32)
    faces = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match=r"vertices: expected a float32 or float64 array of shape \(N, 3\)"):
        prism.accel.Scene(np.zeros((3, 2)), faces)
    with pytest.raises(ValueError, match=r"faces: expected an integer array of shape \(M, 3\)"):
        prism.accel.Scene(verts, faces.astype(np.float32))
    with pytest.raises(ValueError, match="refers to vertex 5"):
        prism.accel.Scene(verts, np.array([[0, 1, 5]]))
    with pytest.raises(ValueError, match="structure"):
        prism.accel.Scene(verts, faces, structure="quadtree")
    scene = prism.accel.Scene(verts, faces)
    with pytest.raises(ValueError, match="same shape"):
        scene.intersect(np.zeros((4, 3)), np.ones((5, 3)))
    with pytest.raises(ValueError, match="no length"):
        scene.intersect(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"tmax: expected shape \(2,\)"):
        scene.intersect(np.zeros((2, 3)), np.ones((2, 3)), tmax=np.ones(3))


def test_empty_mesh_misses_everything():
    scene = prism.accel.Scene(np.zeros((0, 3)), np.zeros((0, 3), np.int32))
    t, tri, _ = scene.intersect(np.zeros((5, 3)), np.ones((5, 3)))
    assert np.all(np.isinf(t)) and np.all(tri == -1)
