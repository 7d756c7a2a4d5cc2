# SPDX-License-Identifier: BSD-3-Clause
"""The Python module's cost (issue 25): fit_profile's call overhead against the C++ bench_fit,
memory over 100,000 calls, and throughput of two threads against one.

    PYTHONPATH=build/python python3 bench/python/bench_fit_profile.py [--bench-fit build/bin/bench_fit]

The profiles are bench_fit's profile_best arcs (tests/support/arc_synth.h, ArcSpec defaults:
centre (4, 120), r 12 mm, apex +- 75 deg, 800 points in arc order, noise 0.01 mm, no spikes;
sphere radius 15), drawn with numpy's generator instead of std::mt19937: the same shape and
noise, not the same numbers. Figures and the date measured: bench/README.md, "Python module".
"""
import argparse
import json
import math
import multiprocessing
import os
import subprocess
import sys
import threading
import time

import numpy as np

import spherecal


def arcs(count, n=800, seed=20000):
    rng = np.random.default_rng(seed)
    cx, cz, r, h = 4.0, 120.0, 12.0, math.radians(75.0)
    apex = math.atan2(-cz, -cx)
    t = -h + 2.0 * h * np.arange(n) / (n - 1)
    out = []
    for _ in range(count):
        radial = 0.01 * rng.standard_normal(n)
        x = cx + (r + radial) * np.cos(apex + t)
        z = cz + (r + radial) * np.sin(apex + t)
        out.append(np.c_[x, np.zeros(n), z].astype(np.float32))  # N x 3 float32, as a PCD holds them
    return out


def per_call_us(profiles, seconds=1.0, repeats=5):
    """Best of `repeats` runs of at least `seconds` each: (wall, CPU) microseconds per call."""
    best = (math.inf, math.inf)
    for _ in range(repeats):
        calls, start, cpu = 0, time.perf_counter(), time.thread_time()
        while True:
            for p in profiles:
                spherecal.fit_profile(p, 15.0)
            calls += len(profiles)
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        run = (elapsed / calls * 1e6, (time.thread_time() - cpu) / calls * 1e6)
        best = min(best, run, key=lambda r: r[1])
    return best


def bench_fit_us(path):
    """bench_fit's profile_best on 800 points without spikes: median (real, CPU) microseconds."""
    out = subprocess.run([path, "--benchmark_filter=BM_Fit/profile_best/n:800/spikes:0$",
                          "--benchmark_format=json", "--benchmark_repetitions=5",
                          "--benchmark_report_aggregates_only=true"],
                         capture_output=True, text=True, check=True).stdout
    rows = json.loads(out)["benchmarks"]
    med = next(b for b in rows if b.get("aggregate_name") == "median")
    return med["real_time"], med["cpu_time"]


def rss_kib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench-fit", default="build/bin/bench_fit")
    ap.add_argument("--calls", type=int, default=100_000)
    a = ap.parse_args()
    profiles = arcs(16)
    print(f"spherecal {spherecal.__version__}, python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"load average {os.getloadavg()[0]:.2f}")

    # 1. call overhead
    py_wall, py_cpu = per_call_us(profiles)
    c_wall, c_cpu = bench_fit_us(a.bench_fit) if os.path.exists(a.bench_fit) else (math.nan, math.nan)
    print(f"fit_profile, 800 points, best: {py_cpu:.1f} us CPU ({py_wall:.1f} wall) per call; bench_fit "
          f"profile_best {c_cpu:.1f} us CPU ({c_wall:.1f} wall); ratio {py_cpu / c_cpu:.3f} CPU, "
          f"{py_wall / c_wall:.3f} wall (target <= 1.2)")

    # 2. memory over many calls (masks and the dict read each time)
    samples = []
    for i in range(a.calls):
        f = spherecal.fit_profile(profiles[i % len(profiles)], 15.0)
        f.inlier_mask, f.kept_mask, f.center_scanner
        if i % (a.calls // 10) == 0 or i == a.calls - 1:
            samples.append((i + 1, rss_kib()))
    print("RSS (KiB) by calls: " + ", ".join(f"{n}: {kib}" for n, kib in samples))
    grown = samples[-1][1] - samples[1][1]
    print(f"RSS growth from call {samples[1][0]} to {samples[-1][0]}: {grown} KiB")

    # 3. two threads against one (the GIL is released in the fit)
    work = profiles * 400  # 6,400 fits

    cpu = []  # per worker thread: CPU seconds spent

    def run(items):
        start = time.thread_time()
        for p in items:
            spherecal.fit_profile(p, 15.0)
        cpu.append(time.thread_time() - start)

    def rate(k, worker):
        parts = [work[i::k] for i in range(k)]
        jobs = [worker(target=run, args=(p,)) for p in parts]
        cpu.clear()
        start = time.perf_counter()
        for j in jobs:
            j.start()
        for j in jobs:
            j.join()
        rate.overlap = sum(cpu) / (time.perf_counter() - start)  # > 1: the threads ran at once
        return len(work) / (time.perf_counter() - start)

    # Two processes share nothing: beside them, two threads show whether the GIL (rather than
    # the machine) limits the threads.
    fork = multiprocessing.get_context("fork")
    for _ in range(3):
        one, two = rate(1, threading.Thread), rate(2, threading.Thread)
        overlap = rate.overlap  # CPU seconds of both threads per wall second
        procs = rate(2, fork.Process)
        print(f"throughput: 1 thread {one:.0f} fits/s, 2 threads {two:.0f} fits/s ({two / one:.2f}x), "
              f"threads' CPU per wall second {overlap:.2f}; "
              f"2 processes {procs:.0f} fits/s ({procs / one:.2f}x); load average {os.getloadavg()[0]:.2f}, "
              f"{os.cpu_count()} cores")

if __name__ == "__main__":
    main()
