"""DEM biaxial figures (paper Fig. 5) and the peak/residual table."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from femdem_cli.analysis.softening import shear_softening
from femdem_cli.io.dem_biaxial_file import read_runs
from femdem_cli.plots import plot_files
from femdem_cli.plots import style
from femdem_cli.plots.dem_biaxial import plot_dem_biaxial, strength_figure, volumetric_figure

GROUPED = [["PF-A", "PF-B"], ["CN-A", "CN-B"], ["RS-A", "RS-B"]]


def curves(ax):
    """The REV curves: labelled lines (matplotlib names unlabelled artists '_child…')."""
    return [line for line in ax.lines if not line.get_label().startswith("_")]


def curve_labels(fig):
    return [[line.get_label() for line in curves(ax)] for ax in fig.axes]


def test_fig5_panels_by_group(biaxial_file):
    path, _ = biaxial_file
    runs = read_runs(path)
    fig = strength_figure(runs)
    assert curve_labels(fig) == GROUPED
    by_label = {r["label"]: r for r in runs}
    for ax in fig.axes:
        assert ax.get_xlabel() == style.AXIAL_STRAIN
        assert "compression > 0" in ax.get_xlabel()
        assert len(ax.lines) == 2
        for line in ax.lines:
            r = by_label[line.get_label()]
            assert np.array_equal(line.get_ydata(), r["q_over_p"])
            assert np.array_equal(line.get_xdata(), r["axial_strain"])
        # the stored peak of each curve is dotted
        dots = np.vstack([np.asarray(c.get_offsets(), dtype=float) for c in ax.collections])
        want = [[by_label[lab]["strain_at_peak"], by_label[lab]["peak_q"]]
                for lab in (line.get_label() for line in curves(ax))]
        np.testing.assert_allclose(dots, want)
    assert fig.axes[0].get_ylabel().replace("\n", " ") == style.DEVIATOR
    assert "(σ1 − σ2)/σ0" in style.DEVIATOR


def test_volumetric_panels(biaxial_file):
    fig = volumetric_figure(read_runs(biaxial_file[0]))
    assert curve_labels(fig) == GROUPED
    assert fig.axes[0].get_ylabel().replace("\n", " ") == style.VOLUMETRIC
    assert "< 0: contraction" in fig.axes[0].get_ylabel()


def test_other_panel_only_when_needed(tmp_path, make_biaxial, peaks):
    make_biaxial(tmp_path / "b.h5", dict(peaks, mine=(1.5, 0.02)))
    fig = strength_figure(read_runs(tmp_path / "b.h5"))
    assert curve_labels(fig) == GROUPED + [["mine"]]
    assert "other" in fig.axes[3].get_title()
    # a file with one group only: one panel
    make_biaxial(tmp_path / "c.h5", {k: peaks[k] for k in ("CN-A", "CN-B")})
    assert curve_labels(strength_figure(read_runs(tmp_path / "c.h5"))) == [["CN-A", "CN-B"]]


def parse_markdown(text: str) -> dict:
    lines = [ln for ln in text.strip().splitlines() if ln.startswith("|")]
    header = [h.strip() for h in lines[0].strip("|").split("|")]
    rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]
    return {r[0]: dict(zip(header, r)) for r in rows}


def test_table_values_are_the_stored_attributes(biaxial_file, peaks):
    path, _ = biaxial_file
    items = dict(plot_dem_biaxial(path))
    md = parse_markdown(items["summary.md"])
    with h5py.File(path) as f:
        stored = {lab: dict(g.attrs) for lab, g in f["runs"].items()}
        strong, weak = f.attrs["strong"], f.attrs["weak"]
    assert list(md) == [lab for pair in GROUPED for lab in pair]  # paper order, not file order
    assert set(md) == set(stored)
    for lab, a in stored.items():
        row = md[lab]
        assert float(row["peak q/σ0"]) == pytest.approx(a["peak_q"], abs=5e-5)
        assert float(row["ε_a at peak"]) == pytest.approx(a["strain_at_peak"], abs=5e-5)
        assert float(row["residual q/σ0"]) == pytest.approx(a["residual_q"], abs=5e-5)
        # the softening moduli: read off the stored curves (tests/analysis/test_softening.py)
        run = next(r for r in read_runs(path) if r["label"] == lab)
        for col, want in zip(("softening modulus steep", "softening modulus mild"), shear_softening(
                run["axial_strain"], run["volumetric_strain"], run["q_over_p"],
                a["residual_q"])):
            assert (row[col] == "—") if np.isnan(want) else \
                float(row[col]) == pytest.approx(want, rel=1e-3, abs=5e-5)
    assert md[strong]["rank"] == "strong" and md[weak]["rank"] == "weak"
    assert {row["status"] for row in md.values()} == {"completed"}
    # paper Table V: within each pair, the higher peak is the strong REV
    for a, b in GROUPED:
        hi, lo = (a, b) if peaks[a][0] > peaks[b][0] else (b, a)
        assert md[hi]["rank in group"] == "strong" and md[lo]["rank in group"] == "weak"
    # the CSV keeps full precision
    lines = items["summary.csv"].strip().splitlines()
    cols = lines[0].split(",")
    for ln in lines[1:]:
        row = dict(zip(cols, ln.split(",")))
        assert float(row["peak_q"]) == pytest.approx(stored[row["label"]]["peak_q"], rel=1e-9)


@pytest.mark.parametrize("fmt,magic", [("png", b"\x89PNG"), ("svg", b"<?xml")])
def test_plot_files_writes_figures_and_tables(biaxial_file, tmp_path, fmt, magic):
    out = plot_files([biaxial_file[0]], tmp_path / "fig", fmt=fmt)
    assert sorted(p.name for p in out) == sorted(
        [f"dem_biaxial_strength.{fmt}", f"dem_biaxial_volumetric.{fmt}",
         "dem_biaxial_summary.md", "dem_biaxial_summary.csv"])
    for p in out:
        assert p.stat().st_size > 100
    assert (tmp_path / "fig" / f"dem_biaxial_strength.{fmt}").read_bytes()[:5].startswith(magic)


def test_a_file_of_an_older_version_spelling_success_ok_and_done_reads_as_completed(
        tmp_path, make_biaxial, peaks):
    """Before femdem_cli.status a dem_biaxial.h5 said ``done`` and each test ``ok``: such a
    file still loads as a success (no "(ok)" in the legend, ``completed`` in the table), and a
    failed test is still shown as one."""
    path = tmp_path / "old.h5"
    make_biaxial(path, peaks)
    with h5py.File(path, "a") as f:
        f.attrs["status"] = "done"
        for lab in f["runs"]:
            f["runs"][lab].attrs["status"] = "ok"
        f["runs"]["PF-B"].attrs["status"] = "failed"
    runs = read_runs(path)
    assert {r["label"]: r["status"] for r in runs} == {
        lab: ("failed" if lab == "PF-B" else "completed") for lab in peaks}
    labels = sum(curve_labels(strength_figure(runs)), [])
    assert "PF-B (failed)" in labels and "PF-A" in labels and "CN-A" in labels
