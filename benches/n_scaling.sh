#!/usr/bin/env bash
# Scaling in N of one cg binary on the paper's state (phi = 0.62, shear rate
# 0.1, boundary drive, dt = t_c/50, skin 0.5), one and two threads: ns per
# particle-step (median and range over the repeats, threads interleaved on
# one packing), list builds per 1000 steps, and bytes per particle.
# Each timing covers about 5e7 particle-steps (at least 50 steps), after
# as many untimed steps (at least 100). The packing is prepared faster than
# data/paper.toml does (compress_rate 0.05, relax_time 5), the same for
# every N, so that N = 1e6 is ready in about a minute; what is timed is the
# sheared state, whose lists and contacts do not depend on how it was made.
#
# Usage: benches/n_scaling.sh "512 4096 32768 262144 1000000" REPEAT BIN
# e.g.   benches/n_scaling.sh "512 4096 32768 262144 1000000" 3 target/release/cg
set -euo pipefail
sizes=${1:?sizes, e.g. "512 4096 32768 262144 1000000"}
repeat=${2:?repeats}
bin=${3:?a cg binary}
[ -x "$bin" ] || { echo "not an executable: $bin" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/prepare.toml" <<'EOF'
[prepare]
compress_rate = 0.05
relax_time = 5.0
EOF
for n in $sizes; do
    steps=$(( 50000000 / n ))
    [ "$steps" -ge 50 ] || steps=50
    warmup=$steps
    [ "$warmup" -ge 100 ] || warmup=100
    "$bin" bench --config "$work/prepare.toml" --n "$n" --steps "$steps" --warmup "$warmup" \
        --threads 1,2 --repeat "$repeat" --json >"$work/$n.json"
done
python3 - "$work" $sizes <<'EOF'
import json, statistics, sys
work, sizes = sys.argv[1], sys.argv[2:]
print("| N | steps | 1 thread, ns | 2 threads, ns | scaling | list builds / 1000 steps | bytes / particle |")
print("|---|---|---|---|---|---|---|")
for n in sizes:
    runs = json.load(open(f"{work}/{n}.json"))
    by_t = {}
    for r in runs:
        by_t.setdefault(r["threads"], []).append(r)
    cell = {}
    for t, rs in by_t.items():
        ns = [r["ns_per_particle_step"] for r in rs]
        cell[t] = (statistics.median(ns), min(ns), max(ns))
    builds = statistics.median(1000 * r["neighbor_rebuilds"] / r["steps"] for r in runs)
    fmt = lambda c: f"{c[0]:.1f} [{c[1]:.1f}, {c[2]:.1f}]"
    print(f"| {n} | {runs[0]['steps']} | {fmt(cell[1])} | {fmt(cell[2])} | {cell[1][0] / cell[2][0]:.2f} "
          f"| {builds:.0f} | {runs[0]['bytes_per_particle']:.0f} |")
EOF
echo "(median [range] of $repeat, threads interleaved, $(nproc) cores, $(date -u +'%F %H:%M'))"
