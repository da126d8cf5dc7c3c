#!/bin/bash
# tests/identical.sh CG DEST: run a fixed set of commands with the cg binary
# CG and record the sha256 of every file they write in DEST/sums.txt. Two
# binaries give the same sums when a change alters no output: run it with
# each (outputs embed their folder, so both runs use one scratch path) and
# diff the two sums.txt. The set: two runs (boundary drive with drag,
# affine), cg analyse --json, cg profile, cg layers, a four-point sweep with
# its summary and figures, cg check --json, cg plot order and snapshot, exports in
# three formats and a LAMMPS dump imported back.
# Usage: tests/identical.sh target/release/cg /tmp/new && diff /tmp/old/sums.txt /tmp/new/sums.txt
set -e
CG=$1; DEST=$2; O=${TMPDIR:-/tmp}/cg-identical-scratch; rm -rf "$O" "$DEST"; mkdir -p "$O"
$CG run --out $O/run --n 200 --phi 0.6 --rate 0.1 --strain 2 --seed 3 --background-drag 216 > /dev/null 2>&1
$CG run --out $O/runb --n 150 --phi 0.55 --rate 0.01 --strain 1 --seed 5 --drive affine > /dev/null 2>&1
for r in run runb; do
  $CG analyse $O/$r --json > $O/$r.analyse.json
  $CG profile $O/$r --out $O/$r.profile.parquet > /dev/null
  $CG layers $O/$r > $O/$r.layers.txt 2>&1 || true
done
cat > $O/sweep.toml <<T
[system]
n = 150
[output]
snapshot_every = 0.25
[sweep]
phi = [0.55, 0.6]
rate = [0.01, 0.1]
strain = 1.5
T
$CG sweep $O/sweep.toml --out $O/sw --jobs 2 > /dev/null 2>&1
$CG check $O/run $O/runb --json > $O/check.json || true
$CG plot order $O/run $O/runb $O/sw/phi0.600_rate1em1_seed1 --out $O/order > /dev/null
$CG plot snapshot $O/run --out $O/snap > /dev/null
$CG layers $O/sw/phi0.600_rate1em1_seed1 > $O/sw.layers.txt 2>&1 || true
$CG analyse $O/sw/phi0.600_rate1em1_seed1 --json > $O/sw.analyse.json
for f in xyz lammps gsd; do $CG export $O/runb --format $f --out $O/runb.$f > /dev/null; done
$CG import lammps $O/runb.lammps --out $O/imported --rate 0.01 --frame centre > /dev/null 2>&1
$CG profile $O/imported --out $O/imported.profile.parquet > /dev/null
$CG check $O/imported --json > $O/imported.check.json || true
$CG layers $O/imported > $O/imported.layers.txt 2>&1 || true
cd $O
find . -type f ! -name "*.log" ! -name log.txt ! -name sums.txt ! -name run.lock | sort | xargs sha256sum > $O/sums.txt
mv $O $DEST
