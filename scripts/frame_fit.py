#!/usr/bin/env python3
"""Tables of scripts/frame_fit.sh's outputs (stdlib only): per frame size,
the worst and median map for each target, then one row per map.

Usage: frame_fit.py OUT_DIR [--maps]   (--maps: the per-map rows too)
"""

import csv
import json
import os
import statistics
import sys


def load_runs(d, label):
    """Every MAP.json of folder `d` as {MAP: its JSON}; a file that does not
    parse is skipped, saying so (`label`/file). Where MAP.frames.csv is
    there too, its per-frame CPU times are added as `cpu_per_frame`."""
    runs = {}
    for f in sorted(os.listdir(d)):
        if f.endswith(".json"):
            try:
                runs[f[:-5]] = json.load(open(os.path.join(d, f)))
            except ValueError as e:
                print(f"skipping {label}/{f}: {e}", file=sys.stderr)
                continue
            frames = os.path.join(d, f[:-5] + ".frames.csv")
            if os.path.exists(frames):
                with open(frames) as fh:
                    rows = list(csv.DictReader(fh))
                if rows and "cpu_ms" in rows[0]:
                    runs[f[:-5]]["cpu_per_frame"] = [float(r["cpu_ms"]) for r in rows]
    return runs


def spread(p):
    """p99 / p50 of a `{"p50", "p99", …}` summary (a zero median counts as
    1e-9)."""
    return p["p99"] / max(p["p50"], 1e-9)


def p99_over_p50(values):
    """`spread` of `values`, each percentile the nearest rank, rounded half
    up as `run`'s summary rounds it (`Percentiles::of`)."""
    v = sorted(values)
    at = lambda q: v[min(len(v) - 1, int((len(v) - 1) * q + 0.5))]
    return spread({"p50": at(0.5), "p99": at(0.99)})


# The tour's first frames: the cache is empty and the CPU's caches cold.
COLD_FRAMES = 10


def load(out):
    data = {}
    for size in sorted(os.listdir(out)):
        d = os.path.join(out, size)
        if not os.path.isdir(d) or "x" not in size:
            continue
        runs = load_runs(d, size)
        if runs:
            data[size] = runs
    return data


def slowest(cpu, n=3):
    """The `n` frames of most CPU time, slowest first."""
    if not cpu:
        return ""
    return " ".join(str(i) for i in sorted(range(len(cpu)), key=lambda i: -cpu[i])[:n])


def row(name, r):
    ms = r["frame_ms"]
    ratio = spread(ms) if ms["p50"] > 0 else float("nan")
    # `spread` of the summary `k`, to `d` decimals; empty where it is not
    # there (runs of older binaries) or its median is 0.
    per = lambda k, d: f"{spread(r[k]):.{d}f}" if k in r and r[k]["p50"] > 0 else ""
    return [
        name,
        f"{r['cache_mb']:.1f}",
        f"{r['density']:.2f}" if r.get("density") is not None else "",
        f"{r['reject_pct']:.2f}",
        f"{ms['p50']:.2f}",
        f"{ms['p99']:.2f}",
        f"{ratio:.2f}",
        per("frame_cpu_ms", 2),
        per("drawn_per_frame", 1),
        per("visible_per_frame", 1),
        slowest(r.get("cpu_per_frame")),
        f"{r['build_ms']['p99']:.2f}",
        f"{r['build_ms']['max']:.2f}",
        f"{r['texels_deferred'] / max(r['frames'], 1):.0f}",
        str(r["max_deferral_age"]),
        f"{r['pixels_coarser_pct']:.2f}",
        str(r.get("holes", "")),
        str(r.get("gap_pixels", "")),
    ]


HEAD = [
    "map",
    "cache MiB",
    "texels/px",
    "rejects %",
    "p50 ms",
    "p99 ms",
    "p99/p50",
    "CPU p99/p50",
    "drawn p99/p50",
    "visible p99/p50",
    "slowest CPU frames",
    "build p99 ms",
    "build max ms",
    "deferred texels/frame",
    "max coarse frames",
    "coarser px %",
    "holes",
    "map gap px",
]


def table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def summary(size, runs):
    maps = {k: v for k, v in runs.items() if k != "builtin"}
    out = [f"### {size}: {len(maps)} maps" + (" and the built-in scene" if "builtin" in runs else "")]
    ratio = lambda r: spread(r["frame_ms"])
    # What the build stage alone adds at its p99 to a median frame: the part
    # of a frame-time spike the budget decides (the wall-clock p99 also holds
    # every stall of a shared machine).
    build = lambda r: 1 + r["build_ms"]["p99"] / max(r["frame_ms"]["p50"], 1e-9)
    # The same ratio of the frames' CPU time (every thread's): the work,
    # without the time the machine gave other processes. Runs from before
    # `frame_cpu_ms` existed count as the wall clock.
    def cpu_warm(r):
        c = r.get("cpu_per_frame")
        return p99_over_p50(c[COLD_FRAMES:]) if c and len(c) > COLD_FRAMES else cpu_ratio(r)

    def cpu_ratio(r):
        return spread(r.get("frame_cpu_ms", r["frame_ms"]))
    checks = [
        ("rejects < 1 %", lambda r: r["reject_pct"], lambda v: v < 1.0, "{:.2f} %"),
        ("p99 <= 2x p50 (wall clock)", ratio, lambda v: v <= 2.0, "{:.2f}x"),
        ("p99 <= 2x p50 (CPU time: the work)", cpu_ratio, lambda v: v <= 2.0, "{:.2f}x"),
        (f"p99 <= 2x p50 (CPU time, after the first {COLD_FRAMES} frames)", cpu_warm,
         lambda v: v <= 2.0, "{:.2f}x"),
        ("1 + build p99 / p50 <= 2", build, lambda v: v <= 2.0, "{:.2f}x"),
        ("coarse <= 4 frames", lambda r: r["max_deferral_age"], lambda v: v <= 4, "{}"),
        ("no hole pixel", lambda r: r.get("holes", 0), lambda v: v == 0, "{}"),
    ]
    rows = []
    for name, f, ok, fmt in checks:
        vals = {k: f(v) for k, v in runs.items()}
        worst = max(vals, key=vals.get)
        fails = sorted(k for k, v in vals.items() if not ok(v))
        rows.append([
            name,
            f"{len(vals) - len(fails)} of {len(vals)}",
            fmt.format(statistics.median(vals.values())),
            f"{fmt.format(vals[worst])} ({worst})",
            ", ".join(fails[:8]) + (" …" if len(fails) > 8 else ""),
        ])
    out.append(table(["target", "met", "median", "worst", "missed on"], rows))
    gaps = {k: v.get("gap_pixels", 0) for k, v in runs.items() if v.get("gap_pixels", 0) > 0}
    if gaps:
        out.append("The maps' own gaps, filled (pixels over all frames): "
                   + ", ".join(f"{k} {v}" for k, v in sorted(gaps.items())) + ".")
    return "\n\n".join(out)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    data = load(out)
    meta = os.path.join(out, "meta.txt")
    if os.path.exists(meta):
        print("```\n" + open(meta).read().strip() + "\n```\n")
    for size, runs in data.items():
        print(summary(size, runs) + "\n")
        if "--maps" in sys.argv:
            print(table(HEAD, [row(k, v) for k, v in sorted(runs.items())]) + "\n")


if __name__ == "__main__":
    main()
