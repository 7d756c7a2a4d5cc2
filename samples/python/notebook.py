# SPDX-License-Identifier: BSD-3-Clause
"""The README's notebook example: fit a profile, calibrate the bundled sample, plot residuals.

Run from the repository root after the build: PYTHONPATH=build/python python3 samples/python/notebook.py
(installed with cmake --install, plain `python3 samples/python/notebook.py`). The tests run it.
"""
import pathlib
import sys

import spherecal

sample = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "samples/paper-eye-to-hand")
points = spherecal.load_profile(sample / "scans/003.pcd")           # (N, 3) float32 view, mm
fit = spherecal.fit_profile(points, radius=15.0, side="+y")
print(f"r = {fit.section_radius:.4f} +- {fit.section_radius_sigma:.4f} mm, centre {fit.center_scanner}")
print(f"{fit.inlier_mask.sum()} of {len(points)} points are inliers")  # masks index `points`

cal = spherecal.calibrate(sample / "dataset.yaml")                   # as `spherecal calibrate`
print(cal.matrix.round(4), cal.model, cal.sigmas["translation_mm"])
print("verify residuals:", cal.residual_stats.get("verify"))
for s in cal.residuals:
    if s.role == "calibrate" and not s.used:
        print(f"{s.scan}: rejected ({s.reason})")
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.bar(range(len(cal.residuals)), cal.residual_array,
            color=["C0" if s.used else "C3" for s in cal.residuals])
    plt.xlabel("sample"), plt.ylabel("residual e_i (mm)")
    plt.savefig("residuals.png")
except ImportError:
    print("matplotlib not installed: no plot (apt-get install python3-matplotlib)")
