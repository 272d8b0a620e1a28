"""Mitsuba 3's volumetric path tracer on tests/peers/gas_box.xml (Bitterli's
volumetric-caustic without its ball, written for Mitsuba), 32 x 32 pixels, 4 x 4096 spp,
averaged: the peer image that crates/trace/tests/bitterli_scenes.rs holds Prism's render of
the pbrt-v4 file (its ball taken out) against. SEED0 shifts the seeds (two runs of different
seeds agreed within 0.3% in every channel, the light's own pixels left out).

  /root/.prism-peers/bin/python bench/mitsuba_gas_box.py tests/peers/gas_box_mitsuba.exr
"""
import os
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
here = os.path.dirname(os.path.abspath(__file__))
scene = mi.load_file(os.path.join(here, "..", "tests", "peers", "gas_box.xml"), res=32)
img = np.mean([np.asarray(mi.render(scene, spp=4096, seed=i + int(os.environ.get("SEED0", "0")))) for i in range(4)], axis=0)
mi.Bitmap(img[..., :3].astype(np.float32)).write(sys.argv[1])
print("mean", img[..., :3].mean((0, 1)))
