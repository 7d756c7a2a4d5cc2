#!/usr/bin/env python3
"""The scale of real scans against their sphere, for the scan-units rule (calibrate_causes.cpp,
scanCauses): each profile's x-z extent (bounding-box diagonal) in sphere diameters.

  bench/realdata/scan_scale.py R DATASET_DIR...   (PCD scans in DATASET_DIR/scans, as import writes)
  bench/realdata/scan_scale.py R --csv DIR...     (x,z[,label] CSV profiles, e.g. the labelled set)
"""
import csv
import glob
import math
import statistics
import struct
import sys


def pcd_xz(path):
    data = open(path, 'rb').read()
    hdr, pos = {}, 0
    while True:
        end = data.index(b'\n', pos)
        key, *values = data[pos:end].decode().split()
        hdr[key], pos = values, end + 1
        if key == 'DATA':
            break
    fields, sizes, n = hdr['FIELDS'], list(map(int, hdr['SIZE'])), int(hdr['POINTS'][0])
    ix, iz = fields.index('x'), fields.index('z')
    if hdr['DATA'][0] == 'ascii':
        rows = [line.split() for line in data[pos:].decode().split('\n')[:n] if line.split()]
        return [(float(r[ix]), float(r[iz])) for r in rows]
    fmt = '<' + ''.join('f' if s == 4 else 'd' for s in sizes)
    step = struct.calcsize(fmt)
    return [(v[ix], v[iz]) for v in (struct.unpack_from(fmt, data, pos + i * step) for i in range(n))]


def csv_xz(path):
    out = []
    for row in csv.reader(open(path)):
        try:
            out.append((float(row[0]), float(row[1])))
        except (ValueError, IndexError):
            pass
    return out


def extent(points):
    pts = [p for p in points if all(math.isfinite(c) for c in p)]
    xs, zs = [p[0] for p in pts], [p[1] for p in pts]
    return math.hypot(max(xs) - min(xs), max(zs) - min(zs)) if len(pts) > 2 else None


def main():
    radius, args = float(sys.argv[1]), sys.argv[2:]
    as_csv = args[:1] == ['--csv']
    for d in args[1:] if as_csv else args:
        files = sorted(glob.glob(d + ('/**/*.csv' if as_csv else '/scans/*.pcd'), recursive=True))
        ex = sorted(e / (2 * radius) for e in (extent(csv_xz(f) if as_csv else pcd_xz(f)) for f in files) if e)
        print('%s: %d profiles, extent in sphere diameters median %.3f, min %.3f, max %.3f'
              % (d, len(ex), statistics.median(ex), ex[0], ex[-1]))


main()
