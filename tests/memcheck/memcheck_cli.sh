#!/usr/bin/env bash
# The release executable under Valgrind's memcheck, through every command on simulated, bundled
# and hostile files: invalid reads and writes, uses of uninitialised values and leaks in the
# fits and solves, which the sanitizer pass (scripts/test: the readers' suites and fuzz targets
# under ASan + UBSan) does not build. No second compile: it runs the binary the suite tested.
# Usage: memcheck_cli.sh commands|readers SPHERECAL_BIN SOURCE_DIR WORK_DIR
#   commands: every command on the bundled sample and on simulated sets (import included)
#   readers:  every reader on the fuzz seeds and regressions of fuzz/corpus
# Exit 0: no memcheck error; 1: an error (its log printed); 77: valgrind missing (skipped).
set -uo pipefail
group=$1 bin=$2 src=$3 work=$4
if ! command -v valgrind >/dev/null; then
  echo "skipped: valgrind is not installed (scripts/install-deps installs it)"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work/logs"
failed=0 runs=0
# run NAME EXPECTED_EXITS ARGS...: one command under memcheck; its own exit code must be one of
# EXPECTED_EXITS (comma list; hostile files exit 2), and memcheck must report nothing.
run() {
  local name=$1 expected=$2
  shift 2
  runs=$((runs + 1))
  local log="$work/logs/$name.log" t0=$SECONDS
  valgrind --quiet --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
    --log-file="$log" "$bin" "$@" >"$work/logs/$name.out" 2>"$work/logs/$name.err"
  local rc=$?
  if [ "$rc" = 99 ] || [ -s "$log" ]; then
    echo "FAIL $name: memcheck reported errors (spherecal $*)"; cat "$log"; failed=1
  elif [[ ",$expected," != *",$rc,"* ]]; then
    echo "FAIL $name: exit $rc, expected $expected (spherecal $*)"; tail -3 "$work/logs/$name.err"; failed=1
  else
    echo "ok   $name (exit $rc, $((SECONDS - t0)) s)"
  fi
}
commands() {
sample=$src/samples/paper-eye-to-hand/dataset.yaml
run version 0 --version
run sample-best 0 calibrate "$sample" -o "$work/sample.yaml" --report "$work/sample.html" -q
run sample-paper 0 calibrate "$sample" -o "$work/sample-paper.yaml" --method paper -q
run sample-verify 0 verify "$work/sample.yaml" "$sample"
run sample-apply 0 apply "$work/sample.yaml" "$sample" -o "$work/sample-cloud.pcd"
run sample-report 0 report "$work/sample.yaml" --dataset "$sample" -o "$work/sample-report.html"
run sample-check 0 check "$sample" --cell "$src/samples/cells/paper-eye-to-hand.cell.yaml"
# A hard preset (clutter, cut arcs) with the models the solver can choose, and centres.
run sim-hard 0 simulate --preset hard --seed 3 --calibrate 12 --verify 4 -o "$work/hard" -q
run hard-models 0,5 calibrate "$work/hard/dataset.yaml" -o "$work/hard.yaml" --model rigid+radius -q
run sim-centres 0 simulate --preset eye-in-hand --seed 2 --calibrate 12 --verify 0 --centres -o "$work/centres" -q
run centres 0,5 calibrate "$work/centres/dataset.yaml" -o "$work/centres.yaml" -q
# A small depth-camera set: the cloud segmentation and sphere fit.
run sim-cloud 0 simulate --preset depth-camera --seed 1 --resolution 120,90 --calibrate 7 --verify 0 -o "$work/cloud" -q
run cloud 0,5 calibrate "$work/cloud/dataset.yaml" -o "$work/cloud.yaml" -q
# import's happy path: a simulated set's ASCII scans as CSV profiles, with its poses file.
run sim-ascii 0 simulate --preset paper --seed 4 --calibrate 8 --verify 0 --encoding ascii -o "$work/ascii" -q
mkdir -p "$work/csv"
for f in "$work"/ascii/scans/*.pcd; do
  sed '1,/^DATA ascii/d' "$f" >"$work/csv/$(basename "$f" .pcd).txt"
done
cut -d, -f2-8 "$work/ascii/poses.csv" >"$work/csv/poses.csv"  # x..qz: what a robot's export holds
radius=$(sed -n 's/^ *radius: *//p' "$work/ascii/dataset.yaml" | head -1)
run import 0 import -o "$work/imported" --poses "$work/csv/poses.csv" --setup eye-to-hand --radius "$radius" \
  --columns x,y,z,intensity "$work"/csv/*.txt
run imported 0 calibrate "$work/imported/dataset.yaml" -o "$work/imported.yaml" -q
}
readers() {
# Every reader's fuzz seeds and regressions (fuzz/corpus): valid and hostile files alike.
for f in "$src"/fuzz/corpus/pcd/*; do
  run "fit-$(basename "$f")" 0,2 fit "$f" --radius 15 --json
done
for f in "$src"/fuzz/corpus/manifest/*; do
  run "manifest-$(basename "$f")" 0,2,5 calibrate "$f" -o "$work/m-$(basename "$f").yaml" -q
done
# import's seeds through the reader their name says (profiles, or robot positions), the
# regressions through both.
for f in "$src"/fuzz/corpus/import/*; do
  b=$(basename "$f")
  case $b in
    poses-*|*.mod|*.ls|*.dat) kinds=poses ;;
    columns*|opencv*) kinds=profiles ;;
    *) kinds="profiles poses" ;;
  esac
  for k in $kinds; do
    if [ "$k" = profiles ]; then
      run "profiles-$b" 0,2 import -o "$work/import-$b" --profiles-only "$f"
    else
      run "poses-$b" 0,2 import --list-poses --poses "$f"
    fi
  done
done
}
case $group in
  commands) commands ;;
  readers) readers ;;
  *) echo "memcheck_cli.sh: unknown group '$group' (commands or readers)"; exit 2 ;;
esac
echo "$runs runs under memcheck, $([ $failed = 0 ] && echo "no errors" || echo "errors above")"
exit $failed
