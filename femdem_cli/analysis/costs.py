"""What a fem_biaxial run cost: DEM particle-steps, wall time, Newton iterations, step cuts.

Costs are read from the per-step rows (they survive an interrupted or resumed run), falling
back to the root ``*_total`` attributes of a file without them. The cost of a run to a strain
is the sum of its rows' ``dem_steps`` and ``wall_time`` up to that strain (the initial row's
included), the row that crosses it counted in proportion.
"""

from __future__ import annotations

import math

import numpy as np

from femdem_cli.analysis.runs import FemRun, curves


def costs(run: FemRun) -> dict:
    """Wall time, DEM particle-steps, Newton iterations, step cuts and strain reached."""
    s, attrs = run.result.steps, run.result.attrs

    def total(key, attr):
        if key in s:
            return float(np.sum(s[key]))
        return float(attrs.get(attr, math.nan))
    ea = np.asarray(s["axial_strain"], float)
    return {"wall_time": total("wall_time", "wall_time_total"),
            "dem_steps": total("dem_steps", "dem_steps_total"),
            "iterations": total("iterations", "newton_iterations_total"),
            "step_cuts": total("step_cuts", "step_cuts_total"),
            "axial_strain": float(np.nanmax(ea)) if len(ea) else math.nan}


def cumulative(run: FemRun, key: str) -> np.ndarray:
    """The running sum of the rows' ``key`` (dem_steps, wall_time), shape (n_rows,); the
    initial row's is the cost of the state before any strain (an implicit run's first
    tangent); NaN where the file has no such column."""
    s = run.result.steps
    if key not in s:
        return np.full(len(s["axial_strain"]), math.nan)
    return np.cumsum(np.asarray(s[key], float))


def cost_to(run: FemRun, strain: float) -> tuple[float, float]:
    """(DEM particle-steps, wall time) of ``run`` up to axial strain ``strain``."""
    ea = curves(run)[0]
    return tuple(float(np.interp(strain, ea, cumulative(run, key)))
                 for key in ("dem_steps", "wall_time"))
