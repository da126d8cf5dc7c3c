#!/usr/bin/env bash
# Side-by-side throughput of cg and LAMMPS on the paper's system (N = 4096,
# phi = 0.62, shear rate 0.1, same time step and contact law), at 1 and 2
# threads/ranks, median of REPEAT runs each. Prints a table and the ratios.
#
# Needs Debian's lammps (and its mpirun), python3 with polars and pyarrow,
# and a release build of cg (cargo build --release -p cg-cli).
# Usage: benches/lammps/compare.sh [STEPS] [REPEAT] [LAMMPS_SKIN]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cg="$root/target/release/cg"
steps=${1:-2000}
repeat=${2:-3}
skin=${3:-1.2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# the prepared packing, as cg makes it (the same one cg bench times)
"$cg" run --out "$work/run" --n 4096 --phi 0.62 --rate 0.1 --strain 0.001 --threads 0 > /dev/null
python3 "$here/to_data.py" "$work/run" "$work/packing.data"
read -r dt gamma < <("$cg" contact --json | python3 -c 'import json,sys; c=json.load(sys.stdin); print(c["dt"], c["gamma_n"])')

lammps() { # ranks -> seconds of the run loop
    (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$1" lmp -nocite -log none -screen none \
        -var data packing.data -var steps "$steps" -var dt "$dt" -var kn 1e5 -var gamma "$gamma" \
        -var rate 0.1 -var skin "$skin" -in "$here/in.shear" -screen "$work/screen.txt" > /dev/null)
    grep -oP 'Loop time of \K[0-9.e+-]+' "$work/screen.txt"
}
cgbench() { # threads -> seconds
    "$cg" bench --n 4096 --phi 0.62 --rate 0.1 --steps "$steps" --threads "$1" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["seconds"])'
}
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

declare -A t
for p in 1 2; do
    t[lmp$p]=$(for _ in $(seq "$repeat"); do lammps "$p"; done | median)
    t[cg$p]=$(for _ in $(seq "$repeat"); do cgbench "$p"; done | median)
done
ns() { python3 -c "print(f'{$1 / ($steps * 4096) * 1e9:.1f}')"; }
printf '%-22s %12s %12s\n' "code, threads/ranks" "seconds" "ns/particle-step"
for p in 1 2; do
    printf '%-22s %12s %12s\n' "LAMMPS, $p" "${t[lmp$p]}" "$(ns "${t[lmp$p]}")"
    printf '%-22s %12s %12s\n' "cg, $p" "${t[cg$p]}" "$(ns "${t[cg$p]}")"
done
python3 -c "
l1, l2, c1, c2 = ${t[lmp1]}, ${t[lmp2]}, ${t[cg1]}, ${t[cg2]}
print(f'cg/LAMMPS speed ratio: 1 thread {l1 / c1:.2f}, 2 threads {l2 / c2:.2f}; cg 2-thread scaling {c1 / c2:.2f}, LAMMPS {l1 / l2:.2f}')
"
lammps 1 > /dev/null
echo "LAMMPS (1 rank): $(grep -oP 'Neighbor list builds = \K[0-9]+' "$work/screen.txt") neighbour list builds, $(grep -oP 'Ave neighs/atom = \K[0-9.]+' "$work/screen.txt") neighbours/atom (half list); last thermo line (Step Temp E_pair TotEng Press): $(grep -B1 'Loop time' "$work/screen.txt" | head -1)"
"$cg" bench --n 4096 --phi 0.62 --rate 0.1 --steps "$steps" --threads 1 | sed 's/^/cg: /'
echo "($steps steps each, median of $repeat, LAMMPS skin $skin, $(nproc) cores, $(date -u +%F))"
