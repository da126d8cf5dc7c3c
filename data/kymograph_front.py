"""Where the layers start: the density contrast of a `cg profile --every S`
table in each quarter of the box height, and the strain at which each
quarter's contrast is halfway from its start to its end (docs/reproduction.md,
"Where the layers start").

Usage: python3 data/kymograph_front.py PROFILE.parquet

The contrast is the standard deviation of the volume fraction over the
quarter's bins; "start" is the mean of the first three windows, "end" of
the last twenty. Needs polars and numpy.
"""
import sys

import numpy as np
import polars as pl


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    t = pl.read_parquet(sys.argv[1]).filter(pl.col("window") > 0)
    y_all = t["y"].unique().sort().to_numpy()
    ly = y_all[-1] + 0.5 * (y_all[1] - y_all[0])
    rows = []
    for _, g in t.group_by("window", maintain_order=True):
        y, f = g["y"].to_numpy(), g["volume_fraction"].to_numpy()
        rows.append([g["strain_from"][0]] + [f[(y >= k * ly / 4) & (y < (k + 1) * ly / 4)].std() for k in range(4)])
    a = np.array(rows)
    start, end = a[:3, 1:].mean(0), a[-20:, 1:].mean(0)
    for k in range(4):
        half = start[k] + 0.5 * (end[k] - start[k])
        at = a[np.argmax(a[:, k + 1] > half), 0]
        print(f"quarter {k} (y {k * ly / 4:.1f} to {(k + 1) * ly / 4:.1f}): contrast {start[k]:.4f} -> {end[k]:.4f}, "
              f"halfway at strain {at:.1f}")


if __name__ == "__main__":
    main()
