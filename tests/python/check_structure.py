"""Compare cg's order parameters of one snapshot with freud's.

Usage: python3 tests/python/check_structure.py RUN_DIR METRICS.json

METRICS.json is what `cg layers RUN_DIR --at-strain S --json` printed. The
same snapshot is read here with polars and handed to freud in a triclinic
box whose xy tilt is the Lees-Edwards offset over L_y (the image above is
displaced by the offset, exactly as freud's second box vector is).

Tolerances: freud computes in single precision, so per-particle q_l agree to
~1e-6 and their means to 1e-5; g(r) bins agree exactly in count up to
float32 rounding of distances right at a bin edge, so 1 % per bin with more
than 100 pairs; the Fourier amplitudes are an independent numpy sum, equal
to round-off (1e-9).
"""
import json
import sys

import freud
import numpy as np
import polars as pl

run, metrics = sys.argv[1], json.load(open(sys.argv[2]))
df = pl.read_parquet(f"{run}/run.parquet")
steps = df.select("step", "strain").unique().sort("step")
step = steps.filter((pl.col("strain") - metrics["strain"]).abs() < 1e-9)["step"][0]
s = df.filter(pl.col("step") == step).sort("id")
lx, ly, lz, off = s["box_x"][0], s["box_y"][0], s["box_z"][0], s["le_offset"][0]
assert abs(off - metrics["le_offset"]) < 1e-12
pos = np.stack([s["x"].to_numpy(), s["y"].to_numpy(), s["z"].to_numpy()], axis=1)
box = freud.box.Box(Lx=lx, Ly=ly, Lz=lz, xy=off / ly)
points = box.wrap(pos - np.array([lx / 2, ly / 2, lz / 2]))

failures = []
for l, key in [(4, "q4"), (6, "q6")]:
    st = freud.order.Steinhardt(l=l)
    st.compute((box, points), neighbors={"r_max": metrics["r_cut"]})
    mine, theirs = metrics[key], float(np.nanmean(st.particle_order))
    if abs(mine - theirs) > 1e-5:
        failures.append(f"{key}: cg {mine} freud {theirs}")

rdf = freud.density.RDF(bins=len(metrics["rdf_g"]), r_max=metrics["rdf_r_max"])
rdf.compute((box, points), reset=True)
n = len(points)
# pairs per bin from freud's normalised g, to weigh the comparison
shell = 4 / 3 * np.pi * np.diff(rdf.bin_edges ** 3)
pairs = np.array(rdf.rdf) * shell * n * (n - 1) / 2 / box.volume
for k, (mine, theirs) in enumerate(zip(metrics["rdf_g"], rdf.rdf)):
    if pairs[k] > 100 and abs(mine - theirs) > 0.01 * theirs:
        failures.append(f"g(r) bin {k}: cg {mine} freud {theirs}")

y = s["y"].to_numpy()
for n_layers, mine in enumerate(metrics["amplitudes"], start=1):
    theirs = abs(np.mean(np.exp(2j * np.pi * n_layers * y / ly)))
    if abs(mine - theirs) > 1e-9:
        failures.append(f"A_{n_layers}: cg {mine} numpy {theirs}")

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"ok: q4 {metrics['q4']:.5f}, q6 {metrics['q6']:.5f}, g(r) and {len(metrics['amplitudes'])} amplitudes agree with freud/numpy")
