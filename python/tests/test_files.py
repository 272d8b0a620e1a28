"""Meshes and images as arrays, radiosity's coloured mesh and energy bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

import prism
from conftest import marschner_lobb


def test_bunny_loads_in_file_order(bunny):
    assert bunny.vertices.shape == (35947, 3) and bunny.faces.shape == (69451, 3)
    assert bunny.vertices.dtype == np.float32 and bunny.faces.dtype == np.int32


@pytest.mark.parametrize("ext", ["ply", "obj", "gltf", "glb"])
def test_mesh_round_trip(tmp_path, ext):
    v, f, n = prism.volume.isosurface(marschner_lobb(24), 0.5)
    path = tmp_path / f"ml.{ext}"
    prism.mesh.save(path, v, f, normals=n)
    m = prism.mesh.load(path)
    # Triangles in the same order with the same corners (OBJ readers may renumber vertices).
    assert m.faces.shape == f.shape
    np.testing.assert_allclose(m.vertices[m.faces], v[f], atol=1e-5)
    np.testing.assert_allclose(m.normals[m.faces], n[f], atol=1e-3)
    again = tmp_path / f"again.{ext}"
    prism.mesh.save(again, m)  # anything with vertices and faces
    m2 = prism.mesh.load(again)
    np.testing.assert_allclose(m2.vertices[m2.faces], v[f], atol=1e-5)


def test_mesh_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        prism.mesh.load(tmp_path / "none.ply")
    with pytest.raises(ValueError, match="mesh files must be"):
        prism.mesh.save(tmp_path / "x.stl", np.zeros((3, 3)), np.array([[0, 1, 2]]))
    bad = tmp_path / "bad.ply"
    bad.write_text("ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")
    with pytest.raises(ValueError):
        prism.mesh.load(bad)
    with pytest.raises(ValueError, match="one row per vertex"):
        prism.mesh.save(tmp_path / "y.ply", np.zeros((3, 3)), np.array([[0, 1, 2]]), normals=np.zeros((2, 3)))


def test_image_round_trip(tmp_path):
    img = np.random.default_rng(0).random((5, 7, 3), dtype=np.float32) * 4
    prism.image.write(tmp_path / "a.exr", img)
    assert np.array_equal(prism.image.read(tmp_path / "a.exr"), img)
    prism.image.write(tmp_path / "a.png", img / 4)
    png = prism.image.read(tmp_path / "a.png")
    np.testing.assert_allclose(png, img / 4, atol=0.01)
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        prism.image.write(tmp_path / "b.exr", np.zeros((4, 4)))


def test_radiosity_of_the_cornell_box():
    sol = prism.radiosity.solve("cornell", element_size=0.25)
    n = len(sol.vertices)
    assert sol.faces.shape[1] == 3 and sol.radiance.shape == (n, 3) and sol.radiosity.shape == (n, 3)
    np.testing.assert_allclose(sol.radiosity, sol.radiance * np.pi, rtol=1e-5)
    e = sol.energy
    total = np.array(e["absorbed"]) + np.array(e["unshot"]) + np.array(e["lost"])
    np.testing.assert_allclose(total, e["emitted"], rtol=1e-3)
    # The box is open at the front: about a third of the light leaves through it.
    assert 0.2 < e["lost_share"] < 0.5
    assert sol.stats["elements"] > 100 and sol.stats["method"] == "progressive"
    # The light's neighbourhood is brighter than the floor's far corners.
    assert sol.radiance.max() > 1.0
    with pytest.raises(ValueError, match="unknown radiosity method"):
        prism.radiosity.solve("cornell", method="monte-carlo")
