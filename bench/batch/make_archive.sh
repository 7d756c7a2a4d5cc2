#!/usr/bin/env bash
# Build a benchmark archive for `spherecal batch`: COUNT datasets of PROFILES profiles each,
# made by simulating BASES datasets (preset paper, seeds 1..BASES) once, in DIR.bases (outside
# the archive, else they would be datasets too), and linking them:
# every archive dataset is a real folder holding symlinks to a base's dataset.yaml,
# poses.csv and scans/ (batch follows symlinked files; discovery does not descend into the
# symlinked scans/ folder). Datasets are spread over 10 "cell" folders.
# Usage: bench/batch/make_archive.sh BIN DIR [COUNT=1000] [ENCODING=binary] [PROFILES=30] [BASES=8]
set -euo pipefail
bin=${1:?spherecal binary}
dir=${2:?archive directory}
count=${3:-1000}
encoding=${4:-binary}
profiles=${5:-30}
bases=${6:-8}
rm -rf "$dir"
bases_dir="$dir.bases"
rm -rf "$bases_dir"
mkdir -p "$bases_dir"
for ((s = 1; s <= bases; s++)); do
  "$bin" simulate --preset paper --seed "$s" -o "$bases_dir/$s" --encoding "$encoding" \
    --calibrate "$profiles" --verify 0 --quiet >/dev/null
done
for ((i = 0; i < count; i++)); do
  b=$(( i % bases + 1 ))
  d=$(printf '%s/cell%02d/session%05d' "$dir" $(( i % 10 )) "$i")
  mkdir -p "$d"
  base=$(cd "$bases_dir/$b" && pwd)
  ln -s "$base/dataset.yaml" "$d/dataset.yaml"
  ln -s "$base/poses.csv" "$d/poses.csv"
  ln -s "$base/scans" "$d/scans"
done
echo "archive $dir: $count datasets x $profiles profiles ($encoding PCD, $bases distinct)"
