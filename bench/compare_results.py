#!/usr/bin/env python3
"""Compare two trees of spherecal outputs (result YAML, summary CSV, text) file by file.

    bench/compare_results.py OLD_DIR NEW_DIR

Every line must have the same text outside its numbers; for each YAML key (a line's text
before ':'), prints the largest relative difference of its numbers. A CSV's elapsed_s column
is skipped; the two directories' own paths inside a line count as the same text.
Exit 1 when a file is missing or a line's text differs."""
import collections
import os
import re
import sys

NUMBER = re.compile(r'-?\d+\.\d+(?:e[-+]?\d+)?|-?\d+e[-+]?\d+|-?\d+')


def without_elapsed(lines):
    header = lines[0].split(',')
    if 'elapsed_s' not in header:
        return lines
    col = header.index('elapsed_s')
    return [','.join(f for i, f in enumerate(line.split(',')) if i != col) for line in lines]


def main(old_dir, new_dir):
    worst = collections.defaultdict(float)
    problems, files, differing = [], 0, 0
    for root, _, names in os.walk(old_dir):
        for name in sorted(names):
            if not name.endswith(('.yaml', '.csv', '.txt')):
                continue
            old = os.path.join(root, name)
            new = os.path.join(new_dir, os.path.relpath(old, old_dir))
            if not os.path.exists(new):
                problems.append(f'{new}: missing')
                continue
            a, b = open(old).read().splitlines(), open(new).read().splitlines()
            if name.endswith('.csv') and a:
                a, b = without_elapsed(a), without_elapsed(b)
            files += 1
            differing += a != b
            if len(a) != len(b):
                problems.append(f'{new}: {len(b)} lines, {len(a)} in {old}')
                continue
            for row, (x, y) in enumerate(zip(a, b), 1):
                if x == y:
                    continue
                nx, ny = NUMBER.findall(x), NUMBER.findall(y)
                if NUMBER.split(x.replace(old_dir, new_dir)) != NUMBER.split(y) or len(nx) != len(ny):
                    problems.append(f'{new}:{row}: text differs')
                    continue
                key = x.split(':')[0].strip()[:40]
                for u, v in zip(nx, ny):
                    fu, fv = float(u), float(v)
                    worst[key] = max(worst[key], abs(fu - fv) / max(abs(fu), abs(fv), 1e-300))
    print(f'{files} files, {differing} not byte-identical, {len(problems)} text differences')
    for p in problems[:20]:
        print('  ' + p)
    for key, d in sorted(worst.items(), key=lambda kv: -kv[1]):
        if d > 0:
            print(f'  {d:.3e}  {key}')
    return 1 if problems else 0


if __name__ == '__main__':
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
