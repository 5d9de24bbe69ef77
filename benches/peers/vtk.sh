#!/usr/bin/env bash
# VTK as a peer: whole-frame time of VTK's volumetric-scattering ray caster against lightprop's
# hard-shadow pipeline, on the same 128^3 cloud (benches/peers/vtk_cloud.ron), at one size.
#
#   benches/peers/vtk.sh [--size 512] [--frames 5] [--runs 3] [--venv DIR] [--lightprop BIN]
#
# VTK 9.x goes into a venv (default target/peers/vtk-venv) with pip and renders offscreen
# through EGL (VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow; Mesa's llvmpipe here). The
# cloud is exported with `lightprop export mitsuba` and VTK reads its sigma_t grid. Each run
# renders both, interleaved, and prints each one's warm median frame; the summary line gives
# the medians over the runs and their ratio. What each models differs (VTK: self-shadowing
# only, its own shading; lightprop: hard shadows, single scattering), so this is a time
# comparison at equal sampling (one sample per voxel), not at equal error.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
size=512
frames=5
runs=3
venv="$root/target/peers/vtk-venv"
bin="$root/target/release/lightprop"
die() { echo "error: $*" >&2; exit 1; }
while [ $# -gt 0 ]; do
  case "$1" in
    --size) size=${2:?--size needs a number}; shift 2 ;;
    --frames) frames=${2:?--frames needs a number}; shift 2 ;;
    --runs) runs=${2:?--runs needs a number}; shift 2 ;;
    --venv) venv=${2:?--venv needs a folder}; shift 2 ;;
    --lightprop) bin=${2:?--lightprop needs a binary}; shift 2 ;;
    *) die "unknown argument $1 (see the header of $0)" ;;
  esac
done
[ -x "$bin" ] || die "$bin is missing: cargo build --release --locked"
py="$venv/bin/python"
if ! "$py" -c "import vtk, numpy" 2>/dev/null; then
  echo "installing VTK into $venv (pip install vtk numpy)" >&2
  python3 -m venv "$venv" || die "python3 -m venv $venv failed"
  "$venv/bin/pip" install --quiet vtk numpy || die "pip could not install vtk into $venv"
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
scene="$root/benches/peers/vtk_cloud.ron"
"$bin" export mitsuba "$scene" -o "$work/export" --force > /dev/null
export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow
vtk_ms=()
lp_ms=()
for run in $(seq "$runs"); do
  v=$("$py" "$root/benches/peers/vtk_render.py" "$work/export/volumes/medium_0_sigma_t.vol" \
      "$size" "$frames" "$work/vtk.png")
  echo "run $run, VTK $("$py" -c "import vtk; print(vtk.vtkVersion.GetVTKVersion())"): $v"
  vtk_ms+=("$(echo "$v" | sed -n 's/.*warm median \([0-9.]*\) ms.*/\1/p')")
  l=$("$bin" render "$scene" --size "${size}x${size}" --frames $((frames + 1)) \
      -o "$work/lightprop.png" --force | grep -E "adapter|warm median")
  echo "run $run, lightprop: $(echo "$l" | tr '\n' ';')"
  lp_ms+=("$(echo "$l" | sed -n 's/.*warm median \([0-9.]*\) ms.*/\1/p')")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
mv=$(median "${vtk_ms[@]}")
ml=$(median "${lp_ms[@]}")
echo "summary: ${size}x${size}, 128^3: VTK median ${mv} ms, lightprop median ${ml} ms, VTK / lightprop $(awk -v a="$mv" -v b="$ml" 'BEGIN {printf "%.2f", a / b}')"
