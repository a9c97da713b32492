#!/usr/bin/env python3
"""The table of BENCHMARKS.md, "Texel density and the working set", from
scripts/density.sh's outputs:

    density.py OUT D1 D2 ...      (OUT/stats/MAP-D.json, trace_stats.py's)

Per map, the per-frame working set (MiB of 16-bit texels that the distinct
surfaces of one frame hold; the median over the frames) at the map's native
density and at each ideal density D; then, for each doubling of D, the
median and range over maps of the ratio of working sets, and the exponent k
of a fit WS ∝ D^k (k = 2: the cache needed grows as the texel area; k = 1:
as the density; k = 0: not at all).
"""
import json
import math
import os
import statistics
import sys


def main():
    out = sys.argv[1]
    ds = sys.argv[2:] or ["0.5", "1", "2", "4"]
    folder = os.path.join(out, "stats")
    maps = sorted(
        {f.rsplit("-", 1)[0] for f in os.listdir(folder) if f.endswith(".json")}
    )
    rows = {}
    for m in maps:
        r = {}
        for d in ["native"] + ds:
            p = os.path.join(folder, f"{m}-{d}.json")
            if os.path.exists(p):
                with open(p) as f:
                    r[d] = json.load(f)["working_set_texels_p50"] / (1 << 19)
        if all(d in r for d in ds):
            rows[m] = r
    meta = open(os.path.join(out, "meta.txt")).read().strip().replace("\n", ", ")
    print(f"<!-- {len(rows)} maps; {meta} -->\n")
    head = ["map", "native"] + [f"D = {d}" for d in ds] + ["k (fit)"]
    print("| " + " | ".join(head) + " |")
    print("|---" + "|---:" * (len(head) - 1) + "|")
    ks = []
    for m, r in rows.items():
        xs = [math.log(float(d)) for d in ds if r[d] > 0]
        ys = [math.log(r[d]) for d in ds if r[d] > 0]
        k = None
        if len(xs) >= 2:
            mx, my = statistics.mean(xs), statistics.mean(ys)
            k = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum(
                (x - mx) ** 2 for x in xs
            )
            ks.append(k)
        cells = [m, f"{r.get('native', float('nan')):.2f}"] + [f"{r[d]:.2f}" for d in ds]
        cells.append("—" if k is None else f"{k:.2f}")
        print("| " + " | ".join(cells) + " |")
    print()
    med = {d: statistics.median(r[d] for r in rows.values()) for d in ds}
    print("| | " + " | ".join(f"D = {d}" for d in ds) + " |")
    print("|---" + "|---:" * len(ds) + "|")
    print("| median over maps, MiB | " + " | ".join(f"{med[d]:.2f}" for d in ds) + " |")
    print()
    for a, b in zip(ds, ds[1:]):
        q = sorted(r[b] / r[a] for r in rows.values() if r[a] > 0)
        print(
            f"- D {a} → {b} (×{float(b) / float(a):g}): working set ×{statistics.median(q):.2f} "
            f"median, ×{q[0]:.2f} … ×{q[-1]:.2f} over maps"
        )
    if ks:
        ks.sort()
        print(
            f"- fitted exponent k over D = {ds[0]}…{ds[-1]}: median {statistics.median(ks):.2f}, "
            f"{ks[0]:.2f} … {ks[-1]:.2f} over maps"
        )


if __name__ == "__main__":
    main()
