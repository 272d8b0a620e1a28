#!/usr/bin/env bash
# Scaling of distributed rendering on this machine (issue 23): the same render as one
# process with 1 and T threads and as `mpirun -n N --distributed` ranks of 1 thread each,
# for the path tracer (Cornell box, 512 x 512, 16 spp) and sort-last DVR (the engine,
# 512 x 512, an 8-frame turntable). Times are medians of RUNS runs: "render" as the
# program reports it (rendering and, distributed, the tile traffic or compositing; not the
# loading), "wall" around the whole command (process start, loading, MPI start-up).
# Efficiency = time(1 rank x N threads) / time(N ranks x 1 thread): the same cores, so 100%
# means MPI costs nothing.
#
#   bench/distributed.sh [--json] [RUNS] [RANKS]      (default 3 runs, 2 ranks)
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
runs="${1:-3}"
ranks="${2:-2}"
data="${PRISM_DATA:-$(pwd)/../shared/data}"
engine="$data/volumes/engine_256x256x128_uint8.raw"
cargo build --release -q -p prism --features mpi
prism="$(pwd)/target/release/prism"
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
out="$(pwd)/target/bench-distributed"
mkdir -p "$out"

median() { sort -n | awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

# run KIND LAUNCH... : prints "render_seconds wall_seconds" of one run.
run() {
  local kind="$1"; shift
  local t0 t1 log
  t0=$(date +%s.%N)
  log=$("$@" 2>&1 >/dev/null)
  t1=$(date +%s.%N)
  local r
  if [ "$kind" = path ]; then
    r=$(echo "$log" | sed -n 's/.* spp, .* primitives, \([0-9.]*\) s (.*/\1/p' | tail -1)
  else
    r=$(echo "$log" | sed -n 's/.* frames in \([0-9.]*\) s:.*/\1/p' | tail -1)
  fi
  echo "$r $(echo "$t1 - $t0" | bc -l)"
}

path=(render cornell --method path --width 512 --height 512 --spp 16 --seed 1 -o "$out/path.pfm")
dvr=(volume render "$engine" --size 512x512 --turntable 8 -o "$out/dvr.png")
mpi=(mpirun -n "$ranks" --oversubscribe "$prism")
names=("path 1x1" "path 1x$ranks" "path ${ranks}x1" "dvr 1x1" "dvr 1x$ranks" "dvr ${ranks}x1")
launch() {
  case "$1" in
    0) run path "$prism" "${path[@]}" --threads 1 ;;
    1) run path "$prism" "${path[@]}" --threads "$ranks" ;;
    2) run path "${mpi[@]}" "${path[@]}" --threads 1 --distributed ;;
    3) run dvr "$prism" "${dvr[@]}" --threads 1 ;;
    4) run dvr "$prism" "${dvr[@]}" --threads "$ranks" ;;
    5) run dvr "${mpi[@]}" "${dvr[@]}" --threads 1 --distributed ;;
  esac
}
# The layouts interleaved run by run, so that a change in the machine's load (other
# processes) falls on all of them alike.
declare -a rs ws
for i in $(seq "$runs"); do
  for k in 0 1 2 3 4 5; do
    read -r r w < <(launch "$k")
    rs[k]="${rs[k]:-} $r"
    ws[k]="${ws[k]:-} $w"
  done
done
rows=()
for k in 0 1 2 3 4 5; do
  rows+=("${names[k]} $(printf '%s\n' ${rs[k]} | median) $(printf '%s\n' ${ws[k]} | median)")
done

printf '%s\n' "${rows[@]}" | awk -v json="$json" -v n="$ranks" '
  { kind[NR] = $1; name[NR] = $2; r[NR] = $3; w[NR] = $4; base[$1 " " $2] = $3 }
  END {
    if (json) printf "{\"ranks\": %d, \"rows\": [", n
    else {
      print "| render | ranks x threads | render s | wall s | speed-up over 1x1 | efficiency vs 1x" n " |"
      print "|---|---|---|---|---|---|"
    }
    for (i = 1; i <= NR; i++) {
      s = base[kind[i] " 1x1"] / r[i]
      e = (name[i] == n "x1") ? sprintf("%.1f%%", 100 * base[kind[i] " 1x" n] / r[i]) : "-"
      if (json) printf "%s{\"render\": \"%s\", \"layout\": \"%s\", \"render_s\": %s, \"wall_s\": %.3f, \"speedup\": %.3f%s}", (i > 1 ? ", " : ""), kind[i], name[i], r[i], w[i], s, (e == "-" ? "" : ", \"efficiency\": " 0.01 * substr(e, 1, length(e) - 1))
      else printf "| %s | %s | %.3f | %.3f | %.2f | %s |\n", kind[i], name[i], r[i], w[i], s, e
    }
    if (json) print "]}"
  }'
