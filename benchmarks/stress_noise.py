"""How much an REV's stress moves between two calls that should give the same answer, against
how much a perturbation PM moves it: the measurement behind the PM and min_iterations warnings
(docs/scale.md).

For each REV of a selected.h5, at rest and after 0.2 % of axial compression:

* noise: the REV is relaxed to level LE (a call with h = 0); then two more h = 0 calls, with
  min_iterations M and M + 1000, start from that state. Both end "in equilibrium at LE", so the
  spread of their stresses, |Δσ| / σ0 (largest component), is what LE leaves undetermined;
* response: one call with h = -PM e_yy (PM = 1.5e-5, the paper's) from the same state:
  E_yy = |Δσ_yy| / PM, the stiffness a perturbed tangent measures;
* what the minimum buys: one load step of the paper's initial size (axial strain 2.5e-4) from
  the same state, ended at the first equilibrium check (min_iterations 100) against ended after
  min_iterations M: ``step_drift`` = |Δσ| / σ0 between the two.

The smallest PM whose response stands above the noise is PM_min = noise / E_yy.

    python benchmarks/stress_noise.py results/paper/selected.h5 [--LE 1 2 3] [--M 1000 10000]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from femdem_cli.dem.rev import PointParams, rev_point
from femdem_cli.io.revs_file import load_revs


def _call(st, h, mat, le, m):
    sig, new, stats = rev_point(st, np.asarray(h, float), mat, PointParams(1e-4, le, m, 200_000, 100))
    return sig, new, stats


def measure(path: str, levels, minima, pm: float = 1.5e-5) -> list[dict]:
    rows = []
    for label, st, mat, _ in load_revs(path, None):
        p = mat.pressure
        for stage, pre in (("rest", 0.0), ("0.2% axial", -2e-3)):
            _, s0, _ = _call(st, [[0, 0], [0, pre]], mat, 2, 10_000)
            for le in levels:
                _, base, _ = _call(s0, np.zeros((2, 2)), mat, le, 10_000)
                step = [[0, 0], [0, -2.5e-4]]
                first = _call(base, step, mat, le, 100)
                for m in minima:
                    a, _, sa = _call(base, np.zeros((2, 2)), mat, le, m)
                    b, _, _ = _call(base, np.zeros((2, 2)), mat, le, m + 1000)
                    r, _, _ = _call(base, [[0, 0], [0, -pm]], mat, le, m)
                    full = _call(base, step, mat, le, m)
                    noise = float(np.abs(a - b).max()) / p
                    e_yy = abs(r[1, 1] - a[1, 1]) / pm / p
                    rows.append({"rev": label, "stage": stage, "LE": le, "min_iterations": m,
                                 "noise": noise, "E_yy": e_yy, "PM_min": noise / e_yy,
                                 "step_drift": float(np.abs(full[0] - first[0]).max()) / p,
                                 "step_steps_first_check": first[2].steps,
                                 "step_reached_first_check": first[2].equilibrium_reached})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("selected")
    ap.add_argument("--LE", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--M", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--json")
    a = ap.parse_args()
    rows = measure(a.selected, a.LE, a.M)
    print("| REV | stage | LE | min_it | noise |Δσ|/σ0 | E_yy/σ0 | PM_min | step drift vs first check "
          "| steps to first check (LE met) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['rev']} | {r['stage']} | {r['LE']} | {r['min_iterations']} | {r['noise']:.2e} | "
              f"{r['E_yy']:.0f} | {r['PM_min']:.1e} | {r['step_drift']:.2e} | "
              f"{r['step_steps_first_check']} ({r['step_reached_first_check']}) |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
