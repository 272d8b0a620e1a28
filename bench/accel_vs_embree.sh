#!/usr/bin/env bash
# Prism's fast BVH paths against Embree 4 on the same rays, back to back, both on 2 threads:
# the bunny, a 1.3M-triangle icosphere and Sponza (long overlapping triangles, where
# spatial splits pay).
# Usage: bench/accel_vs_embree.sh [ROUNDS]   (run from the workspace root after
#        `cargo build --release -p prism`; needs ~/.prism-peers, see ../shared/peers/setup.sh)
set -euo pipefail
ROUNDS=${1:-3}
PY=${PY:-$HOME/.prism-peers/bin/python}
DATA=${PRISM_DATA:-../shared/data}
OUT=target/peers
mkdir -p "$OUT"
declare -A MESH=([bun]="$DATA/meshes/stanford_bunny/bun_zipper.ply" [ico8]="$DATA/meshes/generated/icosphere8.ply"
  [sponza]="$DATA/meshes/sponza_dabrovic/sponza.obj")
for m in bun ico8 sponza; do
  for kind in primary incoherent; do
    rays="$OUT/$m.$kind.rays.npy"
    if [ ! -f "$rays" ]; then
      extra=(); [ "$kind" = incoherent ] && extra=(--count 1048576 --seed 12345)
      "$PY" ../shared/peers/embree_rays.py --mesh "${MESH[$m]}" --make-rays "$kind" "${extra[@]}" --out "$rays" --no-trace >/dev/null
    fi
    for r in $(seq "$ROUNDS"); do
      echo "== $m $kind round $r (load $(cut -d' ' -f1 /proc/loadavg))"
      "$PY" ../shared/peers/embree_rays.py --mesh "${MESH[$m]}" --rays "$rays" --threads 2 --repeats 3 \
        | python3 -c 'import json,sys; d=json.load(sys.stdin); print("embree build_s", d["build_s"], "Mrays/s median", d["mrays_per_s_median"], "best", d["mrays_per_s_best"], "hit", d["hit_fraction"])'
      target/release/prism bench accel --mesh "${MESH[$m]}" --rays "$rays" --structure bvh-wide --structure bvh-packet \
        --structure bvh-spatial --repeats 3 | tail -4
    done
  done
done
