#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Leave-one-out from outside the tool: every calibrate sample in turn is turned into a
verify sample, `spherecal calibrate` runs on the rest (its own noise estimate, and with
`sphere.radius: estimate` its own radius rounds), and the held-out row's residual is the
fold's prediction error. Prints the result's own leave-one-out next to this one.
Folds whose calibrate fails give no figure (their count is printed).

  bench/calibrate/outside_loo.py BIN DATASET.yaml [FOLDS.json]
  bench/calibrate/outside_loo.py --paired A.json B.json

FOLDS.json (optional): the per-fold errors, in sample order, for paired comparisons.
--paired: mean and standard error of B - A over the folds both solved.
Needs python3-yaml (Debian). Writes outside-loo-*.{csv,yaml} next to the manifest.
"""
import csv
import json
import os
import statistics
import subprocess
import sys

import yaml


def calibrate(binary, manifest, out):
    return subprocess.run([binary, "calibrate", manifest, "-o", out, "-q"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0


def paired(a_path, b_path):
    a, b = json.load(open(a_path)), json.load(open(b_path))
    d = [y - x for x, y in zip(a, b) if x is not None and y is not None]
    se = statistics.stdev(d) / len(d) ** 0.5
    print(f"{b_path} - {a_path}: {statistics.mean(d):+.4f} +- {se:.4f} mm over {len(d)} folds (mean +- standard error)")


def main():
    if sys.argv[1] == "--paired":
        paired(sys.argv[2], sys.argv[3])
        return
    binary, manifest = sys.argv[1], sys.argv[2]
    folds_out = sys.argv[3] if len(sys.argv) > 3 else None
    here = os.path.dirname(os.path.abspath(manifest))
    spec = yaml.safe_load(open(manifest))
    with open(os.path.join(here, spec["poses"]["file"]), newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    role = header.index("role")
    full = os.path.join(here, "outside-loo-full.yaml")
    if not calibrate(binary, manifest, full):
        sys.exit(f"{manifest}: calibrate failed on the full set")
    inside = yaml.safe_load(open(full))["leave_one_out"]["mean"]
    errors, failed = [], 0
    for k, row in enumerate(body):
        if row[role] != "calibrate":
            continue
        held = [r[:] for r in body]
        held[k][role] = "verify"
        with open(os.path.join(here, "outside-loo-poses.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(held)
        fold = dict(spec, poses=dict(spec["poses"], file="outside-loo-poses.csv"))
        fold_manifest = os.path.join(here, "outside-loo.yaml")
        with open(fold_manifest, "w") as f:
            yaml.safe_dump(fold, f)
        out = os.path.join(here, "outside-loo-result.yaml")
        e = None
        if calibrate(binary, fold_manifest, out):
            e = yaml.safe_load(open(out))["samples"][k].get("residual")
        if e is None:
            failed += 1
        errors.append(e)
    got = [e for e in errors if e is not None]
    print(f"{manifest}: result's leave-one-out {inside:.4f} mm, from outside {statistics.mean(got):.4f} mm "
          f"({len(got)} folds, {failed} failed)")
    if folds_out:
        with open(folds_out, "w") as f:
            json.dump(errors, f)


if __name__ == "__main__":
    main()
