#!/usr/bin/env python3
"""Where kage's rejects are: from `replay --pages P --log L`, the pages of each
height class and the rejects whose surface falls in it (a surface goes to the
smallest class that holds it; classes are multiples of the height step, 8).

Usage: rejects_by_class.py PAGES.csv LOG.csv LABEL   → one JSON line
"""

import csv
import json
import sys


def main(pages_path, log_path, label):
    pages = {}
    for p in csv.DictReader(open(pages_path)):
        h = int(p["height"])
        pages[h] = pages.get(h, 0) + 1
    heights = sorted(pages)
    rejects = {}
    for r in csv.DictReader(open(log_path)):
        if r["event"] != "reject":
            continue
        h = int(r["height"])
        c = next((c for c in heights if c >= h), heights[-1])
        rejects[c] = rejects.get(c, 0) + 1
    json.dump({"label": label, "pages_256": pages.get(256, 0),
               "rejects": sum(rejects.values()), "rejects_by_class": rejects}, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main(*sys.argv[1:4])
