# SPDX-License-Identifier: BSD-3-Clause
"""calibrate against `spherecal calibrate`'s result YAML, byte for byte; in memory; errors."""
import csv

import numpy as np
import pytest

import spherecal
from conftest import SAMPLE, cli_error, run_cli


def cli_result(tmp_path, manifest, *extra):
    out = tmp_path / "cli.result.yaml"
    run_cli("calibrate", manifest, "-o", out, "-q", *extra)
    return out.read_bytes()


def module_result(tmp_path, cal):
    out = tmp_path / "module.result.yaml"
    cal.to_yaml(out)
    return out.read_bytes()


def test_sample_equals_cli_result_yaml(tmp_path):
    manifest = str(SAMPLE / "dataset.yaml")
    want = cli_result(tmp_path, manifest)
    cal = spherecal.calibrate(manifest)
    assert module_result(tmp_path, cal) == want
    assert cal.yaml().encode() == want
    # reading the CLI's file back gives the same numbers, bit for bit
    back = spherecal.load_result(tmp_path / "cli.result.yaml")
    np.testing.assert_array_equal(back.matrix, cal.matrix)
    assert back.yaml().encode() == want
    assert cal.rigid and cal.matrix.shape == (4, 4) and cal.setup == "eye-to-hand"
    assert len(cal.residuals) == 30 and cal.residual_array.shape == (30,)
    assert [m["name"] for m in cal.models] == ["rigid", "rigid+radius", "rigid+scale", "affine"]
    assert sum(m["chosen"] for m in cal.models) == 1
    assert set(cal.sigmas) == {"translation_mm", "rotation_deg", "sphere_center_mm"}
    np.testing.assert_array_equal(np.sqrt(np.diag(cal.covariance))[3:6], cal.sigmas["translation_mm"])
    # the solve's own covariance: symmetric, correlated (rotation and translation are), and
    # its diagonal is the sigmas in their units; a result read back has the diagonal only
    cov = cal.covariance
    np.testing.assert_allclose(cov, cov.T, rtol=1e-12, atol=1e-15)
    assert np.count_nonzero(cov - np.diag(np.diag(cov))) > 0
    np.testing.assert_allclose(np.sqrt(np.diag(cov))[0:3], cal.sigmas["rotation_deg"], rtol=1e-12)
    np.testing.assert_allclose(np.sqrt(np.diag(cov))[6:9], cal.sigmas["sphere_center_mm"], rtol=1e-12)
    back_cov = back.covariance
    np.testing.assert_array_equal(back_cov, np.diag(np.diag(back_cov)))
    np.testing.assert_allclose(np.diag(back_cov), np.diag(cov), rtol=1e-12)
    unused = [s for s in cal.residuals if not s.used]
    assert all(s.reason for s in unused)


@pytest.mark.parametrize("extra,kwargs", [
    (["--method", "paper"], dict(method="paper")),
    (["--robot-sigma", "0.05", "--no-loo"], dict(robot_sigma=0.05, leave_one_out=False)),
    (["--model", "rigid+radius", "--gate", "3.5"], dict(model="rigid+radius", gate=3.5)),
    (["--estimate-robot-rotation"], dict(estimate_robot_rotation=True)),
    (["--fast-loo"], dict(fast_loo=True)),
])
def test_options_equal_the_cli(tmp_path, extra, kwargs):
    manifest = str(SAMPLE / "dataset.yaml")
    assert module_result(tmp_path, spherecal.calibrate(manifest, **kwargs)) == cli_result(tmp_path, manifest, *extra)


@pytest.mark.parametrize("key", [("paper", 7), ("eye-in-hand", 3)])
def test_simulator_seeds_equal_the_cli(tmp_path, sim_dirs, key):
    manifest = str(sim_dirs[key] / "dataset.yaml")
    assert module_result(tmp_path, spherecal.calibrate(manifest)) == cli_result(tmp_path, manifest)


def test_fast_loo_is_recorded_and_needs_the_leave_one_out():
    manifest = str(SAMPLE / "dataset.yaml")
    assert spherecal.calibrate(manifest).leave_one_out["folds"] == "cold"
    fast = spherecal.calibrate(manifest, fast_loo=True)
    assert fast.leave_one_out["folds"] == "from-full"
    assert "folds: from-full" in fast.yaml()
    with pytest.raises(spherecal.InvalidInputError, match="fast_loo: needs the leave-one-out"):
        spherecal.calibrate(manifest, leave_one_out=False, fast_loo=True)


def test_robot_rotation_sigma_is_the_result_files(tmp_path):
    manifest = str(SAMPLE / "dataset.yaml")
    assert spherecal.calibrate(manifest).robot_noise["rotation_sigma"] is None
    cal = spherecal.calibrate(manifest, estimate_robot_rotation=True)
    sigma = cal.robot_noise["rotation_sigma"]
    assert sigma is not None and sigma >= 0
    path = tmp_path / "rr.yaml"
    cal.to_yaml(path)
    assert spherecal.load_result(path).robot_noise["rotation_sigma"] == sigma
    samples = read_samples(SAMPLE)
    mem = spherecal.calibrate_samples(samples, "eye-to-hand", 15.0, convention="abb", dataset=manifest,
                                      estimate_robot_rotation=True)
    assert mem.yaml() == cal.yaml()


def read_samples(manifest_dir):
    rows = []
    with open(manifest_dir / "poses.csv", newline="") as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    for row in csv.DictReader(lines):
        values = [float(row[k]) for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]
        points = spherecal.load_profile(manifest_dir / row["scan"])
        extra = {"scan": row["scan"], "role": row.get("role") or "calibrate"}
        if row.get("side"):
            extra["side"] = row["side"]
        rows.append((points, values, extra))
    return rows


def test_in_memory_calibrate_equals_the_manifest(tmp_path):
    manifest = str(SAMPLE / "dataset.yaml")
    ref = spherecal.calibrate(manifest)
    samples = read_samples(SAMPLE)
    cal = spherecal.calibrate_samples(samples, setup="eye-to-hand", radius=15.0, convention="abb",
                                      center_side="+y", dataset=manifest)
    assert cal.yaml() == ref.yaml()
    # poses as 4x4 matrices from pose_from: the same
    as_matrix = [(p, spherecal.pose_from(v, "abb"), e) for p, v, e in samples]
    assert spherecal.calibrate_samples(as_matrix, "eye-to-hand", 15.0, dataset=manifest).yaml() == ref.yaml()


def test_simulate_in_memory(tmp_path, cli):
    sim = spherecal.simulate("paper", 7)
    assert len(sim.profiles) == 30 and sim.profiles[0].dtype == np.float32
    truth = sim.truth
    assert truth["transform"].shape == (4, 4) and truth["seed"] == 7
    # written, it is the CLI's dataset file for file
    sim.write(tmp_path / "py")
    cli("simulate", "--preset", "paper", "--seed", 7, "-o", tmp_path / "cli", "-q")
    for name in ["dataset.yaml", "poses.csv", "truth.yaml", "scans/000.pcd", "scans/029.pcd"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # calibrated in memory it finds the truth within the noise
    cal = sim.calibrate()
    err = np.abs(cal.matrix[:3, 3] - truth["transform"][:3, 3])
    assert (err < 5 * cal.sigmas["translation_mm"] + 0.01).all(), (err, cal.sigmas)
    cal2 = spherecal.calibrate_samples(sim.samples(), sim.setup, sim.sphere_radius, center_side="+y")
    assert cal2.yaml() == cal.yaml()


def test_apply_maps_profiles_into_the_flange():
    manifest = SAMPLE / "dataset.yaml"
    cal = spherecal.calibrate(str(manifest), leave_one_out=False)
    rows = read_samples(SAMPLE)
    pts, values, _ = rows[4]
    T_BE = spherecal.pose_from(values, "abb")
    got = spherecal.apply(cal, pts, values, convention="abb")
    q = np.c_[pts[:, 0], np.zeros(len(pts)), pts[:, 2], np.ones(len(pts))].astype(np.float64)
    want = (np.linalg.inv(T_BE) @ cal.matrix @ q.T).T[:, :3]  # eye-to-hand: scanner -> base -> flange
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    # a sample's centre c_i, mapped by the same matrices, lies its residual e_i from p_E
    s = cal.residuals[4]
    c = (np.linalg.inv(T_BE) @ cal.matrix @ np.r_[s.center_scanner, 1.0])[:3]
    assert abs(np.linalg.norm(c - cal.sphere_center) - s.residual) < 1e-9


def test_calibrate_errors_carry_the_cli_message(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SAMPLE / "dataset.yaml").read_text().replace("radius:", "radus:"))
    (tmp_path / "poses.csv").write_text((SAMPLE / "poses.csv").read_text())
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.calibrate(bad)
    assert str(e.value) == cli_error("calibrate", bad, "-o", tmp_path / "x.yaml")
    missing = tmp_path / "none.yaml"
    with pytest.raises(spherecal.IoError) as e:
        spherecal.calibrate(missing)
    assert str(e.value) == cli_error("calibrate", missing)
    manifest = SAMPLE / "dataset.yaml"
    with pytest.raises(ValueError) as e:
        spherecal.calibrate(manifest, robot_sigma=-1)
    assert str(e.value) == cli_error("calibrate", manifest, "--robot-sigma", "-1")
    with pytest.raises(ValueError) as e:
        spherecal.calibrate(manifest, model="quadratic")
    assert str(e.value) == cli_error("calibrate", manifest, "--model", "quadratic")
    with pytest.raises(spherecal.InvalidInputError, match=r"^samples\[0\]: pose: quaternion norm 2, expected 1"):
        spherecal.calibrate_samples([(np.zeros((3, 3)), [0, 0, 0, 2, 0, 0, 0])], "eye-to-hand", 15)


def test_pose_conventions_round_trip():
    rng = np.random.default_rng(1)
    q = rng.normal(size=4)
    T = spherecal.pose_from([10, -20, 30, *(q / np.linalg.norm(q))], "quaternion")
    for conv in spherecal.pose_conventions():
        values = spherecal.pose_to(T, conv)
        assert len(values) == 3 + len(spherecal.rotation_columns(conv))
        np.testing.assert_allclose(spherecal.pose_from(values, conv), T, atol=1e-12)
    with pytest.raises(spherecal.InvalidInputError, match="quaternion norm"):
        spherecal.pose_from([0, 0, 0, 1, 1, 0, 0], "abb")
    with pytest.raises(spherecal.InvalidInputError, match="convention: unknown"):
        spherecal.pose_from([0, 0, 0, 1, 0, 0, 0], "abc")


def test_report_writes_the_html(tmp_path):
    cal = spherecal.calibrate(str(SAMPLE / "dataset.yaml"), leave_one_out=False)
    out = tmp_path / "r.html"
    try:
        spherecal.report(cal, out, dataset=SAMPLE / "dataset.yaml")
    except spherecal.IoError as e:  # no libjs-vega (scripts/install-deps installs it)
        pytest.skip(str(e))
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>") or "<html" in text[:200]
    # a path that is one of the dataset's files is refused, as `spherecal report -o` refuses it
    import shutil
    shutil.copytree(SAMPLE, tmp_path / "ds")
    manifest = (tmp_path / "ds" / "dataset.yaml").read_text()
    with pytest.raises(spherecal.InvalidInputError, match="an input of this command"):
        spherecal.report(cal, tmp_path / "ds" / "dataset.yaml", dataset=tmp_path / "ds" / "dataset.yaml")
    assert (tmp_path / "ds" / "dataset.yaml").read_text() == manifest


def test_implausible_calibration_raises_with_the_failed_result(tmp_path):
    # every calibrate pose paired with the next sample's profile: the CLI's exit 5
    lines = (SAMPLE / "poses.csv").read_text().splitlines()
    cols = lines[0].split(",")
    rows = [r.split(",") for r in lines[1:] if r.strip() and not r.startswith("#")]
    scans = [r[cols.index("scan")] for r in rows]
    for i, r in enumerate(rows):
        r[cols.index("scan")] = str(SAMPLE / (scans[(i + 1) % 20] if i < 20 else scans[i]))
    (tmp_path / "poses.csv").write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    manifest = tmp_path / "dataset.yaml"
    manifest.write_text((SAMPLE / "dataset.yaml").read_text())
    out = tmp_path / "cli.result.yaml"
    p = run_cli("calibrate", manifest, "-o", out, "-q", check=False)
    assert p.returncode == 5
    with pytest.raises(spherecal.ImplausibleCalibrationError) as e:
        spherecal.calibrate(manifest)
    failed = tmp_path / "cli.result.failed.yaml"
    suffix = f" ({out} not written; the refused result, marked failed, is in {failed})"
    assert "spherecal: error: " + str(e.value) + suffix == p.stderr.strip()
    assert e.value.calibration.status == "failed"
    assert not out.exists()
    assert e.value.calibration.yaml().encode() == failed.read_bytes()


def test_pose_from_reads_every_convention_as_the_csv_reader(tmp_path):
    # the simulator writes one dataset per convention; calibrating its CSV rows through
    # pose_from in memory gives the manifest's result: the same poses, bit for bit
    sim = spherecal.simulate("paper", 11, n_calibrate=12, n_verify=2)
    for conv in spherecal.pose_conventions():
        d = tmp_path / conv
        sim.write(d, convention=conv)
        manifest = str(d / "dataset.yaml")
        rot = spherecal.rotation_columns(conv)
        samples = []
        with open(d / "poses.csv", newline="") as f:
            for row in csv.DictReader(ln for ln in f if ln.strip() and not ln.startswith("#")):
                values = [float(row[k]) for k in ["x", "y", "z", *rot]]
                samples.append((spherecal.load_profile(d / row["scan"]), values,
                                {"scan": row["scan"], "role": row["role"], "side": row["side"]}))
        ref = spherecal.calibrate(manifest, leave_one_out=False)
        mem = spherecal.calibrate_samples(samples, sim.setup, sim.sphere_radius, convention=conv,
                                          dataset=manifest, leave_one_out=False)
        assert mem.yaml() == ref.yaml(), conv


def test_radius_estimate_is_flagged_as_in_the_result_file(tmp_path):
    text = (SAMPLE / "dataset.yaml").read_text()
    assert "  radius: 15\n" in text
    manifest = tmp_path / "estimate.yaml"
    manifest.write_text(text.replace("  radius: 15\n", "  radius: estimate\n  nominal: 14.7\n"))
    for name in ("poses.csv", "scans"):
        (tmp_path / name).symlink_to(SAMPLE / name)
    cal = spherecal.calibrate(str(manifest))
    assert cal.sphere_radius_estimated
    assert cal.sphere_radius == 14.7
    written = module_result(tmp_path, cal)
    assert written == cli_result(tmp_path, manifest)
    assert b"sphere_radius_estimated: true\n" in written
    # 2 % below the sample's 15 mm sphere: the estimate rejects the nominal and the
    # calibration runs again at it, the last run's radius said as sphere_radius_solved_at.
    assert cal.sphere_radius_solved_at is not None
    # the rule that stopped the rounds: the last one moved R_eff less than 0.1 sd
    assert abs(cal.sphere_radius_solved_at - cal.sphere_radius_effective) <= 0.1 * cal.sphere_radius_effective_sigma
    assert b"sphere_radius_solved_at: " in written
    certified = spherecal.calibrate(str(SAMPLE / "dataset.yaml"))
    assert not certified.sphere_radius_estimated
    assert certified.sphere_radius_solved_at is None


def test_a_sample_without_a_finite_point_is_rejected_not_the_dataset(tmp_path):
    # as calibrate(manifest) rejects a scan without a finite point (README): the sample is
    # unused with its reason, the others calibrate; messages name the dataset, never ": ..."
    samples = read_samples(SAMPLE)
    p, v, e = samples[5]
    samples[5] = (np.full((3, 3), np.nan), v, e)
    cal = spherecal.calibrate_samples(samples, setup="eye-to-hand", radius=15.0, convention="abb",
                                      center_side="+y")
    row = cal.residuals[5]
    assert not row.used and "no finite point" in row.reason
    full = spherecal.calibrate_samples(read_samples(SAMPLE), setup="eye-to-hand", radius=15.0,
                                       convention="abb", center_side="+y")
    assert sum(r.used for r in cal.residuals) == sum(r.used for r in full.residuals) - 1
    with pytest.raises(spherecal.DegenerateDataError) as e:
        spherecal.calibrate_samples(read_samples(SAMPLE)[:3], setup="eye-to-hand", radius=15.0,
                                    convention="abb")
    assert str(e.value).startswith("calibrate_samples: "), str(e.value)


def test_presets_list_every_preset_and_fit_profile_refuses_a_cloud(tmp_path):
    presets = spherecal.simulate_presets()
    assert "paper" in presets and "depth-camera" in presets and "depth-camera-in-hand" in presets
    sim = spherecal.simulate("depth-camera", 1, n_calibrate=2, n_verify=0)
    sim.write(tmp_path / "cam")
    scan = sorted((tmp_path / "cam" / "scans").iterdir())[0]
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.fit_profile(str(scan), radius=40)
    assert "a 3D cloud" in str(e.value) and "--sensor cloud" in str(e.value)


def test_a_4x4_pose_gets_the_value_forms_checks():
    for bad in (np.full((4, 4), np.nan), np.array([[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])):
        with pytest.raises(spherecal.InvalidInputError):
            spherecal.pose_from(bad)
    with pytest.raises(spherecal.InvalidInputError):
        spherecal.pose_to(np.full((4, 4), np.nan))
    cal = spherecal.calibrate(str(SAMPLE / "dataset.yaml"), leave_one_out=False)
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.apply(cal, np.zeros((3, 3)), np.full((4, 4), np.nan))
    assert str(e.value).startswith("pose: ")


def test_bad_sample_items_and_options_are_named():
    for bad, words in (([5], "samples[0]: expected (points, pose)"),
                       ([(np.zeros((3, 3)), np.eye(4), 5)], "samples[0]: the third item must be a dict")):
        with pytest.raises(spherecal.InvalidInputError) as e:
            spherecal.calibrate_samples(bad, "eye-to-hand", 15.0)
        assert words in str(e.value), str(e.value)
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.calibrate(str(SAMPLE / "dataset.yaml"), method="foo")
    assert str(e.value).startswith("--method: unknown method 'foo'")
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.simulate("paper", 1, n_verify=-1)
    assert "n_verify must be >= 0, got -1" in str(e.value)


def read_ascii_cloud(path):
    """x, y, z of an ascii PCD as an (N, 3) float32 array (NaN rows kept)."""
    lines = path.read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("DATA")) + 1
    return np.array([[float(v) for v in ln.split()[:3]] for ln in lines[start:] if ln.strip()], dtype=np.float32)


def test_calibrate_samples_takes_3d_clouds_with_sensor_cloud(tmp_path):
    # 3D clouds were fitted as their projection on the laser plane: an implausible calibration
    # with residuals of ~200 mm, no reason given.
    d = tmp_path / "cam"
    run_cli("simulate", "--sensor", "cloud", "--seed", 3, "--calibrate", 8, "--verify", 0, "--resolution", "160,120",
            "--encoding", "ascii", "-q", "-o", d)
    manifest = str(d / "dataset.yaml")
    ref = spherecal.calibrate(manifest)
    samples = []
    with open(d / "poses.csv", newline="") as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    for row in csv.DictReader(lines):
        values = [float(row[k]) for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]
        samples.append((read_ascii_cloud(d / row["scan"]), values, {"scan": row["scan"]}))
    mem = spherecal.calibrate_samples(samples, ref.setup, 40.0, sensor="cloud", dataset=manifest)
    assert mem.yaml() == ref.yaml()
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.calibrate_samples(samples, ref.setup, 40.0)
    assert str(e.value).startswith("samples[0]: points: a 3D cloud") and 'sensor="cloud"' in str(e.value)
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.calibrate_samples([(p[:, [0, 2]], v) for p, v, _ in samples], ref.setup, 40.0, sensor="cloud")
    assert "needs an (N, 3) array" in str(e.value)
    with pytest.raises(spherecal.InvalidInputError) as e:
        spherecal.calibrate_samples(samples, ref.setup, 40.0, sensor="camera")
    assert str(e.value).startswith("sensor"), str(e.value)
    # A profile with a little y noise is still a profile (y is ignored).
    prof = read_samples(SAMPLE)
    noisy = [(np.column_stack([p[:, 0], 0.01 * np.random.default_rng(1).standard_normal(len(p)), p[:, 2]]), v, e)
             for p, v, e in prof]
    assert spherecal.calibrate_samples(noisy, "eye-to-hand", 15.0, convention="abb").yaml() == \
        spherecal.calibrate_samples(prof, "eye-to-hand", 15.0, convention="abb").yaml()
    # Nor does a y that is NaN or beyond the limits: a profile's y is ignored, so only the
    # cloud test reads it (the first version of the test refused 1e9 and dropped NaN rows).
    ref = spherecal.calibrate_samples(prof, "eye-to-hand", 15.0, convention="abb").yaml()
    for bad_y in (np.nan, 1e9):
        odd = [(np.column_stack([p[:, 0], np.full(len(p), bad_y), p[:, 2]]), v, e) for p, v, e in prof]
        assert spherecal.calibrate_samples(odd, "eye-to-hand", 15.0, convention="abb").yaml() == ref
