#!/usr/bin/env bash
# Wall time, peak memory and file size of `spherecal report` for a 30-sample dataset (the
# bundled sample: 30 profiles of 800 points), with and without the per-profile panels
# (--dataset), and of a batch index. Usage: bench/report/run.sh [BUILD_DIR] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
runs=${2:-20}
bin=$build/bin/spherecal
ds=samples/paper-eye-to-hand/dataset.yaml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin" calibrate "$ds" -o "$out/r.result.yaml" --quiet >/dev/null
median() { sort -g | awk '{a[NR]=$1} END {printf "%.1f", a[int((NR+1)/2)]/1000}'; }
printf '| report | median wall ms | median CPU ms | peak RSS MiB | file kB |\n|---|---|---|---|---|\n'
for mode in result-only with-dataset; do
  extra=""; [ "$mode" = with-dataset ] && extra="--dataset $ds"
  times=(); cpus=(); peak=0
  for ((i = 0; i < runs; i++)); do
    t0=$(date +%s%N)
    /usr/bin/time -f '%M %U %S' -o "$out/t" "$bin" report "$out/r.result.yaml" $extra -o "$out/r.html" >/dev/null
    t1=$(date +%s%N)
    read -r kb user sys <"$out/t"
    times+=("$(( (t1 - t0) / 1000 ))"); [ "$kb" -gt "$peak" ] && peak=$kb
    cpus+=("$(echo "($user + $sys) * 1000000" | bc -l | cut -d. -f1)")
  done
  size=$(stat -c %s "$out/r.html")
  printf '| %s | %s | %s | %.1f | %d |\n' "$mode" "$(printf '%s\n' "${times[@]}" | median)" \
    "$(printf '%s\n' "${cpus[@]}" | median)" \
    "$(echo "$peak/1024" | bc -l)" "$((size / 1000))"
done
