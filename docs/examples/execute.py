"""Build and execute the cgkit example notebook (docs/examples/cgkit_tour.ipynb).

Usage: python3 docs/examples/execute.py [OUT.ipynb]

The notebook's cells are written here, as plain Python strings, so the
source is reviewable; this script assembles them with nbformat, executes
them with nbclient (a real Jupyter kernel, from the repository root) and
writes the executed notebook with its outputs and figures (default: the
committed docs/examples/cgkit_tour.ipynb, which GitHub renders).
tests/python/test_cgkit.py runs it into a temporary file. Needs cgkit
installed (docs/python.md), nbformat, nbclient, ipykernel, matplotlib,
polars and scipy.
"""
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]

CELLS = [
    ("markdown", """# cgkit: a shear run, its fields, its layers, a flow curve

Five steps with the toolkit's libraries from Python (docs/python.md):
run a short simple shear, coarse-grain it (from the run folder and from
plain arrays), plot its profiles, find its layers, and fit the friction
law mu(I) to the committed imposed-pressure sweeps. Every number is the
`cg` command line's for the same request. Units are the run's
(docs/schema.md)."""),
    ("code", """import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl

import cgkit

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "Cargo.toml").is_file())
work = Path(tempfile.mkdtemp())"""),
    ("markdown", """## 1. Run a short shear

The paper's Table 1 system at 300 particles, phi 0.6, rate 0.01, three
strain units. `cgkit.run` takes a dict, TOML text or a TOML file; it
releases the GIL, and Ctrl-C stops it at its last checkpoint
(`cgkit.resume` goes on)."""),
    ("code", """config = {
    "system": {"n": 300, "phi": 0.6, "seed": 2},
    "shear": {"rate": 0.01, "strain": 3.0},
    "output": {"snapshot_every": 0.25},
}
report = cgkit.run(config, work / "run", threads=1, progress=False)
print(f"{report['steps']} steps to strain {report['strain']:.3f} in {report['wall_s']:.1f} s")"""),
    ("code", """run = cgkit.open(work / "run")
series = run.to_polars("series")
summary = cgkit.analyse(run.path)
print(f"window from strain {summary['strain_discarded']:.2f}: eta {summary['eta']:.3f} +- {summary['eta_err']:.3f}, "
      f"mu {summary['mu']:.3f}, p {summary['p']:.2f}, steady {summary['steady']}")
series.select("strain", "p", "tau", "temperature").tail(3)"""),
    ("markdown", """## 2. Coarse-grain it

`cgkit.profile` is `cg profile`: Lucy-kernel profiles along y averaged
over the window. `cgkit.coarse_grain` does the same for one frame given as
arrays, from any code: here the last snapshot, taken apart into numpy
arrays, with its contacts (the branch vectors are the minimum images
across the sheared boundary)."""),
    ("code", """prof = pl.from_arrow(cgkit.profile(run.path, points=60, from_strain=1.0)).filter(pl.col("window") == 0)

particles = run.particles()
strain = particles["strain"].to_numpy()
last = particles.filter(strain == strain.max())
contacts = run.contacts()
contacts = contacts.filter(contacts["step"].to_numpy() == last["step"][0].as_py())
order = np.argsort(last["id"].to_numpy())
cols = lambda t, *n: np.column_stack([t[c].to_numpy() for c in n])
frame = cgkit.coarse_grain(
    positions=cols(last, "x", "y", "z")[order],
    velocities=cols(last, "vx", "vy", "vz")[order],
    radii=last["radius"].to_numpy()[order],
    box=cols(last, "box_x", "box_y", "box_z")[0],
    offset=last["le_offset"][0].as_py(),
    shear_rate=last["shear_rate"][0].as_py(),
    contacts=cols(contacts, "i", "j").astype(np.int64),
    forces=cols(contacts, "fx", "fy", "fz"),
    density=run.params["system"]["density"],
    diameter=run.params["system"]["mean_diameter"],
    points=60,
)
frame = pl.from_arrow(frame)
print(f"one frame at strain {last['strain'][0].as_py():.3f}: mean tau {frame['tau'].mean():.3f} "
      f"(the window's {prof['tau'].mean():.3f})")"""),
    ("markdown", """## 3. Plot the profiles"""),
    ("code", """fig, axes = plt.subplots(1, 3, figsize=(10, 3.2), sharey=True)
for ax, column, label in zip(axes, ["volume_fraction", "vx", "tau"], ["volume fraction", "v_x", "shear stress"]):
    ax.plot(prof[column], prof["y"], label="window mean")
    ax.plot(frame[column], frame["y"], lw=0.8, alpha=0.7, label="last frame")
    ax.set_xlabel(label)
axes[0].set_ylabel("y")
axes[0].legend(fontsize=8)
fig.tight_layout()"""),
    ("markdown", """## 4. Find the layers

`cgkit.layers` is `cg layers --json`: the layer count and order over the
steady window, the bond order, the shear-band test. A three-strain run of
this system does not layer; `data/stress_chain_055_down.toml` makes one
that does."""),
    ("code", """layers = cgkit.layers(run.path)
print(f"layered {layers['layered']}: {layers['layer_count']} layers, order {layers['layer_order']:.3f} "
      f"(threshold {layers['thresholds'][0]}); q6 {layers['q6']:.3f}; shear band {layers['shear_band']}")"""),
    ("markdown", """## 5. Fit a flow curve from the committed summaries

mu(I) at imposed pressure p* = 0.01 and 0.001 (docs/reproduction.md), read
with polars, fitted at each p* to the mu(I) law
mu = mu_0 + (mu_inf - mu_0) / (1 + I_0 / I)."""),
    ("code", """from scipy.optimize import curve_fit

def mu_of_i(i, mu_0, mu_inf, i_0):
    return mu_0 + (mu_inf - mu_0) / (1.0 + i_0 / i)

fig, ax = plt.subplots(figsize=(5, 3.4))
for name in ["mu_of_i_p1em2", "mu_of_i_p1em3"]:
    d = pl.read_parquet(ROOT / "data" / f"{name}_summary.parquet").filter(pl.col("steady")).sort("I")
    popt, pcov = curve_fit(mu_of_i, d["I"].to_numpy(), d["mu"].to_numpy(), sigma=d["mu_err"].to_numpy(),
                           p0=[0.1, 0.4, 0.1], absolute_sigma=True)
    err = np.sqrt(np.diag(pcov))
    p_star = d["p_star"].mean()
    print(f"p* {p_star:.0e}: mu_0 {popt[0]:.3f} +- {err[0]:.3f}, mu_inf {popt[1]:.3f} +- {err[1]:.3f}, "
          f"I_0 {popt[2]:.3f} +- {err[2]:.3f}")
    ax.errorbar(d["I"], d["mu"], d["mu_err"], fmt="o", ms=4, label=f"p* = {p_star:.0e}")
    grid = np.logspace(np.log10(d["I"].min()), np.log10(d["I"].max()), 50)
    ax.plot(grid, mu_of_i(grid, *popt), "k-", lw=0.7)
ax.set_xscale("log")
ax.set_xlabel("inertial number I")
ax.set_ylabel("mu")
ax.legend(fontsize=8)
fig.tight_layout()"""),
]


def build():
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    for kind, text in CELLS:
        nb.cells.append(nbformat.v4.new_markdown_cell(text) if kind == "markdown" else nbformat.v4.new_code_cell(text))
    return nb


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "examples" / "cgkit_tour.ipynb"
    nb = build()
    t = time.perf_counter()
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    print(f"executed in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    nbformat.write(nb, out)


if __name__ == "__main__":
    main()
