#!/usr/bin/env bash
# A real single-node SLURM on 127.0.0.1, the tiny study run through the project's SLURM
# profile on it, and its datasets and tables compared with a local run of the same config.
#
#   tests/cluster/slurm_local.sh WORKDIR [LOCAL_RUN]
#
# Installs slurm-wlm and munge from Debian when they are missing (needs root and apt-get),
# writes slurm.conf in a temporary folder (no accounting database: the status command must
# be squeue), starts munged, slurmctld and slurmd from it, checks `sinfo` and
# `srun hostname`, then runs in WORKDIR:
#   local/   the tiny study, local executor (`snakemake --cores 2`, the default profile)
#   slurm/   the tiny study, the README's cluster command (`--workflow-profile profiles/slurm`)
# and compares them with tests/cluster/compare_runs.py. LOCAL_RUN, the working directory of a
# finished local run of config/tiny.yaml (the test session's own), replaces local/. Whatever
# happens, the jobs left in the queue are cancelled and the daemons it started are stopped by pid.
#
# Environment: SLURM_LOCAL_CPUS (CPUs of the node, default: all, at most 2), SNAKEMAKE, PYTHON.
# Exit status: 0 passed, 77 skipped (the reason on stderr, starting with "SKIP:"), else failed.
set -euo pipefail
{   # read whole before it runs: editing the file during a run cannot change the run

REPO="$(cd "$(dirname "$0")/../.." && pwd)"
WORK="$(mkdir -p "$1" && cd "$1" && pwd)"
BASELINE="${2:-}"
SNAKEMAKE="${SNAKEMAKE:-$REPO/.venv/bin/snakemake}"
PYTHON="${PYTHON:-$REPO/.venv/bin/python}"
CPUS="${SLURM_LOCAL_CPUS:-$(( $(nproc) < 2 ? $(nproc) : 2 ))}"
STUDY_TIMEOUT="${SLURM_LOCAL_TIMEOUT:-1500}"   # seconds for each study run

skip() { echo "SKIP: $*" >&2; exit 77; }
say() { echo "[slurm_local $(date -u +%H:%M:%S)] $*"; }

# --- 1. slurm-wlm and munge, from Debian when missing ---------------------------------
missing=""
for exe in munged slurmctld slurmd sbatch squeue sinfo srun scancel; do
    command -v "$exe" > /dev/null || missing="$missing $exe"
done
if [ -n "$missing" ]; then
    [ "$(id -u)" = 0 ] || skip "slurm-wlm/munge not installed (missing:$missing) and not root, so apt-get cannot install them"
    command -v apt-get > /dev/null || skip "slurm-wlm/munge not installed (missing:$missing) and no apt-get on this machine"
    say "installing slurm-wlm and munge with apt-get (missing:$missing)"
    # The packages' init scripts must not start system-wide daemons: this test starts its own.
    POLICY=/usr/sbin/policy-rc.d
    own_policy=""
    if [ ! -e "$POLICY" ]; then
        printf '#!/bin/sh\nexit 101\n' > "$POLICY" && chmod +x "$POLICY" && own_policy=1
    fi
    rc=0
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge; } > "$WORK/apt.log" 2>&1 || rc=$?
    [ -z "$own_policy" ] || rm -f "$POLICY"
    if [ "$rc" != 0 ]; then
        tail -20 "$WORK/apt.log" >&2
        echo "apt-get install slurm-wlm munge failed ($rc); log: $WORK/apt.log" >&2
        exit 1
    fi
fi
[ "$(id -u)" = 0 ] || skip "slurmd must run as root to start jobs, and this is not root"

# --- 2. a single-node cluster on 127.0.0.1, in a temporary folder ----------------------
S="$(mktemp -d /tmp/graspqm-slurm.XXXXXX)"   # short: unix socket paths are limited to 108 bytes
chmod 711 "$S"   # munged wants its socket folder searchable by all
PIDS=()
STUDY_PID=""

cleanup() {
    local rc=$?
    set +e
    if [ -n "${STUDY_PID:-}" ]; then   # a study still running: stop it first (timeout passes the signal on)
        kill -TERM "$STUDY_PID" 2> /dev/null
        wait "$STUDY_PID" 2> /dev/null
    fi
    if [ -n "${SLURM_CONF:-}" ] && [ ${#PIDS[@]} -gt 0 ]; then
        scancel --full --quiet --user "$(id -un)" 2> /dev/null
        for _ in $(seq 30); do   # let slurmd end the job steps it runs
            [ -z "$(squeue --noheader --states=RUNNING,COMPLETING,PENDING 2> /dev/null)" ] && break
            sleep 1
        done
    fi
    # the daemons, youngest first, by the pids this script started
    for (( i=${#PIDS[@]}-1; i>=0; i-- )); do kill -TERM "${PIDS[$i]}" 2> /dev/null; done
    for pid in "${PIDS[@]}"; do
        for _ in $(seq 20); do kill -0 "$pid" 2> /dev/null || break; sleep 0.5; done
        kill -KILL "$pid" 2> /dev/null
        wait "$pid" 2> /dev/null
    done
    if [ "$rc" != 0 ] && [ "$rc" != 77 ]; then
        for f in "$S"/*.log; do echo "--- $f (tail)"; tail -15 "$f"; done >&2
    fi
    cp "$S"/*.log "$S/slurm.conf" "$WORK/" 2> /dev/null
    rm -rf "$S"
    say "daemons stopped (pids ${PIDS[*]:-none}), exit $rc"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

free_port() { "$PYTHON" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
CTLD_PORT="$(free_port)"
SLURMD_PORT="$(free_port)"
MEM_MB=$(( $(awk '/^MemTotal/ {print $2}' /proc/meminfo) / 1024 * 8 / 10 ))   # 80 % of the machine
mkdir -p "$S/state" "$S/spool"

cat > "$S/slurm.conf" << EOF
# Written by tests/cluster/slurm_local.sh: one node on 127.0.0.1, no accounting database.
ClusterName=graspqm
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$S/munge.socket
StateSaveLocation=$S/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/slurmctld.log
SlurmdLogFile=$S/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
# Start a submitted or freed-up job at once: the default lets slurmctld hold batch jobs up to
# 3 s to schedule them together (batch_sched_delay); measured 0.2-3 s per job start here.
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$S/slurm.conf"
# Inside a job, snakemake-executor-plugin-slurm-jobstep (0.6.1) starts each rule with `srun` in an
# environment stripped of SLURM_* variables, SLURM_CONF too: a real cluster keeps its config in
# /etc/slurm (or serves it configless), this one keeps it here. An `srun` first on PATH puts it back.
mkdir -p "$S/bin"
printf '#!/bin/sh\nSLURM_CONF=%s exec %s "$@"\n' "$S/slurm.conf" "$(command -v srun)" > "$S/bin/srun"
chmod +x "$S/bin/srun"
export PATH="$S/bin:$PATH"

( umask 077; dd if=/dev/urandom of="$S/munge.key" bs=1024 count=1 status=none )
munged --foreground --force --socket="$S/munge.socket" --key-file="$S/munge.key" \
    --pid-file="$S/munged.pid" --log-file="$S/munged.log" --seed-file="$S/munged.seed" > /dev/null 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$S/munge.socket" ] && break; sleep 0.1; done
[ -S "$S/munge.socket" ] || { echo "munged did not start" >&2; exit 1; }

slurmctld -D -i -f "$S/slurm.conf" > /dev/null 2>&1 &
PIDS+=($!)
slurmd -D -N localhost -f "$S/slurm.conf" > /dev/null 2>&1 &
PIDS+=($!)
say "munged, slurmctld, slurmd started (pids ${PIDS[*]}; $CPUS CPUs, $MEM_MB MB; ports $CTLD_PORT $SLURMD_PORT; $S)"

idle=""
for _ in $(seq 60); do
    if sinfo --noheader --Node --format='%N %t' 2> /dev/null | grep -q '^localhost idle'; then idle=1; break; fi
    sleep 1
done
[ -n "$idle" ] || { sinfo >&2 || true; echo "the node never became idle" >&2; exit 1; }
sinfo
host="$(timeout 60 srun --nodes=1 --ntasks=1 --time=1 hostname)"
say "srun hostname -> $host"
[ -n "$host" ] || { echo "srun hostname printed nothing" >&2; exit 1; }

# --- 3. the tiny study, locally and through the SLURM profile --------------------------
export MPLBACKEND=Agg
unset MLFLOW_TRACKING_URI
CONFIG="$REPO/config/tiny.yaml"

run_timed() {   # run_timed NAME COMMAND...: its log and wall seconds in WORK/NAME.{log,seconds}
    local name="$1"; shift
    local t0 t1 rc=0
    t0="$(date +%s.%N)"
    # in the background, so that a signal to this script runs its cleanup at once (wait returns)
    timeout --kill-after=30 "$STUDY_TIMEOUT" "$@" > "$WORK/$name.log" 2>&1 &
    STUDY_PID=$!
    wait "$STUDY_PID" || rc=$?
    STUDY_PID=""
    t1="$(date +%s.%N)"
    "$PYTHON" -c "print(f'{$t1 - $t0:.1f}')" > "$WORK/$name.seconds"
    say "$name: exit $rc after $(cat "$WORK/$name.seconds") s (log $WORK/$name.log)"
    if [ "$rc" != 0 ]; then tail -40 "$WORK/$name.log" >&2; return "$rc"; fi
}

cd "$REPO"
if [ -z "$BASELINE" ]; then
    rm -rf "$WORK/local"
    run_timed local "$SNAKEMAKE" --cores 2 --configfile "$CONFIG" -d "$WORK/local"
    BASELINE="$WORK/local"
fi
rm -rf "$WORK/slurm"
# The README's "On a cluster" command, run from the clone; -d keeps the results out of it.
run_timed slurm "$SNAKEMAKE" --workflow-profile profiles/slurm --configfile config/tiny.yaml -d "$WORK/slurm"

# --- 4. the same results --------------------------------------------------------------
"$PYTHON" "$REPO/tests/cluster/compare_runs.py" "$BASELINE" "$WORK/slurm"
exit
}
