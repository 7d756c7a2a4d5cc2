#!/usr/bin/env bash
# Throughput and peak memory of `spherecal batch` (bench/results/batch.md).
# Usage: bench/batch/run.sh [BUILD_DIR=build] [COUNT=1000] [EXTRA batch options...]
# Builds ascii and binary archives of COUNT datasets x 30 profiles under $TMPDIR, then runs
# `batch --force` with --jobs 1 and --jobs 2 on each, and prints a markdown table: wall
# time, datasets/s, profiles/s, CPU time (user + system: the figure to trust on a shared,
# loaded machine), peak RSS (/usr/bin/time -v). Then the memory check:
# binary --jobs 2 on COUNT/4 vs COUNT datasets.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
count=${2:-1000}
shift $(( $# > 2 ? 2 : $# ))
extra=("$@")
bin=$(realpath "$build/bin/spherecal")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
profiles=30

run() {  # run ARCHIVE JOBS -> "wall_s peak_kib cpu_s"
  local archive=$1 jobs=$2
  rm -rf "$work/out"
  /usr/bin/time -v -o "$work/time" "$bin" batch "$archive" -o "$work/out" --jobs "$jobs" \
    --force --quiet "${extra[@]}" >"$work/stdout" || { rc=$?; [ $rc -eq 3 ] || exit $rc; }
  local wall kib cpu
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {n = split($2, t, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + t[i]; print s}' "$work/time")
  kib=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$work/time")
  cpu=$(awk -F': ' '/User time|System time/ {s += $2} END {print s}' "$work/time")
  echo "$wall $kib $cpu"
}

printf '| PCD | jobs | datasets | profiles | wall s | datasets/s | profiles/s | CPU s | profiles per CPU s | peak RSS MiB |\n'
printf '|---|---|---|---|---|---|---|---|---|---|\n'
for enc in binary ascii; do
  bench/batch/make_archive.sh "$bin" "$work/archive-$enc" "$count" "$enc" "$profiles" >/dev/null
  for jobs in 1 2; do
    read -r wall kib cpu < <(run "$work/archive-$enc" "$jobs")
    awk -v e="$enc" -v j="$jobs" -v n="$count" -v p="$profiles" -v w="$wall" -v k="$kib" -v c="$cpu" \
      'BEGIN {printf "| %s | %d | %d | %d | %.2f | %.1f | %.0f | %.1f | %.0f | %.1f |\n", e, j, n, n*p, w, n/w, n*p/w, c, n*p/c, k/1024}'
  done
  [ "$enc" = binary ] || rm -rf "$work/archive-$enc"
done
echo
echo "Memory vs archive size (binary, --jobs 2):"
printf '| datasets | wall s | peak RSS MiB |\n|---|---|---|\n'
small=$(( count / 4 ))
bench/batch/make_archive.sh "$bin" "$work/archive-small" "$small" binary "$profiles" >/dev/null
for a in small binary; do
  n=$([ $a = small ] && echo $small || echo $count)
  read -r wall kib cpu < <(run "$work/archive-$a" 2)
  awk -v n="$n" -v w="$wall" -v k="$kib" 'BEGIN {printf "| %d | %.2f | %.1f |\n", n, w, k/1024}'
done
