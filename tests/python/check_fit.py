"""Refit `cg fit --json`'s points with scipy's curve_fit and compare.

Usage: check_fit.py FIT.json

For every group that cg fitted, scipy.optimize.curve_fit (its default
Levenberg-Marquardt, absolute_sigma=False: the covariance scaled by the
reduced chi-square, as cg's) is started a little away from cg's values on
the same points, features and error bars. The values must agree to 1e-4 of
their standard errors and the errors to 1e-4 relative: both codes minimise
the same chi-square and report the same covariance, so only the stopping
rule separates them. Prints "ok: ..." or exits 1 naming the difference.
"""

import json
import sys

import numpy as np
from scipy.optimize import curve_fit


def bagnold(x, b):
    return b * x[0] ** 2


def shi(x, mu0, muinf, i0, ps0):
    return (mu0 + (muinf - mu0) / (1.0 + i0 / x[0])) * (1.0 - np.sqrt(x[1] / ps0))


def jamming(x, ln_a, phi_j, beta):
    return ln_a - beta * np.log(phi_j - x[0])


def drag_plateau(x, a):
    return a * x[0]


def dilatancy(x, phi_c, i_phi, ps_phi):
    return phi_c * (1.0 - x[0] / i_phi) * (1.0 + x[1] / ps_phi)


MODELS = {
    "bagnold": bagnold,
    "shi": shi,
    "jamming": jamming,
    "drag-plateau": drag_plateau,
    "dilatancy": dilatancy,
}


def main():
    doc = json.load(open(sys.argv[1]))
    f = MODELS[doc["model"]]
    checked = []
    for g in doc["fits"]:
        if "Ok" not in g["fit"]:
            continue
        ours = g["fit"]["Ok"]
        values = np.array(ours["values"])
        errors = np.array(ours["errors"])
        pts = g["data"]
        x = np.array([p["features"] for p in pts]).T
        y = np.array([p["y"] for p in pts])
        sigma = np.array([p["sigma"] for p in pts])
        # a start near cg's answer, but not on it (phi_J kept above the data)
        p0 = values * 1.02
        if doc["model"] == "jamming":
            p0[1] = values[1] + 0.1 * (values[1] - x[0].max())
        popt, pcov = curve_fit(
            f, x, y, p0=p0, sigma=sigma, absolute_sigma=False,
            xtol=1e-14, ftol=1e-14, gtol=1e-14, maxfev=100000,
        )
        perr = np.sqrt(np.diag(pcov))
        shift = np.abs(popt - values) / errors
        rel = np.abs(perr / errors - 1.0)
        if shift.max() > 1e-4 or rel.max() > 1e-4:
            print(
                f"phi {g['phi']}: scipy {popt} +- {perr}, cg {values} +- {errors}",
                file=sys.stderr,
            )
            sys.exit(1)
        checked.append(f"{doc['model']} phi {g['phi']}: {shift.max():.1e} sigma, errors {rel.max():.1e}")
    if not checked:
        print("no group was fitted: nothing to compare", file=sys.stderr)
        sys.exit(1)
    print("ok: " + "; ".join(checked))


if __name__ == "__main__":
    main()
