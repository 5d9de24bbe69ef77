#!/bin/bash
# One shard of a lightprop ablation sweep per Slurm array task.
#
#   sbatch --array=0-7 tools/slurm/sweep.sbatch sweeps/small.ron results/small
#   # when every task is done:
#   lightprop sweep merge results/small -o results/small/merged
#   lightprop sweep report results/small/merged
#
# Task i of N runs the sweep's rows whose index is i mod N (`--shard env` reads
# SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT) and writes
# OUT/shard-<i>-of-<N>/results.{json,csv}. The array must be contiguous (0-7, not 0-7:2).
# A task that is requeued or rerun resumes: rows already in its folder are skipped.
#
# Environment:
#   LIGHTPROP             the binary (default: lightprop on PATH)
#   LIGHTPROP_CACHE       reference cache shared by the tasks (default OUT/reference-cache);
#                         put it on a filesystem every node sees so the truth renders once
#   LIGHTPROP_SWEEP_ARGS  more arguments for `lightprop sweep`, e.g. "--repeats 9 --adapter gpu"
#SBATCH --job-name=lightprop-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=lightprop-sweep-%A_%a.out
set -euo pipefail
SWEEP=${1:?usage: sbatch --array=0-N tools/slurm/sweep.sbatch SWEEP.ron OUT_DIR}
OUT=${2:?usage: sbatch --array=0-N tools/slurm/sweep.sbatch SWEEP.ron OUT_DIR}
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    echo "sweep.sbatch: not an array task; submit with sbatch --array=0-<N-1>" >&2
    exit 2
fi
export LIGHTPROP_CACHE=${LIGHTPROP_CACHE:-$OUT/reference-cache}
mkdir -p "$OUT"
# shellcheck disable=SC2086 # LIGHTPROP_SWEEP_ARGS is a list of words
exec "${LIGHTPROP:-lightprop}" sweep "$SWEEP" -o "$OUT" --shard env ${LIGHTPROP_SWEEP_ARGS:-}
