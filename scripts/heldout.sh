#!/usr/bin/env bash
# The capacity targets on maps the cache was never tuned on: the maps of
# Debian's `openarena-088-data` and `openarena-oacmp1` (the community map
# pack) that are not among the 50 of `pak1-maps.pk3`, run through
# scripts/targets.sh. The packages are downloaded and unpacked here, not
# installed, so the system's OpenArena folder (and every other figure) is
# left as it is; the maps see the 0.8.8 patch on top of the 0.8.1 data, as
# the game would with both installed.
#
#   scripts/heldout.sh                   # all of them (31 maps)
#   MAPS="oacmpdm1 ps9ctf" scripts/heldout.sh
#
# Environment: OUT [/tmp/surfcache-heldout], BASE (the 0.8.1 pk3 folder)
# [/usr/share/games/openarena/baseoa]; the rest goes to targets.sh (BIN,
# FRAMES, REPEAT).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
OUT=${OUT:-/tmp/surfcache-heldout}
BASE=${BASE:-/usr/share/games/openarena/baseoa}
base="$OUT/base"
mkdir -p "$OUT/debs" "$base"
if ! ls "$OUT"/debs/*.deb > /dev/null 2>&1; then
  (cd "$OUT/debs" && apt-get download openarena-088-data openarena-oacmp1)
fi
if [[ ! -d "$OUT/debs/unpacked" ]]; then
  for deb in "$OUT"/debs/*.deb; do
    dpkg-deb -x "$deb" "$OUT/debs/unpacked.tmp"
  done
  mv "$OUT/debs/unpacked.tmp" "$OUT/debs/unpacked"
fi
ln -sf "$BASE"/*.pk3 "$base/"
extra=$(find "$OUT/debs/unpacked/usr/share/games/openarena/baseoa" -name '*.pk3')
ln -sf $extra "$base/"
bsps() { for pk3 in "$@"; do unzip -Z1 "$pk3" | sed -n 's#^maps/\([^/]*\)\.bsp$#\1#p'; done | sort -u; }
if [[ -z ${MAPS:-} ]]; then
  # shellcheck disable=SC2086
  MAPS=$(comm -23 <(bsps $extra) <(bsps "$BASE/pak1-maps.pk3") | xargs)
fi
echo "held-out maps: $MAPS" >&2
OUT="$OUT/targets" BASE="$base" MAPS="$MAPS" "$here/scripts/targets.sh"
