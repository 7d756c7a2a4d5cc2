# SPDX-License-Identifier: BSD-3-Clause
"""spherecal: calibrate a line laser profile scanner against a robot with a precision sphere.

The C++ library (the same code as the ``spherecal`` command line), for notebooks and
inspection scripts, on numpy arrays and Open3D point clouds. Lengths are millimetres.

One profile::

    import numpy as np, spherecal
    fit = spherecal.fit_profile(points, radius=15.0, side="+y")   # (N, 3) or (N, 2) array
    fit.section_radius, fit.center_scanner, fit.covariance          # as `spherecal fit --json`
    points[fit.inlier_mask]                                          # masks index your rows

A dataset::

    cal = spherecal.calibrate("samples/paper-eye-to-hand/dataset.yaml")
    cal.matrix                        # 4x4, scanner into base (eye-to-hand)
    [s.residual for s in cal.residuals], cal.models, cal.sigmas
    cal.to_yaml("sample.result.yaml")  # the CLI's result file, byte for byte

Functions: fit_profile, load_profile, calibrate, calibrate_samples, load_result, apply,
report, simulate, simulate_presets, pose_from, pose_to, pose_conventions, rotation_columns.
Classes: FitResult, Calibration, Sample, SimulatedDataset. Exceptions: Error and its
subclasses InvalidInputError and DegenerateDataError (both ValueError), IoError (OSError),
ImplausibleCalibrationError (.calibration holds the refused result). Messages are the CLI's.
The GIL is released during reads, fits and solves: threads run in parallel.
"""

from ._spherecal import (  # noqa: F401  (the module's public names)
    __version__,
    Calibration,
    DegenerateDataError,
    Error,
    FitResult,
    ImplausibleCalibrationError,
    InvalidInputError,
    IoError,
    Sample,
    SimulatedDataset,
    apply,
    calibrate,
    calibrate_samples,
    fit_profile,
    load_profile,
    load_result,
    pose_conventions,
    pose_from,
    pose_to,
    report,
    rotation_columns,
    simulate,
    simulate_presets,
)

#: The keys of ``spherecal fit --json``, each an attribute of FitResult.
FIT_JSON_KEYS = (
    "center_scanner", "center_sigma", "circle_center", "clipped", "converged", "final_tuning",
    "inliers", "iterations", "method", "outliers", "plane_distance", "points",
    "residual_correlation", "rms", "scan", "section_radius", "section_radius_sigma", "side",
    "sigma", "sphere_radius", "used_points",
)

__all__ = [
    "Calibration", "DegenerateDataError", "Error", "FIT_JSON_KEYS", "FitResult",
    "ImplausibleCalibrationError", "InvalidInputError", "IoError", "Sample", "SimulatedDataset",
    "apply", "calibrate", "calibrate_samples", "fit_profile", "load_profile", "load_result",
    "pose_conventions", "pose_from", "pose_to", "report", "rotation_columns", "simulate",
    "simulate_presets",
]
