#!/usr/bin/env bash
# Writes data/lammps/dump.shear, the sample LAMMPS dump the README's tour
# imports (`cg import lammps data/lammps/dump.shear --out runs/l --rate
# 0.1`): cg's packing of 200 particles at phi 0.62 sheared by LAMMPS (fix
# deform, the paper's contact law and dt = t_c/50; tests/lammps/in.validate)
# to strain 1, a frame every 0.25 strain units. Needs lmp (Debian's
# lammps), python3 with polars, and a cg binary.
# Usage: data/lammps/make_sample.sh PATH_TO_CG
set -euo pipefail
cg=$(realpath "$1")
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$cg" run --out "$work/run" --n 200 --phi 0.62 --rate 0.1 --strain 0.001 > /dev/null
python3 "$root/benches/lammps/to_data.py" "$work/run" "$work/packing.data" lower 0.1
read -r dt gamma < <("$cg" contact --json | python3 -c 'import json,sys; c=json.load(sys.stdin); print(c["dt"], c["gamma_n"])')
steps=$(python3 -c "print(round(1.0 / (0.1 * $dt)))")
every=$(python3 -c "print(round(0.25 / (0.1 * $dt)))")
(cd "$work" && lmp -nocite -log log.lammps -screen none -var data packing.data -var steps "$steps" \
    -var every "$every" -var dt "$dt" -var kn 1e5 -var gamma "$gamma" -var rate 0.1 \
    -var dump dump.shear -in "$root/tests/lammps/in.validate")
cp "$work/dump.shear" "$root/data/lammps/dump.shear"
echo "data/lammps/dump.shear: $steps steps of dt = $dt, a frame every $every"
