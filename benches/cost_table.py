"""The cost of the paper's Table 2 sweep at cg's measured throughput.

Usage: python3 benches/cost_table.py BENCH.json [--cores 16,100] [--two-thread-speedup S]

BENCH.json is a list of `cg bench --json` reports (one per volume fraction
and shear rate measured, one thread each). For every point of Table 2 the
script takes the steps the point needs (the strain of data/paper_sweep.toml
divided by the strain per step), the measured nanoseconds per particle-step
at that volume fraction (the report at the nearest shear rate), and prints
the core-hours and the wall time on machines of `--cores` cores: one
one-thread run per core, the longest runs first (the schedule `cg sweep`
and a Slurm array give, as runs queue for cores). Where a machine has more
cores than points, the slowest points may take two threads each, at the
two-thread speedup `--two-thread-speedup` measured with `cg bench --threads
1,2` (none given: one thread a point; no scaling beyond two threads is
assumed).
"""
import argparse
import heapq
import json
import math

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("bench")
ap.add_argument("--cores", default="16,100")
ap.add_argument("--two-thread-speedup", type=float)
args = ap.parse_args()
reports = json.load(open(args.bench))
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
points = []
for phi in phis:
    cells = []
    for rate in rates:
        hours = strain(rate) / (rate * dt) * n * ns(phi, rate) * 1e-9 / 3600
        points.append(hours)
        cells.append(f"{hours:.3g}")
    print(f"| core-hours, phi {phi} | " + " | ".join(cells) + " |")


def wall(cores):
    """Hours until the last run ends: the longest runs first, each on the
    first core free; spare cores give the slowest runs a second thread."""
    runs = sorted(points, reverse=True)
    spare = cores - len(runs)
    if spare > 0 and args.two_thread_speedup:
        # a second thread for the slowest runs, as long as cores are spare
        runs = [h / args.two_thread_speedup if k < spare else h for k, h in enumerate(runs)]
        return max(runs)
    free = [0.0] * min(cores, len(runs))
    for h in runs:
        heapq.heappush(free, heapq.heappop(free) + h)
    return max(free)


print()
print(f"Whole sweep: {sum(points):.0f} core-hours at one thread per run ({len(points)} runs).")
for cores in (int(c) for c in args.cores.split(",")):
    print(f"- {cores} cores: {wall(cores):.1f} h wall time")
