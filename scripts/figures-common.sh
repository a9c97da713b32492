# What scripts/figures.sh and scripts/view-figures.sh share (sourced, not
# run): the repository's folder, the output folder, the binary, a scratch
# folder removed on exit, and the check that a picture is a PNG.
#
# Sets: here (the repository), OUT (created), BIN, work (a scratch folder).
# Environment: OUT [docs/images], BIN [built with cargo build --release -p
# surfcache-cli]; SMALL is read by the scripts themselves.

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${OUT:-$here/docs/images}
if [[ -z ${BIN:-} ]]; then
  (cd "$here" && cargo build --release -q -p surfcache-cli)
  BIN=${CARGO_TARGET_DIR:-$here/target}/release/surfcache
fi
mkdir -p "$OUT"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Fails unless every NAME has become a PNG in $OUT (NAME.png).
check_pngs() {
  local f
  for f in "$@"; do
    head -c 8 "$OUT/$f.png" | cmp -s - <(printf '\x89PNG\r\n\x1a\n') || { echo "$OUT/$f.png is not a PNG" >&2; exit 1; }
  done
}
