#!/bin/bash
# The outputs two builds are compared on when a change to the fits or the solver is meant to
# move figures at rounding level only (bench/README.md): every simulator preset (seeds 1-3,
# `calibrate --truth`), the HandEyeSync sets (R given and `radius: estimate`), the 64 ABB
# centres, lixiny's two cloud sets and a 20 x 30 batch. Then compare two OUT folders with
# bench/writers/compare.py OLD NEW.
#
#   bench/solver/equivalence.sh BUILD_DIR OUT [MIRRORS]
#
# MIRRORS: the folder holding the bare mirrors owner+name/repo (default /work/.mirror); a set
# whose mirror is absent is skipped with a line on stderr.
set -u
build=$1 out=$2 mirrors=${3:-/work/.mirror}
bin=$build/bin/spherecal
rm -rf "$out"
mkdir -p "$out"
presets="paper clean hard eye-in-hand real-noise small-ball clutter robot-error paper-cell depth-camera depth-camera-in-hand"
for p in $presets; do
  for seed in 1 2 3; do
    d=$out/in/$p-$seed
    "$bin" simulate --preset "$p" --seed "$seed" -o "$d" -q --encoding binary >/dev/null
    "$bin" calibrate "$d/dataset.yaml" --truth "$d/truth.yaml" -o "$out/$p-$seed.result.yaml" -q \
      >"$out/$p-$seed.txt" 2>&1
  done
done
hes=$mirrors/GilbertPan97+HandEyeSync/repo
if [ -d "$hes" ]; then
  sh bench/realdata/handeyesync.sh "$hes" "$out/in/hes" "$build" >/dev/null 2>&1
  for s in sphere cam0 cam1; do
    cp "$out/in/hes/$s.best.result.yaml" "$out/hes-$s.result.yaml"
    sed 's/^  radius: 40$/  radius: estimate\n  nominal: 40/' "$out/in/hes/$s/dataset.yaml" >"$out/in/hes/$s/estimate.yaml"
    "$bin" calibrate "$out/in/hes/$s/estimate.yaml" -o "$out/hes-$s-estimate.result.yaml" -q \
      >"$out/hes-$s-estimate.txt" 2>&1
  done
else
  echo "skipped HandEyeSync: no mirror at $hes" >&2
fi
abb=$mirrors/Ssz990220+Kinematic_Param_Calibration/repo
if [ -d "$abb" ]; then
  "$build/bin/realdata_centres" "$abb" -o "$out/in/abb" >"$out/abb.txt" 2>&1
  "$bin" calibrate "$out/in/abb/dataset.yaml" -o "$out/abb.result.yaml" -q >"$out/abb-calibrate.txt" 2>&1
else
  echo "skipped the ABB centres: no mirror at $abb" >&2
fi
lix=$mirrors/lixiny+Handeye-Calibration-ROS/repo
if [ -d "$lix" ]; then
  "$build/bin/realdata_clouds" "$lix" -o "$out/in/clouds" >"$out/clouds.txt" 2>&1
  for s in cropped uncropped; do
    "$bin" calibrate "$out/in/clouds/$s/dataset.yaml" -o "$out/clouds-$s.result.yaml" -q >"$out/clouds-$s.txt" 2>&1
  done
else
  echo "skipped lixiny's clouds: no mirror at $lix" >&2
fi
archive=$out/in/A20
bench/batch/make_archive.sh "$bin" "$archive" 20 binary 30 >/dev/null
"$bin" batch "$archive" -o "$out/batch" --jobs 2 --quiet >/dev/null 2>&1
rm -rf "$out/in"
