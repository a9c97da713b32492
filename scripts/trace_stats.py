#!/usr/bin/env python3
"""Per-frame statistics of a surfcache trace (CSV frame,key,width,height).

Prints one JSON object: frames, requests, requests per frame (median, max),
the per-frame working set in texels (the sum of the areas of the distinct
keys a frame asks for; median, p90, max) and in MiB of 16-bit texels, the
share of requests and of texels at mip 0 (the key's bits 32..36, see
crates/surfcache-render/src/key.rs), distinct keys and their texels over the
whole trace, and the share of requests and texels of surfaces taller
than 128 ("tall").

Usage: trace_stats.py TRACE.csv
"""

import json
import sys


def pct(sorted_values, q):
    if not sorted_values:
        return 0
    i = min(len(sorted_values) - 1, int(q * (len(sorted_values) - 1) + 0.5))
    return sorted_values[i]


def main(path):
    per_frame_req = {}
    per_frame_keys = {}
    all_keys = {}
    requests = 0
    mip0_req = 0
    mip0_texels = 0
    texels = 0
    tall_req = 0
    tall_texels = 0
    with open(path) as f:
        header = f.readline()
        assert header.strip() == "frame,key,width,height", header
        for line in f:
            fr, key, w, h = line.split(",")
            fr = int(fr)
            key = int(key)
            area = int(w) * int(h)
            requests += 1
            texels += area
            if (key >> 32) & 0xF == 0:
                mip0_req += 1
                mip0_texels += area
            if int(h) > 128:
                tall_req += 1
                tall_texels += area
            per_frame_req[fr] = per_frame_req.get(fr, 0) + 1
            keys = per_frame_keys.setdefault(fr, {})
            keys[key] = area
            all_keys[key] = area
    ws = sorted(sum(k.values()) for k in per_frame_keys.values())
    rq = sorted(per_frame_req.values())
    mib = 1 << 19  # texels per MiB at 2 bytes a texel
    out = {
        "trace": path,
        "frames": len(per_frame_req),
        "requests": requests,
        "requests_per_frame_p50": pct(rq, 0.5),
        "requests_per_frame_max": rq[-1] if rq else 0,
        "working_set_texels_p50": pct(ws, 0.5),
        "working_set_texels_p90": pct(ws, 0.9),
        "working_set_texels_max": ws[-1] if ws else 0,
        "working_set_mib_p50": round(pct(ws, 0.5) / mib, 3),
        "working_set_mib_max": round((ws[-1] if ws else 0) / mib, 3),
        "mip0_request_pct": round(100.0 * mip0_req / max(1, requests), 2),
        "mip0_texel_pct": round(100.0 * mip0_texels / max(1, texels), 2),
        "tall_request_pct": round(100.0 * tall_req / max(1, requests), 2),
        "tall_texel_pct": round(100.0 * tall_texels / max(1, texels), 2),
        "distinct_keys": len(all_keys),
        "distinct_texels": sum(all_keys.values()),
        "distinct_mib": round(sum(all_keys.values()) / mib, 2),
    }
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main(sys.argv[1])
