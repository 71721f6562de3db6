"""Iterations per step, step cuts, DEM cost and wall time of every tangent method on one
FEM×DEM problem (issue 7's comparison). Usage:

    python benchmarks/tangent_methods.py SELECTED.h5 [CONFIG] [--set key=value ...]

Runs the config (default configs/smoke/fem_imperfection.yaml) once per method, serially, and
prints a Markdown table; results go to results/tangent_methods/.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import TANGENT_METHODS, FemBiaxialConfig
from femdem_cli.errors import RunFailed
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import read_fem

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> None:
    selected = argv[0]
    cfg_path = argv[1] if len(argv) > 1 and not argv[1].startswith("--") else \
        ROOT / "configs/smoke/fem_imperfection.yaml"
    sets = [a.split("=", 1)[0][6:] + "=" + a.split("=", 1)[1] if a.startswith("--set=") else a
            for a in argv if "=" in a]
    out = ROOT / "results/tangent_methods"
    out.mkdir(parents=True, exist_ok=True)
    print("| method | status | steps | iterations/step (mean, max) | cuts | particle-steps | "
          "wall s | DEM s | peak q/σ0 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for method in TANGENT_METHODS:
        cfg = load_config(cfg_path, FemBiaxialConfig, [f"revs={selected}",
                                                       f"fem.tangent.method={method}"] + sets)
        path = out / f"{cfg.name}_{method}.h5"
        try:
            run_fem_biaxial(cfg, path, overwrite=True)
        except RunFailed:
            pass
        r = read_fem(path)
        it = r.steps["iterations"][1:]
        print(f"| {method} | {r.status} | {len(it)} | {it.mean():.2f}, {int(it.max())} | "
              f"{int(r.steps['step_cuts'].sum())} | {r.steps['dem_steps'].sum():.3g} | "
              f"{r.steps['wall_time'].sum():.1f} | {r.steps['material_time'].sum():.1f} | "
              f"{np.max(r.steps['q_over_p']):.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
