#!/usr/bin/env bash
# README command 1's build path: PCL's headers alone, without libpcl-dev's CMake package
# (cmake/PCLHeaders.cmake; scripts/install-deps --build takes the headers into .deps/pcl).
# Forced with SPHERECAL_PCL_FROM_HEADERS on the installed headers, it must configure the
# executable's build and compile PCL's headers (filters.cpp); refuse the tests with a
# message that says what to install; and refuse a folder without PCL's headers.
#   pcl_headers_only.sh SOURCE_DIR WORK_DIR
set -euo pipefail
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
headers=$(dirname "$(ls -d /usr/include/pcl-1.* | tail -1)")
fail() { echo "FAIL: $*" >&2; exit 1; }
said() { tr -s ' \n' '  ' <"$2" | grep -q -- "$1"; }  # CMake folds its messages
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
cli=(-DSPHERECAL_PCL_FROM_HEADERS=ON -DSPHERECAL_PCL_HEADERS="$headers" -DCMAKE_BUILD_TYPE=Release
     -DSPHERECAL_BUILD_TESTS=OFF -DSPHERECAL_BUILD_BENCH=OFF -DSPHERECAL_PYTHON=OFF)
cmake -S "$src" -B "$work/cli" "${gen[@]}" "${cli[@]}" >"$work/cli.log" 2>&1 || { cat "$work/cli.log"; fail "configure"; }
grep -q "PCL [0-9.]*: headers from $headers/pcl-1\.[0-9]*, library .*libpcl_common\.so" "$work/cli.log" \
  || { cat "$work/cli.log"; fail "no 'headers from' status line"; }
grep -q -- "-fPIC" "$work/cli/compile_commands.json" || fail "-fPIC not passed (libpcl-dev's targets pass it)"
# One PCL-including object (filters.cpp: PCL's point cloud and filter headers), not its room's
# dependencies.
if [ ${#gen[@]} -gt 0 ]; then
  build=(ninja -C "$work/cli" filters/CMakeFiles/spherecal_filters.dir/src/filters.cpp.o)
else
  build=(make -C "$work/cli/filters" src/filters.cpp.o)
fi
"${build[@]}" >"$work/build.log" 2>&1 || { tail -30 "$work/build.log"; fail "compile"; }
# The refusals reconfigure the same directory (no second compiler detection).
if cmake -S "$src" -B "$work/cli" -DSPHERECAL_BUILD_TESTS=ON >"$work/tests.log" 2>&1; then
  fail "tests configured without libpcl-dev's package"
fi
said "only the executable builds. Run scripts/install-deps" "$work/tests.log" || { cat "$work/tests.log"; fail "message"; }
mkdir -p "$work/empty"
if cmake -S "$src" -B "$work/cli" -DSPHERECAL_BUILD_TESTS=OFF -DSPHERECAL_PCL_HEADERS="$work/empty" >"$work/none.log" 2>&1; then
  fail "configured without any PCL headers"
fi
said "PCL not found: neither libpcl-dev's CMake package" "$work/none.log" || { cat "$work/none.log"; fail "message"; }
echo "ok: configured and compiled filters.cpp from $headers alone; tests and an empty folder refused"
