"""Writes the two maps of tests/peers/mitsuba_bump.xml (a 64 x 64 grey height map of
ripples, a 64 x 64 RGB normal map of a dome and ripples) and renders the file with Mitsuba 3
(scalar_rgb, 4 x 1024 spp averaged): the peer image of crates/trace/tests/mitsuba_bump.rs.

  /root/.prism-peers/bin/python bench/mitsuba_bump.py tests/peers/mitsuba_bump_mitsuba.exr
"""
import os
import sys

import mitsuba as mi
import numpy as np
from PIL import Image

mi.set_variant("scalar_rgb")
peers = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "peers")
n = 64
x = (np.arange(n) + 0.5) / n
u, v = np.meshgrid(x, x)  # rows: v from the top row, as Mitsuba's bitmaps are
height = 0.5 + 0.25 * np.sin(2 * np.pi * 2 * u) + 0.25 * np.sin(2 * np.pi * 3 * v)
Image.fromarray(np.round(height * 255).astype(np.uint8), mode="L").save(os.path.join(peers, "mitsuba_bump_height.png"))
# Normals of a dome (tilted away from the centre) plus ripples along u.
dx, dy = (u - 0.5) * 1.2 + 0.3 * np.sin(2 * np.pi * 4 * u), (v - 0.5) * 1.2
nrm = np.stack([dx, -dy, np.ones_like(dx)], -1)
nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
Image.fromarray(np.round((nrm + 1) * 0.5 * 255).astype(np.uint8), mode="RGB").save(
    os.path.join(peers, "mitsuba_bump_normals.png"))
scene = mi.load_file(os.path.join(peers, "mitsuba_bump.xml"))
img = np.mean([np.asarray(mi.render(scene, spp=1024, seed=i)) for i in range(4)], axis=0)
mi.Bitmap(img[..., :3].astype(np.float32)).write(sys.argv[1])
print("mean", img[..., :3].mean((0, 1)))
