#!/usr/bin/env python3
"""The capacity targets of BENCHMARKS.md from scripts/targets.sh's outputs.

For every trace and cache size: kage's misses + rejects against every peer
(etagere, etagere-bucketed, guillotiere, rows, pow2), against the compulsory
misses where fluid LRU has no other, against fluid Belady, the texels
blended (built + rejected), and the waste. Usage: targets.py OUT
"""
import json
import statistics
import sys
from pathlib import Path

PEERS = ["etagere", "etagere-bucketed", "guillotiere", "rows", "pow2"]


def cost(r):
    return r["misses"] + r["rejects"]


def main(out):
    out = Path(out)
    rows = []
    for f in sorted((out / "sweep").glob("*.json")):
        text = f.read_text()
        if not text.strip():
            continue  # a map still being swept
        data = json.loads(text)
        for t in data["traces"]:
            by = {}
            for r in t["runs"]:
                by.setdefault(r["cache_mb"], {})[r["name"]] = r
            for mb, runs in sorted(by.items()):
                k = runs["kage"]
                peers = {p: runs[p] for p in PEERS if p in runs}
                best = min(peers, key=lambda p: cost(peers[p]))
                lru, bel = runs["fluid-lru"], runs["fluid-belady"]
                rows.append({
                    "trace": f.stem, "mb": mb, "kage": cost(k), "peer": cost(peers[best]),
                    "best_peer": best, "lru": cost(lru), "belady": cost(bel),
                    "fits": lru["rejects"] == 0 and lru["misses"] == bel["misses"] and bel["rejects"] == 0,
                    "blended": k["texels_built"] + k.get("texels_rejected", 0),
                    "peer_blended": min(p["texels_built"] + p.get("texels_rejected", 0) for p in peers.values()),
                    "waste": k["mean_waste_pct"],
                })
    sizes = sorted({r["mb"] for r in rows})
    print("| MiB | traces | kage ≤ every peer | worst kage / best peer | median | flight fits: worst kage / compulsory | kage / Belady (median, worst) | blended ≤ every peer | waste median % |")
    print("|---|---|---|---|---|---|---|---|---|")
    for mb in sizes:
        rs = [r for r in rows if r["mb"] == mb]
        ratio = [r["kage"] / max(r["peer"], 1) for r in rs]
        fits = [r["kage"] / max(r["lru"], 1) for r in rs if r["fits"]]
        bel = [r["kage"] / max(r["belady"], 1) for r in rs]
        ok = sum(r["kage"] <= r["peer"] for r in rs)
        blended = sum(r["blended"] <= r["peer_blended"] for r in rs)
        print(f"| {mb:g} | {len(rs)} | {ok} | {max(ratio):.3f} | {statistics.median(ratio):.3f} | "
              f"{(f'{max(fits):.3f} ({len(fits)} traces)') if fits else '—'} | "
              f"{statistics.median(bel):.3f}, {max(bel):.3f} | {blended} | "
              f"{statistics.median(r['waste'] for r in rs):.2f} |")
    print()
    print("Where kage is above the best peer:")
    print()
    print("| trace | MiB | kage | best peer | ratio |")
    print("|---|---|---|---|---|")
    for r in sorted(rows, key=lambda r: -r["kage"] / max(r["peer"], 1)):
        if r["kage"] > r["peer"]:
            print(f"| {r['trace']} | {r['mb']:g} | {r['kage']} | {r['peer']} ({r['best_peer']}) | {r['kage'] / max(r['peer'], 1):.3f} |")
    checks = out / "check" / "results.txt"
    if checks.exists():
        lines = checks.read_text().splitlines()
        failed = [l for l in lines if "FAILED" in l]
        print()
        print(f"`surfcache check`: {len(lines) - len(failed)} of {len(lines)} logs pass.")
        for l in failed:
            print(f"- {l}")


if __name__ == "__main__":
    main(sys.argv[1])
