#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Summarises two runs of nominal_radius.sh (the same presets, seeds and factors, one line
per run: preset seed f R_eff-R z translation-error used refused) into bench/README.md's
tables: per preset and factor the median and max |R_eff - R|, median and max |z|, median
translation error and samples used, old against new; then, per binary, the geometric mean
over the cells of the median translation errors (all factors, 1.0 alone, the others) and,
per factor, the RMS of z and how many runs have |z| > 3.

  bench/calibrate/nominal_radius_table.py OLD.txt NEW.txt
"""
import math
import statistics
import sys


def load(path):
    runs = {}
    for line in open(path):
        p = line.split()
        if len(p) < 8:
            continue
        runs[(p[0], p[1], p[2])] = (float(p[3]), float(p[4]), float(p[5]), int(p[6]))
    return runs


def geomean(values):
    return math.exp(sum(math.log(v) for v in values) / len(values))


def main():
    old, new = load(sys.argv[1]), load(sys.argv[2])
    presets = list(dict.fromkeys(k[0] for k in old))
    factors = list(dict.fromkeys(k[2] for k in old))
    print("| preset | nominal / R | median \\|R_eff - R\\| old, new (mm) | max | median \\|z\\| old, new | max "
          "| translation error median old, new (mm) | samples used old, new |")
    print("|---|---|---|---|---|---|---|---|")
    cells = {"old": {}, "new": {}}
    for p in presets:
        for f in factors:
            keys = [k for k in old if k[0] == p and k[2] == f and k in new]
            if not keys:
                continue
            col = lambda runs, i: [abs(runs[k][i]) for k in keys]
            med = statistics.median
            cells["old"][(p, f)] = med(col(old, 2))
            cells["new"][(p, f)] = med(col(new, 2))
            used = lambda runs: f"{min(runs[k][3] for k in keys)}-{max(runs[k][3] for k in keys)}"
            print(f"| {p} | {f} | {med(col(old, 0)):.4f}, {med(col(new, 0)):.4f} | {max(col(old, 0)):.4f}, "
                  f"{max(col(new, 0)):.4f} | {med(col(old, 1)):.1f}, {med(col(new, 1)):.1f} | {max(col(old, 1)):.1f}, "
                  f"{max(col(new, 1)):.1f} | {med(col(old, 2)):.4f}, {med(col(new, 2)):.4f} | {used(old)}, {used(new)} |")
    print()
    for name, runs in (("old", old), ("new", new)):
        c = cells[name]
        at1 = [v for (p, f), v in c.items() if float(f) == 1.0]
        off = [v for (p, f), v in c.items() if float(f) != 1.0]
        line = f"{name}: geometric mean of the median translation errors {geomean(list(c.values())):.4f} mm"
        if at1:
            line += f", at 1.0 R {geomean(at1):.4f}"
        if off:
            line += f", off it {geomean(off):.4f}"
        print(line)
        for f in factors:
            z = [runs[k][1] for k in runs if k[2] == f]
            print(f"  {name} f={f}: RMS z {math.sqrt(sum(v * v for v in z) / len(z)):.2f}, "
                  f"|z| > 3 in {sum(abs(v) > 3 for v in z)} of {len(z)}")


if __name__ == "__main__":
    main()
