#!/usr/bin/env bash
# What preparing each map costs: wall-clock seconds and peak resident memory
# of `surfcache inspect MAP --scene` (the scene as `run` loads it: pieces,
# visibility, textures decoded, illumination maps, the camera tour), one
# process per map, one map at a time. Prints the table of BENCHMARKS.md,
# "Preparing a map".
#
#   scripts/preparation.sh                     # the 50 maps of pak1-maps.pk3
#   MAPS="oa_dm1 czest3ctf" scripts/preparation.sh
#
# Environment (defaults in brackets):
#   OUT     folder for the JSON reports [/tmp/surfcache-prep]
#   MAPS    maps [every .bsp in pak1-maps.pk3]
#   BASE    folder of the .pk3 files [/usr/share/games/openarena/baseoa]
#   BIN     the surfcache binary [built into $CARGO_TARGET_DIR or /tmp/target-eval]
#   DENSITY --density of the preparation [native]
set -euo pipefail

OUT=${OUT:-/tmp/surfcache-prep}
DENSITY=${DENSITY:-native}
source "$(dirname "$0")/maps-common.sh"
write_meta
for map in $MAPS; do
  "$BIN" inspect "$map" --base "$BASE" --density "$DENSITY" --scene --json > "$OUT/$map.json"
done
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/preparation.py" "$OUT" $MAPS
