#!/usr/bin/env python3
"""An explicit layout fitted to a trace, for measuring what the layout costs:
each height class (multiples of 8, and 256) gets rows of the cache in
proportion to the texels its surfaces take in the frames' working sets
(summed over frames), as whole pages, at least one page per class that the
trace uses while the budget allows (a class left out sends its surfaces to
the next taller one). An oracle (it reads the trace it will be replayed on), not a
proposal: it shows how much of a gap to the peers is the fixed layout.

Usage: demand_layout.py TRACE.csv MIB   → prints explicit:HxN,... for --layout
"""

import sys


def main(path, mib):
    rows = int(mib * (1 << 20) / 2 / 256)
    frames = {}
    with open(path) as f:
        f.readline()
        for line in f:
            fr, key, w, h = line.split(",")
            frames.setdefault(fr, {})[key] = (int(w), int(h))
    weight = {}
    for keys in frames.values():
        for w, h in keys.values():
            c = min(256, (h + 7) // 8 * 8)
            weight[c] = weight.get(c, 0) + w * h
    total = sum(weight.values())
    pages = {c: max(1, int(rows * wt / total) // c) for c, wt in weight.items()}
    # Over budget by the floors of one page: take pages back from the largest.
    # When one page of every class is already too much, the class with the
    # least demand goes (its surfaces use the next taller class); 256 stays.
    pages.setdefault(256, 1)
    weight.setdefault(256, 0)
    while sum(c * n for c, n in pages.items()) > rows:
        many = [c for c in pages if pages[c] > 1]
        if many:
            c = max(many, key=lambda c: pages[c] * c)
            pages[c] -= 1
        else:
            del pages[min((c for c in pages if c != 256), key=lambda c: weight[c])]
    # Rows left over: a page at a time to the class furthest below its share.
    while True:
        left = rows - sum(c * n for c, n in pages.items())
        fits = [c for c in pages if c <= left]
        if not fits:
            break
        c = min(fits, key=lambda c: pages[c] * c / (rows * weight[c] / total))
        pages[c] += 1
    print("explicit:" + ",".join(f"{c}x{n}" for c, n in sorted(pages.items())))


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
