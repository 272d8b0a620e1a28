#!/usr/bin/env bash
# Prism's path tracer (scalar and wavefront cores) against Mitsuba 3 (llvm_ad_rgb) on Sponza,
# back to back, both loading bench/sponza/sponza.xml (every surface one grey diffuse BSDF, a
# constant sky and a sun, depth 8, 256 x 256), 2 threads each (Prism's default is every core: run it on a 2-core machine or under
# `taskset -c 0,1`): samples per second at SPP
# samples per pixel (independent samples), medians of 3 renders per round.
# Usage: bench/sponza_vs_mitsuba.sh [ROUNDS] [SPP]   (from the workspace root after
#        `cargo build --release -p prism`; needs ~/.prism-peers, see ../shared/peers/setup.sh)
#        PRISM=path/to/prism times another build (default target/release/prism).
set -euo pipefail
ROUNDS=${1:-3}
SPP=${2:-16}
PY=${PY:-$HOME/.prism-peers/bin/python}
PRISM=${PRISM:-target/release/prism}
SCENE=bench/sponza/sponza.xml
OUT=target/peers
mkdir -p "$OUT"
field() { python3 -c "import json,sys; d=json.loads(sys.stdin.read().strip().splitlines()[-1]); print(d['$1'])"; }
for r in $(seq "$ROUNDS"); do
  echo "== round $r (load $(cut -d' ' -f1 /proc/loadavg))"
  m=$("$PY" bench/sponza/mitsuba_render.py "$SCENE" --spp "$SPP" --repeats 3 --threads 2 --out "$OUT/sponza_mitsuba.exr")
  m_rate=$(echo "$m" | field msamples_per_s)
  printf '%-22s %8s %12s\n' "renderer" "seconds" "Msamples/s"
  printf '%-22s %8.3f %12.3f\n' "mitsuba llvm" "$(echo "$m" | field seconds_median)" "$m_rate"
  for core in scalar wavefront; do
    flag=""; [ "$core" = wavefront ] && flag="--wavefront"
    p=$("$PRISM" bench path --scene "$SCENE" --spp "$SPP" --repeats 3 --json $flag)
    p_rate=$(echo "$p" | field msamples_per_s)
    printf '%-22s %8.3f %12.3f   (%.2fx mitsuba samples/s)\n' "prism $core" "$(echo "$p" | field seconds_median)" \
      "$p_rate" "$(python3 -c "print($p_rate / $m_rate)")"
  done
done
