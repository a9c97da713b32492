#!/usr/bin/env bash
# The steps of scripts/changing.sh, which scripts/evaluate.sh takes too:
#
#   scripts/changing-steps.sh OUT FRAMES MAP...
#
# For each MAP, into OUT (kept where present, so a run resumes):
# runs/MAP.json (still), changing/MAP-anim.json, changing/MAP-light.json
# (`surfcache run --json` at 640x480 and run's defaults), changing/MAP-light.csv
# (the carried light's trace) and changing/MAP-sweep.json (its sweep at 2,
# 8, 16 MiB). Environment: BIN and BASE (set by the caller), DLIGHT
# [255,220,180,300].
set -euo pipefail
out=$1 frames=$2
shift 2
DLIGHT=${DLIGHT:-255,220,180,300}
mkdir -p "$out"/{runs,changing}
run=("$BIN" run --base "$BASE" --frames "$frames" --size 640x480 --every 0 --json
  --out "$out/run-tmp")
for map in "$@"; do
  c="$out/changing/$map"
  [[ -s $out/runs/$map.json ]] || "${run[@]}" "$map" --animate false \
    > "$out/runs/$map.json" 2>>"$out/changing.log"
  [[ -s $c-anim.json ]] || "${run[@]}" "$map" --animate true \
    > "$c-anim.json" 2>>"$out/changing.log"
  [[ -s $c-light.json ]] || "${run[@]}" "$map" --animate true --dlight "$DLIGHT" \
    > "$c-light.json" 2>>"$out/changing.log"
  [[ -s $c-light.csv ]] || "$BIN" trace "$map" --base "$BASE" --out "$c-light.csv" \
    --frames "$frames" --size 640x480 --fallback direct --cache-mb 64 --threads 1 \
    --animate true --dlight "$DLIGHT" 2>>"$out/changing.log"
  [[ -s $c-sweep.json ]] || "$BIN" sweep "$c-light.csv" --cache-mb 2,8,16 --repeat 1 \
    --out "$out/changing-sweep" --json > "$c-sweep.json" 2>/dev/null
done
rm -rf "$out/run-tmp"
