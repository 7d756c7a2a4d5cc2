#!/usr/bin/env python3
"""compare.py OLD NEW (bench/writers/outputs.sh, and any two output trees of spherecal): every file of two output trees:
byte-identical, or identical except the text of numbers (then: how many numbers changed text, and whether every value is
the same double). A CSV's elapsed_s column (batch's summary.csv: wall time) is left out. At the end, for each key (a
changed line's text before its first ':'), the largest relative change of a value."""
import collections, os, re, struct, sys
NUM = re.compile(r'(?<![A-Za-z0-9_.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z0-9_])')
def bits(t):
    return struct.pack('<d', float(t))
def rel_change(x, y):
    return abs(float(x) - float(y)) / max(abs(float(x)), 1e-300)
def without_elapsed(text):
    lines = text.split('\n')
    header = lines[0].split(',')
    if 'elapsed_s' not in header: return text
    col = header.index('elapsed_s')
    return '\n'.join(','.join(v for i, v in enumerate(l.split(',')) if i != col) for l in lines)
old, new = sys.argv[1], sys.argv[2]
tot = {'same': 0, 'numtext': 0, 'values': 0, 'layout': 0}
by_key = collections.defaultdict(float)
for root, _, files in os.walk(old):
    for f in sorted(files):
        a = os.path.join(root, f); b = os.path.join(new, os.path.relpath(a, old))
        if not os.path.exists(b): print('MISSING', b); continue
        A, B = open(a, 'rb').read(), open(b, 'rb').read()
        if A == B: tot['same'] += 1; continue
        if f.endswith('.pcd'): print('PCD DIFFERS', a); tot['layout'] += 1; continue
        sa, sb = A.decode().replace(os.path.abspath(old), os.path.abspath(new)), B.decode()
        if f.endswith('.csv'): sa, sb = without_elapsed(sa), without_elapsed(sb)
        if sa == sb: tot['same'] += 1; continue
        ta, tb = NUM.split(sa), NUM.split(sb)
        na, nb = NUM.findall(sa), NUM.findall(sb)
        rel = os.path.relpath(a, old)
        if ta != tb or len(na) != len(nb):
            print('LAYOUT', rel); tot['layout'] += 1; continue
        changed = [(x, y) for x, y in zip(na, nb) if x != y]
        diff = [(x, y) for x, y in changed if bits(x) != bits(y)]
        if diff:
            worst = max(rel_change(x, y) for x, y in diff)
            print('VALUES %s: %d of %d numbers changed text, %d changed value (max rel %.2g), e.g. %s -> %s'
                  % (rel, len(changed), len(na), len(diff), worst, diff[0][0], diff[0][1]))
            tot['values'] += 1
            for la, lb in zip(sa.split('\n'), sb.split('\n')):  # same layout: the lines pair up
                for x, y in zip(NUM.findall(la), NUM.findall(lb)):
                    if bits(x) != bits(y):
                        key = la.split(':')[0].strip()[:40]
                        by_key[key] = max(by_key[key], rel_change(x, y))
        else:
            print('NUMTEXT %s: %d of %d numbers changed text, all the same doubles, e.g. %s -> %s'
                  % (rel, len(changed), len(na), changed[0][0], changed[0][1]))
            tot['numtext'] += 1
print(tot)
for key, d in sorted(by_key.items(), key=lambda kv: -kv[1]):
    print('  max rel %.3g  %s' % (d, key))
