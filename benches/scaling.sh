#!/usr/bin/env bash
# Thread scaling of one or more cg binaries on the paper's system (N = 4096,
# or $N if set; phi = 0.62, shear rate 0.1), interleaved so that every binary sees the
# same machine: for each repeat, each thread count, each binary in turn.
# Prints ns per particle-step per run, then the median and the scaling
# against one thread. Only `cg` and python3 are needed, so it runs on a
# machine without the build tools: carry the binaries there, stripped and
# compressed (`strip -o cg target/release/cg && gzip -1 cg`: 25 MB, where
# the release build with its debug information is 640 MB).
#
# Usage: benches/scaling.sh "1 2 4 8 16" REPEAT STEPS BIN [BIN ...]
# e.g.   benches/scaling.sh "1 2 4 8 16" 3 3000 target/release/cg old/cg
#        N=65536 benches/scaling.sh "1 4 16" 3 300 target/release/cg
set -euo pipefail
threads=${1:?thread counts, e.g. "1 2 4 8 16"}
repeat=${2:?repeats}
steps=${3:?timed steps}
shift 3
[ $# -ge 1 ] || { echo "give at least one cg binary" >&2; exit 2; }
for bin in "$@"; do
    [ -x "$bin" ] || { echo "not an executable: $bin" >&2; exit 2; }
done
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for _ in $(seq "$repeat"); do
    for t in $threads; do
        for bin in "$@"; do
            ns=$("$bin" bench --n "${N:-4096}" --phi 0.62 --rate 0.1 --steps "$steps" --threads "$t" --json |
                python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["ns_per_particle_step"])')
            printf '%s %s %s\n' "$bin" "$t" "$ns" | tee -a "$out"
        done
    done
done
python3 - "$out" <<'EOF'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    b, t, ns = line.split()
    runs.setdefault(b, {}).setdefault(int(t), []).append(float(ns))
for b, by_t in runs.items():
    one = statistics.median(by_t.get(1, [float("nan")]))
    for t in sorted(by_t):
        m = statistics.median(by_t[t])
        print(f"{b}: {t:3d} threads  {m:7.1f} ns/particle-step  scaling {one / m:5.2f}")
EOF
echo "($steps steps, median of $repeat, $(nproc) cores, $(date -u +%F))"
