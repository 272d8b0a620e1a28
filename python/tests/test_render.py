"""Rendering: the Cornell box against Mitsuba's reference as the Rust test checks it, the
same image as the command line for the same seed, aux buffers, a scene built in Python,
and Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import prism
from conftest import peer_ref, prism_bin


def relmse(a, b):
    return float(np.mean((a.astype(np.float64) - b) ** 2 / (b.astype(np.float64) ** 2 + 1e-2)))


def test_cornell_matches_mitsuba():
    ref = prism.image.read(peer_ref("cornell_mitsuba_4096spp.exr"))
    img = prism.render("cornell", spp=16, seed=1)
    assert img.shape == (256, 256, 3) and img.dtype == np.float32
    e = relmse(img, ref)
    assert e < 0.0053 * 1.3, e
    m, r = img.reshape(-1, 3).mean(0), ref.reshape(-1, 3).mean(0)
    assert np.all(np.abs((m - r) / r) < 0.01), (m, r)


def test_same_image_as_the_command_line(tmp_path):
    out = tmp_path / "cli.pfm"
    args = ["--method", "path", "--width", "48", "--height", "40", "--spp", "4", "--seed", "7"]
    subprocess.run([prism_bin(), "render", "cornell", *args, "-q", "-o", str(out)], check=True)
    cli = prism.image.read(out)
    ours = prism.render("cornell", "path", width=48, height=40, spp=4, seed=7)
    assert np.array_equal(ours, cli)
    other = prism.render("cornell", "path", width=48, height=40, spp=4, seed=8)
    assert not np.array_equal(other, cli)


def test_aux_buffers():
    img, aux = prism.render("cornell", "raycast", width=32, height=32, spp=1, filter="box", aux=True)
    assert img.shape == (32, 32, 3)
    assert aux["albedo"].shape == (32, 32, 3) and aux["normal"].shape == (32, 32, 3)
    assert aux["depth"].shape == (32, 32)
    # Inside the box ([-1, 1]^3) seen from z = 3.9 (box filter: one sample's depth per
    # pixel): the middle of the image hits walls or boxes from 2.9 (the front edge) to the
    # back corners; only misses at the rim are 0.
    depth = aux["depth"]
    assert np.all((depth[6:26, 6:26] > 2.85) & (depth[6:26, 6:26] < 6.0))
    assert np.all((depth == 0) | ((depth > 2.85) & (depth < 6.0)))
    n = np.linalg.norm(aux["normal"], axis=2)
    assert np.all(np.abs(n[aux["depth"] > 0] - 1) < 0.05)


def test_a_scene_built_in_python():
    s = prism.Scene("py", width=40, height=30)
    s.set_camera(eye=(0, 0, 4), target=(0, 0, 0), fov=30)
    white = s.add_material("white", diffuse=0.5)
    quad_v = np.array([[-5, -5, -1], [5, -5, -1], [5, 5, -1], [-5, 5, -1]], np.float32)
    s.add_mesh(quad_v, np.array([[0, 1, 2], [0, 2, 3]]), material=white)
    s.add_sphere((0, 0, 0), 0.5, material={"diffuse": (0.8, 0.2, 0.2)})
    s.add_point_light((0, 0, 4), 50.0)
    assert s.triangle_count == 2 and s.object_count == 2 and s.light_count == 1
    img, aux = prism.render(s, "raycast", spp=1, aux=True)
    assert img.shape == (30, 40, 3)
    # The sphere's front at z = 0.5 is 3.5 from the eye; the plane's centre is 5 away.
    assert abs(aux["depth"][15, 20] - 3.5) < 0.05
    assert abs(aux["depth"][2, 2] - 5.0 / np.cos(np.radians(0)) ) < 1.0
    assert img[15, 20, 0] > img[15, 20, 2] > 0  # red sphere, lit
    np.testing.assert_allclose(aux["albedo"][15, 20], (0.8, 0.2, 0.2), atol=1e-4)
    with pytest.raises(ValueError, match="material 9"):
        s.add_mesh(quad_v, np.array([[0, 1, 2]]), material=9)
    with pytest.raises(ValueError, match="unknown property"):
        s.add_material(colour=1)
    with pytest.raises(ValueError, match="method"):
        prism.render(s, "bdpt")


def test_load_scene_errors():
    with pytest.raises(ValueError, match="not a scene file or a built-in scene"):
        prism.load_scene("no-such-scene")
    with pytest.raises(FileNotFoundError):
        prism.load_scene("missing.toml")
    names = [n for n, _ in prism.builtin_scenes()]
    assert "cornell" in names


def test_ctrl_c_stops_a_long_render():
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        prism.render("cornell", "path", spp=1 << 16)
    assert time.monotonic() - t0 < 10
