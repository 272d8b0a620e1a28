"""Volumes: sharing numpy memory, histograms, classification, rendering, isosurfaces against
the command line and scikit-image, isolines."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import prism
from conftest import data_file, marschner_lobb, mesh_area, prism_bin


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_c_contiguous_float32_is_shared_not_copied():
    a = np.random.default_rng(0).random((20, 30, 40), dtype=np.float32)
    vol = prism.volume.from_numpy(a, spacing=(1, 2, 3))
    assert vol.shares_numpy and vol.to_numpy() is a
    assert vol.dims == (40, 30, 20) and vol.shape == a.shape and vol.spacing == (1, 2, 3)
    assert vol.value_range == (float(a.min()), float(a.max()))
    # A Fortran-ordered array cannot be shared as it is: one contiguous copy is made.
    f = np.asfortranarray(a)
    vf = prism.volume.from_numpy(f)
    assert vf.to_numpy() is not f and np.array_equal(vf.to_numpy(), a)
    # float64 is converted to float32 once.
    v64 = prism.volume.from_numpy(a.astype(np.float64))
    assert v64.dtype == "float32"


def test_a_large_volume_costs_no_second_copy():
    n = 384  # 226 MB of float32
    a = np.zeros((n, n, n), np.float32)
    a[n // 4 : 3 * n // 4, n // 4 : 3 * n // 4, n // 4 : 3 * n // 4] = 1.0
    before = rss_bytes()
    vol = prism.volume.from_numpy(a)
    counts, _ = vol.histogram(bins=4)
    grown = rss_bytes() - before
    assert counts.sum() == a.size
    assert grown < a.nbytes // 4, f"RSS grew by {grown / 1e6:.0f} MB for a {a.nbytes / 1e6:.0f} MB volume"


def test_histogram_matches_numpy_for_uint8():
    a = np.random.default_rng(1).integers(0, 256, (16, 17, 18), dtype=np.uint8)
    counts, edges = prism.volume.from_numpy(a).histogram(bins=256)
    ref, _ = np.histogram(a, bins=256, range=(0, 256))
    assert counts.dtype == np.uint64 and np.array_equal(counts, ref)
    assert edges[0] == 0 and edges[-1] == 256 and len(edges) == 257


def test_classify_finds_the_materials_of_a_two_value_volume():
    a = np.full((32, 32, 32), 20, np.uint8)
    a[8:24, 8:24, 8:24] = 200
    vol = prism.volume.from_numpy(a)
    materials, labels = vol.classify(labels=True)
    assert len(materials) == 2
    lo, hi = materials
    assert lo["max"] <= 200 and hi["min"] > 20 and hi["min"] <= 200
    assert labels.shape == a.shape and labels.dtype == np.uint8
    assert np.array_equal(labels == 1, a == 200)
    ct = vol.classify(preset="ct")
    assert [m["name"] for m in ct][0] == "air"


def test_engine_loads_from_its_name_and_renders():
    vol = prism.volume.load(data_file("volumes/engine_256x256x128_uint8.raw"))
    assert vol.dims == (256, 256, 128) and vol.dtype == "uint8"
    img = prism.volume.render(vol, size=(96, 64))
    assert img.shape == (64, 96, 4) and img.dtype == np.float32
    assert np.all(np.isfinite(img)) and img.min() >= 0 and img[..., 3].max() <= 1.0 + 1e-6
    assert (img[..., 3] > 0.1).mean() > 0.05  # the engine is in view
    # Premultiplied: no colour exceeds its opacity by much for a tf of colours in [0, 1].
    assert np.all(img[..., :3] <= img[..., 3:4] * 1.5 + 1e-3)
    mip = prism.volume.render(vol, mode="mip", size=(32, 32))
    assert mip.shape == (32, 32, 4)
    for method in ("shear-warp", "splat", "slices-axis", "slices-view"):
        assert prism.volume.render(vol, method, size=(32, 32), tf="ramp").shape == (32, 32, 4)


def test_volume_render_matches_the_command_line(tmp_path):
    """The same volume, transfer function, view and size through Python and `prism volume
    render`: the same pixels (the CLI composites over black, here the default background)."""
    path = data_file("volumes/engine_256x256x128_uint8.raw")
    out = tmp_path / "cli.pfm"
    subprocess.run(
        [prism_bin(), "volume", "render", str(path), "--tf", "ramp", "--size", "80x60", "--azimuth", "30", "-q", "-o", str(out)],
        check=True,
    )
    cli = prism.image.read(out)
    ours = prism.volume.render(prism.volume.load(path), tf="ramp", size=(80, 60), camera={"azimuth": 30})
    assert cli.shape == (60, 80, 3)
    np.testing.assert_allclose(ours[..., :3], cli, atol=2e-5)


def test_render_refuses_bad_options():
    vol = prism.volume.from_numpy(np.random.default_rng(2).random((8, 8, 8), dtype=np.float32))
    with pytest.raises(ValueError, match="mode"):
        prism.volume.render(vol, mode="xray")
    with pytest.raises(ValueError, match="need method=\"raycast\""):
        prism.volume.render(vol, "splat", mode="mip")
    with pytest.raises(ValueError, match="size"):
        prism.volume.render(vol, size=(0, 10))
    with pytest.raises(ValueError, match="tf"):
        prism.volume.render(vol, tf="rainbow")
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        prism.volume.render(vol, tf=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="camera"):
        prism.volume.render(vol, camera={"zoom": 2})
    tf = np.array([[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.5]], np.float32)
    assert prism.volume.render(vol, tf=tf, size=(8, 8)).shape == (8, 8, 4)


def test_load_errors_are_os_and_value_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        prism.volume.load(tmp_path / "missing.nrrd")
    bad = tmp_path / "bad.raw"
    bad.write_bytes(b"\0" * 10)
    with pytest.raises(ValueError):
        prism.volume.load(bad, dims=(4, 4, 4), dtype="uint8")
    with pytest.raises(ValueError, match="dtype"):
        prism.volume.load(bad, dims=(2, 5, 1), dtype="complex")
    with pytest.raises(ValueError, match=r"3-D array of shape \(nz, ny, nx\)"):
        prism.volume.from_numpy(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="spacing"):
        prism.volume.from_numpy(np.zeros((2, 2, 2)), spacing=(1, -1, 1))
    with pytest.raises(ValueError, match="array of numbers"):
        prism.volume.from_numpy(np.zeros((2, 2, 2), complex))


ML = 128


@pytest.fixture(scope="module")
def ml():
    return marschner_lobb(ML)


def test_isosurface_matches_the_command_line(ml):
    """`prism bench iso --ml N` on the same signal: the same triangle count and area."""
    out = subprocess.run([prism_bin(), "bench", "iso", "--ml", str(ML), "--repeats", "1", "--json"], check=True, capture_output=True, text=True)
    cli = json.loads(out.stdout.strip().splitlines()[-1])
    h = 2.0 / (ML - 1)
    vol = prism.volume.from_numpy(ml, spacing=(h, h, h), origin=(-1, -1, -1))
    v, f, n = prism.volume.isosurface(vol, 0.5)
    assert v.dtype == np.float32 and f.dtype == np.int32 and n.shape == v.shape
    assert len(f) == cli["triangles"] and len(v) == cli["vertices"]
    assert abs(mesh_area(v, f) - cli["area"]) <= 1e-4 * cli["area"]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-4)
    assert v.min() >= -1 - 1e-5 and v.max() <= 1 + 1e-5


def test_marching_cubes_is_a_drop_in_for_skimage(ml):
    measure = pytest.importorskip("skimage.measure")
    h = 2.0 / (ML - 1)
    sv, sf, sn, svals = measure.marching_cubes(ml, 0.5, spacing=(h, h, 2 * h))
    pv, pf, pn, pvals = prism.volume.marching_cubes(ml, 0.5, spacing=(h, h, 2 * h))
    assert abs(len(pf) - len(sf)) <= 0.01 * len(sf)
    sa, pa = mesh_area(sv, sf), mesh_area(pv, pf)
    assert abs(pa - sa) <= 0.01 * sa, (pa, sa)
    # Same axis order and extent.
    np.testing.assert_allclose(pv.min(axis=0), sv.min(axis=0), atol=h)
    np.testing.assert_allclose(pv.max(axis=0), sv.max(axis=0), atol=h)
    np.testing.assert_allclose(pvals, 0.5, atol=0.02)

    def facing(v, f, n):
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        return np.mean(np.einsum("ij,ij->i", fn, n[f[:, 0]]) > 0)

    # Winding and normals agree with each other the way they do in skimage.
    assert (facing(pv, pf, pn) > 0.5) == (facing(sv, sf, sn) > 0.5)
    assert np.mean(np.einsum("ij,ij->i", pn[:100], pn[:100]) > 0.99) == 1.0
    # Normals point the same way as skimage's (nearest vertices compared).
    from scipy.spatial import cKDTree

    d, idx = cKDTree(sv).query(pv[:: max(1, len(pv) // 2000)])
    dots = np.einsum("ij,ij->i", pn[:: max(1, len(pv) // 2000)], sn[idx])
    assert np.median(dots) > 0.9


def test_marching_cubes_refusals(ml):
    with pytest.raises(ValueError, match="step_size"):
        prism.volume.marching_cubes(ml, 0.5, step_size=2)
    with pytest.raises(ValueError, match="within the volume's value range"):
        prism.volume.marching_cubes(ml, 7.0)


def test_isolines_of_a_circle():
    y, x = np.mgrid[0:64, 0:64]
    field = np.hypot(x - 31.5, y - 31.5).astype(np.float32)
    lines = prism.volume.isolines(-field, -20.0)
    assert len(lines) == 1
    pts = lines[0]
    assert pts.shape[1] == 2 and np.array_equal(pts[0], pts[-1])  # closed
    r = np.hypot(pts[:, 0] - 31.5, pts[:, 1] - 31.5)
    np.testing.assert_allclose(r, 20.0, atol=0.1)
    many = prism.volume.isolines(field, [5.0, 10.0])
    assert len(many) == 2 and all(len(m) == 1 for m in many)
    with pytest.raises(ValueError, match=r"2-D array of shape \(H, W\)"):
        prism.volume.isolines(np.zeros(5), 1.0)
