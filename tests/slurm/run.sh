#!/usr/bin/env bash
# End-to-end test of `cg sweep --slurm` against a real, one-node Slurm
# started on this machine (localhost only), torn down afterwards.
#
# Usage: tests/slurm/run.sh PATH_TO_CG
# Needs root and Debian's packages (installed here if missing). Every wait
# is bounded; if Slurm cannot start, the script says so and fails.
set -euo pipefail
cg=$(realpath "$1")
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
host=$(hostname)
conf=/etc/slurm/slurm.conf

say() { echo "slurm test: $*"; }
fail() { say "FAILED: $*"; for f in /var/log/slurmctld.log /var/log/slurmd.log; do [ -f "$f" ] && tail -n 20 "$f"; done; exit 1; }
cleanup() {
    scancel --user=root >/dev/null 2>&1 || true
    pkill -x slurmd >/dev/null 2>&1 || true
    pkill -x slurmctld >/dev/null 2>&1 || true
    pkill -x munged >/dev/null 2>&1 || true
    rm -rf "$work"
}
trap cleanup EXIT

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    timeout 300 apt-get update -qq >/dev/null || true
    timeout 600 apt-get install -y -qq slurm-wlm munge >/dev/null || fail "could not install slurm-wlm and munge with apt-get"
fi

# munge with a fresh random key
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge 2>/dev/null || true
chmod 400 /etc/munge/munge.key
munged --force || fail "munged did not start"

mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd
cat > "$conf" <<CONF
ClusterName=cgtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldLogFile=/var/log/slurmctld.log
SlurmdLogFile=/var/log/slurmd.log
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
say "cluster up: $(sinfo -h -o '%P %D %T')"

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
"$cg" sweep "$work/tiny.toml" --out "$work/sweep" --slurm --cpus-per-task 1 --time 00:10:00 --requeue
for _ in $(seq 300); do
    [ -f "$work/sweep/summary.parquet" ] && break
    sleep 1
done
[ -f "$work/sweep/summary.parquet" ] || { "$cg" sweep "$work/sweep" --status || true; squeue || true; fail "no summary within 300 s"; }
status=$("$cg" sweep "$work/sweep" --status)
echo "$status" | tail -n 1
echo "$status" | grep -q "2 finished" || fail "not every run finished"
[ -f "$work/sweep/figures/viscosity.png" ] || fail "the summary job drew no figures"
# a second submission finds nothing left to do
"$cg" sweep "$work/sweep" --slurm | grep -q "nothing to submit" || fail "resubmission should send nothing"
say "passed"
