"""Two runs at one imposed shear stress: the shear rate each holds against
strain (docs/reproduction.md, "At imposed shear stress").

Usage: python3 data/stress_bistability.py OUT.png RUN LABEL [RUN LABEL ...]

Reads each run's series.parquet and draws its shear rate (log scale)
against strain, with the mean over the second half of the series and its
spread printed per run. Needs polars and matplotlib.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import polars as pl


def main():
    out, pairs = sys.argv[1], sys.argv[2:]
    if not pairs or len(pairs) % 2:
        sys.exit(__doc__)
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for run, label in zip(pairs[::2], pairs[1::2]):
        d = pl.read_parquet(os.path.join(run, "series.parquet"))
        strain, rate, tau = d["strain"], d["shear_rate"], d["tau"]
        half = d.filter(pl.col("strain") > strain.max() / 2)
        print(f"{label}: strain {strain.max():.1f}; second half: rate {half['shear_rate'].mean():.3e} "
              f"(spread {half['shear_rate'].std():.1e}), tau {half['tau'].mean():.4f}")
        ax.plot(strain, rate, lw=1.0, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("shear rate γ̇  (1/tᵤ)")
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=150)


if __name__ == "__main__":
    main()
