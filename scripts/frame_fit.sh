#!/usr/bin/env bash
# The defaults of `surfcache run` (`--cache-mb auto`, `--build-budget auto`)
# measured on the default tour of every map of OpenArena's pak1-maps.pk3 and
# the built-in scene, at several frame sizes: the rejects the auto-sized cache
# leaves (target < 1 % of requests), the frame time's p50 and p99 (target
# p99 <= 2x p50), the texels the budget deferred and the longest run of frames
# a piece stayed coarser than its exact level (target <= 4). BENCHMARKS.md
# ("A cache that fits the frame", "A per-frame build budget") quotes it.
#
#   scripts/frame_fit.sh                         # everything, 600 frames
#   MAPS="builtin oa_dm1" SIZES=640x480 scripts/frame_fit.sh
#
# Environment (defaults in brackets):
#   OUT     output folder [/tmp/surfcache-frame-fit]: OUT/SIZE/MAP.json (run's
#           --json) and OUT/SIZE/MAP.frames.csv
#   FRAMES  frames per tour [600, run's default]
#   SIZES   frame sizes [640x480 1280x720 1920x1080]
#   MAPS    maps [builtin and every .bsp in pak1-maps.pk3]
#   BASE    folder of the .pk3 files [/usr/share/games/openarena/baseoa]
#   BIN     the surfcache binary [built into $CARGO_TARGET_DIR or /tmp/target-eval]
#   ARGS    more flags for every run [none], e.g. "--build-budget unlimited"
set -euo pipefail

OUT=${OUT:-/tmp/surfcache-frame-fit}
FRAMES=${FRAMES:-600}
SIZES=${SIZES:-640x480 1280x720 1920x1080}
maps_given=${MAPS:-}
# here, BASE, BIN (built), MAPS, write_meta.
source "$(dirname "$0")/maps-common.sh"
if [[ -z $maps_given ]]; then
  MAPS="builtin $(echo "$MAPS" | xargs)"
fi
write_meta "frames=$FRAMES" "args=${ARGS:-}"
for size in $SIZES; do
  mkdir -p "$OUT/$size"
  for map in $MAPS; do
    j="$OUT/$size/$map.json"
    [[ -s $j ]] && continue
    echo "== $size $map" >&2
    m=()
    [[ $map == builtin ]] || m=("$map" --base "$BASE")
    # shellcheck disable=SC2086
    "$BIN" run "${m[@]}" --size "$size" --frames "$FRAMES" --every 0 --json \
      --out "$OUT/run" ${ARGS:-} > "$j.tmp" 2>>"$OUT/log.txt" && mv "$j.tmp" "$j"
    cp "$OUT/run/frames.csv" "$OUT/$size/$map.frames.csv"
  done
done
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
rm -rf "$OUT/run"
python3 "$here/scripts/frame_fit.py" "$OUT"
