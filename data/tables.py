"""The tables of docs/reproduction.md, printed as Markdown from the
committed sweep summaries (data/*_summary.parquet):

    python3 data/tables.py

Needs polars (tests/python/requirements.txt). Each summary is the
`summary.parquet` of the sweep named in its file name, copied here after
`cg sweep ... --summarise`.
"""

import math
import pathlib

import polars as pl

DATA = pathlib.Path(__file__).parent
GAMMA_N = 2157.124  # `cg contact`
MEAN_MASS = 8610.29  # expected particle mass <m>, docs/physics.md


def load(*names):
    frames = []
    for n in names:
        path = DATA / f"{n}_summary.parquet"
        if path.exists():
            frames.append(pl.read_parquet(path).with_columns(pl.lit(n).alias("sweep")))
    return pl.concat(frames, how="diagonal_relaxed") if frames else None


def fmt(v, err=None, star=False):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    s = f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return s + ("*" if star else "")


def grid(df, value, title):
    rates = sorted(df["shear_rate"].unique().to_list())
    phis = sorted(df["phi"].unique().to_list())
    print(f"\n{title}\n")
    print("|phi \\ rate | " + " | ".join(f"{r:g}" for r in rates) + " |")
    print("|---" * (len(rates) + 1) + "|")
    for f in phis:
        row = []
        for r in rates:
            sel = df.filter((pl.col("phi") == f) & (pl.col("shear_rate") == r))
            if sel.height == 0:
                row.append("")
                continue
            # the longest run of a point wins (a seed-1 run extended, say)
            sel = sel.sort("strain_total", descending=True).head(1)
            steady = bool(sel["steady"][0])
            v = sel[value][0]
            layered = sel["layered"][0]
            row.append(fmt(v, star=not steady) + (" (L)" if layered else ""))
        print(f"| {f:.2f} | " + " | ".join(row) + " |")


TABLE2_RATES = [5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3, 5e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0, 10.0]
TABLE2_PHI = [0.55, 0.58, 0.59, 0.62, 0.63, 0.64, 0.65]
PAPERS_LABEL = "affine, fluctuating dashpot, drag 215.7"


def figure_summaries():
    """The summaries data/paper_figures.txt lists, in its order, each with
    its time step: the summary's own (version 4 on), else the file's
    (t_c/20 where the sweep's name says tc20)."""
    frames = []
    for k, line in enumerate(open(DATA / "paper_figures.txt")):
        name = line.split("#")[0].strip()
        if not name:
            continue
        df = pl.read_parquet(DATA / name)
        named = pl.lit(20.0 if "tc20" in name else 50.0)
        own = pl.col("steps_per_contact") if "steps_per_contact" in df.columns else pl.lit(None)
        frames.append(
            df.with_columns(
                pl.lit(name).alias("file"),
                pl.lit(k).alias("order"),
                pl.coalesce(own.cast(pl.Float64), named).alias("steps_per_contact"),
            )
        )
    return pl.concat(frames, how="diagonal_relaxed")


def table2():
    """Table 2's 91 points under the paper's model: eta of the run the
    figures draw (the largest N, then the longest, then the first listed),
    with its N, seeds, time step, steadiness and layering."""
    df = figure_summaries().filter(pl.col("model") == PAPERS_LABEL)
    print("\nTable 2 under the paper's model: eta of the run drawn; * not steady, L layered, "
          "(u) errors unreliable; [N, xS for S seeds at that point, /20 for dt t_c/20 (else t_c/50)]\n")
    print("|phi \\ rate | " + " | ".join(f"{r:g}" for r in TABLE2_RATES) + " |")
    print("|---" * (len(TABLE2_RATES) + 1) + "|")
    have = 0
    for f in TABLE2_PHI:
        row = []
        for r in TABLE2_RATES:
            sel = df.filter((pl.col("phi") == f) & (pl.col("shear_rate") == r) & (pl.col("status") == "finished"))
            if sel.height == 0:
                row.append("")
                continue
            have += 1
            # the figures' rule: the largest N, the longest (to rounding),
            # the finer time step (t_c/50, the paper's), the first listed
            sel = sel.with_columns(
                pl.col("strain_total").round(4).alias("length"),
                pl.col("steps_per_contact").fill_null(50.0).alias("spc"))
            best = sel.sort(["n", "length", "spc", "order"],
                            descending=[True, True, True, False]).row(0, named=True)
            seeds = sel.filter(pl.col("n") == best["n"])["seed"].n_unique()
            eta = fmt(best["eta"], star=not best["steady"])
            marks = (" L" if best["layered"] else "") + ("" if best["errors_reliable"] else " (u)")
            how = f"{best['n']}" + (f" x{seeds}" if seeds > 1 else "") + (
                " /20" if best["steps_per_contact"] == 20 else "")
            row.append(f"{eta}{marks} [{how}]")
        print(f"| {f:.2f} | " + " | ".join(row) + " |")
    print(f"\n{have} of 91 points have a finished run under the paper's model")


def ours():
    return load("reproduction", "low_rates", "very_low_rates")


def papers():
    return load(
        "mercury_reproduction",
        "mercury_low_rates",
        "mercury_very_low_rates",
        "mercury_layering",
        "mercury_layering_seeds",
    )


def ingredients():
    df = load(
        "mercury_reproduction",
        "mercury_drag_scan",
        "mercury_with_boundary",
        "mercury_with_mass",
        "mercury_with_full",
    )
    if df is None:
        return
    df = df.filter((pl.col("shear_rate") == 1e-3) & (pl.col("phi").is_in([0.55, 0.62])))
    print("\nThe ingredient table (shear rate 1e-3, N = 1000, 20 strain units; (u): error unreliable)\n")
    print("| phi | model | C / gamma_n | eta | mu | T* | drag share | layer order | layered |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in df.sort(["phi", "sweep", "background_drag"]).iter_rows(named=True):
        print(
            f"| {row['phi']:.2f} | {row['model']} | {row['background_drag'] / GAMMA_N:.2f} | "
            f"{fmt(row['eta'])} +- {fmt(row['eta_err'])}{'' if row['errors_reliable'] else ' (u)'}"
            f"{'' if row['steady'] else '*'} | {row['mu']:.3f} | "
            f"{row['T_star']:.2e} | {fmt(row['drag_share'])} | {row['layer_order']:.3f} | "
            f"{'yes' if row['layered'] else 'no'} |"
        )


def collapse():
    """eta / C against St = rate <m> / C, for the runs of the paper's model
    (every drag and rate), per volume fraction."""
    df = load("mercury_reproduction", "mercury_low_rates", "mercury_very_low_rates", "mercury_drag_scan")
    if df is None:
        return
    df = df.filter((pl.col("background_drag") > 0) & (pl.col("model").str.starts_with("affine, fluctuating")))
    df = df.with_columns(
        (pl.col("eta") / pl.col("background_drag")).alias("eta_over_C"),
        (pl.col("shear_rate") * MEAN_MASS / pl.col("background_drag")).alias("St"),
    )
    print("\nThe overdamped picture: eta / C against St = rate <m> / C\n")
    print("| phi | C / gamma_n | rate | St | eta / C | drag share |")
    print("|---|---|---|---|---|---|")
    for row in df.filter(pl.col("phi").is_in([0.55, 0.62])).sort(["phi", "St"]).iter_rows(named=True):
        print(
            f"| {row['phi']:.2f} | {row['background_drag'] / GAMMA_N:.2f} | {row['shear_rate']:g} | "
            f"{row['St']:.3g} | {row['eta_over_C']:.3g} | {row['drag_share']:.2f} |"
        )


SHI = (0.15, 0.42, 0.06, 0.9)  # Shi et al.'s mu_0, mu_inf, I_0, p*_0


def shi_mu(i, p_star):
    mu0, muinf, i0, ps0 = SHI
    return (mu0 + (muinf - mu0) / (1 + i0 / i)) * (1 - math.sqrt(p_star / ps0))


def verdicts():
    """The numbers behind the verdict table's rows that the data decide:
    Shi et al.'s mu against the measured mu in relative terms, and whether
    T* grows with phi at each rate. Steady runs only; the runs are named."""
    for name, df in [("our model", ours()), ("the paper's model", papers())]:
        if df is None:
            continue
        df = df.filter(pl.col("steady"))
        print(f"\nShi et al.'s mu over the measured mu, {name} (steady runs, rates up to 1e-2)\n")
        print("| phi | runs | I | ratio min | ratio max |")
        print("|---|---|---|---|---|")
        for phi in sorted(df["phi"].unique().to_list()):
            sel = df.filter((pl.col("phi") == phi) & (pl.col("shear_rate") <= 1e-2))
            r = [shi_mu(i, ps) / m for i, ps, m in zip(sel["I"], sel["p_star"], sel["mu"]) if m > 0]
            if r:
                print(
                    f"| {phi:.2f} | {sel.height} | {min(sel['I']):.3g} to {max(sel['I']):.3g} | "
                    f"{min(r):.2f} | {max(r):.2f} |"
                )
        print(f"\nT* against phi at each rate, {name}: rises (+) or falls (-) from the lowest to the highest phi\n")
        print("| rate | phi range | T* at lowest phi | T* at highest phi | trend |")
        print("|---|---|---|---|---|")
        for rate in sorted(df["shear_rate"].unique().to_list()):
            sel = df.filter(pl.col("shear_rate") == rate).sort("phi")
            if sel.height < 2:
                continue
            a, b = sel.row(0, named=True), sel.row(sel.height - 1, named=True)
            print(
                f"| {rate:g} | {a['phi']:.2f} to {b['phi']:.2f} | {a['T_star']:.3g} | {b['T_star']:.3g} | "
                f"{'+' if b['T_star'] > a['T_star'] else '-'} |"
            )
        unreliable = df.filter(~pl.col("errors_reliable")).height
        print(f"\n{name}: {unreliable} of {df.height} steady runs have errors_reliable false")


def residuals():
    for name, df in [("ours", ours()), ("the paper's", papers())]:
        if df is None or "energy_residual" not in df.columns:
            print(f"\n{name}: no energy account in these summaries")
            continue
        r = df.filter(pl.col("energy_residual").is_not_null())["energy_residual"].abs()
        if r.len():
            print(
                f"\nenergy residual, {name} model: {r.len()} runs, median {r.median():.1e}, "
                f"largest {r.max():.1e}"
            )


if __name__ == "__main__":
    table2()
    o, p = ours(), papers()
    if o is not None:
        grid(o, "eta", "eta, our model (boundary drive, no drag); * not steady, (L) layered")
    if p is not None:
        grid(p, "eta", "eta, the paper's model (affine drive, fluctuating dashpot, drag 0.1 gamma_n)")
        grid(p, "mu", "mu, the paper's model")
        grid(p, "T_star", "T*, the paper's model")
    ingredients()
    collapse()
    verdicts()
    residuals()
