"""A plot of many files (issue 29 item 7: 200) gives readable legends and no matplotlib warning:
a legend names what fits (style.capped), the rest counted in its last entry; Fig. 7 of more
runs than it can name gives one entry per label."""

from __future__ import annotations

import dataclasses
import io
import re
import warnings

import pytest

from femdem_cli.analysis.runs import fem_run
from femdem_cli.io.dem_biaxial_file import read_runs
from femdem_cli.plots import style
from femdem_cli.plots.compare import fig6, fig7
from femdem_cli.plots.dem_biaxial import strength_figure
from femdem_cli.plots.sweep import curves_figure
from tests.plots.conftest import (PEAKS, SWEEP_RUNS, clipped_texts, write_biaxial, write_fem,
                                  write_sweep)

MORE = re.compile(r"… and (\d+) more, not named here")


def saved_quietly(fig) -> None:
    """Draw and save ``fig``; any warning (a legend larger than the figure: "constrained_layout
    not applied", "No artists with labels") fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig.savefig(io.BytesIO(), format="png", dpi=50)


def entries(legend) -> list[str]:
    return [t.get_text() for t in legend.get_texts()]


def counted(names: list[str]) -> int:
    """Curves a legend stands for: its named entries and the count of its last one."""
    m = MORE.fullmatch(names[-1])
    return len(names) - 1 + int(m.group(1)) if m else len(names)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """200 homogeneous runs (copies of six files, one per paper label, under 200 stems)."""
    d = tmp_path_factory.mktemp("many")
    one = {lab: fem_run(write_fem(d / f"fem_{lab}.h5", lab, name=lab, n=5), lab) for lab in PEAKS}
    labels = list(PEAKS)
    return [dataclasses.replace(one[labels[i % 6]], stem=f"fem_{i:03d}", name=f"run-{i:03d}")
            for i in range(200)]


def test_fig7_of_200_runs_names_each_label_once_with_its_count(runs):
    fig = fig7(runs)
    saved_quietly(fig)
    (legend,) = fig.legends
    assert entries(legend) == [f"{lab} ({n} runs)" for lab, n in
                               zip(PEAKS, (34, 34, 33, 33, 33, 33))]
    assert len(fig.axes[0].lines) == 200 and clipped_texts(fig) == []
    # few runs: each named, as before
    few = fig7(runs[:6])
    assert entries(few.legends[0]) == list(PEAKS)


def test_fig6_of_33_runs_of_one_label_names_the_dem_test_and_counts_the_rest(runs, tmp_path):
    dem = tmp_path / "dem_biaxial.h5"
    write_biaxial(dem)
    test = [d for d in read_runs(dem) if d["label"] == "CN-A"]
    cna = [r for r in runs if r.labels == ["CN-A"]]
    assert len(cna) == 33
    fig = fig6(cna, [("dem_biaxial", test[0])])
    saved_quietly(fig)
    (legend,) = fig.legends
    names = entries(legend)
    assert names[0] == "pure DEM CN-A"               # the reference, whatever the count
    assert len(names) <= 2 * style.legend_rows(fig) and counted(names) == 34
    assert clipped_texts(fig) == []


def test_a_dem_panel_of_200_revs_and_a_sweep_of_60_runs_name_what_fits(tmp_path):
    dem = tmp_path / "dem_biaxial.h5"
    write_biaxial(dem, {f"R{i:03d}": (1.2 + i / 400, 0.02) for i in range(200)})
    fig = strength_figure(read_runs(dem))
    saved_quietly(fig)
    names = entries(fig.axes[0].get_legend())      # the "other" panel: every REV
    assert len(names) == style.LEGEND_INSIDE and counted(names) == 200
    assert names[0] == "R000"

    name, over, *rest = SWEEP_RUNS[0]
    many = [SWEEP_RUNS[0]] + [(f"IN={k}", {"dem.IN": k * 1.0e-4}, *rest) for k in range(2, 61)]
    sweep = write_sweep(tmp_path / "sweep.h5", many, keys=("dem.IN",))
    assert len(sweep) == 60
    from femdem_cli.io.sweep_file import read_sweep

    fig = curves_figure(read_sweep(tmp_path / "sweep.h5"))
    saved_quietly(fig)
    names = entries(fig.axes[0].get_legend())
    assert names[0] == f"{name} (reference)" and len(names) == style.LEGEND_INSIDE
    assert counted(names) == 60
