#!/usr/bin/env python3
"""Where kage's rejects are: from `replay --pages P --log L`, the pages of each
height at the end of the replay (each slab of the pages file divided as the
log's `divide` lines say, FORMATS.md) and the rejects by height class (a
surface goes to the smallest class that holds it; classes are multiples of
the height step, 8).

Usage: rejects_by_class.py PAGES.csv LOG.csv LABEL   → one JSON line
"""

import csv
import json
import sys

STEP = 8


def main(pages_path, log_path, label):
    # Per slab: first row → height of each page; a slab starts as one page.
    slabs = {}
    for p in csv.DictReader(open(pages_path)):
        slabs[int(p["page"])] = {0: int(p["height"])}
    rejects = {}
    for r in csv.DictReader(open(log_path)):
        if r["event"] == "divide":
            divs = slabs[int(r["page"])]
            y, h = int(r["y"]), int(r["height"])
            for start in [s for s, sh in divs.items() if s < y + h and s + sh > y]:
                del divs[start]
            divs[y] = h
        elif r["event"] == "reject":
            h = int(r["height"])
            c = -(-h // STEP) * STEP
            rejects[c] = rejects.get(c, 0) + 1
    pages = {}
    for divs in slabs.values():
        for h in divs.values():
            pages[h] = pages.get(h, 0) + 1
    json.dump({"label": label, "pages_256": pages.get(256, 0),
               "rejects": sum(rejects.values()), "rejects_by_class": rejects}, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main(*sys.argv[1:4])
