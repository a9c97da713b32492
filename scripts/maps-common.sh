# What scripts/preparation.sh, density.sh, evaluate.sh and frame_fit.sh
# share (sourced, not run): the repository's folder, the base folder, the
# binary, the list of maps and the head of OUT/meta.txt.
#
# Sets: here (the repository), BASE, BIN, MAPS. Environment: BASE
# [/usr/share/games/openarena/baseoa], BIN [built into $CARGO_TARGET_DIR or
# /tmp/target-eval, unless BIN_PREBUILT is set], MAPS [every .bsp in
# pak1-maps.pk3]. OUT must be set (and is created).

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BASE=${BASE:-/usr/share/games/openarena/baseoa}
target=${CARGO_TARGET_DIR:-/tmp/target-eval}
BIN=${BIN:-$target/release/surfcache}
if [[ -z ${BIN_PREBUILT:-} ]]; then
  (cd "$here" && CARGO_TARGET_DIR=$target cargo build --release -q -p surfcache-cli)
fi
if [[ -z ${MAPS:-} ]]; then
  MAPS=$(unzip -Z1 "$BASE/pak1-maps.pk3" | sed -n 's#^maps/\([^/]*\)\.bsp$#\1#p' | sort)
fi
mkdir -p "$OUT"

# Writes the head of OUT/meta.txt (commit, date, machine, load), then any
# KEY=VALUE lines given.
write_meta() {
  {
    echo "commit=$(git -C "$here" rev-parse --short HEAD)"
    if (($#)); then printf '%s\n' "$@"; fi
    echo "date=$(date -u +%FT%TZ)"
    echo "machine=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
    echo "load_at_start=$(cut -d' ' -f1-3 /proc/loadavg)"
  } > "$OUT/meta.txt"
}
