"""REV figures: histograms of the population, packings with force chains (the forces alone:
tests/analysis/test_contact_forces.py)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from femdem_cli.analysis.contact_forces import normal_forces
from femdem_cli.analysis.labels import LABELS
from femdem_cli.errors import InputError
from femdem_cli.plots import plot_files
from femdem_cli.plots.packing import Stage, packing_figure
from femdem_cli.plots.revs import histogram_figure, plot_revs
from tests.analysis.test_contact_forces import KN, three_disks


def test_force_chains_one_segment_per_contact_width_like_force():
    radius, s, cell = three_disks()
    fig = packing_figure([Stage("final", radius, s, cell, KN)])
    (ax,) = fig.axes
    (lc,) = [c for c in ax.collections if c.get_gid() == "force_chains"]
    segs = lc.get_segments()
    c = normal_forces(radius, s, cell, KN)
    assert len(segs) == len(c) == 2
    widths = np.asarray(lc.get_linewidths())
    assert np.array_equal(np.argsort(widths), np.argsort(c.force))
    assert widths / widths.max() == pytest.approx(c.force / c.force.max())
    # every segment runs centre to centre: it starts on grain i and ends on an image of grain j
    x = np.mod(s, 1.0) @ cell.T
    for seg, i, j in zip(segs, c.i, c.j):
        assert seg[0] == pytest.approx(x[i])
        shift = np.linalg.solve(cell, seg[1] - x[j])
        assert shift == pytest.approx(np.round(shift), abs=1e-12)
    grains = [c for c in ax.collections if c.get_gid() == "grains"]
    assert len(grains[0].get_offsets()) == 3


def test_no_contacts_draws_no_segments():
    radius = np.array([1.0, 1.0])
    s = np.array([[0.2, 0.5], [0.7, 0.5]])
    fig = packing_figure([Stage("grid", radius, s, np.diag([10.0, 10.0]), KN)])
    (lc,) = [c for c in fig.axes[0].collections if c.get_gid() == "force_chains"]
    assert len(lc.get_segments()) == 0


def test_stored_packings_reproduce_the_stored_coordination(rev_files):
    """The numpy forces of the final states give the CN that the DEM kernels stored."""
    with h5py.File(rev_files["revs"]) as f:
        for name, g in f["revs"].items():
            c = normal_forces(g["radius"][()], g["position"][()], g["cell"][()], g.attrs["kn"])
            in_contact = len(set(c.i) | set(c.j))
            assert 2 * len(c) / in_contact == pytest.approx(g.attrs["cn"]), name


def test_histogram_bins_hold_every_rev_and_mark_mean_std():
    rng = np.random.default_rng(1)
    summary = {"pf": rng.normal(0.82, 0.004, 24), "cn": rng.normal(4.15, 0.015, 24),
               "rs": rng.normal(0.0, 0.02, 24)}
    fig = histogram_figure(summary)
    assert len(fig.axes) == 3
    for ax, q in zip(fig.axes, ("pf", "cn", "rs")):
        assert sum(p.get_height() for p in ax.patches) == 24
        xs = sorted(line.get_xdata()[0] for line in ax.lines)
        m, sd = summary[q].mean(), summary[q].std(ddof=1)
        assert xs == pytest.approx([m - sd, m, m + sd])


def test_revs_file_figures(rev_files):
    items = dict(plot_revs(rev_files["revs"]))
    assert list(items) == ["histograms", "packing_000"]  # only the first REV by default
    hist = items["histograms"]
    assert len(hist.axes) == 3
    for ax in hist.axes:
        assert sum(p.get_height() for p in ax.patches) == rev_files["count"]
        assert len(ax.lines) == 3  # mean, mean ± std; nothing selected in a revs.h5
    pack = items["packing_000"]
    assert [ax.get_title()[:3] for ax in pack.axes] == ["(a)", "(b)", "(c)"]


def test_revs_file_chosen_rev_and_unknown_rev(rev_files):
    assert [n for n, _ in plot_revs(rev_files["revs"], revs=["003", "001"])][1:] == \
        ["packing_003", "packing_001"]
    with pytest.raises(InputError, match="no REV named 999"):
        plot_revs(rev_files["revs"], revs=["999"])


def test_selected_file_marks_the_six(rev_files):
    items = dict(plot_revs(rev_files["selected"]))
    assert list(items) == ["histograms"] + [f"packing_{lab}" for lab in LABELS]
    with h5py.File(rev_files["selected"]) as f:
        t3 = {r["label"].decode(): r for r in f["table3"][()]}
    for ax, q in zip(items["histograms"].axes, ("pf", "cn", "rs")):
        # the whole population, not just the six
        assert sum(p.get_height() for p in ax.patches) == rev_files["count"]
        marks = {line.get_label(): line.get_xdata()[0] for line in ax.lines
                 if line.get_label() in LABELS}
        assert set(marks) == set(LABELS)
        for lab in LABELS:
            assert marks[lab] == pytest.approx(t3[lab][q])
    for lab in LABELS:
        fig = items[f"packing_{lab}"]
        assert len(fig.axes) == 3  # grid, shaken, final
        final = fig.axes[2]
        (lc,) = [c for c in final.collections if c.get_gid() == "force_chains"]
        assert len(lc.get_segments()) > 0


def test_plot_files_writes_every_figure(rev_files, tmp_path):
    out = plot_files([rev_files["revs"], rev_files["selected"]], tmp_path / "fig", fmt="pdf")
    names = sorted(p.name for p in out)
    assert names == sorted(["revs_histograms.pdf", "revs_packing_000.pdf",
                            "selected_histograms.pdf"]
                           + [f"selected_packing_{lab}.pdf" for lab in LABELS])
    for p in out:
        assert p.exists() and p.stat().st_size > 1000
        assert p.read_bytes()[:4] == b"%PDF"
