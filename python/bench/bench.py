"""Speed of the Python bindings against the command line and the peers, on the same inputs.

    target/pyenv/bin/python python/bench/bench.py [--prism target/release/prism]
        [--peer-python ~/.prism-peers/bin/python] [--repeats 5]

* isosurface: ``prism.volume.isosurface`` (no normals) on Marschner-Lobb 256^3 against
  ``prism bench iso --ml 256`` (the same extraction timed inside Rust) and scikit-image's
  ``marching_cubes`` (lewiner), in this interpreter when it has skimage, else through the
  peers' ``marching_cubes.py``;
* intersect: ``prism.accel.Scene(..., structure).intersect`` on the bunny's 1024^2 primary
  rays against ``prism bench accel --rays`` on the same RAYS file and the same structure,
  and Embree (``embree_rays.py``) when the peers' Python is given.

Prints medians and the ratios, then one JSON line. Not a test: timings on a shared 2-core
machine drift 15-25 % between runs, so compare the ratios measured in one sitting.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import prism

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))
from conftest import marschner_lobb  # noqa: E402


def median_time(f, repeats):
    f()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def last_json(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prism", default=str(ROOT / "target" / "release" / "prism"))
    ap.add_argument("--peer-python", default=os.path.expanduser("~/.prism-peers/bin/python"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--structure", default="bvh-wide")
    args = ap.parse_args()
    peers = ROOT.parent / "shared" / "peers"
    scratch = ROOT / "target" / "peers"
    scratch.mkdir(parents=True, exist_ok=True)
    have_peer = Path(args.peer_python).exists()
    out = {"threads": prism.thread_count(), "repeats": args.repeats, "loadavg": os.getloadavg()[0]}

    # Isosurface.
    n = 256
    h = 2.0 / (n - 1)
    vol = prism.volume.from_numpy(marschner_lobb(n), spacing=(h, h, h), origin=(-1, -1, -1))
    py_s = median_time(lambda: prism.volume.isosurface(vol, 0.5, normals=False), args.repeats)
    cli = last_json([args.prism, "bench", "iso", "--ml", str(n), "--repeats", str(args.repeats), "--json"])
    cli_s = cli["median_s"]
    iso = {"python_median_s": py_s, "cli_median_s": cli_s, "python_over_cli": py_s / cli_s}
    try:
        from skimage import measure

        a = marschner_lobb(n)
        sk_s = median_time(lambda: measure.marching_cubes(a, 0.5, method="lewiner"), args.repeats)
        iso["skimage_median_s"] = sk_s
    except ImportError:
        if have_peer:
            r = last_json([args.peer_python, str(peers / "marching_cubes.py"), "--ml", str(n), "--methods", "lewiner", "--repeats", str(args.repeats)])
            iso["skimage_median_s"] = r["results"]["lewiner"]["median_s"]
    if "skimage_median_s" in iso:
        iso["skimage_over_python"] = iso["skimage_median_s"] / py_s
    out["isosurface_ml256"] = iso
    print(f"isosurface ML {n}^3: python {py_s * 1e3:.1f} ms, CLI {cli_s * 1e3:.1f} ms (python/CLI {py_s / cli_s:.3f})"
          + (f", skimage {iso['skimage_median_s'] * 1e3:.0f} ms ({iso['skimage_over_python']:.1f}x slower)" if "skimage_median_s" in iso else ""))

    # Ray queries.
    mesh_path = Path(os.environ.get("PRISM_DATA", ROOT.parent / "shared" / "data")) / "meshes/stanford_bunny/bun_zipper.ply"
    subprocess.run([args.prism, "bench", "accel", "--mesh", str(mesh_path), "--structure", args.structure, "--rays-out", str(scratch), "--repeats", "1", "--count", "1024"], check=True, capture_output=True)
    rays_file = scratch / "primary.rays.npy"
    rays = np.load(rays_file)
    m = prism.mesh.load(mesh_path)
    scene = prism.accel.Scene(m.vertices, m.faces, structure=args.structure)
    o, d = np.ascontiguousarray(rays[:, 0:3]), np.ascontiguousarray(rays[:, 3:6])
    py_rs = median_time(lambda: scene.intersect(o, d), args.repeats)
    py_occ = median_time(lambda: scene.occluded(o, d), args.repeats)
    cli = last_json([args.prism, "bench", "accel", "--mesh", str(mesh_path), "--structure", args.structure, "--rays", str(rays_file), "--repeats", str(args.repeats), "--json"])
    cli_mr = cli["results"][0]["rays"][0]["closest_mrays_per_s"]
    cli_any = cli["results"][0]["rays"][0]["any_mrays_per_s"]
    acc = {
        "rays": len(rays),
        "structure": args.structure,
        "python_closest_mrays_per_s": len(rays) / py_rs / 1e6,
        "cli_closest_mrays_per_s": cli_mr,
        "python_any_mrays_per_s": len(rays) / py_occ / 1e6,
        "cli_any_mrays_per_s": cli_any,
    }
    acc["python_over_cli"] = acc["python_closest_mrays_per_s"] / cli_mr
    if have_peer:
        r = last_json([args.peer_python, str(peers / "embree_rays.py"), "--mesh", str(mesh_path), "--rays", str(rays_file), "--threads", "2", "--repeats", str(args.repeats)])
        acc["embree_mrays_per_s"] = r["mrays_per_s_median"]
        acc["python_over_embree"] = acc["python_closest_mrays_per_s"] / r["mrays_per_s_median"]
    out["intersect_bunny_primary"] = acc
    print(f"intersect bunny {len(rays)} primary rays ({args.structure}): python {acc['python_closest_mrays_per_s']:.2f} Mrays/s, "
          f"CLI {cli_mr:.2f} (python/CLI {acc['python_over_cli']:.3f}); occluded python {acc['python_any_mrays_per_s']:.2f}, CLI {cli_any:.2f}"
          + (f"; Embree {acc['embree_mrays_per_s']:.2f}" if "embree_mrays_per_s" in acc else ""))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
