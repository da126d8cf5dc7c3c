"""Runs at one imposed shear stress: the shear rate each holds and its layer
order, against strain (docs/reproduction.md, "At imposed shear stress").

Usage: CG=target/release/cg [COLUMN=phi] python3 data/stress_bistability.py OUT.png RUN LABEL [RUN LABEL ...]

Reads each run's series.parquet (the rate, or the column COLUMN names:
`phi` for a run at imposed pressure) and `cg layers RUN --json` (the
layer order at the dominant layer count of every snapshot), draws both
against strain in two panels, and prints per run the column's mean over
the last third of its series and the order at its end. Needs polars and
matplotlib.
"""
import json
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import polars as pl

CG = os.environ.get("CG", "cg")
COLUMN = os.environ.get("COLUMN", "shear_rate")


def main():
    out, pairs = sys.argv[1], sys.argv[2:]
    if not pairs or len(pairs) % 2:
        sys.exit(__doc__)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.0, 5.4), sharex=True)
    for run, label in zip(pairs[::2], pairs[1::2]):
        d = pl.read_parquet(os.path.join(run, "series.parquet"))
        layers = json.loads(subprocess.run([CG, "layers", run, "--json"], check=True,
                                           capture_output=True, text=True).stdout)
        ev = layers["evolution"]
        last = d.filter(pl.col("strain") > 2 * d["strain"].max() / 3)
        print(f"{label}: strain {d['strain'].max():.1f}; last third: {COLUMN} {last[COLUMN].mean():.4g} "
              f"(spread {last[COLUMN].std():.1e}), tau {last['tau'].mean():.4f}; "
              f"layer order at the end {ev[-1]['order_at_dominant']:.3f} ({ev[-1]['layer_count']} layers)")
        top.plot(d["strain"], d[COLUMN], lw=1.0, label=label)
        bottom.plot([e["strain"] for e in ev], [e["order_at_dominant"] for e in ev], lw=1.0, label=label)
    if COLUMN == "shear_rate":
        top.set_yscale("log")
        top.set_ylabel("shear rate γ̇  (1/tᵤ)")
    else:
        top.set_ylabel(COLUMN)
    top.legend(frameon=False, fontsize=8)
    bottom.axhline(0.2, ls="--", lw=0.8, color="grey")
    bottom.set_ylabel("layer order (dominant count)")
    bottom.set_xlabel("strain γ")
    fig.tight_layout()
    fig.savefig(out, dpi=150)


if __name__ == "__main__":
    main()
