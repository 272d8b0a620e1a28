"""Writes the opacity map of tests/peers/mitsuba_mask.xml (16 x 16, grey: opaque bars,
holes, one of them half opaque) and renders the file with Mitsuba 3 (scalar_rgb, volpath, 4 x 1024
spp averaged): the peer image of crates/trace/tests/mitsuba_mask.rs.

  /root/.prism-peers/bin/python bench/mitsuba_mask.py tests/peers/mitsuba_mask_mitsuba.exr
"""
import os
import sys

import mitsuba as mi
import numpy as np
from PIL import Image

mi.set_variant("scalar_rgb")
peers = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "peers")
n = 16
op = np.zeros((n, n))
op[:, ::4] = 1.0  # vertical bars
op[::5, :] = 1.0  # horizontal bars
op[11:14, 1:4] = 0.5  # a half-opaque hole
Image.fromarray(np.round(op * 255).astype(np.uint8), mode="L").save(os.path.join(peers, "mitsuba_mask_opacity.png"))
# Mitsuba's `path` integrator casts shadow rays that a mask cannot pass (its holes shadow
# the floor as if closed); `volpath` lets them through null interactions, as light goes.
scene = mi.load_file(os.path.join(peers, "mitsuba_mask.xml"), integrator="volpath")
img = np.mean([np.asarray(mi.render(scene, spp=1024, seed=i)) for i in range(4)], axis=0)
mi.Bitmap(img[..., :3].astype(np.float32)).write(sys.argv[1])
print("mean", img[..., :3].mean((0, 1)))
