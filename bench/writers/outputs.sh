#!/bin/bash
# Every file spherecal writes, for comparing two builds' writers (bench/README.md, "One
# writer per format"): run from the repository root as
#   bench/writers/outputs.sh BIN PLANNING_EVIDENCE OUT
# with BIN a spherecal executable and PLANNING_EVIDENCE its build's bin/planning_evidence,
# then compare two OUT folders with bench/writers/compare.py OLD NEW.
set -u
BIN=$1; EV=$2; OUT=$3; S=samples
rm -rf "$OUT"; mkdir -p "$OUT/in/prof"
python3 - "$OUT/in" <<'PY'
import math, sys
d = sys.argv[1]
for i in range(1, 7):
    with open('%s/prof/p%d.csv' % (d, i), 'w') as f:
        f.write('x,z\n')
        for k in range(40):
            a = math.pi * (0.2 + 0.6 * k / 39)
            f.write('%.6f,%.6f\n' % (10 * math.cos(a), 100 - 10 * math.sin(a)))
with open(d + '/poses.txt', 'w') as f:
    for i in range(6):
        f.write('%.3f %.3f %.3f %.3f %.3f %.3f\n' % (100.1 * i, -2.821 * i, 500.7, -2.821 + i, 1.7 * i, 33.3 - i))
PY
I=$OUT/in
for m in default paper best; do
  opt=$([ $m = default ] || echo "--method $m")
  $BIN calibrate $S/paper-eye-to-hand/dataset.yaml $opt -o $OUT/sample-$m.result.yaml -q > /dev/null 2>&1
done
$BIN simulate --preset paper --seed 2021 --encoding binary -o $OUT/sample-2021 -q > /dev/null
for p in paper eye-in-hand; do $EV --write-cell $p $OUT/$p.cell.yaml; done
for seed in 1 2 3; do
  for p in paper eye-in-hand; do
    $BIN simulate --preset $p --seed $seed -o $OUT/sim-$p-$seed -q --encoding ascii > /dev/null
    $BIN calibrate $OUT/sim-$p-$seed/dataset.yaml -o $OUT/sim-$p-$seed.result.yaml -q > /dev/null 2>&1
  done
  $BIN simulate --preset paper --seed $seed -o $OUT/simc-$seed -q --centres --convention fanuc --units m > /dev/null
  $BIN calibrate $OUT/simc-$seed/dataset.yaml -o $OUT/simc-$seed.result.yaml -q > /dev/null 2>&1
  for c in $S/cells/*.cell.yaml; do
    n=$(basename $c .cell.yaml)
    $BIN plan $c -o $OUT/plan-$n-$seed --seed $seed --poses 6 --candidates 200 > /dev/null 2>&1
  done
  $BIN import -q -o $OUT/import-mod-$seed --poses $OUT/plan-eye-in-hand-$seed/Plan.mod --setup eye-in-hand \
    --radius 15 $I/prof > /dev/null
done
$BIN import -q -o $OUT/import-txt --poses $I/poses.txt --convention fanuc --setup eye-in-hand --radius 12 \
  --side -y $I/prof > /dev/null
rm -rf "$OUT/in"
