#!/usr/bin/env bash
# The viewer's pictures of README.md, taken by `surfcache view` itself: a
# real window under Xvfb, its pixels read back after the last frame of the
# tour (`--screenshot`).
#
#   scripts/view-figures.sh                          # remake docs/images/view-*.png (figures.sh runs it too)
#   OUT=/tmp/f SMALL=1 scripts/view-figures.sh       # CI: the same commands, small, elsewhere
#
# Environment (defaults in brackets):
#   OUT    folder the pictures are written to [docs/images]
#   SMALL  1: a 320x240 view and a short tour, for CI [unset: as captioned]
#   BIN    the surfcache binary [built with cargo build --release -p surfcache-cli]
#
# Needs xvfb-run (Debian's xvfb) or a DISPLAY.
set -euo pipefail

source "$(dirname "$0")/figures-common.sh"
if [[ ${SMALL:-} == 1 ]]; then
  size=320x240 big=320x240 frames=30
else
  size=640x480 big=960x720 frames=300
fi
if command -v xvfb-run >/dev/null 2>&1; then
  x=(xvfb-run -a -s "-screen 0 2048x1536x24")
elif [[ -n ${DISPLAY:-} ]]; then
  x=()
else
  echo "no X server for the viewer's pictures: apt-get install xvfb, or set DISPLAY" >&2
  exit 1
fi

view() { "${x[@]}" "$BIN" view --autopilot --frames "$frames" "$@" >/dev/null; }

# The 3D view with the HUD, at the end of the built-in scene's tour.
view --size "$size" --screenshot "$OUT/view-hud.png"

# The same frame with the live debugger beside it.
view --size "$size" --debugger side --screenshot "$OUT/view-side.png"

# The debugger in the whole window, with the details of the largest surface
# the last frame used (its key taken from the flight's own recording).
view --size "$big" --debugger full --record "$work/flight.csv"
key=$(awk -F, -v last=$((frames - 1)) \
  'NR > 1 && $1 == last && $3 * $4 > best { best = $3 * $4; key = $2 } END { print key }' \
  "$work/flight.csv")
[[ -n $key ]] || { echo "the recording has no request in frame $((frames - 1))" >&2; exit 1; }
view --size "$big" --debugger full --select "$key" --screenshot "$OUT/view-debugger-full.png"

check_pngs view-hud view-side view-debugger-full
echo "wrote the viewer's pictures to $OUT" >&2
