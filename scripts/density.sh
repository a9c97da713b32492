#!/usr/bin/env bash
# The article's first lever: the working set per frame against texel density
# (BENCHMARKS.md, "Texel density and the working set"). For every map and
# every density D, `surfcache trace MAP --density ideal:D` (every face
# re-mapped to square texels at D texels per world unit) on the default
# tour, then scripts/trace_stats.py; scripts/density.py prints the table.
#
#   scripts/density.sh                               # 50 maps, 60 frames each
#   MAPS="oa_dm1" FRAMES=30 scripts/density.sh       # a quick look
#
# Environment (defaults in brackets):
#   OUT        output folder [/tmp/surfcache-density]
#   FRAMES     frames per fly-through [60] (2 s of the tour at 30 fps)
#   DENSITIES  texels per world unit [0.5 1 2 4]
#   MAPS       maps [every .bsp in pak1-maps.pk3]
#   BASE       folder of the .pk3 files [/usr/share/games/openarena/baseoa]
#   BIN        the surfcache binary [built into $CARGO_TARGET_DIR or /tmp/target-eval]
set -euo pipefail

OUT=${OUT:-/tmp/surfcache-density}
FRAMES=${FRAMES:-60}
DENSITIES=${DENSITIES:-0.5 1 2 4}
source "$(dirname "$0")/maps-common.sh"
mkdir -p "$OUT"/{traces,stats}
write_meta "frames=$FRAMES"
for map in $MAPS; do
  for d in native $DENSITIES; do
    if [[ $d == native ]]; then density=native; else density=ideal:$d; fi
    t="$OUT/traces/$map-$d.csv"
    # The trace is what the renderer asks for whatever the cache (direct
    # fallback, no build budget); the cache size only sets the speed.
    [[ -s $t ]] || "$BIN" trace "$map" --base "$BASE" --density "$density" --out "$t" \
      --frames "$FRAMES" --size 640x480 --fallback direct --cache-mb 64 2>>"$OUT/trace.log"
    python3 "$here/scripts/trace_stats.py" "$t" > "$OUT/stats/$map-$d.json"
    rm -f "$t"
  done
done
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/density.py" "$OUT" $DENSITIES
