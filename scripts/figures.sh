#!/usr/bin/env bash
# Every picture of README.md, made by the command its caption names: the
# cache's and `run`'s here, then the viewer's by scripts/view-figures.sh.
#
#   scripts/figures.sh                          # remake the committed pictures in docs/images
#   OUT=/tmp/f SMALL=1 scripts/figures.sh       # CI: the same commands, small, elsewhere
#
# Environment (defaults in brackets):
#   OUT    folder the pictures are written to [docs/images]
#   SMALL  1: frames of 160x120 and a short fly-through, for CI [unset: as captioned]
#   BIN    the surfcache binary [built with cargo build --release -p surfcache-cli]
#
# The debugger picture of the synthetic fly-through is cheap: it is made at
# full size in either mode, and with SMALL=1 compared with the committed one,
# so that it cannot drift from what `surfcache replay --debugger` draws. The
# blending picture (crates/surfcache-texels/tests/images/blend/golden.png) is
# the golden image the texels tests compare against; it is remade by
# `SURFCACHE_BLESS=1 cargo test -p surfcache-texels --test golden`.
set -euo pipefail

source "$(dirname "$0")/figures-common.sh"
if [[ ${SMALL:-} == 1 ]]; then
  size=160x120 frames=61 at=60
else
  size=640x480 frames=600 at=360
fi

# The page debugger after the synthetic fly-through in 2 MiB.
"$BIN" synth --out "$work/synth.csv" 2>/dev/null
"$BIN" replay "$work/synth.csv" --cache-mb 2 --debugger "$OUT/debugger-synth-2mb.png" >/dev/null
if [[ ${SMALL:-} == 1 ]] && ! cmp -s "$OUT/debugger-synth-2mb.png" "$here/docs/images/debugger-synth-2mb.png"; then
  echo "docs/images/debugger-synth-2mb.png is not what its command draws: run scripts/figures.sh" >&2
  exit 1
fi

# Frame 360 of `surfcache run` and its debugger picture at the end, with
# run's defaults (the cache sized from the frame, the build budget auto).
"$BIN" run --frames "$frames" --size "$size" --every "$at" --out "$work/run" >/dev/null
cp "$work/run/frames/$(printf %04d "$at").png" "$OUT/run-builtin-frame.png"
cp "$work/run/debugger.png" "$OUT/run-builtin-debugger.png"

# The first frame of `surfcache run oa_dm1` (needs the OpenArena packages).
"$BIN" run oa_dm1 --frames 1 --size "$size" --every 1 --out "$work/oa_dm1" >/dev/null
cp "$work/oa_dm1/frames/0000.png" "$OUT/run-oa_dm1-frame.png"

# Frame 150 of `surfcache run oa_dm1` with the light the camera carries
# (--dlight), at run's defaults otherwise (the maps' animations on).
"$BIN" run oa_dm1 --frames 151 --size "$size" --every 150 --dlight 255,220,180,300 \
  --out "$work/oa_dm1-light" >/dev/null
cp "$work/oa_dm1-light/frames/0150.png" "$OUT/run-oa_dm1-light.png"

check_pngs debugger-synth-2mb run-builtin-frame run-builtin-debugger run-oa_dm1-frame run-oa_dm1-light

# The viewer's three screenshots, with the same folder, size and binary.
OUT="$OUT" BIN="$BIN" SMALL="${SMALL:-}" "$here/scripts/view-figures.sh"
echo "wrote the README's pictures to $OUT" >&2
