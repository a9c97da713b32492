#!/usr/bin/env python3
"""Tables of BENCHMARKS.md's "The article's claims on real maps", from the
outputs of scripts/evaluate.sh (stdlib only).

Usage: evaluate.py OUT_DIR [FEATURED_MAP ...]   (default: oa_dm1 oa_dm4 ps37ctf)
       evaluate.py --glyphs OUT_DIR              (only "Glyph atlases", OUT_DIR/glyphs
                                                  of scripts/glyphs.sh)
"""

import json
import math
import os
import statistics
import sys

PEERS = ["pow2", "fluid-lru", "etagere", "etagere-bucketed", "guillotiere", "rows"]
# The peers of the capacity target (BENCHMARKS.md, "Core cache"): the atlas
# allocators, not the fluid references.
ATLAS_PEERS = [p for p in PEERS if not p.startswith("fluid-")]
SIZES = [2.0, 8.0, 16.0]


def load(out):
    maps = sorted(
        f[:-5] for f in os.listdir(os.path.join(out, "sweep")) if f.endswith(".json")
    )
    data = {}
    for m in maps:
        try:
            data[m] = load_map(out, m)
        except (OSError, ValueError, KeyError, IndexError) as e:
            print(f"skipping {m}: {e}", file=sys.stderr)
    return data


def load_map(out, m):
    if True:
        d = {}
        d["stats"] = json.load(open(os.path.join(out, "stats", m + ".json")))
        d["stats0"] = json.load(open(os.path.join(out, "stats", m + "-mip0.json")))
        d["sweep"] = json.load(open(os.path.join(out, "sweep", m + ".json")))["traces"][0]
        d["ladder"] = json.load(open(os.path.join(out, "ladder", m + ".json")))["traces"][0]
        d["variants"] = [
            json.loads(line)
            for line in open(os.path.join(out, "variants", m + ".jsonl"))
            if line.strip()
        ]
        if len(d["variants"]) != 42:
            raise ValueError(f"{len(d['variants'])} variant runs, not 42")
        return d


def run(d, name, mb, key="sweep"):
    for r in d[key]["runs"]:
        if r["name"] == name and abs(r["cache_mb"] - mb) < 1e-9:
            return r
    raise KeyError((name, mb))


def miss(r):
    """Misses plus rejects, as a count."""
    return r["misses"] + r["rejects"]


def med(v):
    return statistics.median(v) if v else float("nan")


def fmt(x, nd=2):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    return f"{x:.{nd}f}"


def ratio(a, b):
    if b == 0:
        return 1.0 if a == 0 else float("inf")
    return a / b


def table(head, rows):
    out = ["| " + " | ".join(head) + " |"]
    out.append("|" + "|".join("---:" if i else "---" for i in range(len(head))) + "|")
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def summary(vals, nd=2, worst=max):
    """median / worst (max unless told) and the map of the worst."""
    items = [(v, m) for m, v in vals.items() if v is not None and not math.isnan(v)]
    if not items:
        return "–"
    w = worst(items)
    return f"{fmt(med([v for v, _ in items]), nd)} / {fmt(w[0], nd)} ({w[1]})"


def section_traces(data, featured):
    print("### What the fly-throughs ask for\n")
    keys = [
        ("requests/frame p50", "requests_per_frame_p50", 0),
        ("working set p50, MiB", "working_set_mib_p50", 2),
        ("working set max, MiB", "working_set_mib_max", 2),
        ("mip 0, % of requests", "mip0_request_pct", 1),
        ("mip 0, % of texels", "mip0_texel_pct", 1),
        ("h > 128, % of texels", "tall_texel_pct", 1),
        ("distinct surfaces, MiB", "distinct_mib", 1),
    ]
    head = ["", "median over maps", "min", "max"] + featured
    rows = []
    for label, k, nd in keys:
        v = {m: d["stats"][k] for m, d in data.items()}
        lo = min(v, key=v.get)
        hi = max(v, key=v.get)
        rows.append(
            [label, fmt(float(med(list(v.values()))), nd), f"{fmt(float(v[lo]), nd)} ({lo})",
             f"{fmt(float(v[hi]), nd)} ({hi})"]
            + [fmt(float(data[m]["stats"][k]), nd) for m in featured]
        )
    print(table(head, rows))
    print()
    few = {m: d["stats"]["requests_per_frame_p50"] for m, d in data.items()}
    low = sorted(m for m, v in few.items() if v < 20)
    print(f"Maps with a median under 20 requests a frame: {', '.join(low) or 'none'}.\n")


def section_waste(data, featured):
    print("### 1. Waste with the 8-texel height step\n")
    head = ["MiB", "waste % median / max", "free %, median", "rejects % of requests, median / max",
            "maps with rejects"] + [f"{m} waste / rejects %" for m in featured]
    rows = []
    for mb in SIZES:
        w = {m: run(d, "kage", mb)["mean_waste_pct"] for m, d in data.items()}
        f = {m: run(d, "kage", mb)["mean_free_pct"] for m, d in data.items()}
        rj = {m: 100 * run(d, "kage", mb)["rejects"] / max(1, run(d, "kage", mb)["requests"])
              for m, d in data.items()}
        n = sum(1 for v in rj.values() if v > 0)
        rows.append(
            [int(mb), summary(w, 1), fmt(med(list(f.values())), 1), summary(rj, 1), f"{n}/{len(data)}"]
            + [f"{fmt(w[m], 1)} / {fmt(rj[m], 1)}" for m in featured]
        )
    print(table(head, rows))
    print()


def needed(ladder_runs, target_miss):
    """Smallest size (log-interpolated on the ladder) at which the runs' miss
    count is at most target_miss; None when even the largest misses more."""
    pts = sorted((r["cache_mb"], miss(r)) for r in ladder_runs)
    prev = None
    for mb, ms in pts:
        if ms <= target_miss:
            if prev is None:
                return mb
            pmb, pms = prev
            if pms == ms:
                return mb
            t = (pms - target_miss) / (pms - ms)
            return math.exp(math.log(pmb) + t * (math.log(mb) - math.log(pmb)))
        prev = (mb, ms)
    return None


def section_pow2(data, featured):
    print("### 2. Exact sizes against powers of two\n")
    sizes = [1.0, 2.0, 4.0, 8.0, 16.0]
    head = ["kage MiB", "pow2 MiB for kage's misses + rejects: ratio median / max",
            "maps where pow2 needs > 64 MiB"] + featured
    rows = []
    for mb in sizes:
        ratios = {}
        beyond = 0
        feat = []
        for m, d in data.items():
            k = run(d, "kage", mb, "ladder")
            pruns = [r for r in d["ladder"]["runs"] if r["name"] == "pow2"]
            need = needed(pruns, miss(k))
            if need is None:
                beyond += 1
                ratios[m] = float("inf")
            else:
                ratios[m] = need / mb
        fin = {m: v for m, v in ratios.items()}
        for m in featured:
            feat.append("> 64 MiB" if math.isinf(ratios[m]) else f"{fmt(ratios[m])}×")
        rows.append([fmt(mb, 0), summary(fin), beyond] + feat)
    print(table(head, rows))
    print()


def section_mip(data, featured):
    print("### 3. What mip mapping saves\n")
    head = ["", "with mips: median over maps", "mip 0 everywhere", "ratio median / max / min"] + [
        f"{m} (mips / mip 0)" for m in featured]
    rows = []
    for label, k, nd in [
        ("working set per frame p50, MiB", "working_set_mib_p50", 2),
        ("working set per frame max, MiB", "working_set_mib_max", 2),
        ("distinct surfaces of the flight, MiB", "distinct_mib", 1),
    ]:
        a = {m: d["stats"][k] for m, d in data.items()}
        b = {m: d["stats0"][k] for m, d in data.items()}
        r = {m: ratio(b[m], a[m]) for m in data if a[m] > 0}
        rows.append(
            [label, fmt(med(list(a.values())), nd), fmt(med(list(b.values())), nd),
             f"{fmt(med(list(r.values())))} / {fmt(max(r.values()))} / {fmt(min(r.values()))}"]
            + [f"{fmt(a[m], nd)} / {fmt(b[m], nd)}" for m in featured]
        )
    print(table(head, rows))
    print()


def variants(data, mb, pred):
    out = {}
    for m, d in data.items():
        for v in d["variants"]:
            if abs(v["mb"] - mb) < 1e-9 and pred(v):
                out.setdefault(m, {})[name_of(v)] = miss(v["r"])
    return out


def name_of(v):
    return f'{v["layout"]} {v["policy"]} {v["gap"]}'


def section_choice(data, featured, title, pred, label):
    print(title + "\n")
    first = next(iter(data.values()))["variants"]
    names = []
    for v in first:
        if pred(v) and name_of(v) not in names:
            names.append(name_of(v))
    head = ["MiB"] + [label(n) for n in names]
    rows = []
    wins_rows = []
    for mb in SIZES:
        per = variants(data, mb, pred)
        # miss count relative to the best variant on the same map, then the median.
        rel = {n: [] for n in names}
        wins = {n: 0 for n in names}
        for m, vs in per.items():
            best = min(vs.values())
            for n in names:
                rel[n].append(ratio(vs[n], best))
            for n in names:
                if vs[n] == best:
                    wins[n] += 1
        rows.append([int(mb)] + [fmt(med(rel[n]), 3) for n in names])
        wins_rows.append([int(mb)] + [wins[n] for n in names])
    print("Misses + rejects relative to the best variant of the same map, median over maps:\n")
    print(table(head, rows))
    print("\nMaps (of %d) where the variant is best or tied best:\n" % len(data))
    print(table(head, wins_rows))
    print()
    for m in featured:
        cells = []
        for mb in SIZES:
            vs = variants({m: data[m]}, mb, pred).get(m, {})
            cells.append(f"{int(mb)} MiB: " + ", ".join(f"{label(n)} {vs[n]}" for n in names))
        print(f"- {m}, misses + rejects: " + "; ".join(cells))
    print()


def section_targets(data, featured):
    print("### Targets\n")
    print("Ours / peer's, misses + rejects (texels built in brackets), median and worst "
          "(largest) over maps; 1 or below is the target met:\n")
    head = ["MiB"] + PEERS + ["fluid-belady (texels)", "ns / etagere's"]
    rows = []
    verdict = []
    for mb in SIZES:
        cells = [int(mb)]
        met_all = 0
        met_tex_all = 0
        worst_peer = {}
        for p in PEERS:
            rm = {}
            rt = {}
            for m, d in data.items():
                k = run(d, "kage", mb)
                q = run(d, p, mb)
                rm[m] = ratio(miss(k), miss(q))
                rt[m] = ratio(k["texels_built"], q["texels_built"])
            cells.append(
                f"{fmt(med(list(rm.values())))} / {fmt(max(rm.values()))} "
                f"({fmt(med(list(rt.values())))} / {fmt(max(rt.values()))})"
            )
            worst_peer[p] = (rm, rt)
        met_lru = 0
        for m in data:
            if all(worst_peer[p][0][m] <= 1 for p in ATLAS_PEERS):
                met_all += 1
            if all(worst_peer[p][1][m] <= 1 for p in ATLAS_PEERS):
                met_tex_all += 1
            met_lru += worst_peer["fluid-lru"][0][m] <= 1
        rb = {m: ratio(run(d, "kage", mb)["texels_built"], run(d, "fluid-belady", mb)["texels_built"])
              for m, d in data.items()}
        rbc = {m: ratio(miss(run(d, "kage", mb)), miss(run(d, "fluid-belady", mb)))
               for m, d in data.items()}
        cells.append(f"{fmt(med(list(rb.values())))} / {fmt(max(rb.values()))}")
        rn = {m: ratio(run(d, "kage", mb)["ns_per_request"], run(d, "etagere", mb)["ns_per_request"])
              for m, d in data.items()}
        cells.append(f"{fmt(med(list(rn.values())))} / {fmt(max(rn.values()))}")
        rows.append(cells)
        n = len(data)
        verdict.append([
            int(mb),
            f"{met_all}/{n}",
            f"{met_lru}/{n}",
            f"{met_tex_all}/{n}",
            f"{sum(1 for v in rb.values() if v <= 1.10)}/{n} (count: {sum(1 for v in rbc.values() if v <= 1.10)}/{n}, median {fmt(med(list(rbc.values())))})",
            f"{sum(1 for v in rn.values() if v <= 1 / 3)}/{n}",
        ])
    print(table(head, rows))
    print("\nMaps on which each target is met (the peers: " + ", ".join(ATLAS_PEERS) + "):\n")
    print(table(["MiB", "misses + rejects ≤ every peer's", "≤ fluid-lru's", "texels built ≤ every peer's",
                 "texels built ≤ 1.10× fluid-belady", "ns/request ≤ ⅓ etagere's"], verdict))
    print()
    for m in featured:
        print(f"#### {m}\n")
        d = data[m]
        s = d["sweep"]
        print(f"{s['requests']} requests, {s['frames']} frames, {s['texels_requested']} texels requested.\n")
        rows = []
        for mb in SIZES:
            for r in s["runs"]:
                if abs(r["cache_mb"] - mb) > 1e-9:
                    continue
                rows.append([int(mb), r["name"], miss(r), r["rejects"], r["texels_built"],
                             fmt(r["mean_waste_pct"] + r.get("mean_rounding_pct", 0), 1), fmt(r["mean_free_pct"], 1),
                             fmt(r["ns_per_request"], 0)])
        print(table(["MiB", "allocator", "misses + rejects", "rejects", "texels built", "waste %",
                     "free %", "ns/request"], rows))
        print()


def section_runs(out):
    """`surfcache run` at its defaults per map: frame time, deferrals (OUT/runs)."""
    d = os.path.join(out, "runs")
    if not os.path.isdir(d):
        return
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import frame_fit

    runs = frame_fit.load_runs(d, "runs")
    if not runs:
        return
    print("### Frame time at run's defaults (cache and build budget auto, 640x480)\n")
    print(frame_fit.summary("640x480", runs) + "\n")
    print(frame_fit.table(frame_fit.HEAD, [frame_fit.row(k, v) for k, v in runs.items()]))
    print()


def section_preparation(out):
    """Seconds and peak RSS of preparing each map (OUT/prep, `inspect --scene`)."""
    folder = os.path.join(out, "prep")
    if not os.path.isdir(folder) or not os.listdir(folder):
        return
    print("### Preparing a map\n")
    sys.stdout.flush()
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    subprocess.run([sys.executable, os.path.join(here, "preparation.py"), folder], check=True)
    print()


def section_changing(out):
    """Still, animated, animated with the carried light (OUT/runs, OUT/changing)."""
    d = os.path.join(out, "changing")
    if not os.path.isdir(d):
        return
    rows, ok_fps, ok_cpu, ok_p99, rejects = [], 0, 0, {"still": 0, "light": 0}, 0
    maps = sorted(f[: -len("-light.json")] for f in os.listdir(d) if f.endswith("-light.json"))
    for m in maps:
        try:
            still = json.load(open(os.path.join(out, "runs", m + ".json")))
            anim = json.load(open(os.path.join(d, m + "-anim.json")))
            light = json.load(open(os.path.join(d, m + "-light.json")))
        except (OSError, ValueError):
            continue
        fps = ratio(light["fps_warm"], still["fps_warm"])
        ok_fps += fps >= 0.8
        # The frame rate by CPU time: the median frame's CPU time, still
        # over lit (the other jobs of a loaded machine do not count).
        cpu = ratio(still["frame_cpu_ms"]["p50"], light["frame_cpu_ms"]["p50"])
        ok_cpu += cpu >= 0.8
        for k, r in (("still", still), ("light", light)):
            c = r["frame_cpu_ms"]
            ok_p99[k] += c["p99"] <= 2 * c["p50"]
        rejects += light["rejects"]
        row = [m]
        for r in (still, anim, light):
            t = r["texels_built_per_frame"]
            row += [f"{t['p50']} / {t['p99']}", fmt(100 * r["hit_rate"], 1)]
        row += [fmt(light["pixels_coarser_pct"], 1), light["misses_changed"], fmt(fps), fmt(cpu)]
        sw = os.path.join(d, m + "-sweep.json")
        if os.path.exists(sw):
            runs = json.load(open(sw))["traces"][0]["runs"]
            kage = sorted((r for r in runs if r["name"] == "kage"), key=lambda r: r["cache_mb"])
            row.append(" / ".join(fmt(100 * r["hit_rate"], 1) for r in kage) or "–")
        else:
            row.append("–")
        rows.append(row)
    if not rows:
        return
    n = len(rows)
    print("### Surfaces that change: still, animated, animated with the carried light\n")
    print(f"{n} maps at run's defaults (640x480); the light is `--dlight` at the camera. "
          f"Rejects with the light: {rejects}. Frame rate with the light at least 0.8x "
          f"the still run's on {ok_cpu} of {n} by the median frame's CPU time, {ok_fps} of "
          f"{n} by the warm frames' wall clock; p99 frame CPU time at most 2x the median on "
          f"{ok_p99['light']} of {n} with the light ({ok_p99['still']} still).\n")
    print(table(
        ["map", "still texels/frame p50 / p99", "hit %", "animated texels/frame", "hit %",
         "with light texels/frame", "hit %", "coarser px %", "rebuilt (changed)",
         "fps light / still (wall)", "(CPU)",
         "kage hit % at 2 / 8 / 16 MiB (light trace)"],
        rows,
    ))
    print()


GLYPH_SIZES = [0.25, 0.5, 1.0, 2.0, 4.0]


def section_glyphs(out):
    """The glyph-atlas workload (OUT/glyphs, scripts/glyphs.sh): every
    allocator at 0.25-4 MiB, and the outside check of every log."""
    g = os.path.join(out, "glyphs")
    if not os.path.exists(os.path.join(g, "sweep.json")):
        return
    meta = open(os.path.join(g, "meta.txt")).read().strip().replace("\n", ", ")
    sweep = json.load(open(os.path.join(g, "sweep.json")))["traces"][0]
    stats = json.load(open(os.path.join(g, "stats.json")))
    print(f"### Glyph atlases\n\n<!-- {meta} -->\n")
    print(
        f"`surfcache glyphs` at its defaults: {sweep['requests']} requests in {sweep['frames']} "
        f"frames, {stats['requests_per_frame_p50']} glyphs a frame at the median; a frame's "
        f"glyphs hold {fmt(stats['working_set_mib_p50'])} MiB at the median and "
        f"{fmt(stats['working_set_mib_max'])} MiB at most, all the session's "
        f"{fmt(stats['distinct_mib'])} MiB (in 16-bit texels, the unit of every size here).\n"
    )
    names = []
    for r in sweep["runs"]:
        if r["name"] not in names:
            names.append(r["name"])
    sizes = [mb for mb in GLYPH_SIZES if any(abs(r["cache_mb"] - mb) < 1e-9 for r in sweep["runs"])]

    def at(name, mb):
        for r in sweep["runs"]:
            if r["name"] == name and abs(r["cache_mb"] - mb) < 1e-9:
                return r
        return None

    print("Misses + rejects (rejects in brackets), and ns per request (fastest of the sweep's "
          "repeats):\n")
    head = ["allocator"] + [f"{fmt(mb)} MiB" for mb in sizes] + [f"ns, {fmt(mb)} MiB" for mb in sizes]
    rows = []
    for n in names:
        cells = [n]
        for mb in sizes:
            r = at(n, mb)
            cells.append("–" if r is None else f"{miss(r)} ({r['rejects']})")
        for mb in sizes:
            r = at(n, mb)
            cells.append("–" if r is None or n.startswith("fluid-") else fmt(r["ns_per_request"], 0))
        rows.append(cells)
    print(table(head, rows))
    print()
    peers = [n for n in names if n in ATLAS_PEERS]
    if "kage" in names and peers:
        print("kage against the peers (" + ", ".join(peers) + "):\n")
        head = ["MiB", "misses + rejects / best peer's", "best peer", "ns / etagere's", "ns / rows'",
                "texels built / fluid-belady's"]
        rows = []
        for mb in sizes:
            k = at("kage", mb)
            best = min(peers, key=lambda p: miss(at(p, mb)))
            cells = [fmt(mb), fmt(ratio(miss(k), miss(at(best, mb)))), best]
            for p in ["etagere", "rows"]:
                q = at(p, mb)
                cells.append("–" if q is None else fmt(ratio(k["ns_per_request"], q["ns_per_request"])))
            b = at("fluid-belady", mb)
            cells.append("–" if b is None else fmt(ratio(k["texels_built"], b["texels_built"])))
            rows.append(cells)
        print(table(head, rows))
        print()
    check = os.path.join(g, "check.txt")
    if os.path.exists(check):
        lines = [line for line in open(check) if line.strip()]
        good = sum(1 for line in lines if line.split(" ", 2)[2].startswith("ok:"))
        print(f"`surfcache check` on every allocator's log at every size: {good} of {len(lines)} ok.\n")


def main():
    if sys.argv[1] == "--glyphs":
        section_glyphs(sys.argv[2])
        return
    if sys.argv[1] == "--changing":
        meta = open(os.path.join(sys.argv[2], "meta.txt")).read().strip().replace("\n", ", ")
        print(f"<!-- {meta} -->\n")
        section_changing(sys.argv[2])
        return
    out = sys.argv[1]
    featured = sys.argv[2:] or ["oa_dm1", "oa_dm4", "ps37ctf"]
    data = load(out)
    featured = [m for m in featured if m in data]
    meta = open(os.path.join(out, "meta.txt")).read().strip().replace("\n", ", ")
    print(f"<!-- {len(data)} maps; {meta} -->\n")
    section_traces(data, featured)
    section_waste(data, featured)
    section_pow2(data, featured)
    section_mip(data, featured)
    section_choice(
        data, featured, "### 4. Layouts",
        lambda v: v["policy"] == "newest" and v["gap"] == "first",
        lambda n: n.split()[0].replace("perspective:", "persp "),
    )
    section_choice(
        data, featured, "### 5. Policy and gap rule",
        lambda v: v["layout"] == "perspective:1.5",
        lambda n: " ".join(n.split()[1:]),
    )
    section_targets(data, featured)
    section_glyphs(out)
    section_runs(out)
    section_changing(out)
    section_preparation(out)
    rj = os.path.join(out, "rejects.jsonl")
    if os.path.exists(rj):
        print("Where kage's rejects are (default layout; pages of height 256, rejects, "
              "rejects by the class of the surface):\n")
        for line in open(rj):
            r = json.loads(line)
            print(f"- {r['label']} MiB: {r['pages_256']} pages of 256, {r['rejects']} rejects, "
                  f"by class {r['rejects_by_class']}")
        print()


if __name__ == "__main__":
    main()
