#!/usr/bin/env bash
# Per-step times of a Ninja build, from its .ninja_log: each output's last run (a rebuilt
# output counts once), slowest first, then the sum of the steps and the span (the last end).
# Meant for a clean build directory (scripts/build on a fresh clone, or .ci/run's build/ and
# build-fuzz/): on an incremental one, the sum mixes builds.
#   bench/setup/ninja-times.sh BUILD_DIR [REGEX]   REGEX: only outputs that match (awk ERE)
set -euo pipefail
log=${1:?usage: ninja-times.sh BUILD_DIR [REGEX]}/.ninja_log
[ -f "$log" ] || { echo "ninja-times: no $log (not a Ninja build directory?)" >&2; exit 2; }
awk -v re="${2:-.}" '
  NR > 1 && $4 ~ re { start[$4] = $1; end[$4] = $2 }
  END {
    for (o in start) {
      d = (end[o] - start[o]) / 1000; sum += d; n++
      if (end[o] / 1000 > span) span = end[o] / 1000
      printf "%8.1f s  %s\n", d, o | "sort -rn"
    }
    close("sort -rn")
    printf "%d steps, %.1f s of steps, ending at %.1f s\n", n, sum, span
  }' "$log"
