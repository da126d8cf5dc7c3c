"""The flow curve at imposed shear stress, swept up and down (chained
sweeps, docs/reproduction.md "At imposed shear stress"), with the
fixed-rate runs of the same system for reference.

Usage: python3 data/stress_chain_055.py OUT.png LABEL=SUMMARY [LABEL=SUMMARY ...] [fixed=SUMMARY ...]

Each SUMMARY is a `summary.parquet` of `cg sweep`: a chain's (LABEL names
it in the legend: up, down, high, ...) or, labelled `fixed`, fixed-rate runs
drawn as crosses. The committed ones are data/stress_chain_055_{up,down,high}_summary.parquet
and data/mercury_layering_summary.parquet. A chain's points are joined in
their order (the k00_, k01_, ... of their names) with arrows; marker
colour is the layer order over each point's steady window; open markers
are points whose window is not steady. Prints one line per point. Needs
polars and matplotlib.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import polars as pl


def main():
    if len(sys.argv) < 3 or not all("=" in a for a in sys.argv[2:]):
        sys.exit(__doc__)
    out = sys.argv[1]
    given = [a.split("=", 1) for a in sys.argv[2:]]
    chains = [(label, path) for label, path in given if label != "fixed"]
    fixed = [path for label, path in given if label == "fixed"]
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    cmap = plt.get_cmap("viridis")
    styles = ["-", "--", ":", "-."]
    markers = ["o", "s", "^", "D"]
    for k, (label, path) in enumerate(chains):
        ls, marker = styles[k % 4], markers[k % 4]
        d = pl.read_parquet(path).sort("name")
        print(f"{label}:")
        for r in d.iter_rows(named=True):
            print(f"  {r['name']}: tau {r['tau']:.4f} +- {r['tau_err']:.4f}, rate {r['shear_rate']:.3e} "
                  f"+- {r['shear_rate_err'] or 0:.1e}, eta {r['eta']:.2f}, layer order {r['layer_order']}, "
                  f"strain {r['strain_total']:.1f}, steady {r['steady']}, status {r['status']}")
        x, y = d["tau"].to_list(), d["shear_rate"].to_list()
        ax.plot(x, y, linestyle=ls, color="0.5", lw=0.8, marker=marker,
                mfc="none", mec="0.5", ms=5, label=f"{label}-sweep")
        for k in range(len(x) - 1):
            ax.annotate("", xy=(x[k + 1], y[k + 1]), xytext=(x[k], y[k]),
                        arrowprops=dict(arrowstyle="->", color="0.4", lw=0.8))
        for r in d.iter_rows(named=True):
            order = r["layer_order"] if r["layer_order"] is not None else 0.0
            c = cmap(min(max(order, 0.0), 1.0))
            ax.plot(r["tau"], r["shear_rate"], marker, ms=7,
                    mfc=c if r["steady"] else "none", mec=c, mew=1.5)
    for path in fixed:
        d = pl.read_parquet(path).sort("shear_rate")
        ax.plot(d["tau"], d["shear_rate"], "x", color="k", ms=6, label="fixed rate" if path == fixed[0] else None)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=ax, label="layer order")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("shear stress τ")
    ax.set_ylabel("shear rate γ̇")
    ax.set_title("φ 0.55, the paper's model, N = 1000: imposed τ up and down")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=130)


if __name__ == "__main__":
    main()
