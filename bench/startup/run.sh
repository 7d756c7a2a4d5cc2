#!/usr/bin/env bash
# Whole-process wall time of the three start-up cases of issue 24: `spherecal --version`,
# `spherecal fit` of one 800-point binary PCD and `calibrate` of the bundled sample.
# Usage: bench/startup/run.sh [BIN] [RUNS]   (BIN defaults to build/bin/spherecal, RUNS to 20)
# Prints the median wall ms over RUNS runs after 3 warm-up runs, and the shared objects the
# loader maps for `--version` (LD_DEBUG=libs, so what is loaded, not what ldd lists).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/bin/spherecal}
runs=${2:-20}
ds=samples/paper-eye-to-hand/dataset.yaml
scan=samples/paper-eye-to-hand/scans/000.pcd
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

median_ms() {  # median_ms CMD...: median wall time of RUNS runs in ms, after 3 warm-ups
  local t0 t1 i times=()
  for ((i = 0; i < 3; i++)); do "$@" >/dev/null 2>&1; done
  for ((i = 0; i < runs; i++)); do
    t0=$(date +%s%N)
    "$@" >/dev/null 2>&1
    t1=$(date +%s%N)
    times+=("$(( (t1 - t0) / 1000 ))")
  done
  printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {
    m = (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2; printf "%.1f", m/1000}'
}

libs=$(LD_DEBUG=libs "$bin" --version 2>&1 >/dev/null | grep -c 'calling init:' || true)
printf 'binary: %s\nshared objects initialised for --version: %s\n' "$bin" "$libs"
printf '| command | median wall ms (%s runs) |\n|---|---|\n' "$runs"
printf '| `spherecal --version` | %s |\n' "$(median_ms "$bin" --version)"
printf '| `spherecal fit` (800-point binary PCD) | %s |\n' \
  "$(median_ms "$bin" fit "$scan" --radius 15 --side +y)"
printf '| `spherecal calibrate` (bundled sample) | %s |\n' \
  "$(median_ms "$bin" calibrate "$ds" -o "$out/r.yaml" --quiet)"
