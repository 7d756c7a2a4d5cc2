#!/bin/sh
# Paired comparison of two accuracy_accuracy --per-seed files (same seeds, two builds):
#   bench/accuracy/paired.sh BEFORE.csv AFTER.csv
# Per preset and method, for each metric: both means, the mean of (after - before) over the
# seeds both solved, its standard error and t. A seed-by-seed difference has far less spread
# than either mean, so 1-2 % changes are resolved with a few hundred seeds.
set -eu
if [ $# -ne 2 ]; then
  echo "usage: $0 BEFORE.csv AFTER.csv" >&2
  exit 2
fi
for f in "$1" "$2"; do
  if [ ! -r "$f" ]; then
    echo "$0: cannot read $f" >&2
    exit 2
  fi
done
awk -F, '
  FNR == 1 { if ($0 !~ /^preset,method,seed,ok,/) { print FILENAME ": not a --per-seed file" > "/dev/stderr"; bad = 1; exit 2 } next }
  NR == FNR { if ($4 == 1) for (m = 5; m <= 8; ++m) before[$1 "," $2 "," $3 "," m] = $m; next }
  $4 == 1 {
    for (m = 5; m <= 8; ++m) {
      k = $1 "," $2 "," $3 "," m
      if (!(k in before)) continue
      g = $1 "," $2 "," m
      if (!(g in n)) order[++groups] = g
      d = $m - before[k]
      n[g]++; sa[g] += before[k]; sb[g] += $m; sd[g] += d; sdd[g] += d * d
    }
  }
  END {
    if (bad) exit 2
    name[5] = "verify mean"; name[6] = "verify max"; name[7] = "true mean"; name[8] = "true max"
    print "| preset | method | metric | seeds | before | after | after - before | SE | t | after / before |"
    print "|---|---|---|---|---|---|---|---|---|---|"
    for (i = 1; i <= groups; ++i) {
      g = order[i]; split(g, p, ",")
      c = n[g]; mean = sd[g] / c
      var = 0; if (c > 1) var = (sdd[g] - c * mean * mean) / (c - 1)
      se = 0; if (var > 0) se = sqrt(var / c)
        t = 0; if (se > 0) t = mean / se
      r = 0; if (sa[g] > 0) r = sb[g] / sa[g]
      printf "| %s | %s | %s | %d | %.4f | %.4f | %+.5f | %.5f | %+.1f | %.3f |\n", p[1], p[2], name[p[3]], c, sa[g] / c, sb[g] / c, mean, se, t, r
    }
  }' "$1" "$2"
