#!/usr/bin/env bash
# The cache's decisions on a folder of traces, one CSV row per trace and
# size, so that a change meant to be a pure speed-up is checked by one diff:
#
#   scripts/counts.sh TRACES_DIR > before.csv
#   ... change the cache, rebuild ...
#   scripts/counts.sh TRACES_DIR > after.csv
#   diff before.csv after.csv        # no output: the same decisions
#
# Every `*.csv` of TRACES_DIR is replayed through `surfcache replay TRACE
# --cache-mb N --json` (allocator kage, the default configuration) at each
# size, and the row is `trace,mb,misses,rejects,evictions,hits,
# mean_waste_pct,texels_built`. Only counts are printed (no timings), so two
# runs of the same code print the same bytes.
#
# Environment (defaults in brackets):
#   BIN    the surfcache binary [target/release/surfcache of this checkout]
#   SIZES  cache sizes in MiB [2 4 8 16 32 64]
set -euo pipefail

if [[ $# -ne 1 || ! -d $1 ]]; then
    echo "usage: $0 TRACES_DIR" >&2
    exit 2
fi
dir=$1
here=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BIN:-$here/target/release/surfcache}
SIZES=${SIZES:-2 4 8 16 32 64}

echo "trace,mb,misses,rejects,evictions,hits,mean_waste_pct,texels_built"
for trace in "$dir"/*.csv; do
    name=$(basename "$trace" .csv)
    for mb in $SIZES; do
        "$BIN" replay "$trace" --cache-mb "$mb" --json |
            jq -r --arg t "$name" --arg mb "$mb" \
                '[$t, $mb, .misses, .rejects, .evictions, .hits, .mean_waste_pct, .texels_built] | @csv' |
            tr -d '"'
    done
done
