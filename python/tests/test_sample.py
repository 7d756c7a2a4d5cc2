# SPDX-License-Identifier: BSD-3-Clause
"""samples/python/notebook.py (the README's example) runs to the end."""
import os
import subprocess
import sys

from conftest import SAMPLE, SOURCE_DIR


def test_notebook_sample_runs(tmp_path):
    import spherecal
    package_root = os.path.dirname(os.path.dirname(os.path.abspath(spherecal.__file__)))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=package_root)
    p = subprocess.run([sys.executable, str(SOURCE_DIR / "samples" / "python" / "notebook.py"), str(SAMPLE)],
                       cwd=tmp_path, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "inliers" in p.stdout and "rigid" in p.stdout
