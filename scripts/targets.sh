#!/usr/bin/env bash
# The capacity targets (BENCHMARKS.md, "Capacity against the peers"): every
# map's default tour as a trace, every allocator at 2, 4, 8, 16 and 32 MiB,
# and kage's logs at 2, 8 and 16 MiB checked by `surfcache check` with
# rotation and compaction on. scripts/targets.py prints the tables.
#
#   scripts/targets.sh                      # the 50 maps, the built-in scene, the synthetic trace
#   MAPS="oa_dm1 oa_dm4" scripts/targets.sh # a quick look
#
# Environment: OUT [/tmp/surfcache-targets], FRAMES [300], BASE (the pk3
# folder) [/usr/share/games/openarena/baseoa], BIN [built into
# $CARGO_TARGET_DIR or /tmp/target-eval], REPEAT [1].
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
OUT=${OUT:-/tmp/surfcache-targets}
FRAMES=${FRAMES:-300}
BASE=${BASE:-/usr/share/games/openarena/baseoa}
REPEAT=${REPEAT:-1}
target=${CARGO_TARGET_DIR:-/tmp/target-eval}
BIN=${BIN:-$target/release/surfcache}
if [[ -z ${BIN_PREBUILT:-} ]]; then
  (cd "$here" && CARGO_TARGET_DIR=$target cargo build --release -q -p surfcache-cli)
fi
if [[ -z ${MAPS:-} ]]; then
  MAPS="builtin synth $(unzip -Z1 "$BASE/pak1-maps.pk3" | sed -n 's#^maps/\([^/]*\)\.bsp$#\1#p' | sort)"
fi
mkdir -p "$OUT"/{traces,sweep,check}
: > "$OUT/check/results.txt"  # this run's checks only (traces are kept and reused)
{
  echo "commit=$(git -C "$here" rev-parse --short HEAD)"
  echo "date=$(date -u +%FT%TZ)"
  echo "machine=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
  echo "load_at_start=$(cut -d' ' -f1-3 /proc/loadavg)"
} > "$OUT/meta.txt"
for map in $MAPS; do
  t="$OUT/traces/$map.csv"
  echo "== $map" >&2
  if [[ ! -s $t ]]; then
    case $map in
      synth) "$BIN" synth --out "$t" ;;
      builtin) "$BIN" trace --out "$t" --frames "$FRAMES" --threads 1 2>>"$OUT/trace.log" ;;
      *) "$BIN" trace "$map" --base "$BASE" --out "$t" --frames "$FRAMES" --threads 1 2>>"$OUT/trace.log" ;;
    esac
  fi
  "$BIN" sweep "$t" --cache-mb 2,4,8,16,32 --repeat "$REPEAT" --out "$OUT/sweep" --json \
    > "$OUT/sweep/$map.json" 2>/dev/null
  for mb in 2 8 16; do
    for flags in "" "--rotate true --move-budget 65536"; do
      tag=$mb${flags:+-rot-move}
      "$BIN" replay "$t" --cache-mb "$mb" $flags --pages "$OUT/check/p.csv" --log "$OUT/check/l.csv" \
        --json > "$OUT/check/$map-$tag.json"
      if "$BIN" check "$t" --pages "$OUT/check/p.csv" --log "$OUT/check/l.csv" \
        --summary "$OUT/check/$map-$tag.json" > "$OUT/check/$map-$tag.txt" 2>&1; then
        echo "$map $tag ok" >> "$OUT/check/results.txt"
      else
        echo "$map $tag FAILED: $(tail -1 "$OUT/check/$map-$tag.txt")" >> "$OUT/check/results.txt"
      fi
    done
  done
done
rm -f "$OUT/check/p.csv" "$OUT/check/l.csv"
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/targets.py" "$OUT" | tee "$OUT/report.md"
