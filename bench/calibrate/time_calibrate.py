#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Whole-process wall time of `spherecal calibrate MANIFEST` for several binaries, the
binaries alternating run by run (so a change in machine load hits all alike); the first
round is a warm-up. Prints the median ms per binary and manifest.

  bench/calibrate/time_calibrate.py RUNS MANIFEST[,MANIFEST...] BIN [BIN...]
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time


def main():
    runs, manifests, binaries = int(sys.argv[1]), sys.argv[2].split(","), sys.argv[3:]
    times = {(b, m): [] for b in binaries for m in manifests}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(runs + 1):
            for m in manifests:
                for b in binaries:
                    t0 = time.perf_counter()
                    p = subprocess.run([b, "calibrate", m, "-o", os.path.join(out, "r.yaml"), "--quiet"],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    if p.returncode != 0:
                        sys.exit(f"{b} calibrate {m}: exit {p.returncode}")
                    times[(b, m)].append((time.perf_counter() - t0) * 1e3)
    for (b, m), v in times.items():
        print(f"{m}  {b}: median {statistics.median(v[1:]):.1f} ms over {runs} runs")


if __name__ == "__main__":
    main()
