#!/usr/bin/env bash
# radius: estimate with a nominal off the simulated radius (bench/README.md, "A nominal radius
# below the sphere's" and "sigma(R_eff) at the equator"): for each seed and factor f, the
# preset's dataset with `radius: estimate, nominal: f x R`, calibrated with --truth. One line
# per run: preset seed f R_eff-R (R_eff-R)/sigma translation-error used refused (used:
# calibrate samples in the solve; refused: samples refused as wider than the sphere).
#   bench/calibrate/nominal_radius.sh BIN WORK_DIR [PRESET=paper] [SEEDS="1..10"] [FACTORS="0.98 0.99 1.01"]
set -euo pipefail
bin=${1:?spherecal binary} work=${2:?work directory} preset=${3:-paper}
seeds=${4:-$(seq 1 10)} factors=${5:-0.98 0.99 1.01}
for seed in $seeds; do
  d=$work/$preset-$seed
  [ -d "$d" ] || "$bin" simulate --preset "$preset" --seed "$seed" -o "$d" -q >/dev/null
  R=$(sed -n 's/^ *radius: *//p' "$d/dataset.yaml" | head -1)
  for f in $factors; do
    sed "s/^\( *\)radius: .*/\1radius: estimate\\
\1nominal: $(awk -v f="$f" -v R="$R" 'BEGIN {print f * R}')/" "$d/dataset.yaml" >"$d/est-$f.yaml"
    "$bin" calibrate "$d/est-$f.yaml" -o "$d/r-$f.yaml" --truth "$d/truth.yaml" >"$d/o-$f.txt" 2>&1 || true
    te=$(sed -n 's/.*translation error \([0-9.]*\).*/\1/p' "$d/o-$f.txt")
    refused=$(grep -c 'exceeds sphere radius' "$d/o-$f.txt" || true)
    awk -v p="$preset" -v seed="$seed" -v f="$f" -v R="$R" -v te="${te:-nan}" -v refused="$refused" '
      /^sphere_radius_effective:/ {r = $2} /^sphere_radius_effective_sigma:/ {s = $2}
      /role: calibrate, used: true/ {used++}
      END {printf "%s %s %s %.4f %.1f %s %d %d\n", p, seed, f, r - R, (r - R) / s, te, used, refused}' "$d/r-$f.yaml"
  done
done
