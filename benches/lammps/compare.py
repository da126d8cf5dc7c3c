"""Side-by-side throughput of cg and LAMMPS on the paper's system.

N = 4096, phi = 0.62, shear rate 0.1, the same prepared packing, time step
and contact law; LAMMPS at its fastest for a frictionless system
(`benches/lammps/in.shear`: `fix nve`, `newton on`, the skin that the scan
finds fastest). Runs are interleaved (LAMMPS 1, cg 1, LAMMPS 2, cg 2, then
again) and the medians of `--repeat` reported with their ranges, with each
code's own stage breakdown: LAMMPS's timing table (Pair, Neigh, Comm,
Modify, Output, Other), cg's stage timers (integrate, broad phase, narrow
phase), in ns per particle-step.

Needs Debian's lammps (and its mpirun), python3 with polars and pyarrow,
and a release build of cg (cargo build --release -p cg-cli).

Usage: python3 benches/lammps/compare.py [--steps 3000] [--repeat 5]
           [--skins 0.6,0.9,1.2,1.6] [--skin S] [--ranks 1,2] [--json OUT]
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CG = os.path.join(ROOT, "target", "release", "cg")
N = 4096
SECTIONS = ["Pair", "Neigh", "Comm", "Modify", "Output", "Other"]


def sh(args, **kw):
    return subprocess.run(args, check=True, capture_output=True, text=True, **kw).stdout


def lammps(work, ranks, steps, skin, dt, gamma):
    """One LAMMPS run: (loop seconds, {section: avg seconds}, screen text)."""
    screen = os.path.join(work, "screen.txt")
    sh(
        ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks),
         "lmp", "-nocite", "-log", "none", "-screen", screen,
         "-var", "data", "packing.data", "-var", "steps", str(steps),
         "-var", "dt", dt, "-var", "kn", "1e5", "-var", "gamma", gamma,
         "-var", "rate", "0.1", "-var", "skin", str(skin),
         "-in", os.path.join(HERE, "in.shear")],
        cwd=work,
    )
    text = open(screen).read()
    loop = float(re.search(r"Loop time of ([0-9.e+-]+)", text).group(1))
    sections = {}
    for line in text.splitlines():
        parts = [p.strip() for p in line.split("|")]
        if len(parts) >= 3 and parts[0] in SECTIONS:
            sections[parts[0]] = float(parts[2])
    return loop, sections, text


def cg_bench(steps, threads):
    """One cg bench: (seconds, {stage: seconds})."""
    out = json.loads(sh([CG, "bench", "--n", str(N), "--phi", "0.62", "--rate", "0.1",
                         "--steps", str(steps), "--threads", str(threads), "--json"]))[0]
    stages = dict(zip(["integrate", "broad phase", "narrow phase"], out["stage_seconds"]))
    return out["seconds"], stages, out


def ns(seconds, steps):
    return seconds / (steps * N) * 1e9


def spread(values, steps):
    v = [ns(x, steps) for x in values]
    return statistics.median(v), min(v), max(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skins", default="", help="LAMMPS skins to scan on one rank first")
    ap.add_argument("--skin", type=float, default=1.2, help="LAMMPS skin without a scan")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--json", help="write every timing here")
    a = ap.parse_args()
    ranks = [int(r) for r in a.ranks.split(",")]
    with tempfile.TemporaryDirectory() as work:
        sh([CG, "run", "--out", f"{work}/run", "--n", str(N), "--phi", "0.62", "--rate", "0.1",
            "--strain", "0.001", "--threads", "0"])
        sh([sys.executable, os.path.join(HERE, "to_data.py"), f"{work}/run", f"{work}/packing.data"])
        c = json.loads(sh([CG, "contact", "--json"]))
        dt, gamma = repr(c["dt"]), repr(c["gamma_n"])
        record = {"date": datetime.now(timezone.utc).isoformat(timespec="minutes"),
                  "cores": os.cpu_count(), "steps": a.steps, "repeat": a.repeat}
        skin = a.skin
        if a.skins:
            scan = {float(s): [] for s in a.skins.split(",")}
            for _ in range(a.repeat):
                for s in scan:
                    scan[s].append(lammps(work, 1, a.steps, s, dt, gamma)[0])
            print("LAMMPS skin scan, one rank (ns per particle-step, median [range]):")
            for s, t in scan.items():
                m, lo, hi = spread(t, a.steps)
                print(f"  skin {s:<5} {m:8.1f} [{lo:.1f}, {hi:.1f}]")
            skin = min(scan, key=lambda s: statistics.median(scan[s]))
            record["skin_scan"] = {str(s): t for s, t in scan.items()}
        record["skin"] = skin
        runs = {}
        for _ in range(a.repeat):
            for p in ranks:
                loop, sections, text = lammps(work, p, a.steps, skin, dt, gamma)
                runs.setdefault(("LAMMPS", p), []).append((loop, sections))
                secs, stages, out = cg_bench(a.steps, p)
                runs.setdefault(("cg", p), []).append((secs, stages))
        builds = re.search(r"Neighbor list builds = (\d+)", text).group(1)
        neighs = re.search(r"Ave neighs/atom = ([0-9.]+)", text).group(1)
    print(f"\n{'code, threads/ranks':<22} {'ns/particle-step':>18} {'range':>16}")
    med = {}
    for key, rs in runs.items():
        m, lo, hi = spread([r[0] for r in rs], a.steps)
        med[key] = m
        print(f"{key[0] + ', ' + str(key[1]):<22} {m:18.1f} {f'[{lo:.1f}, {hi:.1f}]':>16}")
    for p in ranks:
        # each repeat's LAMMPS and cg ran back to back: their ratio is
        # robust to the machine's drift between repeats
        paired = sorted(l[0] / c[0] for l, c in zip(runs[("LAMMPS", p)], runs[("cg", p)]))
        print(f"cg/LAMMPS speed ratio, {p}: {med[('LAMMPS', p)] / med[('cg', p)]:.2f} of the "
              f"medians; paired {statistics.median(paired):.2f} [{paired[0]:.2f}, {paired[-1]:.2f}]")
    if 1 in ranks and 2 in ranks:
        print(f"two-thread scaling: cg {med[('cg', 1)] / med[('cg', 2)]:.2f}, "
              f"LAMMPS {med[('LAMMPS', 1)] / med[('LAMMPS', 2)]:.2f}")
    print("\nstages (ns per particle-step, median over the repeats):")
    for key, rs in runs.items():
        names = list(rs[0][1])
        cells = ", ".join(
            f"{n} {statistics.median(ns(r[1].get(n, 0.0), a.steps) for r in rs):.1f}" for n in names)
        print(f"  {key[0]}, {key[1]}: {cells}")
    print(f"\nLAMMPS ({ranks[-1]} ranks, last run): {builds} list builds, {neighs} neighbours/atom "
          f"(half list), skin {skin}; cg: {out['neighbor_rebuilds']} builds, "
          f"{out['neighbors_per_particle']:.2f} per particle (half list), skin 0.5")
    print(f"({a.steps} steps each, median of {a.repeat}, interleaved, {os.cpu_count()} cores, "
          f"{record['date']})")
    if a.json:
        record["runs"] = {f"{k[0]} {k[1]}": v for k, v in runs.items()}
        json.dump(record, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
