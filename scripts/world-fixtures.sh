#!/usr/bin/env bash
# Writes one OpenArena map as other games on the engine ship theirs, each
# layout a base folder of its own (the map in NAME.pk3dir, its light maps
# as maps/NAME/lm_NNNN.tga beside it, its images and shader scripts as
# loose files): external light maps, external + deluxe (told by the
# pattern, and by the worldspawn key), 512x512 light maps, light maps
# missing, one spawn point, none. The tests make the same folders at test
# time (crates/surfcache-world/tests/other_layouts.rs,
# crates/surfcache-cli/tests/other_layouts.rs); this is for trying them by
# hand:
#
#   scripts/world-fixtures.sh OUT [MAP]
#   surfcache run oa_dm1 --base OUT/deluxe
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/world-fixtures.sh OUT [MAP]}
map=${2:-oa_dm1}
base=${SURFCACHE_BASE:-/usr/share/games/openarena/baseoa}
cargo build --release --quiet -p surfcache-world --example rewrite_map
bin=target/release/examples/rewrite_map
for layout in external deluxe deluxe-key 512 missing; do
  "$bin" "$base" "$map" "$out/$layout" "$layout"
done
"$bin" "$base" "$map" "$out/one-spawn" external one
"$bin" "$base" "$map" "$out/no-spawn" external none
