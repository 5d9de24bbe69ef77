#!/usr/bin/env bash
# lightprop on a GPU: one short command that checks the GPU's images against lavapipe's and
# measures frame times, per-node GPU times and the error against the path tracer.
#
#   benches/device/run.sh prepare [-o DIR] [--sizes "512 1024"] [--ref-spp 256] [--force]
#       On a machine with lavapipe (this project's CI machines): builds the release binary,
#       renders every case on lavapipe and with the path tracer (reference) at each size,
#       and copies the binary, scenes and pipelines into DIR (default target/device), so the
#       GPU machine needs no toolchain and no network: carry DIR to it.
#   benches/device/run.sh run [-i DIR] [-o OUT] [--frames 20] [--adapter gpu] [--ladder "1 4 16"]
#       On the GPU machine: renders every case on the GPU (--adapter gpu) at each size,
#       warm median of --frames frames; checks each image against lavapipe's (FLIP <= 0.01);
#       scores it against the reference; times the path tracer at the spp --ladder at the
#       first size (on the machine's CPUs) for the equal-error ratio; runs the criterion
#       pass benches when cargo is there. Writes OUT (default $OUT, else target/device-out):
#       device.csv, device.md (the table, with the adapter's name), and each render's summary.
#       Exits non-zero when an image differs from lavapipe's by more than FLIP 0.01.
#
# The cases: the default mixed scene (hard shadows), the back-lit clouds (hard, and forward
# and back multiple scattering), the mushrooms under an area light (soft shadows), and a
# Bonsai-class volume (benches/device/bonsai_class.ron: a 256^3 grid, about 300 slices at
# 512^2), the paper's frame for which the target is <= 2 ms hard, <= 4 ms soft or multiple
# on an H100-class card.
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
die() { echo "benches/device/run.sh: $*" >&2; exit 1; }

# name scene pipeline
cases=(
  "mixed_default scenes/mixed_default.ron pipelines/mixed_hard.ron"
  "clouds_hard scenes/clouds_backlit.ron pipelines/volume_hard.ron"
  "clouds_multiple scenes/clouds_backlit.ron pipelines/volume_multiple.ron"
  "mushrooms_soft scenes/fig19_mushrooms_soft.ron pipelines/mixed_soft.ron"
  "bonsai_class benches/device/bonsai_class.ron pipelines/volume_hard.ron"
)
# The path tracer's mode for each case's truth: full transport for multiple scattering.
mode_of() { case "$1" in *multiple*) echo multiple ;; *) echo single ;; esac; }

cmd=${1:-}
[ -n "$cmd" ] || die "usage: run.sh prepare|run [options] (see the comment at its top)"
shift
dir="$root/target/device"
out="${OUT:-$root/target/device-out}"
sizes="512 1024"
ref_spp=256
frames=20
adapter=gpu
ladder="1 2 4 8 16 32"
force=""
while [ $# -gt 0 ]; do
  case "$1" in
    -o) [ "$cmd" = prepare ] && dir="$2" || out="$2"; shift 2 ;;
    -i) dir="$2"; shift 2 ;;
    --sizes) sizes="$2"; shift 2 ;;
    --ref-spp) ref_spp="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --adapter) adapter="$2"; shift 2 ;;
    --ladder) ladder="$2"; shift 2 ;;
    --force) force="--force"; shift ;;
    *) die "unknown option $1" ;;
  esac
done

flip_of() { "$1" compare "$2" "$3" | awk '/^FLIP:/ { print $2 }'; }
# The warm median frame time (ms) of a render summary.
frame_ms() { awk '/^  frames / { for (i = 1; i <= NF; i++) if ($i == "median") { print $(i + 1); exit } }' "$1"; }

case "$cmd" in
prepare)
  if [ -e "$dir/manifest.txt" ] && [ -z "$force" ]; then
    die "$dir exists (its manifest.txt); give --force to render it again"
  fi
  (cd "$root" && cargo build --release --locked --bin lightprop)
  mkdir -p "$dir/images"
  bin="$root/target/release/lightprop"
  cp "$bin" "$dir/lightprop"
  rm -rf "$dir/tree" && mkdir -p "$dir/tree/benches/device"
  cp -r "$root/scenes" "$root/pipelines" "$root/assets" "$dir/tree/" 2>/dev/null || cp -r "$root/scenes" "$root/pipelines" "$dir/tree/"
  cp "$root/benches/device/bonsai_class.ron" "$dir/tree/benches/device/"
  {
    echo "commit $(git -C "$root" rev-parse --short HEAD)"
    echo "adapter $("$bin" render --size 16x16 -o "$dir/probe.png" --force 2>&1 | awk '/^  adapter/ { $1 = ""; print substr($0, 2) }')"
    echo "sizes $sizes"
    echo "ref_spp $ref_spp"
  } > "$dir/manifest.txt.partial"
  for c in "${cases[@]}"; do
    read -r name scene pipeline <<< "$c"
    for s in $sizes; do
      echo "lavapipe: $name at ${s}^2" >&2
      (cd "$root" && "$bin" render "$scene" --pipeline "$pipeline" --size "${s}x${s}" --adapter cpu \
        -o "$dir/images/${name}_${s}_lavapipe.exr" --force > "$dir/images/${name}_${s}_lavapipe.txt" 2>&1)
      echo "reference: $name at ${s}^2, $ref_spp spp" >&2
      (cd "$root" && "$bin" reference "$scene" --mode "$(mode_of "$name")" --spp "$ref_spp" \
        --size "${s}x${s}" -o "$dir/images/${name}_${s}_reference.exr" --force > /dev/null 2>&1)
    done
  done
  mv "$dir/manifest.txt.partial" "$dir/manifest.txt"
  echo "prepared $dir ($(du -sh "$dir" | cut -f1)); carry it to the GPU machine and run: benches/device/run.sh run -i $dir" >&2
  ;;
run)
  [ -e "$dir/manifest.txt" ] || die "$dir/manifest.txt is missing: run 'benches/device/run.sh prepare' on a lavapipe machine first"
  bin="$dir/lightprop"
  [ -x "$bin" ] || bin="$root/target/release/lightprop"
  [ -x "$bin" ] || die "no lightprop binary in $dir or target/release"
  prepared_sizes=$(awk '/^sizes / { $1 = ""; print substr($0, 2) }' "$dir/manifest.txt")
  mkdir -p "$out/renders"
  csv="$out/device.csv"
  echo "case,size,adapter,slices,frame_ms,first_ms,flip_vs_lavapipe,flip_vs_reference,lavapipe_frame_ms,process_s" > "$csv"
  failed=0
  device_name=""
  for c in "${cases[@]}"; do
    read -r name scene pipeline <<< "$c"
    for s in $prepared_sizes; do
      log="$out/renders/${name}_${s}.txt"
      img="$out/renders/${name}_${s}.exr"
      (cd "$dir/tree" && "$bin" render "$scene" --pipeline "$pipeline" --size "${s}x${s}" \
        --adapter "$adapter" --frames "$frames" -o "$img" --force > "$log" 2>&1) \
        || { echo "render failed: $name at ${s}^2 (see $log)" >&2; failed=1; continue; }
      # The adapter's name, with its commas made semicolons for the CSV.
      device_name=$(awk '/^  adapter/ { $1 = ""; print substr($0, 2); exit }' "$log" | tr ',' ';')
      slices=$(awk '/^  slices/ { print $2; exit }' "$log")
      ms=$(frame_ms "$log")
      first=$(awk '/^  frames / { for (i = 1; i <= NF; i++) if ($i == "first") { print $(i + 1); exit } }' "$log")
      lava="$dir/images/${name}_${s}_lavapipe.exr"
      fl=$(flip_of "$bin" "$img" "$lava")
      fr=$(flip_of "$bin" "$img" "$dir/images/${name}_${s}_reference.exr")
      lms=$(awk '/^frame / { print $2; exit }' "$dir/images/${name}_${s}_lavapipe.txt")
      # The whole process, as the path tracer is timed: start, scene, one frame, the file.
      t0=$(date +%s.%N)
      (cd "$dir/tree" && "$bin" render "$scene" --pipeline "$pipeline" --size "${s}x${s}" \
        --adapter "$adapter" -o "$out/renders/${name}_${s}_once.exr" --force > /dev/null 2>&1) || true
      t1=$(date +%s.%N)
      wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')
      echo "$name,$s,$device_name,$slices,$ms,$first,$fl,$fr,$lms,$wall" >> "$csv"
      printf '%-16s %5s^2  %8s ms (first %s)  FLIP vs lavapipe %s  vs reference %s\n' \
        "$name" "$s" "$ms" "$first" "$fl" "$fr" >&2
      if awk -v f="$fl" 'BEGIN { exit !(f > 0.01) }'; then
        echo "  $name at ${s}^2: the GPU image differs from lavapipe's by FLIP $fl > 0.01" >&2
        failed=1
      fi
    done
  done
  # Equal error against the path tracer, at the first size, on this machine's CPUs.
  s=${prepared_sizes%% *}
  eq="$out/equal_error.csv"
  echo "case,size,spp,reference_seconds,flip" > "$eq"
  for c in "${cases[@]}"; do
    read -r name scene pipeline <<< "$c"
    for spp in $ladder; do
      t0=$(date +%s.%N)
      (cd "$dir/tree" && "$bin" reference "$scene" --mode "$(mode_of "$name")" --spp "$spp" \
        --seed 1 --size "${s}x${s}" -o "$out/renders/${name}_${s}_ref${spp}.exr" --force > /dev/null 2>&1) || continue
      t1=$(date +%s.%N)
      f=$(flip_of "$bin" "$out/renders/${name}_${s}_ref${spp}.exr" "$dir/images/${name}_${s}_reference.exr")
      echo "$name,$s,$spp,$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }'),$f" >> "$eq"
    done
  done
  if [ -z "${NO_BENCHES:-}" ] && command -v cargo > /dev/null && [ -e "$root/Cargo.toml" ]; then
    # The pass crates' criterion benches (they pick the GPU as `--adapter auto` does);
    # `cargo xtask benchmarks` writes their medians, with the adapter, to docs/benchmarks.md.
    if (cd "$root" && cargo xtask benchmarks > "$out/pass_benches.txt" 2>&1); then
      cp "$root/docs/benchmarks.md" "$out/benchmarks.md"
    else
      echo "the pass benches failed (see $out/pass_benches.txt)" >&2
    fi
  else
    echo "no cargo here: the pass benches were left out (per-node GPU times are in each render's summary)" > "$out/pass_benches.txt"
  fi
  {
    echo "# lightprop on $device_name"
    echo
    echo "Prepared at $(awk '/^commit / { print $2 }' "$dir/manifest.txt") on $(awk '/^adapter / { $1 = ""; print substr($0, 2) }' "$dir/manifest.txt");"
    echo "$frames frames per render, the warm median. FLIP against lavapipe must be <= 0.01."
    echo
    echo "| case | size | slices | frame ms | lavapipe ms (one cold frame) | FLIP vs lavapipe | FLIP vs reference |"
    echo "|---|---|---|---|---|---|---|"
    tail -n +2 "$csv" | awk -F, '{ printf "| %s | %s^2 | %s | %s | %s | %s | %s |\n", $1, $2, $4, $5, $9, $7, $8 }'
    echo
    echo "Equal error at ${s}^2, whole process on both sides (start, scene, one frame, the file):"
    echo "the path tracer on this machine's CPUs at the fewest spp of the ladder whose FLIP against"
    echo "the converged reference is at most the slicer's."
    echo
    echo "| case | slicer s | slicer FLIP | reference spp | reference s | ratio |"
    echo "|---|---|---|---|---|---|"
    tail -n +2 "$csv" | awk -F, -v s="$s" '$2 == s { print $1, $10, $8 }' | while read -r name wall fr; do
      awk -F, -v n="$name" -v fr="$fr" -v w="$wall" '$1 == n && $5 <= fr && !done {
          printf "| %s | %s | %s | %s | %s | %.1fx |\n", n, w, fr, $3, $4, $4 / w; done = 1 }
        END { if (!done) printf "| %s | %s | %s | > ladder | - | - |\n", n, w, fr }' "$eq"
    done
  } > "$out/device.md"
  cat "$out/device.md"
  exit $failed
  ;;
*) die "unknown command $cmd (prepare or run)" ;;
esac
