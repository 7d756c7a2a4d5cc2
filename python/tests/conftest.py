# SPDX-License-Identifier: BSD-3-Clause
"""Fixtures of the Python module's tests: the CLI beside the module, and the sources.

ctest runs these with PYTHONPATH at build/python and SPHERECAL_BIN / SPHERECAL_SOURCE_DIR set
(python/CMakeLists.txt); by hand: PYTHONPATH=build/python python3 -m pytest python/tests.
"""
import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("SPHERECAL_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
CLI = os.environ.get("SPHERECAL_BIN", str(SOURCE_DIR / "build" / "bin" / "spherecal"))
SAMPLE = SOURCE_DIR / "samples" / "paper-eye-to-hand"


def run_cli(*args, check=True):
    """Run the spherecal executable; returns the CompletedProcess (text)."""
    p = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"spherecal {' '.join(map(str, args))}: exit {p.returncode}: {p.stderr}")
    return p


def cli_error(*args):
    """The CLI's one error line without its `spherecal: error: ` prefix (exit 2 expected)."""
    p = run_cli(*args, check=False)
    assert p.returncode == 2, (p.returncode, p.stderr)
    line = p.stderr.strip().splitlines()[-1]
    prefix = "spherecal: error: "
    assert line.startswith(prefix), line
    return line[len(prefix):]


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def sample_dir():
    return SAMPLE


@pytest.fixture(scope="session")
def sim_dirs(tmp_path_factory):
    """Two simulator seeds written by the CLI (eye-to-hand paper, eye-in-hand)."""
    out = {}
    for preset, seed in (("paper", 7), ("eye-in-hand", 3)):
        d = tmp_path_factory.mktemp(f"sim-{preset}-{seed}")
        run_cli("simulate", "--preset", preset, "--seed", seed, "-o", d, "--force", "-q")
        out[(preset, seed)] = d
    return out
