#!/usr/bin/env bash
# Prism's path tracer (scalar and wavefront cores) against Mitsuba 3 (llvm_ad_rgb) on Mitsuba's
# Cornell box, back to back,
# both on 2 threads, 256 x 256, max depth 8: samples per second at 64 spp (independent
# samples, as Mitsuba's scene), and the error against the 4096-spp reference of Mitsuba's
# 64-spp render and of Prism's Sobol renders at each count of SOBOL_SPP, with their times,
# for the comparison at equal time.
# Usage: bench/path_vs_mitsuba.sh [ROUNDS] [SOBOL_SPP...]   (from the workspace root after
#        `cargo build --release -p prism`; needs ~/.prism-peers, see ../shared/peers/setup.sh)
#        PRISM=path/to/prism times another build (default target/release/prism).
set -euo pipefail
ROUNDS=${1:-3}
shift || true
SOBOL=("$@")
[ ${#SOBOL[@]} -eq 0 ] && SOBOL=(32 40 48)
PY=${PY:-$HOME/.prism-peers/bin/python}
PRISM=${PRISM:-target/release/prism}
PEERS=../shared/peers
REF=$PEERS/refs/cornell_mitsuba_4096spp.exr
OUT=target/peers
mkdir -p "$OUT"
field() { python3 -c "import json,sys; d=json.loads(sys.stdin.read().strip().splitlines()[-1]); print(d['$1'])"; }
for r in $(seq "$ROUNDS"); do
  echo "== round $r (load $(cut -d' ' -f1 /proc/loadavg))"
  m=$("$PY" $PEERS/mitsuba_cornell.py --spp 64 --variant llvm_ad_rgb --size 256 --repeats 3 --threads 2 \
    --out "$OUT/mitsuba_64.exr")
  m_s=$(echo "$m" | field seconds_median)
  m_rate=$(echo "$m" | field msamples_per_s_median)
  m_err=$("$PY" $PEERS/image_diff.py --ours "$OUT/mitsuba_64.exr" --ref "$REF" | field relmse)
  p=$("$PRISM" bench path --repeats 3 --json)
  p_s=$(echo "$p" | field seconds_median)
  p_rate=$(echo "$p" | field msamples_per_s)
  p_err=$(echo "$p" | field relmse_vs_mitsuba_4096spp)
  w=$("$PRISM" bench path --repeats 3 --json --wavefront)
  w_s=$(echo "$w" | field seconds_median)
  w_rate=$(echo "$w" | field msamples_per_s)
  w_err=$(echo "$w" | field relmse_vs_mitsuba_4096spp)
  printf '%-26s %8s %12s %10s\n' "renderer" "seconds" "Msamples/s" "relMSE"
  printf '%-26s %8.3f %12.3f %10.5f\n' "mitsuba llvm 64 spp" "$m_s" "$m_rate" "$m_err"
  printf '%-26s %8.3f %12.3f %10.5f   (%.2fx mitsuba samples/s)\n' "prism independent 64 spp" \
    "$p_s" "$p_rate" "$p_err" "$(python3 -c "print($p_rate / $m_rate)")"
  printf '%-26s %8.3f %12.3f %10.5f   (%.2fx mitsuba samples/s)\n' "prism wavefront 64 spp" \
    "$w_s" "$w_rate" "$w_err" "$(python3 -c "print($w_rate / $m_rate)")"
  for spp in "${SOBOL[@]}"; do
    q=$("$PRISM" bench path --repeats 3 --sampler sobol --spp "$spp" --json)
    printf '%-26s %8.3f %12.3f %10.5f\n' "prism sobol $spp spp" "$(echo "$q" | field seconds_median)" \
      "$(echo "$q" | field msamples_per_s)" "$(echo "$q" | field relmse_vs_mitsuba_4096spp)"
  done
done
