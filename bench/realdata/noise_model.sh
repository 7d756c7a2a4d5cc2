#!/bin/sh
# The simulator's real-scan noise model (bench/results/simulator_noise.md): measures
# the labelled real arcs of the Standard Sphere Seg Dataset V1
# (github.com/tangyipeng100/hand_eye_cali_circle_segmentation; extracted from a git mirror
# into WORK_DIR, never into this repository), then the same statistics on simulated arcs of
# the real-noise preset and, for contrast, the white-noise paper preset, with the centre error
# of `best` and of the plain MSAC + geometric fit against the simulator's truth.
#
#   bench/realdata/noise_model.sh MIRROR_GIT_DIR WORK_DIR [BUILD_DIR] [SEEDS]
set -eu
mirror=$1 work=$2 build=${3:-build} seeds=${4:-50}
mkdir -p "$work"
git --git-dir="$mirror" archive HEAD data/Standard_sphere_seg_dataset_v1 | tar x -C "$work"
"$build/bin/realdata_noise_model" "$work/data/Standard_sphere_seg_dataset_v1" --radius 19.05
for preset in real-noise paper; do
  "$build/bin/realdata_noise_model" --sim "$preset" --seeds "$seeds"
done
