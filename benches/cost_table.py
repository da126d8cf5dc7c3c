"""The cost of the paper's Table 2 sweep at cg's measured throughput.

Usage: python3 benches/cost_table.py BENCH.json

BENCH.json is a list of `cg bench --json` reports (one per volume fraction
and shear rate measured, one thread each). For every point of Table 2 the
script takes the steps the point needs (the strain of data/paper_sweep.toml
divided by the strain per step), the measured nanoseconds per particle-step
at that volume fraction (the report at the nearest shear rate), and prints
the core-hours and, for a cluster with one core per point, the wall time of
the slowest point.
"""
import json
import math
import sys

reports = json.load(open(sys.argv[1]))
dt = 0.4903061 / 50  # t_c of the smallest pair over 50 steps, as cg derives it
n = 4096
phis = [0.55, 0.58, 0.59, 0.62, 0.63, 0.64, 0.65]
rates = [5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3, 5e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0, 10.0]


def strain(rate):
    return 20.0 if rate >= 0.5 else 10.0


def ns(phi, rate):
    same = [r for r in reports if abs(r["phi"] - phi) < 1e-9]
    if not same:
        same = reports
    best = min(same, key=lambda r: abs(math.log(r["rate"]) - math.log(rate)))
    return best["ns_per_particle_step"]


print("| shear rate | " + " | ".join(f"{r:g}" for r in rates) + " |")
print("|---|" + "---|" * len(rates))
print("| strain | " + " | ".join(f"{strain(r):g}" for r in rates) + " |")
print("| time steps | " + " | ".join(f"{strain(r) / (r * dt):.1e}" for r in rates) + " |")
total = 0.0
longest = 0.0
for phi in phis:
    cells = []
    for rate in rates:
        hours = strain(rate) / (rate * dt) * n * ns(phi, rate) * 1e-9 / 3600
        total += hours
        longest = max(longest, hours)
        cells.append(f"{hours:.3g}")
    print(f"| core-hours, phi {phi} | " + " | ".join(cells) + " |")
print()
print(f"Whole sweep: {total:.0f} core-hours at one thread per run. On a cluster with one core per point "
      f"(91 cores) the wall time is that of the slowest point, {longest:.0f} h; more threads per point "
      f"shorten it by the parallel efficiency measured in docs/benchmarks.md.")
