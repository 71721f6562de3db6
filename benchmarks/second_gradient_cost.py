"""What the second gradient costs the explicit scheme: the stable time step against r and D,
and the seconds of its force against the rest of a macro step.

The explicit time step is safety · 2/(√(ω²_law + λ_sg) √(1+α)), λ_sg = λ_max(M⁻¹ K_sg)
(fem/explicit.stiffness_bound): printed as dt over the unregularised one for a grid of r/E
and D. The cost: the median over repeated macro steps of (a) the whole macro step, (b) the
second-gradient force alone (two sparse products, the 4-column triangular solves and the
transposed products: ``SecondGradient.force_flat``), with the softening law (whose
return map is the material's share here; an REV's is 10²–10³ times more).

Usage: ``python benchmarks/second_gradient_cost.py [--meshes 10 20 40]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from femdem_cli.config.fem_biaxial import FemBiaxialConfig  # noqa: E402
from femdem_cli.experiments.fem_biaxial import build_simulation  # noqa: E402
from femdem_cli.fem import explicit as ex  # noqa: E402

E = 1000.0


def config(nx: int, reg: dict | None) -> FemBiaxialConfig:
    fem = {"scheme": "explicit", "explicit": {"transit_strain": 2e-4, "row_every": 1e-3}}
    if reg:
        fem["regularisation"] = {"kind": "second_gradient", **reg}
    return FemBiaxialConfig.model_validate({
        "name": "cost", "mesh": {"width": 1.0, "height": 2.0, "nx": nx, "ny": 2 * nx},
        "pattern": {"kind": "homogeneous", "labels": ["soft"]},
        "material": {"kind": "softening_plasticity", "E": E, "nu": 0.3, "yield_stress": 2.0,
                     "softening_modulus": 20.0, "residual_yield_stress": 1.0,
                     "weak": {"at": [0.5, 1.0], "factor": 0.95}},
        "loading": {"confining_pressure": 1.0, "max_axial_strain": 0.01}, "fem": fem})


def time_step_table(nx: int) -> None:
    base = build_simulation(config(nx, None))
    base.initial_record()
    dt0 = base.state.dt
    print(f"{nx}x{2 * nx}: dt without regularisation {dt0:.4g}; dt ratio with it:")
    print("| r/E | D = 0.004 | D = 0.04 | D = 0.4 |")
    print("|---|---|---|---|")
    for ro in (0.1, 0.5, 1.0, 2.0, 10.0):
        cells = []
        for d in (0.004, 0.04, 0.4):
            sim = build_simulation(config(nx, {"D": d, "r": ro * E}))
            sim.initial_record()
            cells.append(f"{sim.state.dt / dt0:.3f}")
        print(f"| {ro:g} | " + " | ".join(cells) + " |")


def step_cost(nx: int, reg: dict, steps: int = 60) -> None:
    sim = build_simulation(config(nx, reg))
    sim.initial_record()
    p = sim.problem
    s = sim.state
    fr = ex.frame(p, s.u, s.law_state["stress"])
    whole, force, law = [], [], []
    for i in range(steps):
        t0 = time.perf_counter()
        st = ex.macro_step(p, s, fr, np.inf, refresh=(i == 0))
        whole.append(time.perf_counter() - t0)
        law.append(st.material_time)
        s, fr = st.state, st.frame
        t0 = time.perf_counter()
        p.sg.force_flat(s.u)
        force.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    p.sg.max_eigenvalue(p.inv_m, p.free)        # cached: the first call was in initial_record
    once = build_simulation(config(nx, reg))
    t1 = time.perf_counter()
    once.problem.sg.max_eigenvalue(once.problem.inv_m, once.problem.free)
    lanczos = time.perf_counter() - t1
    w, f, m = (float(np.median(x)) for x in (whole, force, law))
    print(f"{nx}x{2 * nx}: macro step {1e3 * w:.2f} ms, of which the second-gradient force "
          f"{1e3 * f:.2f} ms ({100 * f / w:.0f} %), the law {1e3 * m:.2f} ms; the time-step "
          f"eigenvalue (once per run) {lanczos:.2f} s; setup {t1 - t0:.2f} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", type=int, nargs="+", default=[10, 20, 40])
    a = ap.parse_args(argv)
    time_step_table(20)
    for nx in a.meshes:
        step_cost(nx, {"D": 0.04, "r": 1000.0})


if __name__ == "__main__":
    main()
