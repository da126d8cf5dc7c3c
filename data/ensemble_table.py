"""The ensemble table: pressure-controlled runs against the fixed-volume runs
whose pressures they were given (docs/physics.md, "Imposed pressure").

Usage: python3 data/ensemble_table.py VOLUME_SUMMARY PRESSURE_SUMMARY

Each argument is a sweep folder or its summary.parquet. Every
pressure-controlled row is matched to the fixed-volume row whose p is
nearest its target. The returned phi is compared with the imposed one
within the combined error: its own `phi_err` and the share of the
fixed-volume pressure's error, `phi sigma_p / (p G)`, with `G = d ln p /
d ln phi` from the fixed-volume rows' neighbours (log-log differences).
mu is compared within the two errors in quadrature. `z` is the difference
over the combined error.
"""
import math
import os
import sys

import polars as pl


def table(path):
    if os.path.isdir(path):
        path = os.path.join(path, "summary.parquet")
    return pl.read_parquet(path).sort("phi")


def main():
    volume, pressure = table(sys.argv[1]), table(sys.argv[2])
    v = volume.filter(pl.col("control") == "volume").to_dicts()
    lphi = [math.log(r["phi"]) for r in v]
    lp = [math.log(r["p"]) for r in v]

    def stiffness(k):
        a, b = max(k - 1, 0), min(k + 1, len(v) - 1)
        return (lp[b] - lp[a]) / (lphi[b] - lphi[a]) if b > a else float("nan")

    print("| imposed phi | p (fixed volume) | G | mu (fixed volume) | returned phi | z | mu | z | steady |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in pressure.filter(pl.col("control") == "pressure").sort("pressure_target").to_dicts():
        k = min(range(len(v)), key=lambda j: abs(v[j]["p"] - r["pressure_target"]))
        f, g = v[k], stiffness(k)
        share = f["phi"] * f["p_err"] / (f["p"] * g)
        phi_sigma = math.hypot(r["phi_err"], share)
        mu_sigma = math.hypot(r["mu_err"], f["mu_err"])
        print(f"| {f['phi']:.3f} | {f['p']:.4g} +- {f['p_err']:.2g} | {g:.1f} | "
              f"{f['mu']:.4f} +- {f['mu_err']:.4f} | {r['phi']:.4f} +- {r['phi_err']:.4f} | "
              f"{(r['phi'] - f['phi']) / phi_sigma:+.1f} | {r['mu']:.4f} +- {r['mu_err']:.4f} | "
              f"{(r['mu'] - f['mu']) / mu_sigma:+.1f} | {r['steady']} |")


if __name__ == "__main__":
    main()
