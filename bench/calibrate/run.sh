#!/usr/bin/env bash
# Process wall time and peak memory of `spherecal calibrate` on a 30-sample dataset
# (bench/README.md, "spherecal calibrate, whole process"). Usage: bench/calibrate/run.sh [BUILD_DIR] [RUNS]
# Prints one line per method: median wall time over RUNS runs and the max peak RSS.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
runs=${2:-20}
bin=$build/bin/spherecal
ds=samples/paper-eye-to-hand/dataset.yaml
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '| method | LOO | median wall ms | peak RSS MiB |\n|---|---|---|---|\n'
for method in paper-baseline paper best; do
  for loo in yes no; do
    extra=""; [ "$loo" = no ] && extra="--no-loo"
    times=(); peak=0
    for ((i = 0; i < runs; i++)); do
      t0=$(date +%s%N)
      /usr/bin/time -f '%M' -o "$out/t" "$bin" calibrate "$ds" -o "$out/r.yaml" \
        --method "$method" $extra --quiet >/dev/null
      t1=$(date +%s%N)
      kb=$(cat "$out/t")
      times+=("$(( (t1 - t0) / 1000 ))"); [ "$kb" -gt "$peak" ] && peak=$kb
    done
    med=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {printf "%.1f", a[int((NR+1)/2)]/1000}')
    printf '| %s | %s | %s | %.1f |\n' "$method" "$loo" "$med" "$(echo "$peak/1024" | bc -l)"
  done
done
