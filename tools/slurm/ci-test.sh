#!/bin/bash
# CI test of the Slurm path: a one-node Slurm cluster on localhost (munged, slurmctld, slurmd
# started directly, no systemd), a 4-task job array running tools/slurm/ci-sweep.ron through
# tools/slurm/sweep.sbatch, then `lightprop sweep merge`, and `lightprop sweep diff` against a
# one-process run of the same sweep: the rows must agree (timing columns aside).
#
#   bash tools/slurm/ci-test.sh        # from the repository root, as root
#
# Installs slurm-wlm and munge from Debian when they are missing. Builds the release binary
# (or uses $LIGHTPROP). Everything it starts it stops on exit. Prints `1 passed, 0 failed` on
# success.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT"
START=$(date +%s)
say() { echo "slurm-ci [$(( $(date +%s) - START ))s] $*"; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

if [ -z "${LIGHTPROP:-}" ]; then
    say "building lightprop"
    cargo build --release -q --bin lightprop
    LIGHTPROP=$ROOT/target/release/lightprop
fi
export LIGHTPROP

WORK=$(mktemp -d /tmp/lightprop-slurm-ci.XXXXXX)
chmod 755 "$WORK"
cleanup() {
    local rc=$?
    local daemons=()
    for f in "$WORK"/slurmd.pid "$WORK"/slurmctld.pid "$WORK"/munged.pid; do
        [ -f "$f" ] && daemons+=("$(cat "$f")")
    done
    for p in "${daemons[@]}"; do kill "$p" 2>/dev/null || true; done
    # Wait for them to exit (they write state files on the way out) before the folder goes.
    for _ in $(seq 40); do
        local alive=0
        for p in "${daemons[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
        [ $alive -eq 0 ] && break
        sleep 0.25
    done
    if [ $rc -ne 0 ]; then
        for log in "$WORK"/*.log "$WORK"/out/*.out; do
            [ -f "$log" ] && { echo "---- $log"; tail -n 40 "$log"; }
        done
        echo "0 passed, 1 failed"
    fi
    rm -rf "$WORK"
    exit $rc
}
trap cleanup EXIT

# munge: a fresh key and a daemon of our own, on its own socket.
say "starting munged"
mkdir -p "$WORK/munge-etc" "$WORK/munge-run" "$WORK/munge-log"
dd if=/dev/urandom of="$WORK/munge-etc/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$WORK/munge-etc" "$WORK/munge-run" "$WORK/munge-log"
chmod 700 "$WORK/munge-etc" "$WORK/munge-log"
chmod 755 "$WORK/munge-run"
chmod 400 "$WORK/munge-etc/munge.key"
SOCKET=$WORK/munge-run/munge.socket
runuser -u munge -- munged --key-file="$WORK/munge-etc/munge.key" --socket="$SOCKET" \
    --pid-file="$WORK/munge-run/munged.pid" --log-file="$WORK/munge-log/munged.log" \
    --seed-file="$WORK/munge-log/munged.seed"
cp "$WORK/munge-run/munged.pid" "$WORK/munged.pid"

# slurm.conf for this node: its real hostname, CPUs and memory, as slurmd -C reports them.
HOST=$(hostname -s)
NODE=$(slurmd -C | head -n 1)
CPUS=$(echo "$NODE" | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p')
say "node: $NODE"
mkdir -p "$WORK/state" "$WORK/spool" "$WORK/out"
export SLURM_CONF=$WORK/slurm.conf
cat > "$SLURM_CONF" <<CONF
ClusterName=lightprop-ci
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
# No cgroups, no systemd: track processes by parent pid, bind no tasks.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
$NODE State=UNKNOWN
PartitionName=ci Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF

say "starting slurmctld and slurmd"
slurmctld -i
slurmd
for _ in $(seq 60); do
    STATE=$(sinfo -h -n "$HOST" -o %t 2>/dev/null || true)
    case "$STATE" in idle*|mix*|alloc*) break ;; esac
    sleep 1
done
say "node state: ${STATE:-none}"
case "$STATE" in idle*|mix*|alloc*) ;; *) echo "slurm node never became idle" >&2; exit 1 ;; esac

say "submitting a 4-task array"
JOB=$(sbatch --parsable --array=0-3 --cpus-per-task=1 --chdir="$ROOT" \
    --output="$WORK/out/%A_%a.out" \
    --export=ALL,LIGHTPROP="$LIGHTPROP",LIGHTPROP_CACHE="$WORK/cache-array",NODEVICE_SELECT=1 \
    tools/slurm/sweep.sbatch tools/slurm/ci-sweep.ron "$WORK/array")
say "job $JOB submitted"
for _ in $(seq 200); do
    [ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] && break
    sleep 1
done
if [ -n "$(squeue -h -j "$JOB" 2>/dev/null)" ]; then
    echo "job $JOB did not finish in 200 s" >&2
    squeue -j "$JOB" >&2 || true
    exit 1
fi
for i in 0 1 2 3; do
    if [ ! -f "$WORK/array/shard-$i-of-4/results.json" ]; then
        echo "array task $i wrote no results" >&2
        exit 1
    fi
done
say "array done"

"$LIGHTPROP" sweep merge "$WORK/array" -o "$WORK/merged"
say "one-process run of the same sweep"
LIGHTPROP_CACHE="$WORK/cache-one" NODEVICE_SELECT=1 \
    "$LIGHTPROP" sweep tools/slurm/ci-sweep.ron -o "$WORK/one" >/dev/null 2>&1
"$LIGHTPROP" sweep diff "$WORK/one" "$WORK/merged"
ROWS=$(grep -c '"index"' "$WORK/merged/results.json")
if [ "$ROWS" -ne 6 ]; then
    echo "merged results have $ROWS rows, expected 6" >&2
    exit 1
fi
say "merged shards equal the one-process run, $ROWS rows"
echo "1 passed, 0 failed"
