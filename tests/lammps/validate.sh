#!/usr/bin/env bash
# cg import lammps against a real LAMMPS run of the paper's system (N =
# 4096, phi = 0.62, shear rate 0.1, dt = t_c/50, frictionless linear
# spring-dashpot; the same packing, cg's). LAMMPS shears it to strain
# STRAIN, dumping the particles every EVERY steps; LAMMPS's `rerun` then
# computes its own pressure tensor (streaming motion removed, compute
# temp/deform) at every dumped frame, from the frame's box, positions and
# velocities. `cg import lammps` makes a run folder of the dump, and `cg
# analyse` must find p and tau within 1 % of LAMMPS's over the same instants
# (strain 1 on); `cg profile` must recover the imposed linear velocity
# profile (slope within 5 %). The rerun also dumps LAMMPS's own contact
# forces (`dump local`); imported with them (`--contacts`), the run must
# give the same p and tau.
#
# The pressure LAMMPS prints during the run is printed too, and is not the
# reference: it comes from forces computed before fix deform tilts the box
# at the end of the step, so with the box of the step before, one step's
# tilt (shear_rate ly dt) behind the dumped positions. Its tau is 2.2 % below
# the dumped states' at t_c/50, 1.1 % at t_c/100 (docs/validation.md).
#
# Needs Debian's lammps (installed here when missing and we are root),
# python3 with polars and pyarrow, and a cg binary.
# Usage: tests/lammps/validate.sh PATH_TO_CG [STRAIN] [EVERY] [STEPS_PER_CONTACT]
# (defaults 4, 100, 50: the paper's time step)
set -euo pipefail
cg=$(realpath "$1")
strain=${2:-4}
every=${3:-100}
spc=${4:-50}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
say() { echo "lammps validation: $*"; }
if ! command -v lmp >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        say "installing Debian's lammps"
        apt-get install -y -q lammps >/dev/null
    else
        say "no lmp on PATH and cannot install it: FAILED"; exit 1
    fi
fi
work=$(mktemp -d)
trap '[ -n "${CG_KEEP:-}" ] || rm -rf "$work"' EXIT

"$cg" run --out "$work/run" --n 4096 --phi 0.62 --rate 0.1 --strain 0.001 > /dev/null
python3 "$root/benches/lammps/to_data.py" "$work/run" "$work/packing.data" lower 0.1
read -r dt gamma < <("$cg" contact --steps-per-contact "$spc" --json | python3 -c 'import json,sys; c=json.load(sys.stdin); print(c["dt"], c["gamma_n"])')
steps=$(python3 -c "print(round($strain / (0.1 * $dt)))")
say "LAMMPS: $steps steps of dt = $dt (strain $strain), dump and pressure every $every"
(cd "$work" && lmp -nocite -log log.lammps -screen none -var data packing.data -var steps "$steps" \
    -var every "$every" -var dt "$dt" -var kn 1e5 -var gamma "$gamma" -var rate 0.1 \
    -var dump dump.txt -in "$here/in.validate")
(cd "$work" && lmp -nocite -log rerun.log -screen none -var data packing.data -var dt "$dt" -var kn 1e5 \
    -var gamma "$gamma" -var rate 0.1 -var dump dump.txt -var contacts contacts.txt -in "$here/in.rerun")
"$cg" import lammps "$work/dump.txt" --out "$work/imported" --dt "$dt" --rate 0.1
"$cg" analyse "$work/imported" --from-strain 1 --json > "$work/analyse.json"
"$cg" import lammps "$work/dump.txt" --contacts "$work/contacts.txt" --contact-columns id1,id2,fx,fy,fz \
    --out "$work/with_contacts" --dt "$dt" --rate 0.1
"$cg" analyse "$work/with_contacts" --from-strain 1 --json > "$work/analyse_contacts.json"
"$cg" profile "$work/imported" --from-strain 1 --out "$work/profile.parquet" > /dev/null
python3 - "$work" "$dt" <<'PY'
import json, sys
import polars as pl
work, dt = sys.argv[1], float(sys.argv[2])
def rows(log):
    """The thermo rows (step and the pressure tensor) of a LAMMPS log."""
    out, on = {}, False
    for line in open(log):
        w = line.split()
        if w[:1] == ["Step"]:
            on = True
            continue
        if on and w[:1] == ["Loop"]:
            on = False
        elif on and len(w) == 5:
            out[int(w[0])] = [float(x) for x in w[1:]]
    return out


def mean(table):
    kept = [v for step, v in table.items() if step * dt * 0.1 >= 1.0 - 1e-9]
    return (
        len(kept),
        sum((v[0] + v[1] + v[2]) / 3 for v in kept) / len(kept),
        sum(-v[3] for v in kept) / len(kept),
    )


instants, p_l, tau_l = mean(rows(f"{work}/rerun.log"))
_, p_run, tau_run = mean(rows(f"{work}/log.lammps"))
cg = json.load(open(f"{work}/analyse.json"))
given = json.load(open(f"{work}/analyse_contacts.json"))
prof = pl.read_parquet(f"{work}/profile.parquet")
y, vx = prof["y"].to_list(), prof["vx"].to_list()
n = len(y)
my, mv = sum(y) / n, sum(vx) / n
slope = sum((a - my) * (b - mv) for a, b in zip(y, vx)) / sum((a - my) ** 2 for a in y)
print(f"lammps validation: {instants} instants from strain 1")
print(f"  p    LAMMPS {p_l:.8g}  cg {cg['p']:.8g}  ratio {cg['p'] / p_l:.7f}")
print(f"  tau  LAMMPS {tau_l:.8g}  cg {cg['tau']:.8g}  ratio {cg['tau'] / tau_l:.7f}")
print(f"  with LAMMPS's contacts: p ratio {given['p'] / p_l:.7f}, tau ratio {given['tau'] / tau_l:.7f}")
print(f"  (printed during the LAMMPS run, one step's tilt behind: p {p_run:.6g}, tau {tau_run:.6g})")
print(f"  velocity profile slope {slope:.5g} (imposed 0.1), mean {mv:.3g}")
bad = []
if abs(cg["p"] / p_l - 1) > 0.01: bad.append("p")
if abs(cg["tau"] / tau_l - 1) > 0.01: bad.append("tau")
if abs(slope / 0.1 - 1) > 0.05: bad.append("profile slope")
if abs(given["p"] / p_l - 1) > 0.01: bad.append("p with LAMMPS's contacts")
if abs(given["tau"] / tau_l - 1) > 0.01: bad.append("tau with LAMMPS's contacts")
if bad:
    sys.exit("lammps validation: FAILED: " + ", ".join(bad))
print("lammps validation: passed")
PY
