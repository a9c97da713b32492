#!/usr/bin/env bash
# Every picture of README.md, made by the command its caption names.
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

here=$(cd "$(dirname "$0")/.." && pwd)
OUT=${OUT:-$here/docs/images}
if [[ -z ${BIN:-} ]]; then
  (cd "$here" && cargo build --release -q -p surfcache-cli)
  BIN=${CARGO_TARGET_DIR:-$here/target}/release/surfcache
fi
if [[ ${SMALL:-} == 1 ]]; then
  size=160x120 frames=61 at=60
else
  size=640x480 frames=600 at=360
fi
mkdir -p "$OUT"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The page debugger after the synthetic fly-through in 2 MiB.
"$BIN" synth --out "$work/synth.csv" 2>/dev/null
"$BIN" replay "$work/synth.csv" --cache-mb 2 --debugger "$OUT/debugger-synth-2mb.png" >/dev/null
if [[ ${SMALL:-} == 1 ]] && ! cmp -s "$OUT/debugger-synth-2mb.png" "$here/docs/images/debugger-synth-2mb.png"; then
  echo "docs/images/debugger-synth-2mb.png is not what its command draws: run scripts/figures.sh" >&2
  exit 1
fi

# Frame 360 of `surfcache run` and its debugger picture at the end, on the
# 2 MiB cache of the caption.
"$BIN" run --cache-mb 2 --frames "$frames" --size "$size" --every "$at" --out "$work/run" >/dev/null
cp "$work/run/frames/$(printf %04d "$at").png" "$OUT/run-builtin-frame.png"
cp "$work/run/debugger.png" "$OUT/run-builtin-debugger.png"

# The first frame of `surfcache run oa_dm1` (needs the OpenArena packages).
"$BIN" run oa_dm1 --frames 1 --size "$size" --every 1 --out "$work/oa_dm1" >/dev/null
cp "$work/oa_dm1/frames/0000.png" "$OUT/run-oa_dm1-frame.png"

for f in debugger-synth-2mb run-builtin-frame run-builtin-debugger run-oa_dm1-frame; do
  head -c 8 "$OUT/$f.png" | cmp -s - <(printf '\x89PNG\r\n\x1a\n') || { echo "$OUT/$f.png is not a PNG" >&2; exit 1; }
done
echo "wrote the README's pictures to $OUT" >&2
