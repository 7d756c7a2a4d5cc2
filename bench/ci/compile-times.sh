#!/usr/bin/env bash
# CPU seconds per compiler run of a build, summed by part (library rooms, CLI, tests, benches,
# Python): where CI's and the README commands' build time goes (bench/README.md, "CI time").
# Usage: bench/ci/compile-times.sh BUILD_DIR [cmake configure args...]
#   e.g. bench/ci/compile-times.sh /tmp/ct -DSPHERECAL_UNITY=ON -DSPHERECAL_BUILD_BENCH=OFF
#   or, the sanitizer build: CC=clang CXX=clang++ bench/ci/compile-times.sh /tmp/ctf \
#        -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1" -DSPHERECAL_FUZZ=ON ...
# Configures BUILD_DIR from this checkout with a compiler launcher that logs user + system CPU
# of every compile (load on the host inflates wall time, hardly CPU), builds it with -j2 and
# prints the table. TARGETS="a b" builds only those targets.
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
dir=$1
shift
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
log=$dir/compile-times.log
: >"$log"
cat >"$dir/time-compile" <<WRAP
#!/usr/bin/env bash
out=""; prev=""
for a in "\$@"; do [ "\$prev" = -o ] && out=\$a; prev=\$a; done
t=\$(mktemp)
/usr/bin/time -f "%U %S" -o "\$t" "\$@"; rc=\$?
echo "\$(tail -1 "\$t") \$out" >>"$log"
rm -f "\$t"
exit \$rc
WRAP
chmod +x "$dir/time-compile"
cmake -S "$src" -B "$dir" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER="$dir/time-compile" "$@" >/dev/null
targets=()
for t in ${TARGETS:-}; do targets+=(--target "$t"); done
start=$(date +%s)
cmake --build "$dir" -j2 "${targets[@]}" >"$dir/build.log"
echo "build: $(( $(date +%s) - start )) s wall"
awk '{cpu = $1 + $2; f = $3; part = "other"
  if (f ~ /spherecal_cli\.dir\/pcl_/) part = "CLI: PCL instantiation files"
  else if (f ~ /spherecal_cli\.dir/) part = "CLI: subcommands"
  else if (f ~ /(accuracy|realdata|planning)_[a-z_]*\.dir/ || f ~ /bench_[a-z_]*\.dir/) part = "benches"
  else if (f ~ /test_[a-z_]*\.dir/) part = "tests"
  else if (f ~ /fuzz_[a-z_]*\.dir/) part = "fuzz targets"
  else if (f ~ /spherecal_python\.dir/) part = "Python module"
  else if (f ~ /spherecal_[a-z_]*\.dir/) { split(f, a, "spherecal_"); split(a[2], b, ".dir"); part = "library: " b[1] }
  s[part] += cpu; n[part]++; total += cpu; runs++ }
  END { for (p in s) printf "%-32s %4d runs %8.1f s CPU\n", p, n[p], s[p]
        printf "%-32s %4d runs %8.1f s CPU\n", "total", runs, total }' "$log" | sort -k1,1
