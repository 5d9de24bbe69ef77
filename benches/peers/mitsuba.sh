#!/usr/bin/env bash
# Mitsuba 3 as a peer, measured on lightprop's own scenes: time and FLIP at an spp ladder.
#
#   benches/peers/mitsuba.sh -o OUT [--size 256x256] [--ladder "1 2 4 8 16 32 64"]
#       [--ref-spp 1024] [--repeats 1] [--single] [--variant scalar_rgb] [--venv DIR]
#       [--lightprop BIN] [--force] [SCENE ...]
#
# SCENE is a .ron file or a name under scenes/ (default: clouds_backlit smoke mixed_default
# fig10_mushrooms fig14_airplane). For each scene it:
#   1. exports it with `lightprop export mitsuba` into OUT/NAME/export,
#   2. renders a converged image at --ref-spp (its own seed) into OUT/NAME/ref.exr,
#   3. renders each spp of the ladder as a whole process (python start, scene load, render,
#      EXR write) timed by the wall clock, median of --repeats,
#   4. scores each against the converged image with `lightprop compare` (FLIP, aces tonemap),
# and writes OUT/mitsuba.csv: scene,spp,seconds,flip,render_seconds (render_seconds is
# mi.render alone). Mitsuba 3 goes into a venv (default target/peers/mitsuba-venv) with pip;
# the scalar_rgb variant needs no LLVM. Images are rgb + (1 - alpha) * background, the image
# lightprop shows (benches/peers/mitsuba_render.py).
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
out=""
size="256x256"
ladder="1 2 4 8 16 32 64"
ref_spp=1024
repeats=1
single=""
variant="scalar_rgb"
venv="$root/target/peers/mitsuba-venv"
bin="$root/target/release/lightprop"
force=0
scenes=()

die() { echo "error: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    -o|--output) out=${2:?-o needs a folder}; shift 2 ;;
    --size) size=${2:?--size needs WxH}; shift 2 ;;
    --ladder) ladder=${2:?--ladder needs a list of spp}; shift 2 ;;
    --ref-spp) ref_spp=${2:?--ref-spp needs a number}; shift 2 ;;
    --repeats) repeats=${2:?--repeats needs a number}; shift 2 ;;
    --single) single="--single"; shift ;;
    --variant) variant=${2:?--variant needs a name}; shift 2 ;;
    --venv) venv=${2:?--venv needs a folder}; shift 2 ;;
    --lightprop) bin=${2:?--lightprop needs a path}; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option $1 (see --help)" ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[ -n "$out" ] || die "give the output folder: -o OUT"
[[ "$size" =~ ^[0-9]+x[0-9]+$ ]] || die "--size $size: expected WxH, e.g. 256x256"
for n in $ladder $ref_spp $repeats; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || die "$n: spp and repeat counts must be positive integers"
done
[ ${#scenes[@]} -gt 0 ] || scenes=(clouds_backlit smoke mixed_default fig10_mushrooms fig14_airplane)
csv="$out/mitsuba.csv"
if [ -e "$csv" ] && [ "$force" != 1 ]; then
  die "$csv exists; pass --force to measure again"
fi

# Mitsuba 3 in a venv.
. "$root/benches/peers/mitsuba_venv.sh"
mitsuba_venv "$venv"
"$py" -c "import mitsuba as mi; mi.set_variant('$variant')" \
  || die "Mitsuba has no variant $variant (see: $py -c 'import mitsuba; print(mitsuba.variants())')"
mitsuba_version=$("$py" -c "import mitsuba; print(mitsuba.__version__)")

if [ ! -x "$bin" ]; then
  echo "building $bin" >&2
  (cd "$root" && cargo build --release --bin lightprop) || die "cargo build failed"
fi

render() { # render DIR SPP SEED OUT.exr -> prints "wall render" seconds
  local t0 t1 line
  t0=$(date +%s.%N)
  line=$("$py" "$root/benches/peers/mitsuba_render.py" "$1" --spp "$2" --seed "$3" \
    --size "$size" --variant "$variant" -o "$4") || die "Mitsuba failed on $1 at $2 spp"
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" -v l="$line" 'BEGIN { split(l, f, " "); printf "%.3f %s\n", b - a, f[4] }'
}

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

mkdir -p "$out"
echo "scene,spp,seconds,flip,render_seconds" > "$csv"
{
  echo "mitsuba $mitsuba_version ($variant), $size, ladder: $ladder, reference: $ref_spp spp, repeats: $repeats ${single:+(--single: max_depth 2)}"
  echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
} > "$out/setup.txt"
cat "$out/setup.txt" >&2

for s in "${scenes[@]}"; do
  if [ -f "$s" ]; then file=$s; else file="$root/scenes/$s.ron"; fi
  [ -f "$file" ] || die "$s: no such scene file (nor $root/scenes/$s.ron)"
  name=$(basename "$file" .ron)
  dir="$out/$name"
  mkdir -p "$dir"
  "$bin" export mitsuba "$file" -o "$dir/export" --size "$size" --spp "$ref_spp" $single --force \
    > "$dir/export.txt" || die "lightprop export mitsuba $file failed"
  read -r ref_wall ref_render < <(render "$dir/export" "$ref_spp" 1000003 "$dir/ref.exr")
  echo "$name: reference $ref_spp spp in $ref_wall s" >&2
  echo "$name,$ref_spp,$ref_wall,0,$ref_render" > "$dir/reference.csv"
  for spp in $ladder; do
    walls=""; renders=""
    for r in $(seq 1 "$repeats"); do
      read -r wall rend < <(render "$dir/export" "$spp" "$r" "$dir/spp_$spp.exr")
      walls+="$wall"$'\n'; renders+="$rend"$'\n'
    done
    wall=$(printf '%s' "$walls" | median)
    rend=$(printf '%s' "$renders" | median)
    flip=$("$bin" compare "$dir/spp_$spp.exr" "$dir/ref.exr" | awk '/^FLIP:/ { print $2 }')
    [ -n "$flip" ] || die "lightprop compare gave no FLIP for $dir/spp_$spp.exr"
    echo "$name,$spp,$wall,$flip,$rend" >> "$csv"
    printf '%-18s %5s spp  %8.3f s  FLIP %s\n' "$name" "$spp" "$wall" "$flip" >&2
  done
done
echo "wrote $csv" >&2
