#!/usr/bin/env bash
# End-to-end test of `cg sweep --slurm` against a real, one-node Slurm that
# this script starts for itself and tears down afterwards.
#
# Usage: tests/slurm/run.sh PATH_TO_CG
#
# Everything it starts is private: munged with its own key, socket and pid
# file, slurmctld and slurmd with their own slurm.conf (through SLURM_CONF),
# spool, state, logs and ports, all under one temporary folder. Nothing in
# /etc is read or written, and at the end only the pids it started are
# stopped. Where a Slurm or munge is already running or configured on the
# machine (a node of a real cluster), it refuses to run unless
# CG_SLURM_TEST_FORCE=1 says to go ahead beside it.
#
# Needs root (slurmd runs jobs as their user) and Debian's packages
# slurm-wlm and munge (installed here if missing). Every wait is bounded;
# if Slurm cannot start, the script says so and fails.
set -euo pipefail
cg=$(realpath "$1")
host=$(hostname)

say() { echo "slurm test: $*"; }

existing=""
for d in slurmctld slurmd munged; do
    if pgrep -x "$d" >/dev/null 2>&1; then existing="$existing $d (running)"; fi
done
for f in /etc/slurm/slurm.conf /etc/slurm-llnl/slurm.conf; do
    if [ -f "$f" ]; then existing="$existing $f"; fi
done
if [ -n "${SLURM_CONF:-}" ]; then existing="$existing SLURM_CONF=$SLURM_CONF"; fi
if [ -n "$existing" ] && [ "${CG_SLURM_TEST_FORCE:-0}" != 1 ]; then
    say "REFUSED: this machine already has a Slurm or munge:$existing"
    say "the test starts its own private daemons and would run beside them; set CG_SLURM_TEST_FORCE=1 to do so anyway"
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    timeout 300 apt-get update -qq >/dev/null || true
    timeout 600 apt-get install -y -qq slurm-wlm munge >/dev/null || { say "FAILED: could not install slurm-wlm and munge with apt-get"; exit 1; }
    # the packages' own scripts may have started a munged of their own
    # (there was none before, or we would have refused above): stop that
    # one by the pid file it wrote, never by name
    for pidfile in /run/munge/munged.pid /var/run/munge/munged.pid; do
        if [ -f "$pidfile" ]; then
            kill "$(cat "$pidfile")" >/dev/null 2>&1 || true
            break
        fi
    done
fi

work=$(mktemp -d)
chmod 755 "$work"
fail() {
    say "FAILED: $*"
    for f in "$work"/slurmctld.log "$work"/slurmd.log "$work"/munged.log; do
        [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }
    done
    exit 1
}
cleanup() {
    scancel --user=root >/dev/null 2>&1 || true
    # our daemons only, by the pids they wrote; wait for each to go (slurmd
    # takes a few seconds), and kill what is still there after 15 s
    for pidfile in "$work"/slurmd.pid "$work"/slurmctld.pid "$work"/munged.pid; do
        [ -f "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        kill "$pid" >/dev/null 2>&1 || continue
        for _ in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" >/dev/null 2>&1 || true
    done
    rm -rf "$work"
}
trap cleanup EXIT

# munge, with a fresh random key, its own socket
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge.key"
socket="$work/munge.socket"
munged --force --key-file="$work/munge.key" --socket="$socket" \
    --pid-file="$work/munged.pid" --log-file="$work/munged.log" \
    --seed-file="$work/munged.seed" || fail "munged did not start"

# ports away from Slurm's defaults (6817, 6818)
port_ctl=$((20000 + RANDOM % 20000))
port_d=$((port_ctl + 1))
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=cgtest
SlurmctldHost=$host
SlurmctldPort=$port_ctl
SlurmdPort=$port_d
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -c || fail "slurmctld did not start"
slurmd -c || fail "slurmd did not start"
for _ in $(seq 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
    sleep 1
done
sinfo -h -o '%T' | grep -qE '^(idle|mixed|allocated)' || fail "the node did not come up within 60 s ($(sinfo 2>&1 | tail -n 1))"
say "private cluster up on ports $port_ctl/$port_d: $(sinfo -h -o '%P %D %T')"

cat > "$work/tiny.toml" <<TOML
[system]
n = 300
[prepare]
relax_time = 5.0
[output]
snapshot_every = 0.25
[sweep]
phi = [0.6]
rate = [0.1, 0.3]
strain = 1.0
TOML
# a hostile folder name: spaces, a quote, a command substitution and a
# comment sign must reach the jobs as one folder and run nothing
sweep="$work/sw eep \$(touch PWNED) 'q' #c"
"$cg" sweep "$work/tiny.toml" --out "$sweep" --slurm --cpus-per-task 1 --time 00:10:00 --requeue
# the summary job writes summary.parquet, then draws the figures: wait
# until it has left the queue, not only for its first file
for _ in $(seq 300); do
    [ -f "$sweep/summary.parquet" ] && [ -z "$(squeue -h 2>/dev/null)" ] && break
    sleep 1
done
[ -f "$sweep/summary.parquet" ] || { "$cg" sweep "$sweep" --status || true; squeue || true; fail "no summary within 300 s"; }
status=$("$cg" sweep "$sweep" --status)
echo "$status" | tail -n 1
echo "$status" | grep -q "2 finished" || fail "not every run finished"
[ -f "$sweep/figures/viscosity.png" ] || fail "the summary job drew no figures"
ls "$sweep"/slurm/task_*.out >/dev/null 2>&1 || fail "the array's logs are not in the sweep's slurm folder"
if find "$work" "$PWD" "$HOME" -maxdepth 4 -name PWNED 2>/dev/null | grep -q .; then
    fail "a folder name ran a command (PWNED was created)"
fi
# a second submission finds nothing left to do
"$cg" sweep "$sweep" --slurm | grep -q "nothing to submit" || fail "resubmission should send nothing"
# flags that would add a line to a script are refused before anything is written
if "$cg" sweep "$sweep" --slurm --dry-run --partition "$(printf 'debug\n#SBATCH --x')" >/dev/null 2>&1; then
    fail "a partition with a newline was accepted"
fi
say "passed"
