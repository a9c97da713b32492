#!/usr/bin/env bash
# The glyph-atlas workload (BENCHMARKS.md, "Glyph atlases"): the trace of
# `surfcache glyphs` at its defaults (a document viewer scrolling and zooming
# through the GPL-3 of base-files in DejaVu Sans, Bold and Mono, one minute
# at 60 frames a second, 2560x1600 at 32 px), every allocator at 0.25, 0.5,
# 1, 2 and 4 MiB in one sweep (fastest of REPEAT), and every allocator's log
# at each size through `surfcache check`. scripts/evaluate.sh runs it beside
# the maps; alone:
#
#   OUT=/tmp/surfcache-glyphs scripts/glyphs.sh
#
# Environment (defaults in brackets):
#   OUT     output folder [/tmp/surfcache-eval]; this script writes OUT/glyphs
#   BIN     the surfcache binary [built as scripts/maps-common.sh does]
#   REPEAT  replays per allocator and size, fastest kept [5]
#   GLYPH_FLAGS  more flags for `surfcache glyphs` [none]
# Prints the section's tables (scripts/evaluate.py --glyphs OUT).
set -euo pipefail

OUT=${OUT:-/tmp/surfcache-eval}
REPEAT=${REPEAT:-5}
MAPS=${MAPS:-none}
# here, BIN (built).
source "$(dirname "$0")/maps-common.sh"

g="$OUT/glyphs"
mkdir -p "$g/sweep" "$g/logs"
(OUT="$g" && write_meta "repeat=$REPEAT" "glyph_flags=${GLYPH_FLAGS:-}")
sizes=0.25,0.5,1,2,4
allocators="kage pow2 fluid-lru fluid-belady etagere etagere-bucketed guillotiere rows"
peers=" etagere etagere-bucketed guillotiere rows "

# shellcheck disable=SC2086
"$BIN" glyphs --out "$g/trace.csv" ${GLYPH_FLAGS:-} 2> "$g/glyphs.log"
# The trace is the same for the same flags, fonts and text (debug or release).
echo "trace_sha256=$(sha256sum "$g/trace.csv" | cut -d' ' -f1)" >> "$g/meta.txt"
python3 "$here/scripts/trace_stats.py" "$g/trace.csv" > "$g/stats.json"
"$BIN" sweep "$g/trace.csv" --cache-mb $sizes --repeat "$REPEAT" --out "$g/sweep" --json \
  > "$g/sweep.json" 2>/dev/null

# Every log through the outside check; a failed check fails the script.
: > "$g/check.txt"
for allocator in $allocators; do
  for mb in ${sizes//,/ }; do
    base="$g/logs/$allocator-$mb"
    "$BIN" replay "$g/trace.csv" --cache-mb "$mb" --allocator "$allocator" \
      --pages "$base.pages.csv" --log "$base.log.csv" --json > "$base.json"
    atlas=()
    [[ $peers == *" $allocator "* ]] && atlas=(--atlas)
    printf '%s %s ' "$allocator" "$mb" >> "$g/check.txt"
    "$BIN" check "$g/trace.csv" --pages "$base.pages.csv" --log "$base.log.csv" \
      --summary "$base.json" "${atlas[@]}" >> "$g/check.txt"
    rm -f "$base.pages.csv" "$base.log.csv"
  done
done

echo "seconds_at_end=$SECONDS" >> "$g/meta.txt"
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$g/meta.txt"
python3 "$here/scripts/evaluate.py" --glyphs "$OUT"
