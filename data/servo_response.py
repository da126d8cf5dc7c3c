"""The pressure servo's step response, against the fixed-volume run it
should reproduce (docs/physics.md, "Imposed pressure").

Usage: CG=target/release/cg python3 data/servo_response.py OUT [--model FILE]
           [--phi 0.6] [--rate 0.01] [--n 300] [--strain 5] [--seed 1]
           [--step 0.03] [--servo-strain 5]

Runs the fixed-volume point (phi, rate), reads its pressure p with
`cg analyse --json`, then runs the pressure control at that p from phi -
step and from phi + step, and prints for each start: where the smoothed
phi (means of ten series rows, 0.1 strain units) first comes within a fifth
of the step of its final mean (settling), how far it goes past that mean
(overshoot, as a fraction of the step), the row-to-row spread of phi over
the second half (noise), and the volume fraction `cg analyse` returns, with
its error, against the imposed phi. Runs go under OUT (kept, so a second
call only reads them).
"""
import argparse
import json
import os
import subprocess

import polars as pl

CG = os.environ.get("CG", "cg")


def run(out, args, extra):
    if not os.path.exists(os.path.join(out, "status.json")):
        cmd = [CG, "run", "--out", out, "--n", str(args.n), "--rate", str(args.rate),
               "--strain", str(args.strain), "--seed", str(args.seed), "--snapshot-every", "1"]
        if args.model:
            cmd += ["--config", args.model]
        subprocess.run(cmd + extra, check=True, stdout=subprocess.DEVNULL)
    return json.loads(subprocess.run([CG, "analyse", "--json", "--no-structure", out],
                                     check=True, capture_output=True, text=True).stdout)


def response(out, start):
    d = pl.read_parquet(os.path.join(out, "series.parquet"))
    strain, phi = d["strain"].to_list(), d["phi"].to_list()
    curve = [(strain[k + 9], sum(phi[k:k + 10]) / 10) for k in range(1, len(phi) - 9, 10)]
    tail = curve[len(curve) // 2:]
    end = sum(c[1] for c in tail) / len(tail)
    step = end - start
    settled = next((c[0] for c in curve if abs(c[1] - end) < 0.2 * abs(step)), None)
    overshoot = max(0.0, max((c[1] - end) * (1 if step > 0 else -1) for c in curve))
    half = [x for x, s in zip(phi, strain) if s > strain[-1] / 2]
    mean = sum(half) / len(half)
    noise = (sum((x - mean) ** 2 for x in half) / len(half)) ** 0.5
    return settled, overshoot / abs(step), noise


def main():
    a = argparse.ArgumentParser()
    a.add_argument("out")
    a.add_argument("--model")
    a.add_argument("--phi", type=float, default=0.6)
    a.add_argument("--rate", type=float, default=0.01)
    a.add_argument("--n", type=int, default=300)
    a.add_argument("--strain", type=float, default=5.0)
    a.add_argument("--seed", type=int, default=1)
    a.add_argument("--step", type=float, default=0.03)
    a.add_argument("--servo-strain", type=float, default=5.0)
    args = a.parse_args()
    os.makedirs(args.out, exist_ok=True)
    tag = f"phi{args.phi}_rate{args.rate}"
    fixed = run(os.path.join(args.out, f"{tag}_volume"), args, ["--phi", str(args.phi)])
    p = fixed["p"]
    print(f"fixed volume: phi {args.phi}, p {p:.5g} +- {fixed['p_err']:.2g}, "
          f"mu {fixed['mu']:.4f} +- {fixed['mu_err']:.4f}, I {fixed['I']:.3g}")
    print("start   settled(strain)  overshoot  noise   phi returned        mu returned")
    for start in (args.phi - args.step, args.phi + args.step):
        out = os.path.join(args.out, f"{tag}_from{start:.3f}_s{args.servo_strain}")
        s = run(out, args, ["--phi", f"{start:.3f}", "--pressure", repr(p),
                            "--servo-strain", str(args.servo_strain)])
        settled, over, noise = response(out, start)
        print(f"{start:.3f}   {settled if settled is not None else 'never':>15}  "
              f"{100 * over:8.0f} %  {noise:.4f}  {s['phi']:.4f} +- {s['phi_err']:.4f}  "
              f"{s['mu']:.4f} +- {s['mu_err']:.4f}  (steady {s['steady']})")


if __name__ == "__main__":
    main()
