#!/usr/bin/env bash
# Whole-process wall time of three start-up cases: `spherecal --version`,
# `spherecal fit` of one 800-point binary PCD and `calibrate` of the bundled sample.
# Usage: bench/startup/run.sh [BIN] [RUNS]   (BIN defaults to build/bin/spherecal, RUNS to 20)
# Prints the median wall ms over RUNS runs after 3 warm-up runs (each run timed from spawn
# to exit by Python's perf_counter, so no shell or `date` process is inside the interval),
# the median CPU ms (user + system, from wait4), and the shared objects the loader
# initialises for `--version` (LD_DEBUG=libs: what is loaded, not what ldd lists).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/bin/spherecal}
runs=${2:-20}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

libs=$(LD_DEBUG=libs "$bin" --version 2>&1 >/dev/null | grep -c 'calling init:' || true)
printf 'binary: %s\nshared objects initialised for --version: %s\nload average before: %s\n' \
  "$bin" "$libs" "$(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$bin" "$runs" "$out" <<'PY'
import os, statistics, subprocess, sys, time
bin, runs, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ds = "samples/paper-eye-to-hand/dataset.yaml"
scan = "samples/paper-eye-to-hand/scans/000.pcd"
cases = [
    ("`spherecal --version`", [bin, "--version"]),
    ("`spherecal fit` (800-point binary PCD)", [bin, "fit", scan, "--radius", "15", "--side", "+y"]),
    ("`spherecal calibrate` (bundled sample)", [bin, "calibrate", ds, "-o", out + "/r.yaml", "--quiet"]),
]
def once(cmd):
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{cmd}: exit {p.returncode}")
    return wall * 1e3, (ru.ru_utime + ru.ru_stime) * 1e3
print(f"| command | median wall ms ({runs} runs) | median CPU ms |\n|---|---|---|")
for name, cmd in cases:
    for _ in range(3):
        once(cmd)
    t = [once(cmd) for _ in range(runs)]
    print(f"| {name} | {statistics.median(w for w, _ in t):.1f} | {statistics.median(c for _, c in t):.1f} |")
PY
printf 'load average after: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)"
