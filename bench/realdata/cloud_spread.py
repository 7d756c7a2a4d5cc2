#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""The y spread of scans against their x or z spread, as ySpreadsOutOfPlane (io/profile.h)
measures it (5th-95th percentile of the finite points): the figures behind kCloudSpreadRatio.

  bench/realdata/cloud_spread.py SCAN.pcd...

Each scan is converted to ascii with PCL's pcl_convert_pcd_ascii_binary (package pcl-tools)
and read with numpy (python3-numpy). Prints the count and the min / median / max ratio.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np


def load(path):
    fd, tmp = tempfile.mkstemp(suffix='.pcd')
    os.close(fd)
    try:
        subprocess.run(['pcl_convert_pcd_ascii_binary', path, tmp, '0'], capture_output=True, check=True)
        lines = open(tmp).read().splitlines()
    finally:
        os.unlink(tmp)
    fields = next(ln for ln in lines if ln.startswith('FIELDS')).split()[1:]
    start = next(i for i, ln in enumerate(lines) if ln.startswith('DATA')) + 1
    a = np.array([[float(v) for v in ln.split()] for ln in lines[start:] if ln.strip()])
    a = a[np.all(np.isfinite(a[:, [fields.index(k) for k in 'xyz']]), axis=1)]
    return (a[:, fields.index(k)] for k in 'xyz')


def spread(v):
    return np.percentile(v, 95) - np.percentile(v, 5)


ratios = []
for p in sys.argv[1:]:
    x, y, z = load(p)
    ratios.append(spread(y) / max(spread(x), spread(z)))
r = np.array(ratios)
print('%d scans: y spread / max(x, z spread) min %.3g median %.3g max %.3g' % (len(r), r.min(), np.median(r), r.max()))
