#!/usr/bin/env bash
# Fuzz every target (or the ones named) for SECONDS each, one after another, then print a
# table: executions, coverage (libFuzzer's edge counters, "cov") and features ("ft"), the
# corpus size, and findings (crash-, timeout-, oom-, leak- and slow-unit artifacts).
#
#   bench/fuzz.sh SECONDS [--merge] [TARGET...]
#
# Needs nightly Rust and cargo-fuzz (cargo install cargo-fuzz). The limits are the
# properties the targets check: at most 1 GiB in one allocation and 2 GiB resident,
# 10 s per input, inputs up to 64 KiB. Each run starts from fuzz/corpus/TARGET and
# fuzz/seeds/TARGET (python3 fuzz/make_seeds.py) and adds what it finds to the corpus;
# --merge then minimises the corpus (libFuzzer's -merge=1). Findings are left in
# fuzz/artifacts/TARGET/. Runs under nice, one process (-jobs=1 -workers=1).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
fuzz="$(pwd)"
secs="${1:?usage: bench/fuzz.sh SECONDS [--merge] [TARGET...]}"
shift
merge=0
if [ "${1:-}" = "--merge" ]; then merge=1; shift; fi
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then mapfile -t targets < <(cargo +nightly fuzz list); fi
limits=(-rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 -max_len=65536)

nice -n 15 cargo +nightly fuzz build -a >/dev/null
bin="$fuzz/target/x86_64-unknown-linux-gnu/release"
[ -d seeds ] || python3 make_seeds.py >/dev/null

rows=()
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "seeds/$t" "artifacts/$t"
  before=$(find "artifacts/$t" -type f | wc -l)
  work=$(mktemp -d)
  # -jobs=1 -workers=1: one fuzzing process, its output in fuzz-0.log.
  (cd "$work" && nice -n 15 "$bin/$t" "$fuzz/corpus/$t" "$fuzz/seeds/$t" "${limits[@]}" \
    -max_total_time="$secs" -jobs=1 -workers=1 -artifact_prefix="$fuzz/artifacts/$t/" \
    -print_final_stats=1 >/dev/null 2>&1 || true)
  log="$work/fuzz-0.log"
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1 || true)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(echo "$last" | grep -oE 'cov: [0-9]+' | grep -oE '[0-9]+' || true)
  ft=$(echo "$last" | grep -oE 'ft: [0-9]+' | grep -oE '[0-9]+' || true)
  if [ -z "$execs" ]; then execs=$(echo "$last" | grep -oE '^#[0-9]+' | tr -d '#' || true); fi
  after=$(find "artifacts/$t" -type f | wc -l)
  if [ "$merge" = 1 ]; then
    rm -rf "$work/min" && mkdir "$work/min"
    (cd "$work" && nice -n 15 "$bin/$t" -merge=1 "${limits[@]}" "$work/min" "$fuzz/corpus/$t" "$fuzz/seeds/$t" >/dev/null 2>&1 || true)
    if [ -n "$(ls -A "$work/min")" ]; then rm -rf "corpus/$t" && mv "$work/min" "corpus/$t"; fi
  fi
  corp=$(find "corpus/$t" -type f | wc -l)
  rows+=("$(printf '| %-22s | %11s | %6s | %7s | %6s | %8s |' "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$corp" "$((after - before))")")
  if [ "$after" -gt "$before" ]; then echo "fuzz: $t found $((after - before)) (see fuzz/artifacts/$t, log $log)" >&2; else rm -rf "$work"; fi
done
printf '| %-22s | %11s | %6s | %7s | %6s | %8s |\n' target executions cov ft corpus findings
printf '|%s|%s|%s|%s|%s|%s|\n' ------------------------ ------------- -------- --------- -------- ----------
printf '%s\n' "${rows[@]}"
