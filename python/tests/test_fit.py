# SPDX-License-Identifier: BSD-3-Clause
"""fit_profile against `spherecal fit --json`, masks, inputs (numpy, Open3D, paths), errors."""
import json
import threading
import time

import numpy as np
import pytest

import spherecal
from conftest import SAMPLE, cli_error, run_cli

SCANS = ["000", "003", "007", "012", "021", "029"]


def cli_fit(scan, *extra):
    return json.loads(run_cli("fit", scan, "--radius", 15, *extra, "--json").stdout)


@pytest.mark.parametrize("scan", SCANS)
@pytest.mark.parametrize("method,side", [("best", "+y"), ("paper", "-y"), ("least-squares", "+y")])
def test_fit_equals_cli_json_key_for_key(scan, method, side):
    path = str(SAMPLE / "scans" / f"{scan}.pcd")
    want = cli_fit(path, "--side", side, "--method", method)
    fit = spherecal.fit_profile(path, 15, side=side, method=method)
    got = fit.to_dict()
    assert list(got) == list(want)  # the same keys in the same order
    assert got == want  # floats compare exactly: the JSON text reads back to the same double
    assert set(spherecal.FIT_JSON_KEYS) == set(want)
    for key, value in want.items():  # every key is an attribute with the same value
        attr = getattr(fit, key)
        if isinstance(value, list):
            np.testing.assert_array_equal(attr, np.array(value))
            assert attr.dtype == np.float64
        else:
            assert attr == value and type(attr) is type(value), key
    # from the array in memory: the same fit, bit for bit
    pts = spherecal.load_profile(path)
    assert spherecal.fit_profile(pts, 15, side=side, method=method, name=path).to_dict() == want


def test_array_layouts_give_the_same_fit():
    path = str(SAMPLE / "scans" / "005.pcd")
    pts = spherecal.load_profile(path)
    assert pts.dtype == np.float32 and pts.shape[1] == 3 and not pts.flags.writeable
    assert pts.base is not None  # a view over the loaded cloud, not a copy
    ref = spherecal.fit_profile(pts, 15).to_dict()
    variants = {
        "float64": pts.astype(np.float64),
        "xz float32": np.ascontiguousarray(pts[:, [0, 2]]),
        "xz strided view": pts[:, ::2],
        "fortran": np.asfortranarray(pts),
        "list": pts.tolist(),
    }
    for name, arr in variants.items():
        assert spherecal.fit_profile(arr, 15).to_dict() == ref, name
    assert spherecal.fit_profile(pts, 15).scan is None


def test_masks_index_the_input_rows():
    pts = spherecal.load_profile(str(SAMPLE / "scans" / "012.pcd")).astype(np.float64)
    clean = spherecal.fit_profile(pts, 15)
    # NaN rows and a shuffle: the masks still pick the same points out of the caller's array
    rng = np.random.default_rng(4)
    noisy = np.insert(pts, rng.integers(0, len(pts), 40), np.nan, axis=0)
    order = rng.permutation(len(noisy))
    shuffled = noisy[order]
    fit = spherecal.fit_profile(shuffled, 15)
    assert fit.kept_mask.shape == (len(shuffled),) and fit.kept_mask.dtype == np.bool_
    assert fit.inlier_mask.sum() == fit.inliers and fit.kept_mask.sum() == fit.used_points
    assert not np.isnan(shuffled[fit.kept_mask]).any()
    assert fit.points == len(pts)
    key = lambda a: sorted(map(tuple, a))  # noqa: E731
    assert key(shuffled[fit.inlier_mask]) == key(pts[clean.inlier_mask])
    assert key(shuffled[fit.kept_mask]) == key(pts[clean.kept_mask])
    np.testing.assert_array_equal(np.sort(fit.kept), np.flatnonzero(fit.kept_mask))
    assert len(fit.weights) == len(fit.kept)
    # inliers lie on the circle within the Tukey band; outliers are not all on it
    cx, cz, r = fit.circle
    d = np.abs(np.hypot(shuffled[:, 0] - cx, shuffled[:, 2] - cz) - r)
    assert d[fit.inlier_mask].max() < 10 * fit.sigma
    np.testing.assert_allclose(fit.section_radius, clean.section_radius, rtol=1e-9)


def test_open3d_point_cloud_gives_the_fit_of_its_array():
    o3d = pytest.importorskip("open3d", reason="open3d does not import (python3-open3d)")
    pts = spherecal.load_profile(str(SAMPLE / "scans" / "009.pcd")).astype(np.float64)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    a = spherecal.fit_profile(pts, 15)
    b = spherecal.fit_profile(pcd, 15)
    assert a.to_dict() == b.to_dict()
    np.testing.assert_array_equal(a.inlier_mask, b.inlier_mask)
    np.testing.assert_array_equal(np.asarray(pcd.points)[b.inlier_mask], pts[a.inlier_mask])


def test_an_array_whose_y_spreads_is_refused_as_a_3d_cloud():
    pts = spherecal.load_profile(str(SAMPLE / "scans" / "009.pcd")).astype(np.float64)
    ref = spherecal.fit_profile(pts, 15).to_dict()
    # y that stays in the laser plane (a constant, a little noise, NaN) is ignored as before
    rng = np.random.default_rng(7)
    spread = np.ptp(pts[:, 0])
    for y in (5.0, rng.normal(0, 0.01 * spread, len(pts)), np.nan):
        moved = pts.copy()
        moved[:, 1] = y
        assert spherecal.fit_profile(moved, 15).to_dict() == ref
    # the same x, z spread over y as wide as x (a surface, as a depth camera sees one): refused,
    # as `spherecal fit` would take it for a cloud; its x, z as an (N, 2) array fit as before
    cloud = pts.copy()
    cloud[:, 1] = rng.uniform(-spread / 2, spread / 2, len(pts))
    with pytest.raises(spherecal.InvalidInputError, match=r"^wide: a 3D cloud .*\(N, 2\) array.*sensor=\"cloud\""):
        spherecal.fit_profile(cloud, 15, name="wide")
    assert spherecal.fit_profile(cloud[:, [0, 2]], 15).to_dict() == ref
    o3d = pytest.importorskip("open3d", reason="open3d does not import (python3-open3d)")
    with pytest.raises(spherecal.InvalidInputError, match=r"^points: a 3D cloud"):
        spherecal.fit_profile(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud)), 15)


def test_side_auto_and_covariances():
    path = str(SAMPLE / "scans" / "003.pcd")
    plus = spherecal.fit_profile(path, 15, side="+y")
    minus = spherecal.fit_profile(path, 15, side="-y")
    auto = spherecal.fit_profile(path, 15, side="auto")
    assert auto.center_scanner is None and auto.to_dict()["center_scanner"] is None
    np.testing.assert_array_equal(auto.centers[0], plus.center_scanner)
    np.testing.assert_array_equal(auto.centers[1], minus.center_scanner)
    np.testing.assert_array_equal(np.sqrt(np.diag(plus.covariance)), plus.center_sigma)
    assert plus.covariance[0, 1] == -minus.covariance[0, 1]
    assert plus.circle_covariance.shape == (3, 3)
    np.testing.assert_array_equal(plus.circle, [*plus.circle_center, plus.section_radius])


def write_pcd(path, rows):
    head = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            f"WIDTH {len(rows)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(rows)}\nDATA ascii\n")
    path.write_text(head + "".join(f"{x} {y} {z}\n" for x, y, z in rows))
    return str(path)


def test_bad_input_raises_the_cli_message(tmp_path):
    scan = str(SAMPLE / "scans" / "000.pcd")
    cases = [
        (dict(radius=-1), ["--radius", "-1"]),
        (dict(radius=15, method="tukey"), ["--radius", "15", "--method", "tukey"]),
    ]
    for kwargs, args in cases:
        want = cli_error("fit", scan, *args)
        with pytest.raises(spherecal.InvalidInputError) as e:
            spherecal.fit_profile(scan, **kwargs)
        assert str(e.value) == want
        assert isinstance(e.value, ValueError)
    missing = str(tmp_path / "missing.pcd")
    with pytest.raises(spherecal.IoError) as e:
        spherecal.fit_profile(missing, 15)
    assert str(e.value) == cli_error("fit", missing, "--radius", "15")
    truncated = tmp_path / "truncated.pcd"
    truncated.write_text((SAMPLE / "scans" / "000.pcd").read_bytes()[:400].decode("latin-1"))
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.fit_profile(str(truncated), 15)
    assert str(e.value) == cli_error("fit", truncated, "--radius", "15")
    # a profile that gives no circle: DegenerateDataError, the CLI's words
    line = write_pcd(tmp_path / "line.pcd", [(x, 0, 2 * x) for x in range(8)])
    with pytest.raises(spherecal.DegenerateDataError) as e:
        spherecal.fit_profile(line, 15)
    assert str(e.value) == cli_error("fit", line, "--radius", "15")
    assert isinstance(e.value, ValueError)
    # arrays: the same checks, named `points` (or the given name)
    with pytest.raises(spherecal.InvalidInputError, match=r"^points: expected an array of shape"):
        spherecal.fit_profile(np.zeros((5, 4)), 15)
    with pytest.raises(spherecal.InvalidInputError, match=r"^scan 7: no finite point \(3 points, all NaN or inf\)"):
        spherecal.fit_profile(np.full((3, 3), np.nan), 15, name="scan 7")
    with pytest.raises(spherecal.InvalidInputError, match=r"outside the plausible range"):
        spherecal.fit_profile(np.array([[1e9, 0, 1.0]] * 5), 15)
    with pytest.raises(spherecal.InvalidInputError, match=r"^--side: unknown side 'x'"):
        spherecal.fit_profile(scan, 15, side="x")


def test_threads_fit_in_parallel_with_the_same_results():
    pts = [spherecal.load_profile(str(SAMPLE / "scans" / f"{s}.pcd")) for s in SCANS]
    ref = [spherecal.fit_profile(p, 15).to_dict() for p in pts]
    out = [[None] * len(pts) for _ in range(2)]

    def work(k):
        for _ in range(5):
            for i, p in enumerate(pts):
                out[k][i] = spherecal.fit_profile(p, 15).to_dict()

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out[0] == ref and out[1] == ref


def test_stub_and_help_name_every_public_name():
    import inspect
    import pathlib
    import pydoc
    stub = (pathlib.Path(spherecal.__file__).parent / "__init__.pyi").read_text()
    for name in spherecal.__all__:
        assert f"def {name}(" in stub or f"class {name}" in stub or f"{name}:" in stub, name
        obj = getattr(spherecal, name)
        if callable(obj) and not isinstance(obj, type):
            assert inspect.getdoc(obj), name
    # and every public attribute of the classes (three of Calibration's were missing)
    for c in ("FitResult", "Calibration", "Sample", "SimulatedDataset"):
        for n in vars(getattr(spherecal, c)):
            if not n.startswith("_"):
                assert f"def {n}(" in stub or f"    {n}: " in stub, f"{c}.{n}"
    text = pydoc.render_doc(spherecal, renderer=pydoc.plaintext)
    assert "fit_profile" in text and "calibrate_samples" in text and "spherecal fit --json" in text


def test_float_arrays_are_read_in_place():
    import tracemalloc
    # a 100,000-point arc, 2.4 MB as float64: a numpy-level copy would show in tracemalloc
    # (numpy reports its buffers); the masks (100 kB each) are the only arrays made
    t = np.linspace(-1.2, 1.2, 100_000)
    pts = np.c_[4 + 12 * np.sin(t), np.zeros_like(t), 120 - 12 * np.cos(t)]
    for arr in (pts, pts[:, ::2], np.asfortranarray(pts)):
        tracemalloc.start()
        fit = spherecal.fit_profile(arr, 15, method="least-squares")
        mask = fit.inlier_mask
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 400_000, peak
        assert mask.all()
    o3d = pytest.importorskip("open3d", reason="open3d does not import (python3-open3d)")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    tracemalloc.start()
    spherecal.fit_profile(pcd, 15, method="least-squares")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 400_000, peak


def test_every_attribute_has_a_docstring():
    missing = [f"{c}.{n}" for c in ("FitResult", "Calibration", "Sample", "SimulatedDataset")
               for n, v in vars(getattr(spherecal, c)).items()
               if not n.startswith("_") and not (getattr(v, "__doc__", None) or "").strip()]
    assert missing == []


def test_stub_signatures_match_the_module():
    import ast
    import pathlib
    import re
    tree = ast.parse((pathlib.Path(spherecal.__file__).parent / "__init__.pyi").read_text())
    stub = {n.name: [a.arg for a in n.args.args] for n in tree.body if isinstance(n, ast.FunctionDef)}
    for name, args in stub.items():
        first = getattr(spherecal, name).__doc__.splitlines()[0]  # pybind11's "name(a: T, b: T = ...) -> R"
        runtime = re.findall(r"(\w+): ", first[first.index("(") + 1:first.rindex(")")])
        assert runtime == args, (name, runtime, args)


def test_the_gil_is_released_during_the_fit():
    # A pure-Python thread notes the time while one long fit (~0.3 s) runs. Were the GIL held
    # for the call, nothing could preempt it: the thread could run only in the switch intervals
    # (5 ms) at either end, never in the middle half of the call, however loaded the host.
    t = np.linspace(-1.2, 1.2, 1_000_000)
    pts = np.c_[4 + 12 * np.sin(t), np.zeros_like(t), 120 - 12 * np.cos(t)]
    stamps, done = [], threading.Event()

    def clock():
        i = 0
        while not done.is_set():
            i += 1
            if i % 1000 == 0:  # a stamp every ~50 us keeps the list small
                stamps.append(time.perf_counter())

    th = threading.Thread(target=clock)
    th.start()
    try:
        while not stamps:
            pass
        start = time.perf_counter()
        spherecal.fit_profile(pts, 15, method="least-squares")
        end = time.perf_counter()
    finally:
        done.set()
        th.join()
    lo, hi = start + 0.25 * (end - start), end - 0.25 * (end - start)
    assert any(lo < s < hi for s in stamps)
