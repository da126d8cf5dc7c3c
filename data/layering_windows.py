"""Viscosity and pressure of a layering run before and after its onset:
the transient (from strain 5 to the onset) and the layered steady window
(from 20 strain units past the onset to the end), each with a block
standard error, so that the steady flow curve at phi 0.55 uses the layered
window and the transient is reported apart (docs/reproduction.md).

    python3 data/layering_windows.py RUN [RUN ...]

Each RUN is a run folder; its onset strain comes from `cg layers RUN
--json` (the `cg` on PATH, or CG=path/to/cg). Needs polars.
"""

import json
import math
import os
import subprocess
import sys

import polars as pl


def block_error(x, blocks=10):
    """Standard error of the mean from `blocks` contiguous blocks (the
    window is long against the correlation time: 20 to 80 strain units
    against a few)."""
    n = len(x) // blocks
    if n < 1:
        return float("nan")
    means = [sum(x[k * n:(k + 1) * n]) / n for k in range(blocks)]
    m = sum(means) / blocks
    return math.sqrt(sum((v - m) ** 2 for v in means) / (blocks * (blocks - 1)))


def window(series, rate, lo, hi):
    w = series.filter((pl.col("strain") >= lo) & (pl.col("strain") <= hi))
    eta = (w["tau"] / rate).to_list()
    p = w["p"].to_list()
    if not eta:
        return None
    return (sum(eta) / len(eta), block_error(eta), sum(p) / len(p), block_error(p), lo, hi)


def main(runs):
    cg = os.environ.get("CG", "cg")
    print("| run | seed | onset strain | layer order | eta, strain 5 to onset | eta, layered window | p before | p layered | window |")
    print("|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        layers = json.loads(subprocess.run([cg, "layers", run, "--json"], check=True, capture_output=True, text=True).stdout)
        params = json.loads(subprocess.run([cg, "analyse", run, "--json", "--no-structure"], check=True, capture_output=True, text=True).stdout)
        rate, seed = params["shear_rate"], params["seed"]
        series = pl.read_parquet(os.path.join(run, "series.parquet"))
        end = series["strain"].max()
        onset = layers.get("onset_strain")
        before = window(series, rate, 5.0, onset if onset is not None else end)
        after = window(series, rate, onset + 20.0, end) if onset is not None else None
        fmt = lambda w, k: f"{w[k]:.3g} ± {w[k + 1]:.2g}" if w else ""
        print(
            f"| {os.path.basename(run.rstrip('/'))} | {seed} | {onset if onset is None else f'{onset:.1f}'} | "
            f"{layers['layer_order']:.3f} | {fmt(before, 0)} | {fmt(after, 0)} | {fmt(before, 2)} | {fmt(after, 2)} | "
            f"{after[4]:.0f} to {after[5]:.0f} |" if after else "|"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
