#!/usr/bin/env bash
# lightprop's reference path tracer against Mitsuba 3, full transport, on drawn scenes.
#
#   benches/peers/crosscheck.sh -o OUT [--size 64x64] [--spp 1024] [--seed 1] [--count 48]
#       [--variant scalar_rgb] [--venv DIR] [--lightprop BIN] [--force] [SCENE.ron ...]
#
# Without scenes it draws the generalization suite's scenes (`lightprop accuracy
# --write-scenes`, seed and count as given; 48 of seed 1 is the full draw). Each scene is
# exported with `lightprop export mitsuba`, rendered by Mitsuba at two seeds and by
# `lightprop reference --mode multiple`, and compared: mean luminance ratio, 8x8 block error
# and FLIP, each beside Mitsuba's own seed-to-seed value (benches/peers/crosscheck.py).
# Writes OUT/crosscheck.csv and OUT/crosscheck.md; exits 1 when a scene differs by more than
# twice Mitsuba's noise (plus 1% for the mean). The noise is one pair of seeds, so at low spp
# (under a few hundred) it can be understated and a scene differ by chance: use 1024.
# Mitsuba 3 and numpy go into a venv (default target/peers/mitsuba-venv) with pip.
# docs/peers.md has the committed run.
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
venv="$root/target/peers/mitsuba-venv"
bin="$root/target/release/lightprop"
args=()

die() { echo "error: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --venv) venv=${2:?--venv needs a folder}; shift 2 ;;
    --lightprop) bin=${2:?--lightprop needs a path}; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) args+=("$1"); shift ;;
  esac
done

# Mitsuba 3 in a venv.
. "$root/benches/peers/mitsuba_venv.sh"
mitsuba_venv "$venv"
if [ ! -x "$bin" ]; then
  echo "building $bin" >&2
  (cd "$root" && cargo build --release --locked --bin lightprop) || die "cargo build failed"
fi
exec "$py" "$root/benches/peers/crosscheck.py" --lightprop "$bin" "${args[@]}"
