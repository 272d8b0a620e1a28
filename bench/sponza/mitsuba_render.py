#!/usr/bin/env python3
"""Time Mitsuba 3 rendering a scene file: mitsuba_render.py SCENE.xml [--spp 16] [--repeats 3]
[--threads 2] [--variant llvm_ad_rgb] [--out img.exr]. One untimed first render (JIT or
kernel-cache load), then --repeats timed ones (seeds 1, 2, ...). Prints one JSON line:
seconds per render (median) and Msamples/s = width * height * spp / seconds."""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.dont_write_bytecode = True
PEERS = Path(__file__).resolve().parents[2] / ".." / "shared" / "peers"
sys.path.insert(0, str(PEERS))
from common import ensure_libllvm19  # noqa: E402

ensure_libllvm19()
import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--out")
    a = ap.parse_args()
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(a.variant)
    dr.set_thread_count(a.threads)
    scene = mi.load_file(a.scene)
    w, h = scene.sensors()[0].film().crop_size()

    def once(seed):
        return np.asarray(mi.render(scene, spp=a.spp, seed=seed), dtype=np.float32)

    once(0)
    times, img = [], None
    for k in range(a.repeats):
        t = time.perf_counter()
        img = once(k + 1)
        times.append(time.perf_counter() - t)
    if a.out:
        mi.util.write_bitmap(a.out, img)
    med = statistics.median(times)
    print(json.dumps({"scene": a.scene, "variant": a.variant, "spp": a.spp, "size": [int(w), int(h)],
                      "seconds_median": med, "times_s": times, "msamples_per_s": w * h * a.spp / med / 1e6,
                      "mean_rgb": img.reshape(-1, img.shape[-1]).mean(0).tolist()}))


main()
