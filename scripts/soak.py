#!/usr/bin/env python3
"""The table of scripts/soak.sh: per map, resident memory early and at the
end of the run, and rejects and evictions per frame in the first and the last
tenth of the frames (memory flat and rejects not growing is the soak's
claim), and whether `surfcache check` accepted the replay's log.

    python3 scripts/soak.py OUT
"""
import csv
import json
import pathlib
import sys


def tenths(rows, column):
    """Mean of `column` per frame over the first and the last tenth."""
    n = max(1, len(rows) // 10)
    first = sum(float(r[column]) for r in rows[:n]) / n
    last = sum(float(r[column]) for r in rows[-n:]) / n
    return first, last


def main():
    out = pathlib.Path(sys.argv[1])
    meta = (out / "meta.txt").read_text().strip().splitlines()
    print("| map | frames | RSS at 10 s | RSS at end | rejects/frame first → last tenth "
          "| evictions/frame first → last tenth | hit rate | check |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    unfinished = []
    for d in sorted(p for p in out.iterdir() if p.is_dir()):
        frames_csv = d / "run" / "frames.csv"
        if not frames_csv.exists() or not (d / "check.result").exists():
            unfinished.append(d.name)
            continue
        with open(frames_csv) as f:
            rows = list(csv.DictReader(f))
        with open(d / "rss.csv") as f:
            rss = [int(r["rss_kib"]) for r in csv.DictReader(f)]
        early = rss[min(10, len(rss) - 1)] if rss else 0
        end = rss[-1] if rss else 0
        rj = tenths(rows, "rejects")
        ev = tenths(rows, "evictions")
        summary = json.loads((d / "run.json").read_text())
        hit = summary.get("hit_rate", 0.0)
        check = (d / "check.result").read_text().strip()
        print(f"| {d.name} | {len(rows)} | {early / 1024:.1f} MiB | {end / 1024:.1f} MiB "
              f"| {rj[0]:.2f} → {rj[1]:.2f} | {ev[0]:.2f} → {ev[1]:.2f} | {100 * hit:.1f} % | {check} |")
    print()
    if unfinished:
        print(f"Not finished (running or stopped): {', '.join(unfinished)}.\n")
    print("; ".join(meta))


if __name__ == "__main__":
    main()
