#!/usr/bin/env bash
# radius: estimate with a nominal off the simulated radius (bench/README.md, "A nominal radius
# below the sphere's"): preset paper (R = 15 mm), seeds 1-10, nominal f x 15 for f in 0.98,
# 0.99, 1.01; one line per run: seed f R_eff-R (R_eff-R)/sigma translation-error used refused.
#   bench/calibrate/nominal_radius.sh BIN WORK_DIR
set -euo pipefail
bin=${1:?spherecal binary} work=${2:?work directory}
for seed in 1 2 3 4 5 6 7 8 9 10; do
  d=$work/$seed
  [ -d "$d" ] || "$bin" simulate --preset paper --seed "$seed" -o "$d" -q >/dev/null
  for f in 0.98 0.99 1.01; do
    nominal=$(awk -v f="$f" 'BEGIN {print 15 * f}')
    sed "s/^\( *\)radius: .*/\1radius: estimate\\
\1nominal: $nominal/" "$d/dataset.yaml" >"$d/est-$f.yaml"
    "$bin" calibrate "$d/est-$f.yaml" -o "$d/r-$f.yaml" --truth "$d/truth.yaml" >"$d/o-$f.txt" 2>&1
    awk -v seed="$seed" -v f="$f" -v refused="$(grep -c exceeds "$d/o-$f.txt" || true)" '
      /^sphere_radius_effective:/ {r = $2} /^sphere_radius_effective_sigma:/ {s = $2}
      /role: calibrate, used: true/ {used++}
      END {printf "%s %s %.4f %.1f", seed, f, r - 15, (r - 15) / s; printf " %s %d %d\n", "", used, refused}' "$d/r-$f.yaml" |
      sed "s/  / $(sed -n 's/.*translation error \([0-9.]*\).*/\1/p' "$d/o-$f.txt") /"
  done
done
