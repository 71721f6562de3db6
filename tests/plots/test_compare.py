"""Figures across files (paper Figs. 6, 7, 9-12, Table VI) from synthetic fem_biaxial files
(conftest.write_fem: FemWriter files with known curves, costs and fields, no run)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from femdem_cli.analysis.costs import cost_to
from femdem_cli.analysis.runs import fem_run
from femdem_cli.fem.patterns import build_pattern
from femdem_cli.io.dem_biaxial_file import read_runs
from femdem_cli.io.fem_file import read_fem
from femdem_cli.plots import PLOTTERS, plot_files, style
from femdem_cli.plots.compare import compare_items, counterparts
from tests.plots.conftest import clipped_texts, synthetic_run, write_biaxial, write_fem

NX, NY = 5, 10
IMP_ELEMENT = 3 * NX + 1  # element (ix, iy) = (1, 3): row-major, ix fastest


def lines(ax, gid=None):
    return [ln for ln in ax.lines if gid is None or ln.get_gid() == gid]


@pytest.fixture(scope="session")
def cng(tmp_path_factory):
    """The paper's CNG set: homogeneous CN-A (weak) and CN-B, a checkerboard, the IMP specimen
    (one CN-A element, 68 % of CN-B's wall time per step as in Table VI), an unrelated PF-A run,
    a linear elastic 'CN-A' run, and the pure DEM tests."""
    d = tmp_path_factory.mktemp("compare")
    make_fem = write_fem
    files = {
        "dem": d / "dem_biaxial.h5",
        "CN-A": make_fem(d / "fem_CN-A.h5", "CN-A", name="homogeneous-CN-A", peak=1.25),
        "CN-B": make_fem(d / "fem_CN-B.h5", "CN-B", name="homogeneous-CN-B", peak=1.7,
                         e_peak=0.025, dem_per_step=2.0e6),
        "PF-A": make_fem(d / "fem_PF-A.h5", "PF-A", name="homogeneous-PF-A", peak=1.6),
        "checker": make_fem(d / "fem_C-CNG.h5",
                            build_pattern("checkerboard", NX, NY, ["CN-B", "CN-A"]),
                            name="checkerboard-CNG", pattern="checkerboard", weak="CN-A",
                            peak=1.3),
        "imp": make_fem(d / "fem_IMP.h5",
                        build_pattern("imperfection", NX, NY, ["CN-B", "CN-A"], element=[1, 3]),
                        name="imperfection-IMP", pattern="imperfection", weak="CN-A",
                        peak=1.65, wall_per_step=0.68, dem_per_step=1.5e6, iterations=2),
        "elastic": make_fem(d / "fem_elastic.h5", "CN-A", name="elastic-CN-A",
                            material="linear_elastic"),
    }
    write_biaxial(files["dem"])
    return files


def items_of(files, keys, **options):
    inputs = [(files[k], "dem_biaxial" if k == "dem" else "fem_biaxial", files[k].stem)
              for k in keys]
    return dict(compare_items(inputs, **options))


def test_fig6_fem_dem_against_pure_dem_per_label(cng):
    items = items_of(cng, ["dem", "CN-A", "CN-B", "elastic"])
    figs6 = sorted(k for k in items if k.startswith("compare_fig6_"))
    # the elastic run has label CN-A too, but it is no FEM×DEM run: one figure per DEM run
    assert figs6 == ["compare_fig6_CN-A", "compare_fig6_CN-B"]
    dem = {r["label"]: r for r in read_runs(cng["dem"])}
    fem = read_fem(cng["CN-A"])
    fig = items["compare_fig6_CN-A"]
    # a run far past the DEM peak gets a third panel: q/σ0 up to 1.5 × the peak strain
    peak = dem["CN-A"]["axial_strain"][np.argmax(dem["CN-A"]["q_over_p"])]
    zoom = fem.steps["axial_strain"].max() > 3 * peak
    assert len(fig.axes) == (3 if zoom else 2)
    if zoom:
        assert fig.axes[2].get_xlim() == pytest.approx((0.0, 1.5 * peak))
    for ax, key in zip(fig.axes, ("q_over_p", "volumetric_strain", "q_over_p")):
        (f,), (d,) = lines(ax, "fem"), lines(ax, "dem")
        np.testing.assert_array_equal(f.get_xdata(), fem.steps["axial_strain"])
        np.testing.assert_array_equal(f.get_ydata(), fem.steps[key])
        np.testing.assert_array_equal(d.get_xdata(), dem["CN-A"]["axial_strain"])
        np.testing.assert_array_equal(d.get_ydata(), dem["CN-A"][key])
        assert f.get_label() == "FEM×DEM homogeneous-CN-A" and d.get_label() == "pure DEM CN-A"
        assert to_rgba(f.get_color()) == to_rgba(style.COLOURS["CN-A"])
        assert ax.get_xlabel() == style.AXIAL_STRAIN
    assert fig.axes[0].get_title().startswith("(a) CN-A")
    assert clipped_texts(fig) == []
    # no DEM file, or a DEM file without the label: no Fig. 6
    assert not any(k.startswith("compare_fig6") for k in items_of(cng, ["CN-A", "CN-B"]))


def test_fig7_all_homogeneous_in_paper_order(cng):
    items = items_of(cng, ["CN-B", "PF-A", "CN-A", "elastic"])
    fig = items["compare_fig7_homogeneous"]
    assert len(fig.axes) == 2
    for ax in fig.axes:
        got = [(ln.get_label(), ln.get_gid()) for ln in lines(ax)
               if not ln.get_label().startswith("_")]
        assert got == [("PF-A", "fem_PF-A"), ("CN-A", "fem_CN-A"), ("CN-B", "fem_CN-B")]
        for ln in lines(ax):
            if ln.get_label() in style.COLOURS:
                assert to_rgba(ln.get_color()) == to_rgba(style.COLOURS[ln.get_label()])
    assert "(3)" in fig.axes[0].get_title()
    # one homogeneous run alone is its own response figure: no Fig. 7
    assert "compare_fig7_homogeneous" not in items_of(cng, ["CN-A", "dem"])


def test_fig9_12_inhomogeneous_with_counterparts_and_maps(cng):
    items = items_of(cng, ["CN-A", "CN-B", "PF-A", "elastic", "imp"], strains=[0.0035, 0.08])
    fig = items["compare_fig9-12_fem_IMP"]
    left, middle, right = fig.subfigs
    a, b = left.axes
    for ax in (a, b):
        (inh,) = lines(ax, "inhomogeneous")
        assert inh.get_label() == "imperfection-IMP (imperfection)"
        # PF-A is not in the pattern, the elastic 'CN-A' is another material; the counterparts
        # in the paper's label order
        assert [ln.get_label() for ln in lines(ax, "homogeneous")] == [
            "homogeneous CN-A", "homogeneous CN-B"]
    imp = read_fem(cng["imp"])
    np.testing.assert_array_equal(inh.get_ydata(), imp.steps["volumetric_strain"])
    # (b) the pattern: one CN-A element at (1, 3)
    (p,) = middle.axes
    assert p.get_title() == "(b) REV pattern: imperfection"
    legend = sorted(h.get_label() for h in middle.legends[0].legend_handles)
    assert legend == ["CN-A (1)", "CN-B (49)"]
    # maps at the rows nearest to 0.35 % and 8 %, the weak element strained 4x its neighbours
    ea = imp.steps["axial_strain"]
    rows = sorted({int(np.argmin(abs(ea - e))) for e in (0.0035, 0.08)})
    maps = [ax for ax in right.axes
            if ax.collections and ax.collections[-1].get_gid() == "elements"]
    assert len(maps) == len(rows) == 2
    for ax, k in zip(maps, rows):
        assert ax.get_title().startswith(f"step {k},")
        v = ax.collections[-1].get_array()
        assert v[IMP_ELEMENT] == pytest.approx(4 * ea[k])
        np.testing.assert_allclose(np.delete(v, IMP_ELEMENT), ea[k])
    # readable at its size: no title (the maps' long one wrapped) or legend entry cut off
    assert clipped_texts(fig) == []
    one = items_of(cng, ["CN-A", "imp"])["compare_fig9-12_fem_IMP"]  # one map: a narrow column
    assert clipped_texts(one) == [] and "\n" in one.subfigs[2].get_suptitle()
    # the checkerboard too; an inhomogeneous run without counterparts draws nothing
    assert "compare_fig9-12_fem_C-CNG" in items_of(cng, ["checker", "CN-A"])
    assert not any(k.startswith("compare_fig9-12") for k in items_of(cng, ["checker", "PF-A"]))


def test_fig8_one_panel_per_layout_strong_dark_weak_light(cng, tmp_path):
    # a second group's checkerboard has the same layout: it shares the checkerboard's panel
    pfg = write_fem(tmp_path / "fem_C-PFG.h5",
                    build_pattern("checkerboard", NX, NY, ["PF-A", "PF-B"]),
                    name="checkerboard-PFG", pattern="checkerboard", weak="PF-B")
    files = {**cng, "pfg": pfg}
    fig = items_of(files, ["CN-A", "checker", "imp", "pfg"])["compare_fig8_patterns"]
    board, imp = fig.axes
    assert "checkerboard-CNG, checkerboard-PFG" in board.get_title()
    assert "imperfection-IMP" in imp.get_title() and "1 of 50 weak" in imp.get_title()
    checker = read_fem(cng["checker"]).mesh["element_rev"]
    faces = board.collections[0].get_facecolors()
    weak = np.array([str(lab) == "CN-A" for lab in checker])
    np.testing.assert_array_equal(faces[weak], [to_rgba("0.82")] * int(weak.sum()))
    np.testing.assert_array_equal(faces[~weak], [to_rgba("0.35")] * int((~weak).sum()))
    assert imp.collections[0].get_facecolors()[IMP_ELEMENT] == pytest.approx(to_rgba("0.82"))
    assert clipped_texts(fig) == []
    # one layout alone is the per-file pattern figure
    assert "compare_fig8_patterns" not in items_of(files, ["checker", "pfg"])


def test_table6_relative_cost_of_imp(cng):
    items = items_of(cng, ["CN-B", "imp", "CN-A"])
    rows = list(csv.DictReader(io.StringIO(items["compare_table6.csv"])))
    # a block of two rows per counterpart, the counterpart first at 100 %
    assert [(r["comparison"], r["specimen"]) for r in rows] == [
        ("imperfection-IMP vs homogeneous-CN-A", "homogeneous-CN-A"),
        ("imperfection-IMP vs homogeneous-CN-A", "imperfection-IMP"),
        ("imperfection-IMP vs homogeneous-CN-B", "homogeneous-CN-B"),
        ("imperfection-IMP vs homogeneous-CN-B", "imperfection-IMP")]
    n = read_fem(cng["imp"]).n_steps - 1  # steps after the initial row
    cna, imp_a, cnb, imp_b = rows
    for r in (cnb, cna):
        assert float(r["time_cost_pct"]) == 100 and float(r["dem_steps_pct"]) == 100
    # IMP: 0.68 s a step against 1 s, 1.5e6 particle-steps against CN-B's 2e6 and CN-A's 1e6
    assert float(imp_b["wall_time"]) == pytest.approx(0.68 * n)
    assert float(imp_b["time_cost_pct"]) == pytest.approx(68.0)
    assert float(imp_b["dem_steps_pct"]) == pytest.approx(75.0)
    assert float(imp_a["dem_steps_pct"]) == pytest.approx(150.0)
    assert int(imp_b["iterations"]) == 2 * n and float(imp_b["iterations_pct"]) == pytest.approx(
        100.0 * 2 / 3)
    assert imp_b["pattern"] == "imperfection" and imp_b["revs"] == "CN-A/CN-B"
    assert {r["status"] for r in rows} == {"completed"}
    assert float(imp_b["axial_strain"]) == pytest.approx(0.08)
    md = items["compare_table6.md"]
    assert "| time cost [%] |" in md.splitlines()[0]
    assert "| imperfection-IMP | imperfection | CN-A/CN-B | completed | 0.08 | 10.9 | 68 |" in md
    # no inhomogeneous run with a counterpart: no table
    assert "compare_table6.md" not in items_of(cng, ["CN-A", "CN-B"])


def test_plot_files_adds_comparisons_after_the_per_file_figures(cng, tmp_path, monkeypatch):
    # the per-file figures (tested in test_plots_fem_biaxial) stubbed: this is the wiring
    monkeypatch.setitem(PLOTTERS, "fem_biaxial", lambda path, **_: [("stub.md", "stub\n")])
    out = tmp_path / "figs"
    written = [p.name for p in plot_files([cng["CN-A"], cng["imp"]], out, strains=[0.0035])]
    assert written == ["fem_CN-A_stub.md", "fem_IMP_stub.md", "compare_fig9-12_fem_IMP.png",
                       "compare_table6.md", "compare_table6.csv"]
    assert all((out / n).stat().st_size > 0 for n in written)
    assert (out / "compare_fig9-12_fem_IMP.png").read_bytes()[:4] == b"\x89PNG"
    # a single file: no comparison
    assert plot_files([cng["imp"]], tmp_path / "one") == [tmp_path / "one" / "fem_IMP_stub.md"]


def test_schemes_one_specimen_both_schemes_cost_to_common_strain(cng, tmp_path):
    # the CN-B specimen again with the explicit scheme: twice the rows, a quarter of the
    # particle-steps a row, half the wall time a row, a lower peak
    files = dict(cng)
    files["CN-B-ex"] = write_fem(tmp_path / "fem_CN-B-ex.h5", "CN-B", name="homogeneous-CN-B-ex",
                                 peak=1.6, e_peak=0.025, n=33, dem_per_step=0.5e6,
                                 wall_per_step=0.5, scheme="explicit")
    items = items_of(files, ["CN-A", "CN-B", "CN-B-ex", "imp", "elastic"])
    # one specimen has two schemes; CN-A, the IMP layout and the elastic run have one each
    assert [k for k in items if k.startswith("compare_schemes")] == [
        "compare_schemes_fem_CN-B-ex", "compare_schemes.md", "compare_schemes.csv"]
    rows = list(csv.DictReader(io.StringIO(items["compare_schemes.csv"])))
    assert [(r["run"], r["scheme"]) for r in rows] == [("homogeneous-CN-B-ex", "explicit"),
                                                       ("homogeneous-CN-B", "implicit")]
    ex, im = rows
    for r in rows:
        assert float(r["common_strain"]) == pytest.approx(0.08)
    # to 8 %: explicit 32 rows x 0.5e6 = 1.6e7, implicit 16 rows x 2e6 = 3.2e7 (200 %);
    # wall 32 x 0.5 = 16 s against 16 x 1 = 16 s (100 %)
    assert float(ex["dem_steps"]) == pytest.approx(1.6e7) and float(ex["dem_steps_pct"]) == 100
    assert float(im["dem_steps"]) == pytest.approx(3.2e7)
    assert float(im["dem_steps_pct"]) == pytest.approx(200.0)
    assert float(im["wall_time_pct"]) == pytest.approx(100.0)
    # the implicit curve (rows every 0.5 %) at the explicit rows, peaks 1.7 against 1.6: the
    # difference is 0.1 of the hump's shape wherever a row falls on both (every other row), and
    # at most 0.1 anywhere
    assert float(ex["rms_q"]) == 0.0
    q_ex, q_im = (synthetic_run(peak, 0.025, n=33)[0]["q_over_p"] for peak in (1.6, 1.7))
    on_both = np.sqrt(np.mean((q_im - q_ex)[::2] ** 2))
    assert 0.5 * on_both < float(im["rms_q"]) < 0.1
    # the cost to a strain between two rows counts the row that crosses it in proportion:
    # 3.75 % is half-way through the implicit run's eighth row
    steps, wall = cost_to(fem_run(files["CN-B"], "fem_CN-B"), 0.0375)
    assert steps == pytest.approx(7.5 * 2.0e6) and wall == pytest.approx(7.5)
    fig = items["compare_schemes_fem_CN-B-ex"]
    a, b, c = fig.axes
    assert [ln.get_gid() for ln in lines(a) if ln.get_gid()] == ["fem_CN-B-ex", "fem_CN-B"]
    cost_ex, cost_im = [ln for ln in lines(c) if ln.get_gid()]
    assert cost_ex.get_ydata()[-1] == pytest.approx(1.6e7)
    assert cost_im.get_ydata()[-1] == pytest.approx(3.2e7) and c.get_yscale() == "log"
    assert clipped_texts(fig) == []
    assert not any(k.startswith("compare_schemes") for k in items_of(cng, ["CN-A", "CN-B"]))


def test_schemes_common_strain_is_the_shortest_run_and_counts_the_first_tangent(tmp_path):
    # an explicit run stopped at 3 % (13 of 33 rows, every 0.25 %), an implicit one to 8 % whose
    # initial row cost 5e6 particle-steps (its first tangent), and an explicit run of a specimen
    # twice as wide (the same 5 x 10 elements and REVs): another specimen, in no group
    ex = write_fem(tmp_path / "fem_ex.h5", "CN-B", name="ex", n=33, rows=13,
                   status="interrupted", dem_per_step=0.5e6, scheme="explicit")
    im = write_fem(tmp_path / "fem_im.h5", "CN-B", name="im", n=17, dem_per_step=2.0e6,
                   initial_dem_steps=5.0e6)
    wide = write_fem(tmp_path / "fem_wide.h5", "CN-B", name="wide", width=2.0,
                     scheme="explicit")
    items = items_of({"ex": ex, "im": im, "wide": wide}, ["ex", "im", "wide"])
    assert [k for k in items if k.startswith("compare_schemes_")] == ["compare_schemes_fem_ex"]
    rows = list(csv.DictReader(io.StringIO(items["compare_schemes.csv"])))
    assert [r["run"] for r in rows] == ["ex", "im"]
    for r in rows:
        assert float(r["common_strain"]) == pytest.approx(0.03)
    assert [float(r["axial_strain"]) for r in rows] == pytest.approx([0.03, 0.08])
    # to 3 %: explicit 12 rows x 0.5e6 = 6e6; implicit 5e6 + 6 rows x 2e6 = 1.7e7 (283 %)
    assert float(rows[0]["dem_steps"]) == pytest.approx(6.0e6)
    assert float(rows[1]["dem_steps"]) == pytest.approx(1.7e7)
    assert float(rows[1]["dem_steps_pct"]) == pytest.approx(100 * 1.7e7 / 6.0e6)


def _imperfection(nx, ny, block):
    """CN-B everywhere, CN-A in the elements (ix, iy) of ``block``; element e = iy nx + ix."""
    labels = ["CN-B"] * (nx * ny)
    for ix, iy in block:
        labels[iy * nx + ix] = "CN-A"
    return labels


def test_meshes_one_specimen_on_two_meshes_band_per_mesh(tmp_path):
    # IMP on 5 x 10 (element [1, 3]) and drawn as a map on 10 x 20 over the same square, both
    # with a band at -45° through the centre; a 10 x 20 map with the block elsewhere and a
    # homogeneous 5 x 10 run are other specimens (no group with them)
    same = [(2, 6), (3, 6), (2, 7), (3, 7)]
    coarse = write_fem(tmp_path / "fem_c.h5", _imperfection(5, 10, [(1, 3)]), name="IMP",
                       pattern="imperfection", weak="CN-A", band_angle=-45.0, scheme="explicit")
    fine = write_fem(tmp_path / "fem_f.h5", _imperfection(10, 20, same), name="IMP-10x20",
                     pattern="map", nx=10, ny=20, band_angle=-45.0, scheme="explicit",
                     dem_per_step=4.0e6)
    moved = write_fem(tmp_path / "fem_m.h5", _imperfection(10, 20, [(x + 4, y) for x, y in same]),
                      name="moved", pattern="map", nx=10, ny=20, scheme="explicit")
    hom = write_fem(tmp_path / "fem_h.h5", "CN-B", name="CN-B", scheme="explicit")
    files = {"c": coarse, "f": fine, "m": moved, "h": hom}
    items = items_of(files, ["c", "f", "m", "h"])
    assert [k for k in items if k.startswith("compare_meshes_")] == ["compare_meshes_fem_c"]
    rows = list(csv.DictReader(io.StringIO(items["compare_meshes.csv"])))
    # the band at 2, 4 and 8 % (rows every 0.5 %: all three met), the last row being 8 %
    assert [(r["run"], r["mesh"], r["gauss_points"], float(r["at_strain"])) for r in rows] == [
        (run, mesh, pts, e) for run, mesh, pts in (("IMP", "5 × 10", "200"),
                                                   ("IMP-10x20", "10 × 20", "800"))
        for e in (0.02, 0.04, 0.08)]
    q = synthetic_run(1.5, 0.02, n=17)[0]
    ea, qq = q["axial_strain"], q["q_over_p"]
    for r in rows:
        assert float(r["peak_q"]) == pytest.approx(qq.max())
        assert float(r["residual_q"]) == pytest.approx(qq[ea >= 0.06 - 1e-12].mean())
        assert abs(float(r["inclination_deg"]) + 45.0) < 3.0
        h = 0.2 if r["mesh"] == "5 × 10" else 0.1          # element side; the specimen is 1 wide
        assert float(r["width_fraction"]) == pytest.approx(float(r["width_elements"]) * h)
        # the band misses the weak square (x 0.2-0.4, y 0.6-0.8): the line x + y = 1.5 passes
        # its nearest corner at 0.21, the band is 0.2 (coarse) or 0.1 (fine) wide each side
        assert float(r["weak_share"]) == 0.0
    # 16 rows of constant cost: 1e6 and 4e6 per row, over 200 and 800 Gauss points
    per_point = [float(r["dem_steps_per_point"]) for r in rows[::3]]
    assert per_point == pytest.approx([16e6 / 200, 64e6 / 800])
    # a run stopped early has no residual: its last 2 % are post-peak, not residual
    short = write_fem(tmp_path / "fem_s.h5", _imperfection(10, 20, same), name="IMP-short",
                      pattern="map", nx=10, ny=20, band_angle=-45.0, scheme="explicit",
                      rows=12, status="interrupted")
    short_rows = list(csv.DictReader(io.StringIO(items_of({**files, "s": short}, ["c", "s"])[
        "compare_meshes.csv"])))
    assert [math.isnan(float(r["residual_q"])) for r in short_rows] == [False] * 3 + [True] * 3
    fig = items["compare_meshes_fem_c"]
    a = fig.subfigs[0].axes[0]
    assert [ln.get_gid() for ln in lines(a) if ln.get_gid()] == ["fem_c", "fem_f"]
    assert clipped_texts(fig) == []
    # counterparts (Fig. 12, Table VI): those on the run's own mesh when there are any, else
    # those of another mesh
    hom_fine = write_fem(tmp_path / "fem_hf.h5", "CN-B", name="CN-B-fine", nx=10, ny=20,
                         scheme="explicit")
    runs = {k: fem_run(p, p.stem) for k, p in {**files, "hf": hom_fine}.items()}
    both = list(runs.values())
    assert [h.name for h in counterparts(runs["c"], both)] == ["CN-B"]
    assert [h.name for h in counterparts(runs["f"], both)] == ["CN-B-fine"]
    assert [h.name for h in counterparts(runs["f"], [runs["f"], runs["h"]])] == ["CN-B"]


def test_revsets_band_seeks_the_weak_revs_of_a_twelve_rev_draw(tmp_path):
    # a two-REV random run and a four-REV draw on 5 x 10, both with a band at +45° through the
    # centre (no 4x weak elements of write_fem: a random half of them would hide the band); in the draw the weakest REV "W" sits in the elements the band crosses, so the
    # mean DEM peak of the band's REVs is W's and below the specimen's mean
    from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh

    mesh = rectangle_mesh(1.0, 2.0, NX, NY)
    centres = gauss_point_coordinates(mesh).reshape(-1, 4, 2).mean(axis=1)
    a = np.deg2rad(45.0)
    dist = np.abs((centres[:, 0] - 0.5) * np.sin(a) - (centres[:, 1] - 1.0) * np.cos(a))
    in_band = dist <= 0.2
    draw = np.array(["A", "B", "C"] * 17)[:NX * NY].astype(object)
    draw[in_band] = "W"
    dem_peaks = {"A": (1.8, 0.02), "B": (1.9, 0.02), "C": (2.0, 0.02), "W": (1.2, 0.02),
                 "CN-B": (1.7, 0.02), "CN-A": (1.5, 0.02)}
    write_biaxial(tmp_path / "dem_biaxial.h5", dem_peaks)
    files = {"dem": tmp_path / "dem_biaxial.h5",
             "rnd": write_fem(tmp_path / "fem_rnd.h5",
                              build_pattern("random", NX, NY, ["CN-B", "CN-A"],
                                            weak_fraction=0.5, seed=1),
                              name="random-CNG", pattern="random", band_angle=45.0,
                              scheme="explicit"),
             "draw": write_fem(tmp_path / "fem_draw.h5", list(draw), name="draw4",
                               pattern="draw", band_angle=45.0, scheme="explicit"),
             # the same draw on another mesh and an implicit one: other specimens
             "fine": write_fem(tmp_path / "fem_fine.h5", "A", name="fine", pattern="draw",
                               nx=10, ny=20, scheme="explicit"),
             "impl": write_fem(tmp_path / "fem_impl.h5", list(draw), name="implicit",
                               pattern="draw", band_angle=45.0)}
    items = items_of(files, ["dem", "rnd", "draw", "fine", "impl"])
    assert [k for k in items if k.startswith("compare_revsets_")] == ["compare_revsets_fem_rnd"]
    rows = list(csv.DictReader(io.StringIO(items["compare_revsets.csv"])))
    assert [(r["run"], r["revs"], float(r["at_strain"])) for r in rows] == [
        (run, n, e) for run, n in (("random-CNG", "2"), ("draw4", "4"))
        for e in (0.01, 0.02, 0.04, 0.08)]
    gauss = gauss_point_coordinates(mesh)
    band = np.abs((gauss[:, 0] - 0.5) * np.sin(a) - (gauss[:, 1] - 1.0) * np.cos(a)) <= 0.2
    for r in rows:
        labels = np.repeat(draw if r["run"] == "draw4" else
                           [str(x) for x in read_fem(files["rnd"]).mesh["element_rev"]], 4)
        peak = np.array([dem_peaks[str(lab)][0] for lab in labels])
        assert abs(float(r["inclination_deg"]) - 45.0) < 3.0
        assert float(r["band_dem_peak"]) == pytest.approx(peak[band].mean())
        assert float(r["specimen_dem_peak"]) == pytest.approx(peak.mean())
    draw_rows = [r for r in rows if r["run"] == "draw4"]
    assert all(float(r["band_dem_peak"]) < float(r["specimen_dem_peak"]) - 0.3 for r in draw_rows)
    # no random set of as many elements is as weak as the band on the W elements (10 of 50)
    assert all(float(r["chance"]) < 0.01 for r in draw_rows)
    assert all(0.0 <= float(r["chance"]) <= 1.0 for r in rows)
    fig = items["compare_revsets_fem_rnd"]
    ax = fig.subfigs[0].axes[0]
    assert [ln.get_gid() for ln in lines(ax) if ln.get_gid() != "dem"] == ["fem_rnd", "fem_draw"]
    assert len(lines(ax, "dem")) == 6                # the DEM tests of the six REVs of the group
    assert clipped_texts(fig) == []
    # without the DEM test of every REV of a run, no band strength
    bare = items_of(files, ["rnd", "draw"])
    assert all(r["band_dem_peak"] in ("", "nan") and r["chance"] in ("", "nan") for r in
               csv.DictReader(io.StringIO(bare["compare_revsets.csv"])))


def recorded_revs(path, digest: str):
    """Record in a result's root attributes that it read the REV file of content hash
    ``digest`` (as every runner does: io/inputs.record)."""
    import json

    import h5py

    from femdem_cli.io.inputs import ATTR

    with h5py.File(path, "a") as f:
        f.attrs[ATTR] = json.dumps({"revs": digest})
    return path


P, Q = "a" * 64, "b" * 64   # two REV populations: every label in both


def test_results_of_two_rev_populations_are_never_paired(tmp_path):
    """Issue 29 item 2: a label names an REV only within its population. A fem file is drawn
    against the DEM test of its own REV file (Fig. 6), gets only counterparts of its REV file
    (Figs. 9-12, Table VI) and is grouped with runs of its REV file only (schemes, meshes);
    each refused pair is one warning naming both files."""
    told: list[str] = []
    files = {
        "demP": recorded_revs(tmp_path / "dem_P.h5", P),
        "demQ": recorded_revs(tmp_path / "dem_Q.h5", Q),
        "aP": recorded_revs(write_fem(tmp_path / "fem_A-P.h5", "CN-A", name="A-P", peak=1.25), P),
        "aQ": recorded_revs(write_fem(tmp_path / "fem_A-Q.h5", "CN-A", name="A-Q", peak=1.4,
                                      scheme="explicit"), Q),
        "bQ": recorded_revs(write_fem(tmp_path / "fem_B-Q.h5", "CN-B", name="B-Q"), Q),
        "imp": recorded_revs(write_fem(
            tmp_path / "fem_IMP.h5",
            build_pattern("imperfection", NX, NY, ["CN-B", "CN-A"], element=[1, 3]),
            name="IMP-P", pattern="imperfection", weak="CN-A"), P),
    }
    # the dem files are written before their hashes are recorded: write then record again
    write_biaxial(files["demP"])
    write_biaxial(files["demQ"], {"CN-A": (1.9, 0.03), "CN-B": (1.1, 0.01)})
    recorded_revs(files["demP"], P)
    recorded_revs(files["demQ"], Q)
    inputs = [(p, "dem_biaxial" if k.startswith("dem") else "fem_biaxial", p.stem)
              for k, p in files.items()]
    items = dict(compare_items(inputs, warn=told.append))

    # Fig. 6: one figure per REV file of CN-A, each with its own population's DEM test only
    figs6 = {k: v for k, v in items.items() if k.startswith("compare_fig6_CN-A")}
    assert sorted(figs6) == ["compare_fig6_CN-A_fem_A-P", "compare_fig6_CN-A_fem_A-Q"]
    for key, dem, run in (("compare_fig6_CN-A_fem_A-P", "demP", "aP"),
                          ("compare_fig6_CN-A_fem_A-Q", "demQ", "aQ")):
        a = figs6[key].axes[0]
        (f,), (d,) = lines(a, "fem"), lines(a, "dem")
        test = {r["label"]: r for r in read_runs(files[dem])}["CN-A"]
        np.testing.assert_array_equal(d.get_ydata(), test["q_over_p"])
        np.testing.assert_array_equal(f.get_ydata(), read_fem(files[run]).steps["q_over_p"])
    # CN-B of Q is drawn against Q's test only
    (d,) = lines(items["compare_fig6_CN-B"].axes[0], "dem")
    np.testing.assert_array_equal(
        d.get_ydata(), {r["label"]: r for r in read_runs(files["demQ"])}["CN-B"]["q_over_p"])
    # IMP (P) has the CN-A run of P as its counterpart, not the CN-A nor the CN-B of Q
    rows = list(csv.DictReader(io.StringIO(items["compare_table6.csv"])))
    assert {r["comparison"] for r in rows} == {"IMP-P vs A-P"}
    hom = lines(items["compare_fig9-12_fem_IMP"].subfigs[0].axes[0], "homogeneous")
    assert [ln.get_label() for ln in hom] == ["homogeneous CN-A"]
    # A-P (implicit) and A-Q (explicit) are one specimen with two schemes, but other REVs
    assert not any(k.startswith("compare_schemes") for k in items)
    # each refused pair once, naming both files
    pairs = [("fem_A-P.h5", "dem_Q.h5"), ("fem_A-Q.h5", "dem_P.h5"), ("fem_B-Q.h5", "dem_P.h5"),
             ("fem_IMP.h5", "fem_A-Q.h5"), ("fem_IMP.h5", "fem_B-Q.h5"),
             ("fem_A-P.h5", "fem_A-Q.h5")]
    assert len(told) == len(pairs), told
    for a, b in pairs:
        (line,) = [w for w in told if str(tmp_path / a) in w and str(tmp_path / b) in w]
        assert "different REV files" in line and "not compared" in line and "\n" not in line


def test_cli_plot_warns_of_results_of_other_revs_and_draws_no_pair(tmp_path):
    from typer.testing import CliRunner

    import femdem_cli.cli  # noqa: F401
    from femdem_cli.commands.common import app

    fem = recorded_revs(write_fem(tmp_path / "fem_A.h5", "CN-A", name="A", n=5), P)
    dem = tmp_path / "dem_biaxial.h5"
    write_biaxial(dem)
    recorded_revs(dem, Q)
    res = CliRunner().invoke(app, ["plot", str(fem), str(dem), "--out", str(tmp_path / "figs")])
    assert res.exit_code == 0, res.output
    assert not list((tmp_path / "figs").glob("compare_fig6*"))
    warned = [ln for ln in res.output.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1 and str(fem) in warned[0] and str(dem) in warned[0], res.output


def test_schemes_a_run_that_stopped_at_once_is_listed_apart_not_compared_to(tmp_path):
    """Issue 29 item 2: one run `unstable` after one row collapsed the comparison to ε_a = 0
    (RMS 0 and cost 0 for every run). A run stopped for good (unstable, min_step_reached) does
    not set the common strain; short of it, it is listed after the others with its status and
    what it cost to where it stopped, with nothing measured against it. (An interrupted run,
    to be resumed, is compared as far as it went: the test above.)"""
    bad = write_fem(tmp_path / "fem_bad.h5", "CN-B", name="bad", n=33, rows=1, status="unstable",
                    dem_per_step=0.5e6, initial_dem_steps=1.0e5, scheme="explicit")
    ex = write_fem(tmp_path / "fem_ex.h5", "CN-B", name="ex", n=33, peak=1.6, e_peak=0.025,
                   dem_per_step=0.5e6, scheme="explicit")
    im = write_fem(tmp_path / "fem_im.h5", "CN-B", name="im", n=17, peak=1.7, e_peak=0.025,
                   dem_per_step=2.0e6)
    # and an implicit run whose Newton solver gave up at 3 %: stopped for good too
    stuck = write_fem(tmp_path / "fem_stuck.h5", "CN-B", name="stuck", n=17, rows=7,
                      status="min_step_reached")
    items = items_of({"bad": bad, "ex": ex, "im": im, "stuck": stuck},
                     ["bad", "ex", "im", "stuck"])
    rows = list(csv.DictReader(io.StringIO(items["compare_schemes.csv"])))
    assert [(r["run"], r["status"]) for r in rows] == [("ex", "completed"), ("im", "completed"),
                                                       ("bad", "unstable"),
                                                       ("stuck", "min_step_reached")]
    ex_row, im_row, bad_row, stuck_row = rows
    assert float(stuck_row["axial_strain"]) == pytest.approx(0.03)
    assert float(stuck_row["dem_steps"]) == pytest.approx(6 * 1.0e6)   # to where it stopped
    assert math.isnan(float(stuck_row["common_strain"]))
    for r in (ex_row, im_row):
        assert float(r["common_strain"]) == pytest.approx(0.08)
    # the completed runs compared over 0-8 %: explicit 32 rows x 0.5e6, implicit 16 x 2e6
    assert float(ex_row["dem_steps"]) == pytest.approx(1.6e7)
    assert float(ex_row["dem_steps_pct"]) == 100.0 and float(ex_row["rms_q"]) == 0.0
    assert float(im_row["dem_steps_pct"]) == pytest.approx(200.0)
    q_ex, q_im = (synthetic_run(peak, 0.025, n=33)[0]["q_over_p"] for peak in (1.6, 1.7))
    assert 0.5 * np.sqrt(np.mean((q_im - q_ex)[::2] ** 2)) < float(im_row["rms_q"]) < 0.1
    # the short run: where it stopped, its cost there (its initial row), no comparison
    assert float(bad_row["axial_strain"]) == 0.0 and float(bad_row["dem_steps"]) == 1.0e5
    for k in ("common_strain", "dem_steps_pct", "wall_time_pct", "rms_q"):
        assert math.isnan(float(bad_row[k])), k
    assert "| bad | explicit | unstable | 0 | — |" in items["compare_schemes.md"]
    fig = items["compare_schemes_fem_bad"]
    for ax in fig.axes:   # the dotted line at the strain compared
        (line,) = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
        assert line.get_xdata()[0] == pytest.approx(0.08)
