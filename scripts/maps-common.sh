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

# The source the outputs are made from: the commit, and where tracked
# files differ from it, a hash of the difference (`COMMIT+dirty-HASH`).
source_id() {
  local id
  id=$(git -C "$here" rev-parse --short HEAD)
  if ! git -C "$here" diff --quiet HEAD --; then
    id="$id+dirty-$(git -C "$here" diff HEAD -- | sha1sum | cut -c1-8)"
  fi
  echo "$id"
}

# Writes the head of OUT/meta.txt (commit, source, date, machine, load),
# then any KEY=VALUE lines given. The scripts resume: an output already in
# OUT is kept. So where OUT already holds outputs (files beside meta.txt)
# made from another source or with other KEY=VALUE settings, this refuses
# (exit 1) rather than let one table mix them under one label.
write_meta() {
  local src old line
  src=$(source_id)
  if [[ -f $OUT/meta.txt ]] && [[ -n $(find "$OUT" -mindepth 1 -type f ! -name meta.txt -print -quit) ]]; then
    old=$(sed -n 's/^source=//p' "$OUT/meta.txt")
    [[ -n $old ]] || old=$(sed -n 's/^commit=//p' "$OUT/meta.txt")
    if [[ $old != "$src" ]]; then
      echo "$OUT holds outputs of $old, and this is $src: resuming would mix them; use another OUT, or empty it" >&2
      exit 1
    fi
    for line in "$@"; do
      if ! grep -qxF -- "$line" "$OUT/meta.txt"; then
        echo "$OUT holds outputs made without $line: resuming would mix them; use another OUT, or empty it" >&2
        exit 1
      fi
    done
  fi
  {
    echo "commit=$(git -C "$here" rev-parse --short HEAD)"
    echo "source=$src"
    if (($#)); then printf '%s\n' "$@"; fi
    echo "date=$(date -u +%FT%TZ)"
    echo "machine=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
    echo "load_at_start=$(cut -d' ' -f1-3 /proc/loadavg)"
  } > "$OUT/meta.txt"
}
