"""One row per layering run: what sets it apart (phi, rate, N, size width,
box shape, drag, time step) and what it did (layers, order, onset, the
strongest planes along any direction the shear keeps and their onset,
crossings, viscosity before and after), for the mechanism table and the phase diagram of
docs/reproduction.md ("Where layering happens").

    python3 data/layering_table.py RUN [RUN ...] [--csv OUT.csv]

Each RUN is a run folder (or a sweep folder: its runs). The structure comes
from `cg layers RUN --json` (the `cg` on PATH, or CG=path/to/cg) over its
default window, the second half of the run; eta = tau / rate from
series.parquet in 10-strain means. Needs polars.
"""

import json
import os
import subprocess
import sys
import tomllib

import polars as pl


def runs(paths):
    for p in paths:
        if os.path.exists(os.path.join(p, "run.toml")):
            yield p
        else:
            for name in sorted(os.listdir(p)):
                q = os.path.join(p, name)
                if os.path.exists(os.path.join(q, "run.toml")):
                    yield q


def row(run, cg):
    with open(os.path.join(run, "run.toml"), "rb") as f:
        params = tomllib.load(f)
    s, sh, nu = params["system"], params["shear"], params["numerics"]
    layers = json.loads(
        subprocess.run([cg, "layers", run, "--json"], check=True, capture_output=True, text=True).stdout
    )
    series = pl.read_parquet(os.path.join(run, "series.parquet"))
    rate = sh["rate"]
    end = series["strain"].max()
    means = []
    lo = 0.0
    while lo + 10.0 <= end + 1e-3:
        w = series.filter((pl.col("strain") > lo) & (pl.col("strain") <= lo + 10.0))
        means.append((w["tau"] / rate).mean())
        lo += 10.0
    planes = layers.get("planes") or {}
    shape = s.get("box_shape", [1.0, 1.0, 1.0])
    return {
        # the sweep's folder and the run's: point names repeat across sweeps
        "run": "/".join(os.path.normpath(run).split(os.sep)[-2:]),
        "phi": s["phi"],
        "rate": rate,
        "n": s["n"],
        "seed": s["seed"],
        "polydispersity": s["polydispersity"],
        "box_y_over_x": shape[1] / shape[0],
        "drag": sh["background_drag"],
        "steps_per_contact": nu["steps_per_contact"],
        "strain": end,
        "layered": layers["layered"],
        "layer_count": layers["layer_count"],
        "layer_order": layers["layer_order"],
        "onset_strain": layers["onset_strain"],
        "crossings": layers["crossings_per_strain"],
        "planes_order": planes.get("order"),
        "planes_tilt": planes.get("tilt_degrees"),
        "planes_counts": f"{planes.get('count_y')},{planes.get('count_z')}" if planes else None,
        "planes_random": planes.get("random_level"),
        "planes_onset": planes.get("onset_strain"),
        "eta_first10": means[0] if means else None,
        "eta_last10": means[-1] if means else None,
        "eta_drop": means[0] / means[-1] if len(means) > 1 else None,
        "eta_10": " ".join(f"{m:.3g}" for m in means),
    }


def main(argv):
    csv = None
    if "--csv" in argv:
        k = argv.index("--csv")
        csv = argv[k + 1]
        argv = argv[:k] + argv[k + 2:]
    if not argv:
        sys.exit(__doc__)
    cg = os.environ.get("CG", "cg")
    rows = [row(r, cg) for r in runs(argv)]
    table = pl.DataFrame(rows)
    if csv:
        table.write_csv(csv)
    fmt = lambda v, p=3: "-" if v is None else (f"{v:.{p}g}" if isinstance(v, float) else str(v))
    cols = ["run", "polydispersity", "box_y_over_x", "drag", "layered", "layer_count", "layer_order",
            "onset_strain", "crossings", "planes_order", "planes_tilt", "planes_onset", "eta_first10", "eta_last10", "eta_drop"]
    print("| " + " | ".join(cols) + " | eta, 10-strain means |")
    print("|" + "---|" * (len(cols) + 1))
    for r in rows:
        print("| " + " | ".join(fmt(r[c]) for c in cols) + f" | {r['eta_10']} |")


if __name__ == "__main__":
    main(sys.argv[1:])
