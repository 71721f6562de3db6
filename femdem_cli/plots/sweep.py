"""Figures and tables of a sweep.h5 (SPEC §10, paper Tables A.1/A.3): speed against accuracy.

* ``pareto``: cost against error. Cost is the run's DEM particle-steps (log x); a sweep where
  no run has any (FE-only materials) uses the wall time instead, and its Pareto front is
  recomputed over wall time (:func:`femdem_cli.io.sweep_metrics.pareto_front`), the
  stored ``pareto`` column being over particle-steps. Error is ``error_rms`` of q/σ0 against
  the reference (log y where positive); the reference's error 0 cannot sit on a log axis, so
  it is drawn on a **floor** a decade below the smallest positive error, a dotted line the
  legend names. Every finished run is labelled with its name (gid ``runs``, the reference
  ``reference``); the front is joined in cost order (gid ``front``). Runs that did not finish
  (or have no measured error) are marked × along the bottom of the axes at their cost, with
  their status (gid ``failed``); those without a cost are listed in the title.
* ``failures``: a success/failure map over the swept keys (root ``keys``; each run's values in
  its ``overrides``, ``base`` where a run leaves a key at the base config's value). Two keys:
  a grid, x the first key, y the second, one cell per run coloured by status (``finished`` or
  the failure status); one key: one row; more: one panel per combination of the remaining keys
  (at most :data:`MAX_FACETS`), else (or with no keys) a list of runs. Each cell shows the
  status and, for a failure, a note number [n] whose abbreviated cause the legend gives.
  Cells are Rectangles with gid ``cell:<run name>``; axis values are categories, in numeric
  order where they are numbers (log-spaced values get equal cells).
* ``curves``: q/σ0 against ε_a of every run with a curve (gid: its name), the reference bold
  black, unfinished runs dashed with their status.
* ``table.md`` / ``table.csv`` (Tables A.1/A.3): one row per run in run order: its value of each
  swept key, status and cause, wall time and time cost [%] = 100·wall time / the reference's,
  particle-steps and the same ratio, Newton iterations, step cuts, error RMS and peak, peak
  q/σ0, axial strain reached, Pareto mark.

A run is finished when its record says so (``finished``, set by the runner from the
experiment's own success status), else when its status reads as
:attr:`~femdem_cli.status.Status.COMPLETED` (older spellings included).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import yaml
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from femdem_cli.io.sweep_metrics import pareto_front
from femdem_cli.io.sweep_file import read_sweep
from femdem_cli.plots import style, tables
from femdem_cli.status import Status, is_completed

BASE = "base"
MAX_FACETS = 12
FAIL_COLOUR = "#c0392b"
FRONT_COLOUR = "#d35400"
WRONG = 0.2            # RMS error / reference peak beyond which a finished run is "wrong"
WRONG_CATEGORY = "finished, wrong (RMS > 20 % of the reference peak)"
# a failure-map category: "finished", WRONG_CATEGORY, or the status of a run that did not finish
STATUS_COLOURS = {"finished": "#2e8b57", WRONG_CATEGORY: "#d4ac0d",
                  Status.MIN_STEP_REACHED.value: "#e67e22", Status.ERROR.value: "#c0392b",
                  Status.FAILED.value: "#8e44ad", Status.INTERRUPTED.value: "#7f8c8d",
                  Status.UNSTABLE.value: "#a04000", Status.BUDGET_REACHED.value: "#5d6d7e"}
OTHER_COLOURS = ("#2471a3", "#b7950b", "#6c3483", "#117864", "#873600", "#1b2631")
CURVE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf")
COST_LABELS = {"dem_steps": "cost: DEM particle-steps (grains × time steps)",
               "wall_time": "cost: wall time [s]"}
COST_WORDS = {"dem_steps": "particle-steps", "wall_time": "wall time (no run has particle-steps)"}
ERROR_LABEL = "error: RMS of q/σ0 − the reference's\n(over the common ε_a range)"
TITLE_FONTSIZE = 9
CAUSE_CHARS = 120  # a sweep's stop cause in a figure title; the tables give it in full


# ------------------------------------------------------------------------------------ data
def is_finished(sweep: dict, row: dict) -> bool:
    rec = sweep["runs"].get(row["name"], {})
    if "finished" in rec:
        return bool(rec["finished"])
    return is_completed(row["status"])


def category(sweep: dict, row: dict) -> str:
    """A run's cell in the failure map: its stop status, ``finished``, or ``finished, wrong``
    when its RMS error exceeds WRONG of the reference's peak q/σ0 — far past the scatter
    between sound runs (pure DEM RS-A: 5–8 % of the peak after it; runs beyond the stable
    time step: 39–50 %), so a wrong curve that finished is not shown as a success."""
    if not is_finished(sweep, row):
        return row["status"] or "unknown"
    ref = next((r for r in sweep["summary"] if r["reference"]), None)
    err, peak = row.get("error_rms", math.nan), (ref or {}).get("peak_q", math.nan)
    if np.isfinite(err) and np.isfinite(peak) and peak > 0 and err > WRONG * peak:
        return WRONG_CATEGORY
    return "finished"


def cost_key(summary: list[dict]) -> str:
    """dem_steps when any run has some, else wall_time (FE-only sweeps)."""
    d = np.array([r["dem_steps"] for r in summary], float)
    return "dem_steps" if np.any(np.isfinite(d) & (d > 0)) else "wall_time"


def front_of(sweep: dict, key: str) -> np.ndarray:
    """The stored Pareto column (over dem_steps), or the front recomputed over wall time."""
    rows = sweep["summary"]
    if key == "dem_steps":
        return np.array([bool(r["pareto"]) for r in rows])
    return pareto_front([r["wall_time"] for r in rows], [r["error_rms"] for r in rows],
                        [is_finished(sweep, r) for r in rows])


def fmt_value(v) -> str:
    if isinstance(v, float):
        return format(v, "g")
    return str(v)


def abbreviate(cause: str, n: int = 60) -> str:
    text = " ".join(str(cause).split())
    return text if len(text) <= n else text[: n - 1].rstrip() + "…"


def _name(sweep: dict) -> str:
    """The sweep config's name (else the file's stem)."""
    try:
        cfg = yaml.safe_load(str(sweep["attrs"].get("config", ""))) or {}
        return str(cfg.get("name") or sweep["path"].stem)
    except (yaml.YAMLError, AttributeError):
        return sweep["path"].stem


def _title(sweep: dict, cause_chars: int | None = None) -> str:
    """Name, experiment, reference and the stop cause of an unfinished sweep (abbreviated to
    ``cause_chars`` where given: a figure's title, not its table)."""
    a = sweep["attrs"]
    name = _name(sweep)
    status = str(a.get("status", ""))
    cause = str(a.get("status_cause", ""))
    if cause_chars:  # cut at a word: a number cut short reads as another number
        cause = textwrap.shorten(cause, cause_chars, placeholder=" …")
    note = f" [{status}: {cause}]" if status and not is_completed(status) else ""
    return f"sweep {name} ({a.get('experiment', '?')}), reference {a.get('reference', '?')}{note}"


def _title_width(fig) -> float:
    """Width [in] an axes title of a one-panel figure may take: centred on the axes, which sit
    right of the y labels, it reaches the right edge before it fills the figure."""
    return fig.get_figwidth() - style.AXIS_LABELS_IN


# ---------------------------------------------------------------------------------- pareto
def pareto_figure(sweep: dict) -> Figure:
    rows = sweep["summary"]
    key = cost_key(rows)
    cost = np.array([r[key] for r in rows], float)
    err = np.array([r["error_rms"] for r in rows], float)
    done = np.array([is_finished(sweep, r) for r in rows])
    front = front_of(sweep, key)
    point = done & np.isfinite(err) & np.isfinite(cost)
    fig, (ax,) = style.panels(1, width=6.4, height=4.8)
    positive = err[point & (err > 0)]
    log_y = len(positive) > 0
    floor = 10 ** (math.floor(math.log10(positive.min())) - 1) if log_y else 0.0
    y = np.where(err > 0, err, floor) if log_y else err
    known = cost[np.isfinite(cost)]
    log_x = len(known) > 0 and bool(np.all(known > 0))
    ref = np.array([bool(r["reference"]) for r in rows])
    others = point & ~ref
    ax.scatter(cost[others], y[others], color="k", s=22, zorder=3, label="finished run",
               gid="runs")
    if np.any(point & ref):
        ax.scatter(cost[point & ref], y[point & ref], color="k", marker="*", s=90, zorder=3,
                   label="reference", gid="reference")
    for i in np.flatnonzero(point):
        ax.annotate(rows[i]["name"], (cost[i], y[i]), xytext=(4, 4), textcoords="offset points",
                    fontsize=7)
    on = np.flatnonzero(point & front)
    if len(on):
        on = on[np.argsort(cost[on])]
        ax.plot(cost[on], y[on], color=FRONT_COLOUR, lw=2.0, marker="o", ms=9, mfc="none",
                mew=1.6, zorder=2, label=f"Pareto front ({len(on)} runs)", gid="front")
    if log_y and np.any(point & (err <= 0)):
        ax.axhline(floor, color="0.5", lw=0.8, ls=":", gid="floor",
                   label=f"error 0 (the reference) drawn at {floor:.0e}")
    bad = ~point
    mark = bad & np.isfinite(cost)
    if mark.any():
        ax.scatter(cost[mark], np.full(mark.sum(), 0.03), marker="x", s=50, color=FAIL_COLOUR,
                   transform=ax.get_xaxis_transform(), clip_on=False, zorder=4,
                   label="not finished / no error (at its cost)", gid="failed")
        for i in np.flatnonzero(mark):
            why = "no error" if done[i] else rows[i]["status"]
            ax.annotate(f"{rows[i]['name']}: {why}", (cost[i], 0.06),
                        xycoords=ax.get_xaxis_transform(), rotation=90, fontsize=7,
                        color=FAIL_COLOUR, va="bottom", ha="center")
    if log_x:
        ax.set_xscale("log")
    if len(known):  # the failure marks (axes-fraction y) do not widen the data limits
        lo, hi = float(known.min()), float(known.max())
        if log_x:
            ax.set_xlim(lo / 2, hi * 2)
        else:
            pad = 0.08 * (hi - lo) or 0.5 * abs(hi) or 1.0
            ax.set_xlim(lo - pad, hi + pad)
    if log_y:
        ax.set_yscale("log")
        ax.set_ylim(floor / 3, max(positive.max(), floor) * 10)  # room above for the labels
    ax.set_xlabel(COST_LABELS[key])
    ax.set_ylabel(ERROR_LABEL)
    nocost = [f"{rows[i]['name']} ({rows[i]['status']})" for i in np.flatnonzero(bad & ~mark)]
    title = _title(sweep, CAUSE_CHARS)
    if key == "wall_time":
        title += "\nno DEM particle-steps: cost is wall time, front over wall time"
    if not point.any():
        title += "\nno error measured (no finished run with an error)"
    if nocost:
        title += "\nwithout a cost: " + ", ".join(nocost)
    ax.set_title(style.wrap(title, _title_width(fig), TITLE_FONTSIZE), fontsize=TITLE_FONTSIZE)
    ax.grid(alpha=0.3, which="both")
    style.legend_below(fig, ax, ncols=2)  # inside, it covered runs and their labels
    return fig


# -------------------------------------------------------------------------------- failures
def _categories(values: list) -> list:
    """Distinct values: numbers in numeric order, then the others as met, ``base`` last."""
    seen = list(dict.fromkeys(fmt_value(v) for v in values))
    nums = {fmt_value(v): v for v in values
            if isinstance(v, (int, float)) and not isinstance(v, bool)}
    ordered = sorted((s for s in seen if s in nums), key=lambda s: nums[s])
    ordered += [s for s in seen if s not in nums and s != BASE]
    return ordered + ([BASE] if BASE in seen else [])


def _colours(cats: list[str]) -> dict:
    out, k = {}, 0
    for c in cats:
        if c in STATUS_COLOURS:
            out[c] = STATUS_COLOURS[c]
        else:
            out[c] = OTHER_COLOURS[k % len(OTHER_COLOURS)]
            k += 1
    return out


def _grid_panel(ax, cells: list[dict], xs: list, ys: list, colours: dict, notes: dict) -> None:
    """One rectangle per run at (x, y) category indices; runs sharing a cell split it."""
    by_cell: dict = {}
    for c in cells:
        by_cell.setdefault((xs.index(c["x"]), ys.index(c["y"])), []).append(c)
    for (i, j), here in by_cell.items():
        w = 1.0 / len(here)
        for s, c in enumerate(here):
            x0 = i - 0.5 + s * w
            ax.add_patch(Rectangle((x0, j - 0.5), w, 1.0, facecolor=colours[c["category"]],
                                   edgecolor="white", lw=1.5, gid=f"cell:{c['name']}"))
            text = {"finished": "ok", WRONG_CATEGORY: "wrong"}.get(c["category"], c["category"])
            text = "\n".join(text.split("_"))  # min_step_reached: one word a line
            if c["reference"]:
                text += "\n(reference)"
            if c["cause"]:
                text += f"\n[{notes[c['cause']]}]"
            ax.text(x0 + w / 2, j, text, ha="center", va="center", fontsize=7, color="white",
                    gid=f"text:{c['name']}")
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    ax.set_xticks(range(len(xs)), xs, rotation=30 if max(map(len, xs)) > 5 else 0)
    ax.set_yticks(range(len(ys)), ys)
    ax.set_facecolor("0.93")  # a combination no run tried


def failures_figure(sweep: dict) -> Figure:
    rows = sweep["summary"]
    keys = list(sweep["attrs"].get("keys") or [])
    runs = sweep["runs"]
    cells = []
    for r in rows:
        over = runs.get(r["name"], {}).get("overrides", {}) or {}
        cat = category(sweep, r)
        cells.append({"name": r["name"], "category": cat, "reference": bool(r["reference"]),
                      "values": [over.get(k, BASE) for k in keys],
                      "cause": (abbreviate(r["cause"]) if r["cause"] and not is_finished(sweep, r)
                                else "")})
    cats = list(dict.fromkeys(["finished"] + [c["category"] for c in cells]))
    cats = [c for c in cats if any(x["category"] == c for x in cells)]
    colours = _colours(cats)
    notes = {cause: n + 1 for n, cause in
             enumerate(dict.fromkeys(c["cause"] for c in cells if c["cause"]))}
    facets = [()]
    if len(keys) > 2:
        facets = list(dict.fromkeys(tuple(fmt_value(v) for v in c["values"][2:]) for c in cells))
    as_list = not keys or len(facets) > MAX_FACETS
    if as_list:  # one row per run
        for c in cells:
            c["x"], c["y"] = "", c["name"]
        xs, ys, facets = [""], [c["name"] for c in cells][::-1], [()]
    else:
        for c in cells:
            c["x"] = fmt_value(c["values"][0])
            c["y"] = fmt_value(c["values"][1]) if len(keys) > 1 else ""
        xs = _categories([c["values"][0] for c in cells])
        ys = _categories([c["values"][1] for c in cells]) if len(keys) > 1 else [""]
    width = len(facets) * (1.2 * len(xs) + 1.4) + 3.4  # + the legend
    height = 0.8 * len(ys) + 2.0
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = list(fig.subplots(1, len(facets), squeeze=False)[0])
    for ax, facet in zip(axes, facets):
        mine = [c for c in cells if as_list or
                tuple(fmt_value(v) for v in c["values"][2:]) == facet]
        _grid_panel(ax, mine, xs, ys, colours, notes)
        if not as_list:
            ax.set_xlabel(keys[0])
            if len(keys) > 1:
                ax.set_ylabel(keys[1])
        if facet:
            ax.set_title(", ".join(f"{k}={v}" for k, v in zip(keys[2:], facet)), fontsize=9)
    handles = [Patch(facecolor=colours[c], label=f"{c} ({sum(x['category'] == c for x in cells)})")
               for c in cats]
    handles += [Line2D([], [], ls="none", label=f"[{n}] {cause}") for cause, n in notes.items()]
    fig.legend(handles=handles, loc="outside right center", fontsize=7)
    what = ("runs (no swept keys)" if not keys else "runs (too many combinations to facet)") \
        if as_list else " × ".join(keys[:2])
    fig.suptitle(style.wrap(f"{_title(sweep, CAUSE_CHARS)}\nsuccess / failure: {what}", width,
                            TITLE_FONTSIZE), fontsize=TITLE_FONTSIZE)
    return fig


# ---------------------------------------------------------------------------------- curves
def curves_figure(sweep: dict) -> Figure:
    fig, (ax,) = style.panels(1, width=6.4, height=4.6)
    missing = []
    k = 0
    for r in sweep["summary"]:
        rec = sweep["runs"].get(r["name"])
        if rec is None or len(rec["axial_strain"]) == 0:
            missing.append(f"{r['name']} ({r['status']})")
            continue
        if r["reference"]:
            kw = {"color": "k", "lw": 2.6, "zorder": 3, "label": f"{r['name']} (reference)"}
        else:
            kw = {"color": CURVE_COLOURS[k % len(CURVE_COLOURS)], "lw": 1.2,
                  "label": r["name"]}
            k += 1
            if not is_finished(sweep, r):
                kw.update(ls="--", label=f"{r['name']} [{r['status']}]")
        ax.plot(rec["axial_strain"], rec["q_over_p"], gid=r["name"], **kw)
    ax.set_xlabel(style.AXIAL_STRAIN)
    ax.set_ylabel(style.two_lines(style.DEVIATOR))
    title = _title(sweep, CAUSE_CHARS)
    if missing:
        title += "\nno curve: " + ", ".join(missing)
    ax.set_title(style.wrap(title, _title_width(fig), TITLE_FONTSIZE), fontsize=TITLE_FONTSIZE)
    ax.grid(alpha=0.3)
    style.legend_inside(ax, fontsize=style.LEGEND_FONTSIZE, loc="best")  # the reference first
    return fig


# ---------------------------------------------------------------------------------- tables
TABLE_TAIL = ("reference", "status", "cause", "wall_time", "time_cost_pct", "dem_steps",
              "dem_steps_pct", "iterations", "step_cuts", "error_rms", "error_peak", "peak_q",
              "reached_strain", "pareto")
TABLE_HEADER = ("reference", "status", "cause", "wall time [s]", "time cost [%]",
                "DEM particle-steps", "particle-steps [%]", "Newton iterations", "step cuts",
                "error RMS", "error peak", "peak q/σ0", "ε_a reached", "Pareto")
TABLE_FORMATS = {"wall_time": ".3g", "time_cost_pct": ".3g", "dem_steps": ".4g",
                 "dem_steps_pct": ".3g", "error_rms": ".3g", "error_peak": ".3g",
                 "peak_q": ".4g", "reached_strain": ".4g"}


def _pct(x: float, ref: float) -> float:
    ok = math.isfinite(x) and math.isfinite(ref) and ref > 0
    return 100.0 * x / ref if ok else math.nan


def table_rows(sweep: dict) -> list[dict]:
    """One row per run; the Pareto mark over the cost the ``pareto`` figure uses."""
    rows, keys = sweep["summary"], list(sweep["attrs"].get("keys") or [])
    ref = next((r for r in rows if r["reference"]), None)
    front = front_of(sweep, cost_key(rows))
    out = []
    for r, on in zip(rows, front):
        over = sweep["runs"].get(r["name"], {}).get("overrides", {}) or {}
        row = {"name": r["name"]}
        row.update({k: fmt_value(over.get(k, BASE)) for k in keys})
        row.update({"reference": "yes" if r["reference"] else "", "status": r["status"],
                    "cause": "" if is_finished(sweep, r) else r["cause"],
                    "wall_time": float(r["wall_time"]), "dem_steps": float(r["dem_steps"]),
                    "time_cost_pct": _pct(r["wall_time"], ref["wall_time"] if ref else math.nan),
                    "dem_steps_pct": _pct(r["dem_steps"], ref["dem_steps"] if ref else math.nan),
                    "iterations": int(r["iterations"]), "step_cuts": int(r["step_cuts"]),
                    "error_rms": float(r["error_rms"]), "error_peak": float(r["error_peak"]),
                    "peak_q": float(r["peak_q"]), "reached_strain": float(r["reached_strain"]),
                    "pareto": "*" if on else ""})
        out.append(row)
    return out


def tables_of(sweep: dict) -> tuple[str, str]:
    keys = list(sweep["attrs"].get("keys") or [])
    rows = table_rows(sweep)
    columns = ("name", *keys, *TABLE_TAIL)
    ref = sweep["attrs"].get("reference", "?")
    md = tables.markdown(rows, columns, ("run", *keys, *TABLE_HEADER), TABLE_FORMATS, ".4g")
    md += (f"\n{_title(sweep)}. Time cost and particle-steps relative to the reference run "
           f"{ref} (= 100 %), as paper Tables A.1/A.3; errors of q/σ0 against it over the "
           "common axial-strain range (— : not measured). Pareto (*): no other finished run "
           f"has both {COST_WORDS[cost_key(sweep['summary'])]} and error RMS lower or equal, "
           "one of them strictly.\n")
    return md, tables.csv(rows, columns)


def plot_sweep(path: Path, **_) -> list[tuple[str, Figure | str]]:
    sweep = read_sweep(path)
    md, csv = tables_of(sweep)
    return [("pareto", pareto_figure(sweep)), ("failures", failures_figure(sweep)),
            ("curves", curves_figure(sweep)), ("table.md", md), ("table.csv", csv)]
