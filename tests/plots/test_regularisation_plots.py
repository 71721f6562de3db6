"""``femdem plot`` of second-gradient runs (plots/second_gradient.py, plots/regularisation.py) on
real result files: the softening law of benchmarks/second_gradient_study.py (J2 with linear
softening, one weakened element at the specimen's centre, smooth platens) on 4 × 8 and 8 × 16,
without and with ``fem.regularisation: second_gradient``, implicit, to 0.5 % (past the peak at
0.23 %: a band on every mesh). About 25 s for the four runs together, made once."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from femdem_cli.analysis import run_bands
from femdem_cli.analysis import second_gradient as sg
from femdem_cli.analysis.response import common_strain, row_nearest
from femdem_cli.analysis.runs import fem_run
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import read_fem
from femdem_cli.plots import plot_files
from femdem_cli.plots import regularisation as reg_plots
from femdem_cli.plots.compare import compare_items
from femdem_cli.plots import second_gradient as sg_plots
from femdem_cli.plots.fem_biaxial import plot_fem_biaxial
from femdem_cli.plots.mesh_maps import element_means

# one test process makes the module's four runs once (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("regularisation_plots")

D, R = 0.06, 1000.0      # the study's: FWHM π √(D/|H_s|) = 0.21, r = 72 |H_s|
MESHES = (4, 8)
BEFORE = ["response", "convergence", "pattern", "fields", "localisation", "band.md", "band.csv"]


def config(nx: int, reg: bool, **material) -> FemBiaxialConfig:
    fem = {"tangent": {"method": "perturbation_every_iteration"}, "ED": None, "EF": 1e-3,
           "max_iterations": 30, "initial_step": 1e-3, "min_step": 2e-6, "max_step": 2e-3}
    if reg:
        fem["regularisation"] = {"kind": "second_gradient", "D": D, "r": R}
    return FemBiaxialConfig.model_validate({
        "name": f"soft{nx}" + ("_sg" if reg else ""),
        "mesh": {"width": 1.0, "height": 2.0, "nx": nx, "ny": 2 * nx},
        "pattern": {"kind": "homogeneous", "labels": ["soft"]},
        "material": {"kind": "softening_plasticity", "E": 1000.0, "nu": 0.3,
                     "yield_stress": 2.0, "softening_modulus": 40.0,
                     "residual_yield_stress": 1.0, "weak": {"at": [0.505, 1.005], "factor": 0.8},
                     **material},
        "loading": {"confining_pressure": 1.0, "max_axial_strain": 0.005, "platens": "smooth"},
        "fem": fem, "executor": {"kind": "serial", "workers": 1}})


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    """{(nx, regularised): path} of the four runs."""
    root = tmp_path_factory.mktemp("sg_runs")
    out = {}
    for nx in MESHES:
        for reg in (False, True):
            path = root / f"fem_{nx}_{'sg' if reg else 'none'}.h5"
            run_fem_biaxial(config(nx, reg), path)
            assert read_fem(path).status == "completed"
            out[(nx, reg)] = path
    return out


def _csv(path: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def test_the_group_of_one_specimen_gets_its_figure_and_table(runs, tmp_path):
    written = plot_files(list(runs.values()), tmp_path)
    names = {p.name for p in written}
    assert {"compare_regularisation_fem_4_none.png", "compare_regularisation.md",
            "compare_regularisation.csv"} <= names
    assert sum(n.startswith("compare_regularisation_") for n in names) == 1   # one specimen
    rows = _csv(tmp_path / "compare_regularisation.csv")
    assert [(r["mesh"], r["regularisation"]) for r in rows] == [
        ("4 × 8", "none"), ("8 × 16", "none"),
        ("4 × 8", f"D = {D:g}, r = {R:g}"), ("8 × 16", f"D = {D:g}, r = {R:g}")]
    group = [fem_run(runs[(nx, reg)], f"s{nx}{reg}") for reg in (False, True) for nx in MESHES]
    strain = common_strain(group)
    by = {}
    for r, row in zip(group, rows):
        # the table's width is bands.measure's on the row nearest the strain all reached
        k = row_nearest(r, strain)
        b = run_bands.measure_row(r.result, k)
        h = run_bands.element_size(r.result)
        assert float(row["axial_strain"]) == pytest.approx(float(r.result.steps["axial_strain"][k]),
                                                           rel=1e-9)
        assert b.localised and row["localised"] == "True"
        assert float(row["width"]) == pytest.approx(b.width * h, rel=1e-9)
        assert float(row["width_elements"]) == pytest.approx(b.width, rel=1e-9)
        assert float(row["inclination_deg"]) == pytest.approx(b.inclination, rel=1e-9)
        assert float(row["h"]) == pytest.approx(1.0 / int(row["mesh"].split()[0]), rel=1e-12)
        by[(row["mesh"], row["regularisation"] != "none")] = float(row["width_elements"])
    # the physics the figure is for: without the regularisation the band is one element on
    # both meshes (its width follows the mesh); with it, wider on each (measured 2 elements)
    assert by[("4 × 8", False)] == by[("8 × 16", False)] == 1.0
    assert by[("4 × 8", True)] > 1.0 and by[("8 × 16", True)] > 1.0


def test_the_drawn_profiles_are_the_bands_whose_fwhm_the_table_gives(runs):
    group = reg_plots.regularisation_groups(
        [fem_run(p, f"{nx}_{int(reg)}") for (nx, reg), p in runs.items()])
    assert len(group) == 1 and len(group[0]) == 4
    group = group[0]
    fig = reg_plots.figure(group)
    rows = [reg_plots.band_row(group, r) for r in group]
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines()}
    for r, row in zip(group, rows):
        p = run_bands.profile_row(r.result, row_nearest(r, common_strain(group)))
        assert p.width == pytest.approx(row["width"], rel=1e-12)
        if p.span >= row["h"]:
            assert p.span == pytest.approx(row["width"], rel=1e-12)
        ln = lines[r.stem]
        assert np.array_equal(ln.get_xdata(), p.distance)
        assert np.allclose(ln.get_ydata(), p.excess / p.excess.max())
        # the drawn curve's run of bins at or above half its maximum is the span (bins h/2,
        # none empty here)
        y = np.asarray(ln.get_ydata())
        assert np.allclose(np.diff(p.distance), 0.5 * row["h"])
        lo = hi = int(np.argmax(y))
        while lo > 0 and y[lo - 1] >= 0.5:
            lo -= 1
        while hi < len(y) - 1 and y[hi + 1] >= 0.5:
            hi += 1
        assert (hi - lo + 1) * 0.5 * row["h"] == pytest.approx(p.span, rel=1e-9)
    # (c): one width curve per regularisation, its points (h, width) those of the table
    for key in ((), (D, R)):
        ln = lines[f"width_{reg_plots.setting_name(key)}"]
        mine = sorted((row["h"], row["width"]) for r, row in zip(group, rows)
                      if reg_plots.setting(r) == key)
        assert np.allclose(np.column_stack([ln.get_xdata(), ln.get_ydata()]), mine)


def test_a_regularised_file_gets_its_fields_figure(runs, tmp_path):
    path = runs[(8, True)]
    written = {p.name for p in plot_files([path], tmp_path)}
    assert "fem_8_sg_regularisation.png" in written
    assert not any(n.startswith("compare_") for n in written)       # one file: no comparison
    result = read_fem(path)
    assert sg.settings(result) == {"D": D, "r": R}
    fig = sg_plots.fields_figure(result)
    rows = sg_plots.map_rows(result)
    assert rows[-1] == result.n_steps - 1 and len(rows) == 2        # the onset and the last
    ne = len(result.mesh["elements"])
    maps = [c for sub in fig.subfigs for ax in sub.axes for c in ax.collections
            if c.get_gid() == "elements"]
    assert len(maps) == 3 * len(rows)                               # field columns × rows
    for j, name in enumerate(sg.FIELDS):
        for i, k in enumerate(rows):
            want = element_means(sg.gauss_scalars(result, k)[name], ne)
            assert np.array_equal(maps[j * len(rows) + i].get_array(), want)
    last = sg.gauss_scalars(result, rows[-1])
    # v follows ∇u: the penalty's misfit is a few % of v's shear (measured 4.2 %; r = 72 |H_s|)
    assert last["misfit"].max() < 0.1 * last["v_shear"].max()
    # v's shear is largest on the band measured from ε_d
    band = run_bands.measure_row(result, rows[-1])
    x = run_bands.gauss_coordinates(result, rows[-1])
    a = np.deg2rad(band.inclination)
    dist = (x - band.point) @ np.array([-np.sin(a), np.cos(a)])
    h = run_bands.element_size(result)
    assert abs(dist[np.argmax(last["v_shear"])]) <= 0.5 * band.width * h + h


def test_an_unregularised_file_draws_what_it_drew_before(runs, tmp_path):
    assert [n for n, _ in plot_fem_biaxial(runs[(8, False)])] == BEFORE
    assert sg.settings(read_fem(runs[(8, False)])) is None
    # the two unregularised meshes are a pair, but no regularisation study
    written = {p.name for p in plot_files([runs[(4, False)], runs[(8, False)]], tmp_path)}
    assert not any("regularisation" in n for n in written)


def test_files_of_different_specimens_are_not_grouped(runs):
    def run(nx, reg, stem, **material):
        r = fem_run(runs[(nx, reg)], stem)
        if material:     # the same file as another specimen's: only its stored config differs
            r.result.attrs["config"] = config(nx, reg, **material).model_dump_json()
        return r
    # a regularised run of another law (yield stress) is no part of the others' study
    other = run(4, True, "other", yield_stress=2.2)
    groups = reg_plots.regularisation_groups([run(4, False, "a"), run(8, True, "b"), other,
                                              run(8, False, "c")])
    assert [[r.stem for r in g] for g in groups] == [["a", "c", "b"]]
    # the same law written out anew is the same specimen (the comparison is of values)
    groups = reg_plots.regularisation_groups([run(4, False, "a"), run(8, True, "b2", nu=0.3)])
    assert [[r.stem for r in g] for g in groups] == [["a", "b2"]]
    # alone with an unregularised run of its own law it is a group of its own
    alike = run(8, False, "alike", yield_stress=2.2)
    groups = reg_plots.regularisation_groups([run(4, False, "a"), other, alike])
    assert [[r.stem for r in g] for g in groups] == [["alike", "other"]]
    # unregularised runs alone, or one run per specimen: no study
    assert reg_plots.regularisation_groups([run(4, False, "a"), run(8, False, "c")]) == []
    assert reg_plots.regularisation_groups([run(4, True, "a"), other]) == []
    # a second run of one mesh and regularisation is left out (one curve per mesh)
    groups = reg_plots.regularisation_groups([run(4, True, "a"), run(4, True, "again"),
                                              run(8, True, "b")])
    assert [[r.stem for r in g] for g in groups] == [["a", "b"]]


def test_rev_layouts_are_compared_element_by_element(tmp_path):
    """FEM×DEM: an imperfection on 5 x 10 and the map that lays the same square out on 10 x 20
    are one specimen (compare_meshes' rule), with or without the second gradient; a map with
    the weak square elsewhere is another."""
    from tests.plots.conftest import write_fem
    from tests.plots.test_compare import _imperfection

    sgk = {"kind": "second_gradient", "D": 0.3, "r": 1000.0}
    same = [(2, 6), (3, 6), (2, 7), (3, 7)]
    kw = dict(band_angle=-45.0, scheme="explicit")
    files = {
        "c": write_fem(tmp_path / "c.h5", _imperfection(5, 10, [(1, 3)]), name="c",
                       pattern="imperfection", weak="CN-A", **kw),
        "c_sg": write_fem(tmp_path / "c_sg.h5", _imperfection(5, 10, [(1, 3)]), name="c_sg",
                          pattern="imperfection", weak="CN-A", regularisation=sgk, **kw),
        "f_sg": write_fem(tmp_path / "f_sg.h5", _imperfection(10, 20, same), name="f_sg",
                          pattern="map", nx=10, ny=20, regularisation=sgk, **kw),
        "moved": write_fem(tmp_path / "m.h5", _imperfection(10, 20, [(x + 4, y) for x, y in same]),
                           name="moved", pattern="map", nx=10, ny=20, regularisation=sgk, **kw),
    }
    runs = [fem_run(p, k) for k, p in files.items()]
    groups = reg_plots.regularisation_groups(runs)
    assert [[r.stem for r in g] for g in groups] == [["c", "c_sg", "f_sg"]]
    # the moved square, alone with an unregularised run of its own layout, is its own study
    moved_none = write_fem(tmp_path / "m0.h5", _imperfection(10, 20, [(x + 4, y) for x, y in same]),
                           name="moved0", pattern="map", nx=10, ny=20, **kw)
    groups = reg_plots.regularisation_groups(runs + [fem_run(moved_none, "moved0")])
    assert [[r.stem for r in g] for g in groups] == [["c", "c_sg", "f_sg"], ["moved0", "moved"]]


def test_a_strain_asked_for_moves_the_comparison_there_and_never_beyond(runs):
    """``plot --strain e``: the table's rows at each run's row nearest e (below the strain all
    reached); a strain beyond it is compared at that strain."""
    group = [fem_run(runs[(nx, reg)], f"s{nx}{reg}") for reg in (False, True) for nx in MESHES]
    common = common_strain(group)
    early = 0.6 * common
    assert reg_plots.group_strain(group, [early]) == early
    assert reg_plots.group_strain(group, [2.0 * common]) == common
    assert reg_plots.group_strain(group, None) == common
    # through the comparisons `plot --strain` reaches (without the per-file figures)
    items = dict(compare_items([(p, "fem_biaxial", p.stem) for p in runs.values()],
                               strains=[early]))
    rows = list(csv.DictReader(io.StringIO(items["compare_regularisation.csv"])))
    for r, row in zip(group, rows):
        k = row_nearest(r, early)
        assert float(row["axial_strain"]) == pytest.approx(
            float(r.result.steps["axial_strain"][k]), rel=1e-9)
        assert float(row["axial_strain"]) < 0.8 * common
