#!/usr/bin/env bash
# The article's claims and the cache's targets on real fly-throughs of the 50
# maps of OpenArena's pak1-maps.pk3 (BENCHMARKS.md, "The article's claims on
# real maps"). Every figure of that section comes from this script's outputs.
#
#   scripts/evaluate.sh                  # all 50 maps, 300 frames each
#   MAPS="oa_dm1 oa_dm2" FRAMES=100 scripts/evaluate.sh   # a quick look
#
# Environment (defaults in brackets):
#   OUT     output folder [/tmp/surfcache-eval]; traces, JSON, plots go there
#   FRAMES  frames per fly-through [300] (at 30 fps: 10 s, 2000 units)
#   MAPS    maps to evaluate [every .bsp in pak1-maps.pk3]
#   BASE    folder of the .pk3 files [/usr/share/games/openarena/baseoa]
#   BIN     the surfcache binary [built into $CARGO_TARGET_DIR or /tmp/target-eval]
#   REPEAT  replays per allocator and size in the target sweep, fastest kept [3]
#
# Traces are written with `--fallback direct`, so a trace is exactly what the
# renderer asks for: a refused surface is one request (a reject on replay),
# never followed by requests for coarser levels that depend on the cache the
# trace was made with; the trace is then the same whatever --cache-mb it was
# made with (checked on oa_dm1). Two traces per map: mip selection as the
# renderer does it, and mip 0 everywhere (`--mip-bias -8`: a pixel would have
# to cover 256 texels of mip 0 to get level 1).
#
# Layouts: perspective with exponents 0.5..3, uniform, and one fitted to the
# trace itself (scripts/demand_layout.py). Each map's preparation is timed and its
# peak RSS measured (`inspect --scene`, OUT/prep). Each map is also run as `surfcache run`
# has it by default (cache and build budget auto, 640x480): frame time p50 and
# p99 and the texels deferred per map (OUT/runs). Beside the maps, the
# glyph-atlas workload (scripts/glyphs.sh, OUT/glyphs): every allocator at
# 0.25 to 4 MiB and every log through `surfcache check`. Every trace and
# run above is still (`--animate false`: the maps' animations and scrolls
# off, the requests of before they were animated); beside them each map is
# run animated, and animated with a light the camera carries (`--dlight`),
# at run's defaults (OUT/changing), and the carried light's trace is swept
# (OUT/changing/MAP-sweep.json). At the end, scripts/evaluate.py prints the
# tables of BENCHMARKS.md.
set -euo pipefail

OUT=${OUT:-/tmp/surfcache-eval}
FRAMES=${FRAMES:-300}
REPEAT=${REPEAT:-3}
# here, BASE, BIN (built), MAPS, write_meta.
source "$(dirname "$0")/maps-common.sh"

mkdir -p "$OUT"/{traces,stats,sweep,ladder,variants,runs,prep,changing}
# The carried light of the animated rows (warm white, 300 units across).
export DLIGHT=${DLIGHT:-255,220,180,300}
dirty=$(git -C "$here" status --porcelain --untracked-files=no -- crates Cargo.toml Cargo.lock | wc -l)
write_meta "dirty_files=$dirty" "frames=$FRAMES"
start=$(date +%s)

sizes=2,8,16
ladder=1,1.5,2,3,4,6,8,12,16,24,32,48,64
layouts="perspective:0.5 perspective:1 perspective:1.5 perspective:2 perspective:2.5 perspective:3 uniform"

for map in $MAPS; do
  t="$OUT/traces/$map.csv"
  t0="$OUT/traces/$map-mip0.csv"
  echo "== $map" >&2
  # 1. The traces (the cache size only changes how fast the renderer runs).
  [[ -s $t ]] || "$BIN" trace "$map" --base "$BASE" --out "$t" --frames "$FRAMES" \
    --size 640x480 --fallback direct --cache-mb 64 --threads 1 --animate false 2>>"$OUT/trace.log"
  [[ -s $t0 ]] || "$BIN" trace "$map" --base "$BASE" --out "$t0" --frames "$FRAMES" \
    --size 640x480 --fallback direct --cache-mb 64 --threads 1 --mip-bias -8 --animate false \
    2>>"$OUT/trace.log"
  # 1b. The renderer as `surfcache run` has it by default (cache sized from
  # the frame, build budget auto): frame time p50/p99, deferred texels.
  [[ -s "$OUT/runs/$map.json" ]] || "$BIN" run "$map" --base "$BASE" --frames "$FRAMES" \
    --size 640x480 --every 0 --json --out "$OUT/run-tmp" --animate false \
    > "$OUT/runs/$map.json" 2>>"$OUT/trace.log"
  # 1d. The same run animated, and animated with the carried light; the
  # carried light's trace, swept at 2, 8, 16 MiB (scripts/changing-steps.sh).
  BIN="$BIN" BASE="$BASE" "$here/scripts/changing-steps.sh" "$OUT" "$FRAMES" "$map"
  # 1c. What preparing the map costs (seconds, CPU seconds, peak RSS of a
  # process that only prepares it: scripts/preparation.py's table).
  [[ -s "$OUT/prep/$map.json" ]] || "$BIN" inspect "$map" --base "$BASE" --scene --json \
    > "$OUT/prep/$map.json" 2>>"$OUT/trace.log"
  # 2. What a frame asks for.
  python3 "$here/scripts/trace_stats.py" "$t" > "$OUT/stats/$map.json"
  python3 "$here/scripts/trace_stats.py" "$t0" > "$OUT/stats/$map-mip0.json"
  # 3. Every allocator at 2, 8, 16 MiB (the targets; waste of claim 1).
  "$BIN" sweep "$t" --cache-mb $sizes --repeat "$REPEAT" --out "$OUT/sweep" --json \
    > "$OUT/sweep/$map.json" 2>/dev/null
  # 4. kage and pow2 on a ladder of sizes (claim 2).
  "$BIN" sweep "$t" --cache-mb $ladder --allocators kage,pow2 --out "$OUT/ladder" --json \
    > "$OUT/ladder/$map.json" 2>/dev/null
  # 5. Layouts, policies and gap rules (claims 4 and 5).
  v="$OUT/variants/$map.jsonl"
  : > "$v"
  for mb in 2 8 16; do
    for layout in $layouts; do
      printf '{"map":"%s","mb":%s,"layout":"%s","policy":"newest","gap":"first","r":' \
        "$map" "$mb" "$layout" >> "$v"
      "$BIN" replay "$t" --cache-mb "$mb" --layout "$layout" --json | tr -d '\n' >> "$v"
      echo '}' >> "$v"
    done
    for policy in newest sum-of-ages area-weighted; do
      for gap in first smallest; do
        printf '{"map":"%s","mb":%s,"layout":"perspective:1.5","policy":"%s","gap":"%s","r":' \
          "$map" "$mb" "$policy" "$gap" >> "$v"
        "$BIN" replay "$t" --cache-mb "$mb" --policy "$policy" --gap "$gap" --json | tr -d '\n' >> "$v"
        echo '}' >> "$v"
      done
    done
    # The layout fitted to this trace's demand (an oracle, scripts/demand_layout.py):
    # how much of what the default layout misses is the layout.
    layout=$(python3 "$here/scripts/demand_layout.py" "$t" "$mb")
    printf '{"map":"%s","mb":%s,"layout":"demand","policy":"newest","gap":"first","r":' \
      "$map" "$mb" >> "$v"
    "$BIN" replay "$t" --cache-mb "$mb" --layout "$layout" --json | tr -d '\n' >> "$v"
    echo '}' >> "$v"
  done
done

# 6. Where kage's rejects are, on the maps shown in full.
FEATURED=${FEATURED:-oa_dm1 oa_dm4 ps37ctf}
: > "$OUT/rejects.jsonl"
for map in $FEATURED; do
  [[ -s "$OUT/traces/$map.csv" ]] || continue
  for mb in 2 8 16; do
    "$BIN" replay "$OUT/traces/$map.csv" --cache-mb "$mb" --pages "$OUT/p.csv" --log "$OUT/l.csv" \
      --json > /dev/null
    python3 "$here/scripts/rejects_by_class.py" "$OUT/p.csv" "$OUT/l.csv" "$map $mb" \
      >> "$OUT/rejects.jsonl"
  done
done
rm -f "$OUT/p.csv" "$OUT/l.csv"
rm -rf "$OUT/run-tmp"

# 7. The glyph-atlas workload beside the maps: its trace, every allocator at
# 0.25 to 4 MiB, every log through `surfcache check` (a failed check stops
# the script).
echo "== glyphs" >&2
BIN_PREBUILT=1 BIN="$BIN" OUT="$OUT" REPEAT="$REPEAT" "$here/scripts/glyphs.sh" > /dev/null

echo "seconds=$(( $(date +%s) - start ))" >> "$OUT/meta.txt"
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/evaluate.py" "$OUT" $FEATURED | tee "$OUT/report.md"
