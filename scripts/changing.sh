#!/usr/bin/env bash
# Surfaces that change on the 50 maps (BENCHMARKS.md, "Surfaces that
# change"): each map's tour at `run`'s defaults (640x480, cache and build
# budget auto) still (`--animate false`), animated (animMap frames, moving
# stages, wave-coloured stages), and animated with a light the camera
# carries (`--dlight`); the carried light's trace swept through every
# allocator at 2, 8 and 16 MiB. scripts/evaluate.py --changing prints the
# table. scripts/evaluate.sh runs the same steps into its own OUT.
#
#   scripts/changing.sh
#   MAPS="oa_dm1 oa_dm4" FRAMES=100 scripts/changing.sh   # a quick look
#
# Environment (defaults in brackets): OUT [/tmp/surfcache-changing], FRAMES
# [300], DLIGHT [255,220,180,300], BASE, BIN, MAPS (scripts/maps-common.sh).
set -euo pipefail
OUT=${OUT:-/tmp/surfcache-changing}
FRAMES=${FRAMES:-300}
# here, BASE, BIN (built), MAPS, write_meta.
source "$(dirname "$0")/maps-common.sh"
mkdir -p "$OUT"/{runs,changing}
write_meta "frames=$FRAMES"
BIN="$BIN" BASE="$BASE" "$here/scripts/changing-steps.sh" "$OUT" "$FRAMES" $MAPS
echo "load_at_end=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/meta.txt"
python3 "$here/scripts/evaluate.py" --changing "$OUT" | tee "$OUT/report.md"
