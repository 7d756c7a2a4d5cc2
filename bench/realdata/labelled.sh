#!/bin/sh
# Standard Sphere Seg Dataset V1 (github.com/tangyipeng100/hand_eye_cali_circle_segmentation):
# extracts the labelled profiles from a git mirror into WORK_DIR (never into this repository)
# and runs realdata_labelled on them.
#
#   bench/realdata/labelled.sh MIRROR_GIT_DIR WORK_DIR [BUILD_DIR]
set -eu
mirror=$1 work=$2 build=${3:-build}
mkdir -p "$work"
git --git-dir="$mirror" archive HEAD data/Standard_sphere_seg_dataset_v1 | tar x -C "$work"
"$build/bin/realdata_labelled" "$work/data/Standard_sphere_seg_dataset_v1" --radius 19.05
