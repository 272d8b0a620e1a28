"""Mitsuba 3's path tracer on the glass-caustic scene of crates/trace/tests/bdpt.rs: its
built-in Cornell box without the boxes, a clear glass ball (index 1.5, radius 0.4 at
(0.2, -0.6, 0.2)) on the floor, 32 x 32 pixels, box filter, depth 8, 4 x 4096 spp.

  /root/.prism-peers/bin/python bench/mitsuba_glass_caustic.py tests/peers/glass_caustic_mitsuba.exr
"""
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
d = mi.cornell_box()
for k in [k for k in d if k.endswith("box") and k != "type"]:
    del d[k]
d["ball"] = {"type": "sphere", "center": [0.2, -0.6, 0.2], "radius": 0.4,
             "bsdf": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}}
d["integrator"] = {"type": "path", "max_depth": 8}
d["sensor"]["film"]["width"] = 32
d["sensor"]["film"]["height"] = 32
d["sensor"]["film"]["rfilter"] = {"type": "box"}
scene = mi.load_dict(d)
img = np.mean([np.asarray(mi.render(scene, spp=4096, seed=i)) for i in range(4)], axis=0)
mi.Bitmap(img[..., :3].astype(np.float32)).write(sys.argv[1])
print("mean", img[..., :3].mean((0, 1)))
