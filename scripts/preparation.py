#!/usr/bin/env python3
"""The table of BENCHMARKS.md, "Preparing a map", from the reports that
scripts/preparation.sh (or evaluate.sh, OUT/prep) wrote:

    preparation.py DIR [MAP ...]

One row per map (DIR/MAP.json, `surfcache inspect MAP --scene --json`):
wall-clock seconds in all and per stage, peak resident memory, light
samples and pieces; then the largest of each column and how many maps pass
the targets (5 s, 600 MB).
"""
import json
import os
import sys


def main():
    folder = sys.argv[1]
    maps = sys.argv[2:] or sorted(
        f[:-5] for f in os.listdir(folder) if f.endswith(".json")
    )
    rows = []
    for m in maps:
        path = os.path.join(folder, m + ".json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            r = json.load(f)
        c = r.get("preparation")
        if c is None:
            continue
        rows.append((m, r["pieces"], c))
    print("| map | pieces | total s | CPU s | prepare s | textures + light s | tour s | peak RSS MB | light samples M |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for m, pieces, c in rows:
        rss = c.get("peak_rss_mb")
        cpu = c.get("cpu_seconds")
        print(
            f"| {m} | {pieces} | {c['seconds']:.2f} | "
            f"{'?' if cpu is None else f'{cpu:.2f}'} | {c['prepare_seconds']:.2f} | "
            f"{c['scene_seconds']:.2f} | {c['tour_seconds']:.2f} | "
            f"{'?' if rss is None else f'{rss:.0f}'} | {c['light_samples'] / 1e6:.1f} |"
        )
    if not rows:
        return
    worst_t = max(rows, key=lambda r: r[2]["seconds"])
    worst_m = max(rows, key=lambda r: r[2].get("peak_rss_mb") or 0)
    worst_c = max(rows, key=lambda r: r[2].get("cpu_seconds") or 0)
    ok_t = sum(r[2]["seconds"] <= 5 for r in rows)
    ok_m = sum((r[2].get("peak_rss_mb") or 0) <= 600 for r in rows)
    print()
    print(
        f"{len(rows)} maps: slowest {worst_t[0]} {worst_t[2]['seconds']:.2f} s, "
        f"most CPU {worst_c[0]} {worst_c[2].get('cpu_seconds') or 0:.2f} s, "
        f"largest {worst_m[0]} {worst_m[2].get('peak_rss_mb') or 0:.0f} MB; "
        f"{ok_t}/{len(rows)} within 5 s, {ok_m}/{len(rows)} within 600 MB"
    )


if __name__ == "__main__":
    main()
