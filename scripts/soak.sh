#!/usr/bin/env bash
# A long run under load (BENCHMARKS.md, "A long run under load"): `surfcache
# run` on five maps for 20 000 frames each with a cache small enough that
# every frame evicts, its resident memory sampled while it runs, and the same
# fly-through's trace replayed through a cache of that size and checked by
# `surfcache check`. scripts/soak.py prints the table.
#
#   scripts/soak.sh                                  # the five maps below
#   MAPS=oa_dm1 FRAMES=2000 scripts/soak.sh          # a quick look
#
# Environment (defaults in brackets): OUT [/tmp/surfcache-soak], FRAMES
# [20000], CACHE_MB [8], MAPS [oa_dm1 oa_ctf2 oa_bases5 ctf_inyard pul1ctf],
# BASE, BIN (scripts/maps-common.sh).
set -euo pipefail
OUT=${OUT:-/tmp/surfcache-soak}
FRAMES=${FRAMES:-20000}
CACHE_MB=${CACHE_MB:-8}
MAPS=${MAPS:-oa_dm1 oa_ctf2 oa_bases5 ctf_inyard pul1ctf}
# here, BASE, BIN (built), write_meta.
source "$(dirname "$0")/maps-common.sh"
mkdir -p "$OUT"
write_meta "frames=$FRAMES" "cache_mb=$CACHE_MB"

for map in $MAPS; do
  echo "== $map" >&2
  dir="$OUT/$map"
  mkdir -p "$dir"
  # 1. The run, its resident set sampled every second: `rss.csv` holds
  # seconds since the start and VmRSS in KiB.
  "$BIN" run "$map" --base "$BASE" --frames "$FRAMES" --cache-mb "$CACHE_MB" \
    --every 0 --json --out "$dir/run" > "$dir/run.json" 2>"$dir/run.log" &
  pid=$!
  echo "seconds,rss_kib" > "$dir/rss.csv"
  t0=$(date +%s)
  while kill -0 "$pid" 2>/dev/null; do
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    [[ -n $rss ]] && echo "$(($(date +%s) - t0)),$rss" >> "$dir/rss.csv"
    sleep 1
  done
  wait "$pid"
  # 2. The same fly-through's requests through a cache of the same size, and
  # the log checked against them.
  "$BIN" trace "$map" --base "$BASE" --frames "$FRAMES" --out "$dir/trace.csv" 2>>"$dir/run.log"
  "$BIN" replay "$dir/trace.csv" --cache-mb "$CACHE_MB" --pages "$dir/pages.csv" \
    --log "$dir/log.csv" --json > "$dir/replay.json"
  if "$BIN" check "$dir/trace.csv" --pages "$dir/pages.csv" --log "$dir/log.csv" \
    --summary "$dir/replay.json" > "$dir/check.txt" 2>&1; then
    echo ok > "$dir/check.result"
  else
    echo "FAILED: $(tail -1 "$dir/check.txt")" > "$dir/check.result"
  fi
  rm -f "$dir/log.csv" "$dir/trace.csv"
done
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/soak.py" "$OUT" | tee "$OUT/report.md"
