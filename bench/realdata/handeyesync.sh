#!/bin/sh
# HandEyeSync (github.com/GilbertPan97/HandEyeSync): three eye-in-hand sphere sets on a Fanuc
# robot. Extracts them from a git mirror (never into this repository), imports each with
# `spherecal import`, calibrates with every method and measures the honest leave-one-out.
#
#   bench/realdata/handeyesync.sh MIRROR_GIT_DIR WORK_DIR [BUILD_DIR]
#
# MIRROR_GIT_DIR: a bare clone (git clone --bare https://github.com/GilbertPan97/HandEyeSync), or a
# checkout's .git. WORK_DIR receives raw/ (the extracted files), the datasets and results.
# The sphere radius is not stored in the set: 40 mm is the authors' default; the centre is
# on the -y side of the laser plane.
set -eu
mirror=$1 work=$2 build=${3:-build}
bin=$build/bin
mkdir -p "$work/raw"
for f in $(git --git-dir="$mirror" ls-tree -r --name-only HEAD |
           grep -E '^data/(Experiments/Sphere|LeiChi-12\.22/sphere/cam[01])/[^/]*\.(yml|ls)$'); do
  mkdir -p "$work/raw/$(dirname "$f")"
  git --git-dir="$mirror" show "HEAD:$f" >"$work/raw/$f"
done
set_dir() { case $1 in sphere) echo Experiments/Sphere ;; *) echo "LeiChi-12.22/sphere/$1" ;; esac; }
set_ls() { case $1 in sphere) echo calib_sph.ls ;; cam0) echo calib_0.ls ;; cam1) echo calib_1.ls ;; esac; }
manifests=
for s in sphere cam0 cam1; do
  raw="$work/raw/data/$(set_dir $s)"
  rm -rf "$work/$s"
  "$bin/spherecal" import -q -o "$work/$s" --poses "$raw/$(set_ls $s)" --pair name \
    --setup eye-in-hand --radius 40 --side -y "$raw"
  for m in best paper paper-baseline; do
    "$bin/spherecal" calibrate "$work/$s/dataset.yaml" -o "$work/$s.$m.result.yaml" --method "$m" -q \
      >"$work/$s.$m.txt" 2>&1 || echo "calibrate $s --method $m failed (exit $?), see $work/$s.$m.txt"
  done
  manifests="$manifests $work/$s/dataset.yaml"
done
# shellcheck disable=SC2086
"$bin/realdata_loo" $manifests
# The radius estimated: the same sets with `sphere: {radius: estimate, nominal: 40}`;
# method best, model rigid+radius; the result's honest leave-one-out and R_eff.
echo
echo "| set | radius | model | R_eff (mm) | sigma R_eff | honest LOO mean | max |"
echo "|---|---|---|---|---|---|---|"
for s in sphere cam0 cam1; do
  sed 's/^\( *\)radius: .*/\1radius: estimate\
\1nominal: 40/' "$work/$s/dataset.yaml" >"$work/$s/estimate.yaml"
  for m in dataset estimate; do
    out="$work/$s.$m.models.yaml"
    if "$bin/spherecal" calibrate "$work/$s/$m.yaml" -o "$out" -q >"$work/$s.$m.models.txt" 2>&1; then
      awk -v set="$s" -v kind="$m" '
        /^model:/ {model=$2} /^sphere_radius_effective:/ {r=$2} /^sphere_radius_effective_sigma:/ {sr=$2}
        /^leave_one_out:/ {gsub(/[{},]/, ""); mean=$3; max=$5}
        END {printf "| %s | %s | %s | %s | %s | %.3f | %.3f |\n", set, (kind == "dataset" ? "40 given" : "estimated"),
             model, (r == "" ? "-" : sprintf("%.3f", r)), (sr == "" ? "-" : sprintf("%.3f", sr)), mean, max}' "$out"
    else
      echo "| $s | $m | failed: $(tail -1 "$work/$s.$m.models.txt") | | | | |"
    fi
  done
done
