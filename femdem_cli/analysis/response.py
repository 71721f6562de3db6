"""The global response of fem_biaxial runs, measured: peak, residual, the rows nearest given
strains, the strain a group of runs is compared to (and the runs short of it) and the
difference of two runs' curves."""

from __future__ import annotations

import math

import numpy as np

from femdem_cli.analysis.costs import costs
from femdem_cli.analysis.runs import FemRun, curves
from femdem_cli.status import Status, is_completed, is_unfinished


def rows_near(run: FemRun, strains) -> list[int]:
    """Rows nearest ``strains`` the run reached (a row within half a row spacing of the strain),
    and its last row; sorted."""
    ea = curves(run)[0]
    last = len(ea) - 1
    spacing = float(np.median(np.diff(ea))) if len(ea) > 1 else 0.0
    rows = {last}
    for e in strains:
        k = int(np.argmin(np.abs(ea - e)))
        if abs(ea[k] - e) <= 0.5 * spacing:
            rows.add(k)
    return sorted(rows)


def summary(run: FemRun) -> dict:
    """Peak, its strain, the residual (mean over the last 2 % reached, and only of a completed
    run: a run stopped early ends past its peak, not at its residual), particle-steps and wall
    time (sums of the rows)."""
    ea, q, _ = curves(run)
    k = int(np.nanargmax(q))
    tail = ea >= ea[-1] - 0.02
    cost = costs(run)
    steps = cost["dem_steps"]
    return {"axial_strain": float(ea[-1]), "peak_q": float(q[k]), "peak_strain": float(ea[k]),
            "residual_q": float(np.mean(q[tail])) if run.result.status == Status.COMPLETED
            else math.nan,
            "dem_steps": steps,
            "dem_steps_per_point": steps / len(run.result.mesh["gauss_points"]),
            "wall_time": cost["wall_time"]}


def row_nearest(run: FemRun, strain: float) -> int:
    """The row whose axial strain is nearest ``strain``."""
    return int(np.argmin(np.abs(curves(run)[0] - strain)))


def reached(run: FemRun) -> float:
    return float(np.nanmax(curves(run)[0]))


def stopped_for_good(run: FemRun) -> bool:
    """Whether a run ended short of its strain with no way on (``unstable``,
    ``min_step_reached``): not completed, and not one a resume continues (unfinished, or
    stopped at its budget)."""
    status = run.result.status
    return not (is_completed(status) or is_unfinished(status)
                or status == Status.BUDGET_REACHED)


def common_strain(group: list[FemRun]) -> float:
    """The axial strain a group of runs is compared to: the one every run reached that was not
    stopped for good — completed, or unfinished (an interrupted run, to be resumed, is compared
    as far as it went). A run stopped for good (unstable after one row, say) would pull the
    comparison down to where it broke, so it does not count; when every run was, the strain
    all runs past their first row reached (else 0)."""
    basis = ([r for r in group if not stopped_for_good(r)]
             or [r for r in group if len(curves(r)[0]) > 1] or group)
    return min(reached(r) for r in basis)


def short_runs(group: list[FemRun], strain: float) -> list[FemRun]:
    """The runs of ``group`` that stopped short of ``strain`` (to a part in 1e9), in order."""
    return [r for r in group if reached(r) < strain * (1.0 - 1e-9)]


def rms_difference(run: FemRun, ref: FemRun, strain: float) -> float:
    """RMS of q/σ0 of ``run`` against ``ref`` at ``ref``'s rows up to ``strain`` (``run``
    interpolated linearly there)."""
    ea_r, q_r, _ = curves(ref)
    ea, q, _ = curves(run)
    at = ea_r <= strain
    if not at.any():
        return math.nan
    return float(np.sqrt(np.mean((np.interp(ea_r[at], ea, q) - q_r[at]) ** 2)))
