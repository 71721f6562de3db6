"""sweep.h5 figures and tables (SPEC §10, paper Tables A.1/A.3) from a sweep file written by hand
with io/sweep_file (conftest.write_sweep: a 2 x 2 grid over dem.IN x dem.LE with a Newton
failure, the reference, and a run that crashed before it had a cost)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from typer.testing import CliRunner

import femdem_cli.cli  # noqa: F401  (every subcommand registered)
from femdem_cli.commands.common import app
from femdem_cli.io.sweep_file import read_sweep
from femdem_cli.plots import PLOTTERS
from femdem_cli.plots.sweep import (
    STATUS_COLOURS, curves_figure, failures_figure, pareto_figure, plot_sweep, tables_of)
from tests.plots.conftest import SWEEP_RUNS, clipped_texts

REF, FAILED, CRASHED = "IN=0.0001,LE=4", "IN=0.001,LE=2", "coarse"


@pytest.fixture
def sweep(tmp_path, make_sweep):
    path = tmp_path / "tableA1.h5"
    rows = make_sweep(path)
    return read_sweep(path), rows


def gid(ax, name):
    return [c for c in ax.collections if c.get_gid() == name]


def cells(fig):
    """{run name: (x centre, y centre, width, facecolour)} of the failure map's rectangles."""
    out = {}
    for ax in fig.axes:
        for p in ax.patches:
            if str(p.get_gid()).startswith("cell:"):
                out[p.get_gid()[5:]] = (p.get_x() + p.get_width() / 2,
                                        p.get_y() + p.get_height() / 2, p.get_width(),
                                        p.get_facecolor())
    return out


def test_registered():
    assert PLOTTERS["sweep"] is plot_sweep


def test_pareto_points_front_floor_and_failures(sweep):
    sw, rows = sweep
    fig = pareto_figure(sw)
    (ax,) = fig.axes
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert "particle-steps" in ax.get_xlabel()
    finished = [n for n, r in rows.items() if math.isfinite(r["error_rms"]) and not r["reference"]]
    (pts,) = gid(ax, "runs")
    np.testing.assert_allclose(pts.get_offsets(),
                               [[rows[n]["dem_steps"], rows[n]["error_rms"]] for n in finished])
    # the reference's error 0 sits on the floor a decade below the smallest positive error
    positive = min(rows[n]["error_rms"] for n in finished)
    floor = 10 ** (math.floor(math.log10(positive)) - 1)
    (ref,) = gid(ax, "reference")
    np.testing.assert_allclose(ref.get_offsets(), [[rows[REF]["dem_steps"], floor]])
    (line,) = [ln for ln in ax.lines if ln.get_gid() == "floor"]
    assert line.get_ydata()[0] == pytest.approx(floor) and "reference" in line.get_label()
    # the front joins the stored pareto runs in cost order (here the three finished ones)
    front = sorted((n for n, r in rows.items() if r["pareto"]), key=lambda n: rows[n]["dem_steps"])
    assert len(front) == 3
    (fl,) = [ln for ln in ax.lines if ln.get_gid() == "front"]
    np.testing.assert_allclose(fl.get_xdata(), [rows[n]["dem_steps"] for n in front])
    # every finished run is labelled with its name
    texts = [t.get_text() for t in ax.texts]
    assert all(n in texts for n in finished + [REF])
    # the Newton failure at its cost along the axis with its status; the crash has no cost
    (bad,) = gid(ax, "failed")
    assert bad.get_offsets()[:, 0].tolist() == [rows[FAILED]["dem_steps"]]
    assert f"{FAILED}: min_step_reached" in texts
    assert f"without a cost: {CRASHED} (error)" in ax.get_title()
    lo, hi = ax.get_xlim()
    assert lo < rows[FAILED]["dem_steps"] < hi  # the failure mark is inside the axes


def test_pareto_falls_back_to_wall_time(tmp_path, make_sweep):
    runs = [(n, o, s, c, 0.0 if math.isfinite(d) else d, w, p)
            for n, o, s, c, d, w, p in SWEEP_RUNS]
    rows = make_sweep(tmp_path / "fe.h5", runs)
    fig = pareto_figure(read_sweep(tmp_path / "fe.h5"))
    (ax,) = fig.axes
    assert "wall time" in ax.get_xlabel() and "front over wall time" in ax.get_title()
    (pts,) = gid(ax, "runs")
    assert sorted(pts.get_offsets()[:, 0]) == sorted(
        rows[n]["wall_time"] for n in ("IN=0.0001,LE=2", "IN=0.001,LE=4"))
    # stored front over particle-steps (all 0): only the reference; over wall time: all three
    assert [n for n, r in rows.items() if r["pareto"]] == [REF]
    (fl,) = [ln for ln in ax.lines if ln.get_gid() == "front"]
    assert len(fl.get_xdata()) == 3
    # the crashed run has a wall time, so it is marked too
    (bad,) = gid(ax, "failed")
    assert sorted(bad.get_offsets()[:, 0]) == [0.5, 12.0]


def test_failure_map_two_keys(sweep):
    sw, rows = sweep
    fig = failures_figure(sw)
    got = cells(fig)
    assert set(got) == set(rows)
    # x: dem.IN in numeric order; y: dem.LE, 'base' (the crash left it at the base value) last
    (ax,) = [a for a in fig.axes if a.patches]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.0001", "0.001", "0.01"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["2", "4", "base"]
    assert ax.get_xlabel() == "dem.IN" and ax.get_ylabel() == "dem.LE"
    where = {n: (x, y) for n, (x, y, _, _) in got.items()}
    assert where == {REF: (0, 1), "IN=0.0001,LE=2": (0, 0), "IN=0.001,LE=4": (1, 1),
                     FAILED: (1, 0), CRASHED: (2, 2)}
    colour = {n: c for n, (_, _, _, c) in got.items()}
    for n in (REF, "IN=0.0001,LE=2", "IN=0.001,LE=4"):
        assert colour[n] == to_rgba(STATUS_COLOURS["finished"])
    assert colour[FAILED] == to_rgba(STATUS_COLOURS["min_step_reached"])
    assert colour[CRASHED] == to_rgba(STATUS_COLOURS["error"])
    # the legend: each status with its count, each cause abbreviated and numbered
    labels = [h.get_label() for h in fig.legends[0].legend_handles]
    assert labels[:3] == ["finished (3)", "min_step_reached (1)", "error (1)"]
    assert labels[3].startswith("[1] step size 4.9e-05 below") and labels[3].endswith("…")
    assert labels[4] == "[2] FloatingPointError: overflow in the contact forces"
    texts = {t.get_gid(): t.get_text() for t in ax.texts}
    assert texts[f"text:{FAILED}"] == "min\nstep\nreached\n[1]"
    assert texts[f"text:{REF}"] == "ok\n(reference)"


def test_failure_map_one_key_is_a_row_and_many_keys_facet(tmp_path, make_sweep):
    make_sweep(tmp_path / "one.h5", keys=["dem.IN"])
    got = cells(failures_figure(read_sweep(tmp_path / "one.h5")))
    assert {y for _, y, _, _ in got.values()} == {0}
    # the two runs of dem.IN = 1e-4 (LE is not a swept key here) share its cell side by side
    pair = sorted((x, w) for n, (x, _, w, _) in got.items() if n.startswith("IN=0.0001"))
    assert pair == [(-0.25, 0.5), (0.25, 0.5)]
    # three keys: one panel per value of the third (fem.ED: 0.01 for two runs, base for others)
    runs = [(n, {**o, "fem.ED": 0.01} if i % 2 else o, s, c, d, w, p)
            for i, (n, o, s, c, d, w, p) in enumerate(SWEEP_RUNS)]
    make_sweep(tmp_path / "three.h5", runs, keys=["dem.IN", "dem.LE", "fem.ED"])
    fig = failures_figure(read_sweep(tmp_path / "three.h5"))
    panels = [a for a in fig.axes if a.patches]
    assert sorted(a.get_title() for a in panels) == ["fem.ED=0.01", "fem.ED=base"]
    assert sum(len(a.patches) for a in panels) == len(runs)


def test_curves_every_run_reference_bold(sweep):
    sw, rows = sweep
    fig = curves_figure(sw)
    (ax,) = fig.axes
    by = {ln.get_gid(): ln for ln in ax.lines}
    assert set(by) == set(rows) - {CRASHED}  # the crash has no curve: named in the title
    assert f"no curve: {CRASHED} (error)" in ax.get_title()
    ref = by[REF]
    assert ref.get_linewidth() > max(ln.get_linewidth() for g, ln in by.items() if g != REF)
    assert to_rgba(ref.get_color()) == to_rgba("k") and "(reference)" in ref.get_label()
    assert by[FAILED].get_linestyle() == "--" and "[min_step_reached]" in by[FAILED].get_label()
    np.testing.assert_array_equal(ref.get_ydata(), sw["runs"][REF]["q_over_p"])


def test_table_relative_costs(sweep):
    sw, rows = sweep
    md, text = tables_of(sw)
    table = list(csv.DictReader(io.StringIO(text)))
    assert [r["name"] for r in table] == [r[0] for r in SWEEP_RUNS]  # run order, names quoted
    by = {r["name"]: r for r in table}
    ref = rows[REF]
    for n, r in by.items():
        assert float(r["time_cost_pct"]) == pytest.approx(100 * rows[n]["wall_time"]
                                                          / ref["wall_time"])
        assert r["pareto"] == ("*" if rows[n]["pareto"] else "")
        assert r["status"] == rows[n]["status"]
    assert by["IN=0.0001,LE=2"]["dem_steps_pct"] == "75"
    assert (by["IN=0.001,LE=4"]["dem.IN"], by["IN=0.001,LE=4"]["dem.LE"]) == ("0.001", "4")
    assert by[CRASHED]["dem.LE"] == "base" and by[CRASHED]["dem_steps_pct"] == "nan"
    assert by[FAILED]["cause"].startswith("step size") and by[REF]["cause"] == ""
    mid = "IN=0.001,LE=4"
    assert float(by[mid]["error_rms"]) == pytest.approx(rows[mid]["error_rms"])
    header = md.splitlines()[0]
    assert header.startswith("| run | dem.IN | dem.LE |") and "| time cost [%] |" in header
    line = next(ln for ln in md.splitlines() if ln.startswith(f"| {FAILED} |"))
    assert "| min_step_reached |" in line and "| — | — |" in line  # no error measured
    assert "reference run IN=0.0001,LE=4 (= 100 %)" in md


def test_cli_plot_sweep_writes_figures_and_tables(sweep, tmp_path):
    sw, _ = sweep
    out = tmp_path / "figs"
    res = CliRunner().invoke(app, ["plot", str(sw["path"]), "--out", str(out), "-f", "pdf"])
    assert res.exit_code == 0, res.output
    listed = sorted(p.split("/")[-1] for p in res.stdout.split())
    assert listed == sorted(f"tableA1_{n}" for n in ("pareto.pdf", "failures.pdf", "curves.pdf",
                                                     "table.md", "table.csv"))
    assert all((out / n).stat().st_size > 0 for n in listed)


def test_long_sweep_cause_shortened_in_figures_whole_in_table(sweep):
    sw, _ = sweep
    cause = ("reference run IN=0.0001,LE=4 did not finish (min_step_reached: step 8 at axial "
             "strain 0.0059082: no convergence in 25 iterations (E_D=0.0583, E_F=0.0121 > "
             "0.005) after 6 cuts of the step size)")
    sw["attrs"].update(status="failed", status_cause=cause)
    for fig in (pareto_figure(sw), failures_figure(sw), curves_figure(sw)):
        assert clipped_texts(fig) == []
        title = fig.get_suptitle() or fig.axes[0].get_title()
        flat = " ".join(title.split())
        assert "[failed: reference run IN=0.0001,LE=4 did not finish" in flat
        assert "…]" in flat and "after 6 cuts" not in flat  # cut at a word, marked
    md, text = tables_of(sw)
    assert cause in md


def test_a_finished_run_with_a_wrong_curve_is_not_shown_as_a_success():
    from femdem_cli.plots.sweep import WRONG_CATEGORY, category

    ref = {"name": "ref", "reference": True, "status": "completed", "peak_q": 2.0, "error_rms": 0.0}
    fine = {"name": "a", "reference": False, "status": "completed", "peak_q": 1.9, "error_rms": 0.15}
    wrong = {"name": "b", "reference": False, "status": "completed", "peak_q": 0.9, "error_rms": 0.8}
    sweep = {"summary": [ref, fine, wrong],
             "runs": {n: {"finished": True} for n in ("ref", "a", "b")}}
    # 0.15 is 7.5 % of the reference peak (the scatter of sound runs); 0.8 is 40 %
    assert [category(sweep, r) for r in (ref, fine, wrong)] == ["finished", "finished",
                                                               WRONG_CATEGORY]
